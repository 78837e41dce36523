"""A project node in a separate process on the pip setup, `ros2 run`'s clear errors
for a missing package or executable, and which executables a user gets (the
graph's tests start every node with `ros2 run`)."""
from __future__ import annotations

import subprocess
import sys

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy


#: the smoke node, for the project's own tests only (not installed for `ros2 run`)
SMOKE = [sys.executable, "-m", "sanm_bringup.orchestration.smoke"]


def test_a_node_in_another_process_answers(ros_processes):
    from sanm_msgs.msg import RunStatus

    proc = ros_processes.popen(SMOKE, "smoke")
    # talk to it from a node on the process graph's domain
    from sanm_bringup.orchestration.graph import InProcessGraph
    with InProcessGraph(domain=ros_processes.domain) as g:
        node = g.add(Node, "ping_client")
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        got = []
        node.create_subscription(RunStatus, "pong", got.append, qos)
        pub = node.create_publisher(RunStatus, "ping", qos)

        def ping():
            assert proc.poll() is None, proc.output()
            if pub.get_subscription_count() and not got:
                pub.publish(RunStatus(message="hello"))
            return bool(got)

        assert g.spin_until(ping, timeout=30.0), proc.output()
    assert got[0].message == "pong:hello"
    assert ros_processes.stop(proc) == 0, proc.output()   # clean exit on SIGINT


def _ros2_run(*args):
    return subprocess.run(["ros2", "run", *args], capture_output=True, text=True, timeout=60)


def test_ros2_run_unknown_package():
    r = _ros2_run("no_such_pkg", "node")
    assert r.returncode != 0
    assert r.stderr.strip().splitlines() == ["Package 'no_such_pkg' not found"]


def test_ros2_run_unknown_executable():
    r = _ros2_run("cable_sim", "no_such_exe")
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "'no_such_exe'" in lines[0] and "'cable_sim'" in lines[0]


def test_the_smoke_node_is_not_a_users_executable():
    """`smoke` is the tests' node: `ros2 run sanm_bringup smoke` is refused, and what
    `ros2 run sanm_bringup` offers is the user's tools and nodes."""
    r = _ros2_run("sanm_bringup", "smoke")
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "No executable found: 'smoke'" in lines[0], lines
    offered = lines[0].split("(executables of 'sanm_bringup': ")[1].rstrip(")").split(", ")
    assert offered == ["bag", "container", "demo", "live_view", "long_runs", "recorder", "run", "sweep"], offered
