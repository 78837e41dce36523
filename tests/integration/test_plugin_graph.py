"""A controller plug-in (sanm_payload_controller.plugins) in the node graph: the example
PDWrench run by the real nodes equals the ROS-free loop and its bag is labelled with the
plug-in's name (in this process, and, a user's file named by a relative path, in each
layout's processes); a plug-in that fails mid-run is a logged reject and the payload
controller's hold, not a crash."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sanm_payload_controller"))
import plugin_cases as cases  # noqa: E402
from sanm_bringup.orchestration.layouts import LAYOUTS  # noqa: E402

PD = "sanm_payload_controller.examples.pd_wrench:PDWrench"


def _params(kind: str, duration: float, **case) -> dict:
    from sanm_bringup.common.scenarios import scenario_params
    p = scenario_params("group_b", {"sim": {"duration": duration}, "controller": {"kind": kind}})
    if case:
        p.setdefault("plugins", {})["case"] = case
    return p


def _bag_info(bag) -> str:
    r = subprocess.run([sys.executable, "-m", "sanm_bringup.bag_cli", "info", str(bag)], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_the_example_plugin_in_the_graph_is_the_ros_free_loop_and_its_bag_says_so(tmp_path):
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.bags.bagio import load_run
    from sanm_bringup.orchestration.inprocess import run_inprocess
    from sanm_payload_controller.plugins import PluginPayloadController
    p = _params(PD, 0.5)
    bag = tmp_path / "bag"
    r = run_inprocess(p, bag=bag)
    assert r["done"] and not r["failed"], r["message"]
    assert isinstance(r["nodes"]["payload"].ctrl, PluginPayloadController)
    loop = NumpyLoop(p)
    loop.run(0.5)
    assert r["nodes"]["plant"].k == loop.k == 200
    np.testing.assert_allclose(r["nodes"]["plant"].plant.state_vector, loop.plant.state_vector, rtol=0, atol=1e-8)
    assert f"controller: {PD}\n" in _bag_info(bag)
    run = load_run(bag)
    assert run["controller"] == PD
    # the wrench commands carry the adapter's outputs: the nominal mass, no SANM
    assert np.allclose(run["m0_hat"], p["controller"]["m0_ref"]) and not np.any(run["phi_x"])


def test_a_plugin_that_fails_mid_run_is_rejected_and_held_by_the_node(tmp_path):
    """From t = 0.1 s (step 40) the plug-in raises: the payload controller rejects each step
    (logged) and holds its last valid wrench (status HOLD); the run goes on to its end."""
    from sanm_bringup.bags.bagio import open_reader, read_messages
    from sanm_bringup.orchestration.inprocess import run_inprocess
    from sanm_common import topics
    from sanm_msgs.msg import PayloadWrenchCommand
    p = _params(cases.kind("FailsLater"), 0.2, t_fail=0.1, how="raise")
    bag = tmp_path / "bag"
    r = run_inprocess(p, bag=bag)
    assert r["done"] and not r["failed"], r["message"]
    node = r["nodes"]["payload"]
    assert node.ctrl.steps == 40 and node.rejects >= 40, (node.ctrl.steps, node.rejects)
    rd = open_reader(bag)
    try:
        cmds = {m.step: (m.status, [m.wrench.force.x, m.wrench.force.y, m.wrench.force.z])
                for _t, _ts, m in read_messages(rd, [topics.WRENCH_COMMAND])}
    finally:
        rd.close()
    assert {cmds[k][0] for k in range(40)} == {PayloadWrenchCommand.STATUS_OK}
    held = [k for k in cmds if k >= 40]
    assert len(held) >= 39 and {cmds[k][0] for k in held} == {PayloadWrenchCommand.STATUS_HOLD}
    assert all(cmds[k][1] == cmds[39][1] for k in held)          # the last valid wrench
    assert r["nodes"]["plant"].k == 80


#: a user's plug-in file, the example PD by another name (docs/plugins.md has the reader write one)
MINE = "from sanm_payload_controller.examples.pd_wrench import PDWrench\n\n\nclass Mine(PDWrench):\n    pass\n"


@pytest.mark.slow
@pytest.mark.parametrize("layout", LAYOUTS)
def test_a_plugin_file_in_every_layout(tmp_path, layout):
    """`run --controller mine.py:Mine --layout L` for each layout (one process per node, the two
    sides of the link, all in one), the plug-in a file of the user's named by a path relative to
    the directory `run` starts in: it is loaded in whichever process runs the payload controller;
    completed, and the bag says its name."""
    (tmp_path / "mine.py").write_text(MINE)
    bag = tmp_path / "bag"
    r = subprocess.run([sys.executable, "-m", "sanm_bringup.run", "group_b", "--controller", "mine.py:Mine",
                        "--layout", layout, "--duration", "0.25", "--bag", str(bag), "--logs", str(tmp_path / "logs")],
                       capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert r.stdout.strip().splitlines()[-1].startswith("completed:"), r.stdout
    assert "controller: mine.py:Mine\n" in _bag_info(bag)
