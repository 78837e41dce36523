"""sanm_common.liveliness.watch over real DDS liveliness, in-process: a watched
name that goes silent is reported once its grace ran out, one that comes back
within the grace is not, and the grace's timer only runs while a loss is pending.

The watched writer here is MANUAL_BY_TOPIC (compatible with the watch's AUTOMATIC
request) so that the test decides when it is alive: it asserts once, then stops."""
from __future__ import annotations

import time

import pytest
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import LivelinessPolicy, QoSProfile, ReliabilityPolicy

from sanm_common import liveliness

LEASE = 0.3   # [s]


def _silent_writer(node):
    from std_msgs.msg import Empty
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, liveliness=LivelinessPolicy.MANUAL_BY_TOPIC,
                     liveliness_lease_duration=Duration(seconds=LEASE))
    return node.create_publisher(Empty, liveliness.alive_topic("/fake"), qos)


def _until(pred, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.01)
    return pred()


def _setup(ros_graph, grace: float):
    lost: list[str] = []
    watcher = ros_graph.add(Node, "watcher")
    fake = ros_graph.add(Node, "fake")
    pub = _silent_writer(fake)
    ents = liveliness.watch(watcher, ["/fake"], LEASE, lost.append, grace=lambda: grace)
    sub, timer = ents[0], ents[-1]
    assert _until(lambda: pub.get_subscription_count() >= 1, 10.0)
    return lost, pub, sub, timer


@pytest.mark.parametrize("executor", ["events", "single"])
def test_a_silent_name_is_reported_after_its_grace(executor):
    from sanm_bringup.graph import InProcessGraph
    with InProcessGraph(executor=executor) as g:
        g.start()
        lost, pub, _sub, timer = _setup(g, grace=0.4)
        assert timer.is_canceled()                  # nothing pending: no timer fires
        pub.assert_liveliness()
        t0 = time.monotonic()
        assert _until(lambda: lost, 5.0), "the silent writer was never reported"
        waited = time.monotonic() - t0
        assert lost == ["fake"]
        assert waited >= 0.4                         # not before the grace ran out
        assert _until(timer.is_canceled, 1.0)       # and idle again afterwards
        time.sleep(0.5)
        assert lost == ["fake"]                      # reported once


def test_a_name_back_within_its_grace_is_not_lost():
    from sanm_bringup.graph import InProcessGraph
    with InProcessGraph(executor="events") as g:
        g.start()
        lost, pub, _sub, timer = _setup(g, grace=3.0)
        pub.assert_liveliness()
        assert _until(lambda: not timer.is_canceled(), 5.0), "the loss never started the grace timer"
        pub.assert_liveliness()                      # back before the grace ran out
        assert _until(timer.is_canceled, 3.0)
        time.sleep(3.2)
        assert lost == []
