"""The topics one run's graph publishes: what a complete bag of it holds.

The names are the nodes' own (cable_sim/plant_node.py,
sanm_payload_controller/*_node.py); the recorder waits for every one of
them before it lets the lockstep plant start (``recorder.expect_topics``).
"""
from __future__ import annotations


def graph_topics(n: int) -> list[str]:
    """Every topic of an n-quadrotor run (plant, payload controller, cable
    controller, attitude controllers /quad<i>)."""
    plant = ["/clock", "/system_state", "/disturbances", "/run_status", "/payload/odom", "/sanm/markers"]
    payload = ["/payload/wrench_command", "/sanm/diagnostics", "/payload/wrench"]
    cable = ["/cable_setpoints"]
    per_vehicle = []
    for i in range(1, n + 1):
        per_vehicle += [f"/quad{i}/odom", f"/quad{i}/cable_setpoint", f"/quad{i}/command"]
    return plant + payload + cable + per_vehicle
