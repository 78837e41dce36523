"""sanm_common.liveliness over real DDS: a watched name that goes silent is
reported once its grace ran out, one that comes back within the grace is not,
and the grace's timer only runs while a loss is pending; a node that leaves says
why and is reported at once, also when its writer just disappears; a second
node of a name is named and its departure is not the member's; the later of two
beacons of one name finds itself displaced; and between the nodes of one
process a lapsed liveliness is no departure.

The watched node ("/fake") runs in another process, driven line by line from
here (DDS reports neither a removed writer nor liveliness in one process). Its
writer is MANUAL_BY_TOPIC (compatible with the watch's AUTOMATIC request) so
that the test decides when it is alive."""
from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest
from rclpy.node import Node

from sanm_common import liveliness

LEASE = 0.3   # [s]

_FAKE = """
import os, sys, rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from sanm_common import liveliness
rclpy.init()
node = Node("fake")
lease = float(sys.argv[1])
qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, liveliness=LivelinessPolicy.MANUAL_BY_TOPIC,
                 liveliness_lease_duration=Duration(seconds=lease), durability=DurabilityPolicy.TRANSIENT_LOCAL)
pubs = {}
print("ready", flush=True)
for line in sys.stdin:
    cmd, _, arg = line.strip().partition(" ")
    if cmd == "writer":                      # writer <key>
        pubs[arg] = node.create_publisher(String, liveliness.alive_topic("/fake"), qos)
    elif cmd == "say":                       # say <key> <text>
        key, _, text = arg.partition(" ")
        pubs[key].publish(String(data=text))
        pubs[key].assert_liveliness()
    elif cmd == "assert":
        for p in pubs.values():
            p.assert_liveliness()
    elif cmd == "close":                     # the writer disappears without a leaving message
        node.destroy_publisher(pubs.pop(arg))
    elif cmd == "beacon":                    # a real beacon of a node named <arg>
        beacon = liveliness.Beacon(Node(arg), lease, lambda line: None)
    elif cmd == "exit":
        os._exit(0)
    print("ok", flush=True)
"""


class Fake:
    """The watched node in another process (module docstring)."""

    def __init__(self, domain_id: int):
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
        self.p = subprocess.Popen([sys.executable, "-c", _FAKE, str(LEASE)], env=env, text=True,
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        assert self.p.stdout.readline().strip() == "ready"

    def __call__(self, line: str) -> None:
        self.p.stdin.write(line + "\n")
        self.p.stdin.flush()
        if line != "exit":
            assert self.p.stdout.readline().strip() == "ok"

    def close(self) -> None:
        self.p.kill()
        self.p.wait()


def _until(pred, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.01)
    return pred()


@pytest.fixture(params=["events", "single"])
def watched(request):
    """(graph, fake, watch(grace) -> (gone, seconds, timer))."""
    from sanm_bringup.orchestration.graph import InProcessGraph
    g = InProcessGraph(executor=request.param)
    g.start()
    fake = Fake(g.domain.domain_id)

    def watch(grace: float):
        gone: list[tuple[str, str, str]] = []
        seconds: list[str] = []
        watcher = g.add(Node, "watcher")
        ents = liveliness.watch(watcher, ["/fake"], LEASE, lambda *a: gone.append(a), grace=lambda: grace,
                                on_second=lambda _name, line: seconds.append(line))
        return gone, seconds, ents[-1]
    try:
        yield g, fake, watch
    finally:
        fake.close()
        g.close()


def _matched(g, fake_key_count: int = 1) -> None:
    node = g.nodes[-1]
    assert _until(lambda: node.count_publishers(liveliness.alive_topic("/fake")) >= fake_key_count, 10.0)
    time.sleep(0.3)                 # (matched both ways)


def test_a_silent_name_is_reported_after_its_grace(watched):
    g, fake, watch = watched
    gone, _s, timer = watch(grace=0.4)
    fake("writer a")
    _matched(g)
    assert timer.is_canceled()                  # nothing pending: no timer fires
    fake("say a " + liveliness.hello("t1", 100.0))
    t0 = time.monotonic()
    assert _until(lambda: gone, 5.0), "the silent writer was never reported"
    waited = time.monotonic() - t0
    assert gone == [("fake", "went silent", "its process ended or hangs")]
    assert waited >= 0.4                         # not before the grace ran out
    assert _until(timer.is_canceled, 1.0)       # and idle again afterwards
    time.sleep(0.5)
    assert len(gone) == 1                        # reported once


def test_a_name_back_within_its_grace_is_not_lost(watched):
    g, fake, watch = watched
    gone, _s, timer = watch(grace=3.0)
    fake("writer a")
    _matched(g)
    fake("assert")
    assert _until(lambda: not timer.is_canceled(), 5.0), "the loss never started the grace timer"
    fake("assert")                               # back before the grace ran out
    assert _until(timer.is_canceled, 3.0)
    time.sleep(3.2)
    assert gone == []


@pytest.mark.parametrize("how, grace, verb, detail, within", [
    # its leaving message: at once, long before the grace
    ("say a " + liveliness.leaving("t1", "stopped by signal SIGTERM"), 5.0, "left", "stopped by signal SIGTERM", 1.0),
    # its writer removed without a word (a clean close): left
    ("close a", 0.3, "left", "its process ended", 2.0),
    # its process gone without a word: its liveliness lapses
    ("exit", 0.3, "went silent", "its process ended or hangs", 2.0)])
def test_a_node_that_leaves_is_reported_with_its_reason(watched, how, grace, verb, detail, within):
    g, fake, watch = watched
    gone, _s, _t = watch(grace=grace)
    fake("writer a")
    _matched(g)
    fake("say a " + liveliness.hello("t1", 100.0))
    time.sleep(0.1)
    t0 = time.monotonic()
    fake(how)
    assert _until(lambda: gone, 5.0), f"{how}: not reported"
    assert gone == [("fake", verb, detail)]
    assert time.monotonic() - t0 < within


def test_a_second_node_of_a_name_is_named_and_its_leaving_is_not_the_members(watched):
    g, fake, watch = watched
    gone, seconds, _t = watch(grace=5.0)
    fake("writer a")
    fake("writer b")
    _matched(g, 2)
    fake("say a " + liveliness.hello("early", 100.0))
    time.sleep(0.2)
    fake("say b " + liveliness.hello("late", 200.0))
    assert _until(lambda: seconds, 2.0), "the second node was not named"
    assert "a second /fake" in seconds[0] and "not this run's" in seconds[0]
    fake("say b " + liveliness.leaving("late", "its role is taken"))
    time.sleep(0.5)
    assert gone == []                    # the member is still there
    fake("say a " + liveliness.leaving("early", "finished"))
    assert _until(lambda: gone, 2.0)
    assert gone == [("fake", "left", "finished")]


def test_a_displaced_node_heard_before_the_member_is_no_departure(watched):
    """A second graph's node whose hello arrived before the run member's (the member's
    TRANSIENT_LOCAL history is late) finds its role taken and leaves: its leaving and its
    writer's removal are named as a second node, never reported as the member's departure
    (a second graph's controllers ended with "cable_controller left during start-up")."""
    g, fake, watch = watched
    gone, seconds, _t = watch(grace=5.0)
    fake("writer b")
    _matched(g)
    fake("say b " + liveliness.hello("late", 200.0))
    time.sleep(0.2)
    why = "another /fake runs on this ROS domain (since 10:00:00): this one leaves"
    assert liveliness.is_displacement(why)
    fake("say b " + liveliness.leaving("late", why))
    assert _until(lambda: seconds, 2.0), "the displaced node was not named"
    fake("close b")
    time.sleep(1.5)                      # > LEFT_GRACE: a removal would have been reported
    assert gone == []
    fake("writer a")                     # the member's beacon, heard later, is still watched
    fake("say a " + liveliness.hello("early", 100.0))
    time.sleep(0.2)
    fake("say a " + liveliness.leaving("early", "finished"))
    assert _until(lambda: gone, 2.0)
    assert gone == [("fake", "left", "finished")]


def test_the_later_of_two_beacons_of_one_name_is_displaced(watched):
    """A node whose role another process holds already finds the other's hello (transient
    local) on its own topic; the first one is not displaced by the second."""
    g, fake, _watch = watched
    fake("beacon twin")
    time.sleep(0.2)
    lines: list[str] = []
    b = liveliness.Beacon(g.add(Node, "twin"), LEASE, lines.append)
    assert _until(lambda: lines, 10.0), "the later beacon did not find its role taken"
    assert "another /twin runs on this ROS domain" in lines[0] and b.displaced


def test_a_beacon_in_the_same_process_is_not_lost_after_its_hello(ros_graph):
    """In one process Fast DDS does not assert AUTOMATIC liveliness: a beacon that sent its
    hello reads as lost one lease later (seen in the composed layout); no departure."""
    ros_graph.start()
    gone: list = []
    watcher = ros_graph.add(Node, "watcher")
    liveliness.watch(watcher, ["/fake"], LEASE, lambda *a: gone.append(a), grace=lambda: 0.1)
    liveliness.Beacon(ros_graph.add(Node, "fake"), LEASE)
    time.sleep(10 * LEASE)
    assert gone == []


def test_beacon_messages_parse():
    assert liveliness.parse(liveliness.hello("ab12", 1.5)) == ("hello", "ab12", "1.500000")
    assert liveliness.parse(liveliness.leaving("ab12", "stopped by\nsignal  SIGINT")) == (
        "leaving", "ab12", "stopped by signal SIGINT")
    assert liveliness.parse("") is None and liveliness.parse("bye x") is None
    assert liveliness.earlier((1.0, "b"), (2.0, "a")) and liveliness.earlier((1.0, "a"), (1.0, "b"))
