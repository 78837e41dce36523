"""docs/plugins.md's walk-through as written: the files it has a reader write (each fenced
block under a `` `path`: `` line) are loaded and run as the walk-through runs them, so the
walk-through cannot drift from the plug-in contract (sanm_payload_controller.plugins)
unnoticed: the payload stage is the shipped example's law plus its integral, the cable stage
the built-in's law less its cable-rate feedforward, the sweep a valid definition of the three
controllers."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "plugins.md"
PID, CABLE, SWEEP = "my_controllers/my_pid.py", "my_controllers/my_cable.py", "my_controllers/my_sweep.yaml"


def doc_files() -> dict[str, str]:
    """{path: text} of every file docs/plugins.md has the reader write."""
    found = re.finditer(r"^`([^`\n]+)`:\n\n```\w+\n(.*?)^```$", DOC.read_text(), flags=re.M | re.S)
    return {m.group(1): m.group(2) for m in found}


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    """A directory holding the walk-through's files, made the current one (as the reader's
    checkout is: the doc names the plug-ins by paths relative to it)."""
    d = tmp_path_factory.mktemp("walk")
    for name, text in doc_files().items():
        (d / name).parent.mkdir(parents=True, exist_ok=True)
        (d / name).write_text(text)
    mp = pytest.MonkeyPatch()
    mp.chdir(d)
    yield d
    mp.undo()


def _loop(kind: str, cable: str = "", duration: float = 1.0, **plugins):
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    loop = NumpyLoop(scenario_params("group_b", {"controller": {"kind": kind, "cable_kind": cable},
                                                 "plugins": plugins}))
    tr = loop.run(duration)
    assert loop.ending is None, (kind, cable, loop.ending)
    return loop, tr


def test_the_walk_through_has_the_reader_write_its_three_files():
    assert set(doc_files()) == {PID, CABLE, SWEEP}


def test_the_payload_plugin_without_its_integral_is_the_shipped_example(walk):
    """MyPID with ki = 0 is PDWrench (same law, same default gains): the same closed loop;
    with its integral it is another one, and its parameters reach it (plugins.my_pid)."""
    pid0, _ = _loop(f"{PID}:MyPID", my_pid={"ki": [0.0, 0.0, 0.0]})
    pd, _ = _loop("sanm_payload_controller.examples.pd_wrench:PDWrench")
    np.testing.assert_allclose(pid0.plant.state_vector, pd.plant.state_vector, rtol=0, atol=1e-9)
    pid, _ = _loop(f"{PID}:MyPID")
    assert np.abs(pid.plant.state_vector - pd.plant.state_vector).max() > 1e-6


def test_the_cable_plugin_flies_as_the_builtin_cable_stage(walk):
    """sanm + MyCable against sanm with the built-in cable stage, Group B for 1 s: the
    payload's path and attitude and the cables within 2 % of the built-in's (MyCable leaves
    out the cable-rate feedforward and SANM's per-cable term)."""
    from sanm_bringup.analysis.metrics import trace_metrics
    mine, tr_m = _loop("sanm", f"{CABLE}:MyCable")
    ref, tr_r = _loop("sanm")
    a, b = trace_metrics(tr_m, mine.dt), trace_metrics(tr_r, ref.dt)
    for key in ("rms_pos_err_m", "rms_att_err", "rms_cable_dir_err"):
        assert a[key] == pytest.approx(b[key], rel=0.02), key


def test_the_sweep_is_a_definition_of_the_three_controllers_with_the_plugins_parameter(walk):
    from sanm_bringup.sweeps import sweep_def as sd
    sw = sd.load(str(walk / SWEEP))
    assert sw.controllers == ("baseline", "sanm", f"{PID}:MyPID")
    assert (walk / PID).is_file()
    point = sd.points(sw)[0]
    from sanm_bringup.common.scenarios import scenario_params
    over = sd.overrides(sw, point, scenario_params(sw.base))
    assert over["plugins"]["my_pid"]["ki"] == [5.0, 5.0, 500.0]
