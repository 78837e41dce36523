"""The whole graph in one process (as the tests and `inprocess_rtf` run it).

``InProcessRun(params)`` adds the plant, payload controller, cable
controller, one attitude controller per quadrotor (namespace /quad<i>) and,
optionally, the recorder to an :class:`InProcessGraph` and runs the scenario
to its end in lockstep.
"""
from __future__ import annotations

import time
from pathlib import Path

from sanm_common import topics
from sanm_common.ros_params import overrides

from .graph import InProcessGraph


def add_graph(graph: InProcessGraph, params: dict, bag: Path | None = None, more_subscribers: int = 0) -> dict:
    """Add every node of one run to ``graph``; returns them by name. ``more_subscribers``:
    /system_state subscribers the plant waits for beyond the graph's own (e.g. a live view's)."""
    from cable_sim.plant_node import PlantNode
    from sanm_payload_controller.attitude_controller_node import AttitudeControllerNode
    from sanm_payload_controller.cable_controller_node import CableControllerNode
    from sanm_payload_controller.payload_controller_node import PayloadControllerNode

    n = int(params["plant"]["n"])
    p = {**params, "sim": {**params["sim"], "min_state_subscribers": 2 + (bag is not None) + more_subscribers,
                           "wait_for_vehicles": True,
                           "start_delay": 0.0}}
    ov = overrides(p)
    nodes = {}
    if bag is not None:
        from ..bags.recorder_node import RecorderNode
        nodes["recorder"] = graph.add(RecorderNode, parameter_overrides=overrides(
            {**p, "recorder": {**p.get("recorder", {}), "output": str(bag)}}))
    nodes["payload"] = graph.add(PayloadControllerNode, parameter_overrides=ov)
    nodes["cable"] = graph.add(CableControllerNode, parameter_overrides=ov)
    for i in range(1, n + 1):
        nodes[f"att{i}"] = graph.add(AttitudeControllerNode, namespace=topics.vehicle_ns(i),
                                     parameter_overrides=ov + overrides({"vehicle_id": i}))
    nodes["plant"] = graph.add(PlantNode, parameter_overrides=ov)
    return nodes


def run_inprocess(params: dict, bag: Path | None = None, executor: str = "events",
                  timeout: float = 600.0) -> dict:
    """Run one scenario to its end in this process; returns the nodes and wall time."""
    with InProcessGraph(executor=executor) as g:
        nodes = add_graph(g, params, bag)
        t0 = time.monotonic()
        g.spin_here_until(lambda: nodes["plant"].done, timeout)
        wall = time.monotonic() - t0
        if "recorder" in nodes:
            nodes["recorder"].finish()
        plant = nodes["plant"]
        return {"nodes": nodes, "wall_s": wall, "done": plant.done, "failed": plant.failed,
                "message": plant.message, "sim_s": plant.plant.t}
