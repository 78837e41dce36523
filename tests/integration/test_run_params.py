"""One run, one configuration (issue 27 item 1; sanm_common.run_params): every node
publishes its parameters once and latched, the recorder keeps them, the plant refuses a
run whose nodes disagree on what must agree, and `bag info` takes the controller from
what the payload controller ran.

The graphs here are the real nodes, in this process (``ros_graph``) or as the processes
of a by-hand split layout (``ros_processes``), each node given its own parameters as a
user's terminals would."""
from __future__ import annotations

import copy
import subprocess
import sys

import pytest

from sanm_common import topics

N = 3
DURATION = 0.0125      # [s] 5 control steps


@pytest.fixture(scope="module")
def base():
    from sanm_bringup.common.scenarios import scenario_params
    p = scenario_params("group_b")
    p["sim"].update(duration=DURATION, min_state_subscribers=3, wait_for_vehicles=True, start_delay=0.0,
                    marker_decimation=0)
    return p


def _with(params: dict, **sections) -> dict:
    p = copy.deepcopy(params)
    for sec, values in sections.items():
        p.setdefault(sec, {}).update(values)
    return p


def add_run(graph, bag, plant, payload, cable, vehicles, recorder) -> dict:
    """Every node of one run in ``graph``, each with its own parameters (nested dicts)."""
    from cable_sim.plant_node import PlantNode
    from sanm_bringup.bags.recorder_node import RecorderNode
    from sanm_common.ros_params import overrides
    from sanm_payload_controller.attitude_controller_node import AttitudeControllerNode
    from sanm_payload_controller.cable_controller_node import CableControllerNode
    from sanm_payload_controller.payload_controller_node import PayloadControllerNode
    nodes = {"recorder": graph.add(RecorderNode, parameter_overrides=overrides(
        _with(recorder, recorder={"output": str(bag)})))}
    nodes["payload"] = graph.add(PayloadControllerNode, parameter_overrides=overrides(payload))
    nodes["cable"] = graph.add(CableControllerNode, parameter_overrides=overrides(cable))
    for i in range(1, N + 1):
        nodes[f"att{i}"] = graph.add(AttitudeControllerNode, namespace=topics.vehicle_ns(i),
                                     parameter_overrides=overrides({**vehicles, "vehicle_id": i}))
    nodes["plant"] = graph.add(PlantNode, parameter_overrides=overrides(plant))
    return nodes


def _end(graph, nodes, timeout=240.0) -> None:
    """Spin until the plant is done and every other node saw the run's end; close the bag."""
    others = [n for k, n in nodes.items() if k != "plant"]
    assert graph.spin_here_until(lambda: nodes["plant"].done and all(n.run_end.ended for n in others), timeout), \
        nodes["plant"].message
    nodes["recorder"].finish()


def _bag_cli(*args):
    return subprocess.run([sys.executable, "-m", "sanm_bringup.bag_cli", *map(str, args)], capture_output=True,
                          text=True, timeout=120)


def _recorded(bag) -> tuple[dict, dict]:
    """(custom data, {node: its NodeParameters messages}) of a bag."""
    from sanm_bringup.bags.bagio import custom_data, open_reader, read_messages
    r = open_reader(bag)
    try:
        per_node: dict = {}
        for _t, _ts, m in read_messages(r, [topics.NODE_PARAMS]):
            per_node.setdefault(m.node, []).append(m)
        return custom_data(r), per_node
    finally:
        r.close()


MEMBERS = {"/cable_sim", "/payload_controller", "/cable_controller", "/recorder",
           *(f"/quad{i}/attitude_controller" for i in range(1, N + 1))}


def test_the_motivating_mismatch_is_refused_and_every_node_ends(ros_graph, base, tmp_path):
    """Issue 27: the recorder and the vehicles given sanm.enabled false, the ground station
    not. Was: a bag labelled baseline of a run whose payload controller ran SANM. Now the
    plant refuses to start: FAILED with one line naming the key and the nodes; every node
    ends with a non-zero exit code; the bag says why."""
    told = _with(base, sanm={"enabled": False})
    bag = tmp_path / "refused"
    nodes = add_run(ros_graph, bag, plant=told, payload=base, cable=base, vehicles=told, recorder=told)
    _end(ros_graph, nodes)
    plant = nodes["plant"]
    assert plant.failed and plant.k == 0, plant.message
    assert plant.message.startswith("refused to start the run: parameters that must agree differ between nodes: "
                                    "controller.kind / sanm.enabled: sanm at /payload_controller (which runs it); "
                                    "baseline at /cable_sim, /quad1/attitude_controller, /quad2/attitude_controller, "
                                    "/quad3/attitude_controller, /recorder"), plant.message
    assert "\n" not in plant.message
    assert {k: n.close() for k, n in nodes.items()} == {k: 1 for k in nodes}      # every node: non-zero
    meta, per_node = _recorded(bag)
    assert meta["sanm.run_end"] == f"failed: {plant.message}"
    assert set(per_node) == MEMBERS and all(len(v) == 1 for v in per_node.values())
    assert meta["sanm.controller"] == "sanm"                      # what the payload controller would have run
    r = _bag_cli("info", bag)
    assert r.returncode == 0, r.stderr
    assert "controller: sanm" in r.stdout
    assert "parameters: 7 nodes on /sanm/node_params (`bag params` prints them): parameters that must agree " \
           "differ between nodes: controller.kind / sanm.enabled" in r.stdout, r.stdout


def test_controller_kind_on_the_ground_station_alone_is_enough(ros_graph, base, tmp_path):
    """``controller.kind: baseline`` given to the payload and cable controllers only: the run
    goes, the payload controller runs the baseline, the bag records every node's parameters
    and says baseline (the recorder and the plant were never told)."""
    from sanm_bringup.bags.bagio import load_run, open_reader, read_messages
    gs = _with(base, controller={"kind": "baseline"})
    bag = tmp_path / "gs_alone"
    nodes = add_run(ros_graph, bag, plant=base, payload=gs, cable=gs, vehicles=base, recorder=base)
    _end(ros_graph, nodes)
    plant = nodes["plant"]
    assert plant.done and not plant.failed, plant.message
    meta, per_node = _recorded(bag)
    assert set(per_node) == MEMBERS and all(len(v) == 1 for v in per_node.values())
    told = {name: ms[0].controller for name, ms in per_node.items()}
    assert told == {name: ("baseline" if name in ("/payload_controller", "/cable_controller") else "")
                    for name in MEMBERS}
    for ms in per_node.values():        # each the node's whole parameters, with their hash
        import hashlib
        import yaml
        m = ms[0]
        assert hashlib.sha256(m.parameters.encode()).hexdigest() == m.hash
        assert yaml.safe_load(m.parameters)["scenario"]["name"] == "group_b"
    assert yaml.safe_load(per_node["/recorder"][0].parameters)["recorder"]["output"] == str(bag)
    assert meta["sanm.controller"] == "baseline" and meta["sanm.scenario"] == "group_b"
    assert set(yaml.safe_load(meta["sanm.nodes"])) == MEMBERS
    r = open_reader(bag)
    try:
        assert {m.sanm_enabled for _t, _ts, m in read_messages(r, [topics.WRENCH_COMMAND])} == {False}
        statuses = [m for _t, _ts, m in read_messages(r, [topics.RUN_STATUS])]
    finally:
        r.close()
    assert statuses[-1].controller == "baseline"         # the plant's status says the run's, not its own
    out = _bag_cli("info", bag).stdout
    assert "scenario:   group_b   controller: baseline\n" in out, out
    assert "(`bag params` prints them): the keys that must agree do" in out
    assert load_run(bag)["controller"] == "baseline"
    p = _bag_cli("params", bag)
    assert p.returncode == 0 and p.stdout.splitlines()[-1] == "the keys that must agree do", p.stdout
    assert "/payload_controller" in p.stdout and "controller baseline" in p.stdout
    yml = _bag_cli("params", bag, "--node", "/payload_controller").stdout
    assert yaml.safe_load(yml)["controller"]["kind"] == "baseline"


@pytest.mark.slow
def test_by_hand_split_layout_with_the_mismatch_is_refused_in_one_line(ros_processes, tmp_path):
    """The same mismatch as a user's terminals start it (the split layout: recorder,
    `container ground_station`, `container vehicles`), -p sanm.enabled:=false on all but the
    ground station: every process ends non-zero without a traceback, and the plant's one
    error line names the key and the nodes."""
    import time

    from tests.conftest import CONFIG
    files = [a for f in ("base_sim.yaml", "base_controller.yaml", "scenarios/group_b.yaml", "overlays/stable.yaml")
             for a in ("--params-file", str(CONFIG / f))]
    off = ["-p", "sanm.enabled:=false"]
    bag = tmp_path / "bag"
    procs = [ros_processes.run("sanm_bringup", "recorder", files + off + ["-p", f"recorder.output:={bag}"],
                               name="recorder"),
             ros_processes.run("sanm_bringup", "container", files, args=["ground_station"], name="ground_station"),
             ros_processes.run("sanm_bringup", "container", files + off + [
                 "-p", "sim.min_state_subscribers:=3", "-p", "sim.wait_for_vehicles:=true"], args=["vehicles"],
                 name="vehicles")]
    t0 = time.monotonic()
    while any(p.poll() is None for p in procs) and time.monotonic() - t0 < 240:
        time.sleep(0.2)
    outs = {p.name: p.output() for p in procs}
    assert {p.name: p.poll() for p in procs} == {"recorder": 1, "ground_station": 1, "vehicles": 1}, outs
    assert not any("Traceback" in o for o in outs.values()), outs
    refusals = [ln for ln in outs["vehicles"].splitlines() if "[cable_sim]: refused to start the run" in ln]
    assert len(refusals) == 1, outs["vehicles"]
    # the plant refuses as soon as the members it waits for disagree; the recorder (not one the
    # plant waits for here) is named too when its parameters were in by then (a fresh clone's run:
    # they were not)
    assert ("controller.kind / sanm.enabled: sanm at /payload_controller (which runs it); baseline at /cable_sim, "
            "/quad1/attitude_controller, /quad2/attitude_controller, /quad3/attitude_controller"
            in refusals[0]), refusals[0]
    r = _bag_cli("info", bag)
    assert r.returncode == 0 and "run end:    failed: refused to start the run" in r.stdout, r.stdout + r.stderr
