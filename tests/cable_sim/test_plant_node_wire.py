"""The plant node's lockstep step in one compiled call (cable_sim.node_kernel.node_step)
against its readable path (the scheduler's hold, Plant.step, the messages' fill and the
limits' check in Python), fed the same commands' bytes: every outgoing buffer byte for
byte after every step, the same rejects, the same end - through commands rejected by
the hold (NaN, beyond sim.max_thrust), a command on another vehicle's topic, slack
cables (thrust cut: the cable events take the readable Plant.step) and a limit passed
(saturation: the run ends FAILED naming it). Stepping compiles nothing beyond the
node's warm-up."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sanm_common.ros_params import overrides

STEPS = 170


def _params():
    from sanm_bringup.common.scenarios import scenario_params
    p = scenario_params("group_b")
    p["sim"]["duration"] = 1.0
    p["plant"]["saturation_time"] = 0.02            # [s] 8 steps: the run's end below
    p["plant"]["cable"]["max_tension"] = 1e4         # [N] the slack cable's snap taut is no end here
    return p


def _commands(f0, M0, case: str) -> list[list[tuple[int, bytes]]]:
    """Per step, [(vehicle index of the topic, QuadrotorCommand bytes)]: ``case`` "slack"
    (rejects, a slack cable, then saturation while it is slack) or "limit" (saturation
    with every cable taut)."""
    from rclpy.serialization import serialize_message
    from sanm_msgs.msg import QuadrotorCommand
    n = len(f0)
    steps = []
    for k in range(STEPS):
        row = []
        for i in range(n):
            c = QuadrotorCommand(step=k, vehicle_id=i + 1)
            c.header.frame_id = f"quad{i + 1}"
            c.thrust = float(f0[i]) * (1.0 + 0.02 * math.sin(0.3 * k + i))
            c.moment.x, c.moment.y, c.moment.z = (float(M0[i][r]) + 0.01 * math.cos(0.2 * k + r) for r in range(3))
            if k == 5 and i == 1:
                c.thrust = math.nan                  # rejected: the hold keeps step 4's
            if k == 8 and i == 0:
                c.thrust = 1e4                       # beyond sim.max_thrust: rejected
            if k == 11 and i == 2:
                c.vehicle_id = 2                     # on quad3's topic: rejected (the readable step)
            if case == "slack" and 20 <= k < 110:
                # quad1 at full thrust, the others' cut: quad1's cable goes slack (~ step 90)
                c.thrust = 100.0 if i == 0 else 0.0
            if k >= (140 if case == "slack" else 30) and i == 0:
                c.thrust = 150.0                     # outside plant.thrust_range, held: saturation
            row.append((i, serialize_message(c)))
        steps.append(row)
    return steps


def _feed(wire: bool, case: str, monkeypatch) -> list:
    from cable_sim import node_kernel, plant_node
    from sanm_bringup.orchestration.graph import InProcessGraph
    monkeypatch.setattr(plant_node, "WIRE", wire)
    real, codes = plant_node.node_step, []

    def counted(*args):                     # node_step's result of every step it took
        codes.append(real(*args))
        return codes[-1]
    monkeypatch.setattr(plant_node, "node_step", counted)
    out = []
    with InProcessGraph(executor="events") as g:
        node = g.add(plant_node.PlantNode, parameter_overrides=overrides(_params()))
        assert (node.wire is not None) is wire
        msgs = node.msgs
        bufs = [msgs.o_state, msgs.o_dist, *msgs.o_odom, msgs.o_odom0, msgs.o_tf, msgs.o_markers, msgs.o_clock]
        cbs = {s.topic_name: s.callback for s in node.subscriptions}
        f0, M0 = node.plant.outputs()["command"]
        compiled = len(node_kernel.node_step.signatures)
        taut = []
        for row in _commands(f0, M0, case):
            codes.append(None)              # (None: the step's readable, or not taken)
            for i, raw in row:
                cbs[f"/quad{i + 1}/command"](raw)
            taut.append((bool(node.plant.taut.all()), codes[-1]))
            out.append((node.k, node.done, node.failed, node.message, node.sched.hold.rejected,
                        [bytes(o.buf) for o in bufs]))
            if node.done:
                break
        assert len(node_kernel.node_step.signatures) == compiled       # nothing compiled while stepping
    return out, taut


@pytest.mark.parametrize("case", ["slack", "limit"])
def test_compiled_step_equals_the_readable_one(case, monkeypatch):
    from cable_sim import node_kernel as nk
    fast, steps = _feed(True, case, monkeypatch)
    readable, _ = _feed(False, case, monkeypatch)
    assert [r[:5] for r in fast] == [r[:5] for r in readable]
    for k, (a, b) in enumerate(zip(fast, readable)):
        assert a[5] == b[5], f"step {k}: a buffer differs"
    # what the feed went through (steps: (every cable taut after it, node_step's result or
    # None: the readable step)): rejects (NaN, beyond max_thrust, another vehicle's id),
    # compiled steps, and the run's end on a limit
    assert fast[4][4] == 0 and fast[5][4] == 1 and fast[8][4] == 2 and fast[11][4] == 3
    assert steps[5] == steps[8] == (True, nk.DONE) and steps[11] == (True, None)
    k, done, failed, message = fast[-1][:4]
    assert done and failed and "saturation" in message, message
    if case == "slack":                 # a cable event: Plant.step takes it, and every slack period
        first = next(j for j, (taut, _) in enumerate(steps) if not taut)
        assert steps[first] == (False, nk.EVENT) and all(c is None for _, c in steps[first + 1:]) and k > 140
    else:                               # the limit seen by the compiled step, named by the readable check
        assert all(taut for taut, _ in steps) and steps[-1] == (True, nk.LIMIT) and 30 < k < 60


def test_the_readable_path_is_taken_where_the_compiled_one_is_not(monkeypatch):
    """Real time and an actuator delay: the readable path (node.wire None)."""
    from cable_sim import plant_node
    from sanm_bringup.orchestration.graph import InProcessGraph
    for change in ({"sim": {"mode": "realtime"}}, {"plant": {"actuator_delay": 0.005}}):
        p = _params()
        for sec, kv in change.items():
            p[sec].update(kv)
        with InProcessGraph(executor="events") as g:
            node = g.add(plant_node.PlantNode, parameter_overrides=overrides(p))
            assert node.wire is None, change


def test_the_warm_up_leaves_the_node_untouched(monkeypatch):
    """Building the node (its warm-up of node_step on copies) changes neither the plant's
    state nor the hold."""
    from cable_sim import plant_node
    from sanm_bringup.orchestration.graph import InProcessGraph
    monkeypatch.setattr(plant_node, "WIRE", False)
    with InProcessGraph(executor="events") as g:
        ref = g.add(plant_node.PlantNode, parameter_overrides=overrides(_params()))
        z, f = ref.plant.hybrid_view.copy(), ref.sched.hold.f.copy()
    monkeypatch.setattr(plant_node, "WIRE", True)
    with InProcessGraph(executor="events") as g:
        node = g.add(plant_node.PlantNode, parameter_overrides=overrides(_params()))
        assert node.wire is not None
        assert np.array_equal(node.plant.hybrid_view, z) and np.array_equal(node.sched.hold.f, f)
        assert node.plant.t == 0.0 and node.k == 0
