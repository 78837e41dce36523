"""sanm_common.liveliness over real DDS, in-process: a watched name that goes
silent is reported once its grace ran out, one that comes back within the grace
is not, and the grace's timer only runs while a loss is pending; a node that
leaves says why and is reported at once, also when its writer just disappears;
a second node of a name is named, its departure is not the member's, and the
beacon of the later one of two finds itself displaced.

The watched writer here is MANUAL_BY_TOPIC (compatible with the watch's AUTOMATIC
request) so that the test decides when it is alive: it asserts once, then stops."""
from __future__ import annotations

import time

import pytest
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from sanm_common import liveliness

LEASE = 0.3   # [s]


def _silent_writer(node):
    from std_msgs.msg import String
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, liveliness=LivelinessPolicy.MANUAL_BY_TOPIC,
                     liveliness_lease_duration=Duration(seconds=LEASE), durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return node.create_publisher(String, liveliness.alive_topic("/fake"), qos)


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
    ents = liveliness.watch(watcher, ["/fake"], LEASE, lambda name, verb, _why: lost.append(name),
                            grace=lambda: grace)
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


def _watch_all(ros_graph, seconds=None):
    gone: list[tuple[str, str, str]] = []
    watcher = ros_graph.add(Node, "watcher")
    liveliness.watch(watcher, ["/fake"], LEASE, lambda *a: gone.append(a), grace=lambda: 5.0,
                     on_second=None if seconds is None else (lambda name, line: seconds.append(line)))
    return gone


def test_a_node_that_leaves_is_reported_at_once_with_its_reason():
    from sanm_bringup.graph import InProcessGraph
    from std_msgs.msg import String
    with InProcessGraph(executor="events") as g:
        g.start()
        gone = _watch_all(g)
        pub = _silent_writer(g.add(Node, "fake"))
        assert _until(lambda: pub.get_subscription_count() >= 1, 10.0)
        pub.publish(String(data=liveliness.hello("t1", 100.0)))
        pub.assert_liveliness()
        time.sleep(0.3)
        pub.publish(String(data=liveliness.leaving("t1", "stopped by signal SIGTERM")))
        assert _until(lambda: gone, 2.0), "the leaving node was not reported"
        assert gone == [("fake", "left", "stopped by signal SIGTERM")]


_OTHER_PROCESS = """
import os, sys, time, rclpy
from rclpy.node import Node
from sanm_common import liveliness
rclpy.init()
node = Node("fake")
b = liveliness.Beacon(node, float(sys.argv[2]))
time.sleep(3.0)
print("now", flush=True)
if sys.argv[1] == "close":
    node.destroy_publisher(b.pub)      # the writer disappears without a leaving message
    time.sleep(3.0)
else:
    os._exit(0)                          # the process ends without a word: its liveliness lapses
"""


@pytest.mark.parametrize("how, verb, detail", [("close", "left", "its process ended"),
                                                ("exit", "went silent", "its process ended or hangs")])
def test_a_node_in_another_process_that_ends_without_a_word(how, verb, detail):
    """(In one process DDS reports neither a removed writer nor a lapsed liveliness.)"""
    import os
    import subprocess
    import sys
    from sanm_bringup.graph import InProcessGraph
    with InProcessGraph(executor="events") as g:
        g.start()
        gone: list = []
        watcher = g.add(Node, "watcher")
        liveliness.watch(watcher, ["/fake"], LEASE, lambda *a: gone.append((time.monotonic(),) + a),
                         grace=lambda: 0.3)
        env = dict(os.environ, ROS_DOMAIN_ID=str(g.domain.domain_id))
        p = subprocess.Popen([sys.executable, "-c", _OTHER_PROCESS, how, str(LEASE)], env=env,
                             stdout=subprocess.PIPE, text=True)
        try:
            assert p.stdout.readline().strip() == "now"
            t0 = time.monotonic()
            assert _until(lambda: gone, 5.0), f"{how}: not reported"
            assert [a[1:] for a in gone] == [("fake", verb, detail)]
            assert gone[0][0] - t0 < 2.0
        finally:
            p.kill()
            p.wait()


def test_a_second_node_of_a_name_is_named_and_its_leaving_is_not_the_members():
    from sanm_bringup.graph import InProcessGraph
    from std_msgs.msg import String
    with InProcessGraph(executor="events") as g:
        g.start()
        seconds: list[str] = []
        gone = _watch_all(g, seconds)
        first, second = _silent_writer(g.add(Node, "fake")), _silent_writer(g.add(Node, "fake2"))
        assert _until(lambda: first.get_subscription_count() >= 1 and second.get_subscription_count() >= 1, 10.0)
        first.publish(String(data=liveliness.hello("early", 100.0)))
        time.sleep(0.2)
        second.publish(String(data=liveliness.hello("late", 200.0)))
        assert _until(lambda: seconds, 2.0), "the second node was not named"
        assert "a second /fake" in seconds[0] and "not this run's" in seconds[0]
        second.publish(String(data=liveliness.leaving("late", "its role is taken")))
        time.sleep(0.5)
        assert gone == []                    # the member is still there
        first.publish(String(data=liveliness.leaving("early", "finished")))
        assert _until(lambda: gone, 2.0)
        assert gone == [("fake", "left", "finished")]


def test_the_later_of_two_beacons_of_one_name_is_displaced():
    from sanm_bringup.graph import InProcessGraph
    with InProcessGraph(executor="events") as g:
        g.start()
        a_lines: list[str] = []
        b_lines: list[str] = []
        a = liveliness.Beacon(g.add(Node, "twin"), LEASE, a_lines.append)
        time.sleep(0.05)
        b = liveliness.Beacon(g.add(Node, "twin"), LEASE, b_lines.append)
        assert _until(lambda: b_lines, 5.0), "the later beacon did not find its role taken"
        assert "another /twin runs on this ROS domain" in b_lines[0] and b.displaced
        time.sleep(0.3)
        assert a_lines == [] and a.displaced is None


def test_beacon_messages_parse():
    assert liveliness.parse(liveliness.hello("ab12", 1.5)) == ("hello", "ab12", "1.500000")
    assert liveliness.parse(liveliness.leaving("ab12", "stopped by\nsignal  SIGINT")) == (
        "leaving", "ab12", "stopped by signal SIGINT")
    assert liveliness.parse("") is None and liveliness.parse("bye x") is None
    assert liveliness.earlier((1.0, "b"), (2.0, "a")) and liveliness.earlier((1.0, "a"), (1.0, "b"))
