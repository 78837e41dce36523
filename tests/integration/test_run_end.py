"""A run ends, so every node ends: a controller started by hand (`ros2 run`)
exits by itself with the run's status once the plant says the run is over or
goes silent; and no process hangs in its teardown."""
from __future__ import annotations

from sanm_common.ros_params import data_qos  # the run's QoS: these stand in for its members

import subprocess
import sys
import textwrap
import time

import pytest

from tests.conftest import CONFIG

PARAMS = ["--params-file", str(CONFIG / "base_sim.yaml"), "--params-file", str(CONFIG / "base_controller.yaml"),
          "--params-file", str(CONFIG / "scenarios" / "group_a.yaml")]


def _wait_exit(proc, timeout: float):
    t0 = time.monotonic()
    while proc.poll() is None and time.monotonic() - t0 < timeout:
        time.sleep(0.05)
    return proc.poll(), time.monotonic() - t0


@pytest.mark.parametrize("state, code", [("DONE", 0), ("FAILED", 1)])
def test_controller_by_hand_exits_with_the_run(ros_processes, state, code):
    from rclpy.node import Node
    from sanm_bringup.orchestration.graph import InProcessGraph
    from sanm_msgs.msg import RunStatus, SystemState

    proc = ros_processes.run("sanm_payload_controller", "cable_controller", ros_args=PARAMS)
    with InProcessGraph(domain=ros_processes.domain) as g:
        node = g.add(Node, "fake_plant")
        status = node.create_publisher(RunStatus, "/run_status", data_qos(10))
        state_pub = node.create_publisher(SystemState, "/system_state", data_qos(10))
        assert g.spin_until(lambda: state_pub.get_subscription_count() >= 1 and status.get_subscription_count() >= 1,
                            60.0), proc.output()
        assert proc.poll() is None
        status.publish(RunStatus(state=getattr(RunStatus, f"STATE_{state}"), message="the plant's reason"))
        rc, took = _wait_exit(proc, 10.0)
    assert rc == code, proc.output()
    assert took < 3.0, f"took {took:.1f} s to end"


def test_controllers_end_when_the_plant_goes_silent(ros_processes):
    """A plant that dies without a final status: its liveliness ends the run."""
    plant = ros_processes.run("cable_sim", "cable_sim_node", ros_args=PARAMS + ["-p", "sim.min_state_subscribers:=1",
                                                                              "-p", "sim.duration:=600.0"])
    ctrl = ros_processes.run("sanm_payload_controller", "payload_controller", ros_args=PARAMS)
    # the payload controller alone does not let the lockstep plant step (no vehicles): the plant
    # waits in start-up. The controller watches the plant once it reads the plant's beacon
    # (the plant's own reader of it is the first): then a lease for the match to settle
    from rclpy.node import Node
    from sanm_bringup.orchestration.graph import InProcessGraph
    from sanm_common import liveliness
    with InProcessGraph(domain=ros_processes.domain) as g:
        probe = g.add(Node, "probe")
        assert g.spin_until(lambda: probe.count_subscribers(liveliness.alive_topic("/cable_sim")) >= 2, 90.0), \
            plant.output() + ctrl.output()
    time.sleep(2.0)
    assert plant.poll() is None and ctrl.poll() is None, plant.output() + ctrl.output()
    import os
    import signal
    os.killpg(plant.popen.pid, signal.SIGKILL)
    rc, took = _wait_exit(ctrl, 20.0)
    assert rc == 1, ctrl.output()
    assert "cable_sim went silent" in ctrl.output()
    # before the first step a silent plant gets the start-up grace (liveliness.START_GRACE)
    assert took < 15.0, f"took {took:.1f} s"


def _hanging_teardown(tmp_path, name: str, hang: str):
    """Run a node that ends at once and whose ``destroy_node`` runs ``hang`` (a statement
    that never returns); the CompletedProcess and the seconds it took."""
    script = tmp_path / f"{name}.py"
    script.write_text(textwrap.dedent(f"""
        import ctypes, sys, time
        from rclpy.node import Node
        from sanm_common import ros_spin

        class Hangs(Node):
            def __init__(self):
                super().__init__("{name}")
            def finished(self):
                return True                 # ends at once
            def destroy_node(self):
                {hang}                      # ... and never finishes tearing down

        sys.exit(ros_spin.run_nodes([Hangs], "hangs"))
    """))
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=60)
    return r, time.monotonic() - t0


def test_teardown_cannot_hang(tmp_path):
    """A node whose teardown hangs (as Fast DDS participant teardown was seen to) is cut
    short after ros_spin.TEARDOWN_LIMIT, with one line saying so."""
    r, took = _hanging_teardown(tmp_path, "hangs", "time.sleep(120)")
    from sanm_common.ros_spin import TEARDOWN_LIMIT
    assert took < TEARDOWN_LIMIT + 10, took
    assert r.returncode == 3, (r.returncode, r.stderr)
    assert "shutdown took longer than" in r.stderr.strip().splitlines()[-1], r.stderr


def test_teardown_stuck_in_a_c_call_holding_the_gil_cannot_hang(tmp_path):
    """A teardown stuck in a C call that holds the GIL (rcl_node_fini was seen to, in CI, for
    over 10 s), where the Python timer cannot fire: faulthandler's thread ends the process
    ros_spin.GIL_FREE_MARGIN s after TEARDOWN_LIMIT, status 1, with every thread's stack."""
    # libc sleep(3) through PyDLL: the GIL stays held
    r, took = _hanging_teardown(tmp_path, "hangs_holding_the_gil", "ctypes.PyDLL(None).sleep(120)")
    from sanm_common.ros_spin import GIL_FREE_MARGIN, TEARDOWN_LIMIT
    assert r.returncode == 1, (r.returncode, r.stderr)
    assert "Timeout (" in r.stderr and "destroy_node" in r.stderr, r.stderr
    assert "shutdown took longer than" not in r.stderr, r.stderr     # (the Python timer never ran)
    # process start-up (imports, DDS) comes on top of the teardown's bound
    assert took < TEARDOWN_LIMIT + GIL_FREE_MARGIN + 4.0, took
