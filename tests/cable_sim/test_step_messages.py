"""step_messages.py: the plant node's per-step messages filled by one compiled call
(message_kernel.fill_step) are the readable fill's (StepMessages.fill_readable), byte for
byte, on every message the node publishes, through taut and slack periods."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from sanm_common.ros_params import overrides

STEPS = 80


def _commands(params) -> list:
    """Per step, each vehicle's serialized QuadrotorCommand: the team's hover thrust."""
    from rclpy.serialization import serialize_message
    from sanm_common import conversions as cv
    from sanm_common import prototypes as proto
    p = params["plant"]
    n = int(p["n"])
    hover = (float(p["m0"]) + float(np.sum(p["m"]))) * 9.81 / n
    dt = 1.0 / float(params["sim"]["control_rate"])
    steps = []
    for k in range(STEPS):
        msgs = []
        for i in range(1, n + 1):
            m = proto.command(i)
            m.step, m.header.stamp = k, cv.stamp(k * dt)
            m.thrust = hover
            msgs.append((f"/quad{i}/command", serialize_message(m)))
        steps.append(msgs)
    return steps


def _run(params, steps, compiled: bool, monkeypatch) -> tuple[list, list]:
    from cable_sim import step_messages
    from cable_sim.message_kernel import fill_step
    from cable_sim.plant_node import PlantNode
    from sanm_bringup.orchestration.graph import InProcessGraph
    monkeypatch.setattr(step_messages, "FILL_COMPILED", compiled)
    got, taut = [], []
    with InProcessGraph(executor="events") as g:
        node = g.add(PlantNode, parameter_overrides=overrides(params))
        # quad1 starts 0.3 m inside its cable's reach: slack until the cable pulls taut again
        pl = node.plant
        s0 = pl.state
        l1 = float(pl.params.l[0])
        pl.reset(replace(s0, taut=np.array([False, True, True]), d=np.array([0.7 * l1, *pl.params.l[1:]]),
                         d_dot=np.array([0.5, 0.0, 0.0])), t=0.0)
        assert (node.msgs._fill_args is not None) is compiled
        outs = [o for o in vars(node.msgs).values() if hasattr(o, "buf") and hasattr(o, "layout")]
        outs += node.msgs.o_odom
        cbs = {s.topic_name: s.callback for s in node.subscriptions}
        compiled_before = len(getattr(fill_step, "signatures", ()))
        for step in steps:
            for topic, raw in step:
                cbs[topic](raw)
            got.append([bytes(o.buf) for o in outs])
            taut.append(node.plant.outputs()["taut"].copy())
        # called as the warm-up typed it: nothing compiled while stepping
        assert len(getattr(fill_step, "signatures", ())) == compiled_before
    return got, taut


def test_the_compiled_fill_is_the_readable_one(monkeypatch):
    from sanm_bringup.common.scenarios import scenario_params
    params = scenario_params("group_a", {"sim": {"duration": 10.0, "marker_decimation": 1,
                                                 "odometry_decimation": 1, "liveliness_lease": 0.0}})
    steps = _commands(params)
    fast, taut = _run(params, steps, True, monkeypatch)
    slow, _ = _run(params, steps, False, monkeypatch)
    assert not np.all(taut) and np.any(np.all(taut, axis=1))           # taut periods and slack ones
    assert len(fast) == STEPS and fast == slow
