"""Slow end-to-end: every wait for the graph is bounded and names who is missing
by role and vehicle, and a discovery problem as such, on every side.

* The plant started first and one attitude controller killed during start-up:
  was "2 of 3 subscribers of /system_state" after 120 s, quad2 not named.
* A ground station given a wrong discovery-server address: ran on silently
  (the controllers had no start-up timeout at all) while the vehicles gave up
  naming nobody."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import time

import pytest

from tests.conftest import CONFIG

STARTUP = 15.0     # [s wall] sim.startup_timeout of the one-process sides
#: [s wall] that of the seven processes started at once (on two busy cores their imports and
#: compiles took more than 15 s before every node had subscribed)
STARTUP_ALL = 40.0
PARAMS = ["--params-file", str(CONFIG / "base_sim.yaml"), "--params-file", str(CONFIG / "base_controller.yaml"),
          "--params-file", str(CONFIG / "scenarios" / "group_a.yaml"), "-p", f"sim.startup_timeout:={STARTUP}"]


@pytest.mark.slow
def test_a_vehicle_that_never_joins_is_named_by_the_plants_wait(ros_processes, tmp_path):
    """The run's processes started by hand, the plant first; quad2's killed at once."""
    from sanm_bringup.orchestration.run import node_commands
    cmds = node_commands("group_a", "baseline", tmp_path / "bag",
                         {"sim.duration": 5.0, "sim.startup_timeout": STARTUP_ALL}, layout="processes")
    cmds = [c for c in cmds if c.has_plant] + [c for c in cmds if not c.has_plant]
    procs = {c.name: ros_processes.run(c.package, c.executable, ros_args=c.ros_args, args=c.args, name=c.name)
             for c in cmds}
    ros_processes.stop(procs["attitude_controller_2"], grace=0.0, first=signal.SIGKILL)
    plant = procs["cable_sim"]
    t0 = time.monotonic()
    while plant.poll() is None and time.monotonic() - t0 < STARTUP_ALL + 60:
        time.sleep(0.1)
    took = time.monotonic() - t0
    out = plant.output()
    assert plant.poll() == 1, out[-2000:]
    line = [ln for ln in out.splitlines() if "graph incomplete after" in ln][-1]
    assert "nobody on /quad2/odom" in line, line
    assert "never joined: quad2's attitude controller (/quad2/attitude_controller)" in line, line
    assert "the recorder" not in line.split("never joined:")[1], line     # it was there (waiting for quad2)
    assert "nobody on /quad1/odom" not in line, line
    assert took < STARTUP_ALL + 30, took


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
@pytest.mark.parametrize("side, phrase", [
    ("ground_station", "no plant (/cable_sim) within 15 s: no other process found on this ROS domain: "
                       "a discovery problem"),
    ("vehicles", "no other process found on this ROS domain: a discovery problem"),
])
def test_a_wrong_discovery_server_is_named_on_each_side(ros_processes, side, phrase):
    """Each side alone, pointed at a discovery server that is not there: it ends within its
    start-up timeout, names discovery as the likely cause, and shows its own settings."""
    server = f"127.0.0.1:{_free_port()}"
    ros_processes.env["ROS_DISCOVERY_SERVER"] = server
    plant = ["-p", "sim.min_state_subscribers:=2", "-p", "sim.wait_for_vehicles:=true"] if side == "vehicles" else []
    proc = ros_processes.run("sanm_bringup", "container", args=[side], ros_args=PARAMS + plant)
    t0 = time.monotonic()
    while proc.poll() is None and time.monotonic() - t0 < STARTUP + 60:
        time.sleep(0.1)
    took = time.monotonic() - t0
    out = proc.output()
    assert proc.poll() == 1, (proc.poll(), out[-2000:])
    assert took < STARTUP + 30, took
    assert phrase in out and f"ROS_DISCOVERY_SERVER={server}" in out, out[-2000:]
    if side == "vehicles":
        assert "never joined: the payload controller (/payload_controller), the cable controller" in out, out[-2000:]
    assert "Traceback" not in out
