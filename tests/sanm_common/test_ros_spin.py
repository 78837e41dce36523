"""The drive loop's sweep (sanm_common.ros_spin.Sweep): messages in a reader's
cache that no event announced reach their callback, in order, once."""
from __future__ import annotations

import threading
import time

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def _pair(graph, raw: bool):
    from std_msgs.msg import UInt32
    got = []
    a = graph.add(Node, "talker")
    b = graph.add(Node, "listener")
    pub = a.create_publisher(UInt32, "/count", QOS)
    b.create_subscription(UInt32, "/count", got.append, QOS, raw=raw)
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    return pub, b, got


def _values(got, raw: bool):
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import UInt32
    return [deserialize_message(m, UInt32).data if raw else m.data for m in got]


def test_the_sweep_delivers_what_no_executor_took(ros_graph):
    """Nothing spins: the messages sit in the reader's cache; the sweep hands them
    to the callback in order and counts them per topic."""
    from sanm_common.ros_spin import Sweep
    from std_msgs.msg import UInt32
    for raw in (False, True):
        pub, listener, got = _pair(ros_graph, raw)
        for k in range(50):
            pub.publish(UInt32(data=k))
        sweep = Sweep([listener])
        deadline = time.monotonic() + 10.0
        while len(got) < 50 and time.monotonic() < deadline:
            sweep()
            time.sleep(0.01)
        assert _values(got, raw) == list(range(50))
        assert listener.swept == {"/count": 50}
        for node in list(ros_graph.nodes):
            ros_graph.executor.remove_node(node)
            node.destroy_node()
        ros_graph.nodes.clear()


def test_the_sweep_and_the_events_executor_deliver_each_message_once():
    """The EventsExecutor and the sweep take from the same subscription (a stream
    from another thread while the drive loop runs, paced so that the reader's
    history, 1000 deep, never overflows): every message once, in order."""
    from sanm_bringup.orchestration.graph import InProcessGraph
    from sanm_common.ros_spin import drive
    from std_msgs.msg import UInt32
    g = InProcessGraph(executor="events")
    try:
        pub, listener, got = _pair(g, raw=True)
        N = 3000
        stop = threading.Event()
        spin = threading.Thread(target=drive, args=(g.executor, stop.is_set),
                                kwargs={"period": 0.005, "ok": g.context.ok, "nodes": g.nodes})
        spin.start()
        for k in range(N):
            pub.publish(UInt32(data=k))
            time.sleep(0.0002)
        deadline = time.monotonic() + 20.0
        while len(got) < N and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.2)           # nothing more may come (a second delivery)
        stop.set()
        spin.join(5.0)
        assert _values(got, True) == list(range(N))
    finally:
        g.close()
