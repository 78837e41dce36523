"""The node graph (all nodes in-process, real rclpy pub/sub, lockstep) is the
same closed loop as the ROS-free one: same math, same order, same one-step
delay of the cable errors. The only difference is the quaternion round trip
of attitudes through the messages (~1e-16 per step)."""
from __future__ import annotations

import numpy as np
import pytest


@pytest.mark.parametrize("group, sanm", [("group_a", False), ("group_c", True), ("team_n6", True)])
def test_node_graph_reproduces_numpy_loop(group, sanm):
    from sanm_bringup.orchestration.inprocess import run_inprocess
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params

    duration = 0.5
    p = scenario_params(group, {"sim": {"duration": duration}, "sanm": {"enabled": sanm}})
    r = run_inprocess(p)
    assert r["done"] and not r["failed"], r["message"]
    loop = NumpyLoop(p)
    loop.run(duration)
    y_graph = r["nodes"]["plant"].plant.state_vector
    y_loop = loop.plant.state_vector
    assert r["nodes"]["plant"].k == loop.k == int(round(duration * 400))
    np.testing.assert_allclose(y_graph, y_loop, rtol=0, atol=1e-8)
    # the graph stops when the plant is done: the payload controller may or may not
    # have answered the final state (one more update); compare after as many updates
    pc = r["nodes"]["payload"].ctrl
    assert pc.steps - loop.pc.steps in (0, 1), (pc.steps, loop.pc.steps)
    if pc.steps > loop.pc.steps:
        loop.control()
    est = pc.estimates
    np.testing.assert_allclose(est["m0_bar"], loop.pc.estimates["m0_bar"], atol=1e-9)
    np.testing.assert_allclose(est["W_R"], loop.pc.estimates["W_R"], atol=1e-8)
