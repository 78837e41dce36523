"""sanm_common.rclpy_internals: rclpy's private internals in one module, verified for one
rclpy; another is one line and exit code 2 at start-up, not a failure later."""
from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from sanm_common import rclpy_internals as ri
from sanm_common.errors import ConfigError


def test_this_rclpy_is_the_verified_one():
    assert ri.rclpy_version() in ri.VERIFIED
    ri.check_version()


def test_another_rclpy_is_one_line_naming_both(monkeypatch):
    monkeypatch.delenv("SANM_RCLPY_UNVERIFIED", raising=False)
    with pytest.raises(ConfigError) as exc:
        ri.check_version("99.0.0")
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(f"rclpy 99.0.0 is not the verified {ri.VERIFIED[0]}")
    monkeypatch.setenv("SANM_RCLPY_UNVERIFIED", "1")
    ri.check_version("99.0.0")           # asked for: runs on it


def test_an_executable_on_another_rclpy_says_one_line_and_exits_2():
    code = ("import sys; from sanm_common import rclpy_internals as r; r.VERIFIED = ('0.0.1',); "
            "from sanm_common.ros_spin import run; sys.exit(run(lambda: None, 'probe'))")
    env = {k: v for k, v in os.environ.items() if k != "SANM_RCLPY_UNVERIFIED"}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, env=env)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"probe: rclpy {ri.rclpy_version()} is not the verified 0.0.1")


def test_the_internals_exist_and_work_on_this_rclpy(ros_graph):
    """What the module reaches into: the raw publish, a take, the delivery by callback type
    (message only, and message with MessageInfo). Nothing spins: only take() delivers."""
    from rclpy.node import Node
    from rclpy.serialization import serialize_message
    from std_msgs.msg import UInt32
    a = ros_graph.add(Node, "talker")
    b = ros_graph.add(Node, "listener")
    pub = a.create_publisher(UInt32, "/n", 10)
    got, with_info = [], []
    sub = b.create_subscription(UInt32, "/n", got.append, 10, raw=True)
    sub2 = b.create_subscription(UInt32, "/n", lambda m, info: with_info.append((m, info)), 10)
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() < 2 and time.monotonic() < deadline:
        time.sleep(0.01)
    publish = ri.raw_publisher(pub)
    assert publish is not pub.publish            # the pybind publisher's publish_raw
    for k in range(3):
        publish(serialize_message(UInt32(data=k)))
    taken = []
    deadline = time.monotonic() + 10.0
    while len(taken) < 6 and time.monotonic() < deadline:
        for s in (sub, sub2):
            info = ri.take(s)
            if info is not None:
                taken.append(s)
                ri.deliver(s, info)
        time.sleep(0.01)
    assert len(taken) == 6 and ri.take(sub) is None
    assert got == [serialize_message(UInt32(data=k)) for k in range(3)]
    assert [m.data for m, _ in with_info] == [0, 1, 2]
    assert all("source_timestamp" in info for _, info in with_info)      # rclpy's MessageInfo dict
