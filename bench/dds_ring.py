"""A ring of processes passing bare byte messages: the DDS floor of the graph.

Each member ``k`` of an ``m``-ring subscribes ``/sanm_ring/hop<k>`` and
publishes a std_msgs/UInt8MultiArray of ``size[k+1]`` bytes on
``/sanm_ring/hop<k+1 mod m>``; member 0 closes the ring and times it. Used
by bench/bench_graph.py as ``dds_floor_ms`` (the same number of sequential
hops as one lockstep step, with messages of the same serialized sizes).

    python bench/dds_ring.py member K M SIZE      (runs until SIGINT/SIGTERM)
    python bench/dds_ring.py leader M SIZE0 CYCLES
        (prints 'median_ms: X' and 'cpu_us_per_hop: Y': the leader's own CPU,
         all threads, per cycle = one take + one publish, the rclpy cost of a hop)

Every member takes raw (serialized) messages and publishes pre-serialized
bytes, the cheapest path rclpy offers and the one the graph's nodes use
(sanm_common.wire).
"""
from __future__ import annotations

import resource
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from std_msgs.msg import UInt8MultiArray

from sanm_common.ros_spin import init as ros_init, make_executor, signalled, spin

QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def _payload(size: int) -> bytes:
    """A serialized UInt8MultiArray of ``size`` serialized bytes in all."""
    empty = len(serialize_message(UInt8MultiArray()))
    return serialize_message(UInt8MultiArray(data=bytes(max(0, size - empty))))


def member(k: int, m: int, size: int) -> int:
    ros_init()
    node = Node(f"ring_{k}")
    out = _payload(size)
    pub = node.create_publisher(UInt8MultiArray, f"/sanm_ring/hop{(k + 1) % m}", QOS)
    node.create_subscription(UInt8MultiArray, f"/sanm_ring/hop{k}", lambda _m: pub.publish(out), QOS, raw=True)
    try:
        spin(node)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def leader(m: int, size: int, cycles: int) -> int:
    ros_init()
    node = Node("ring_0")
    got = []
    out = _payload(size)
    pub = node.create_publisher(UInt8MultiArray, "/sanm_ring/hop1", QOS)
    node.create_subscription(UInt8MultiArray, "/sanm_ring/hop0", lambda _m: got.append(time.perf_counter()), QOS,
                             raw=True)
    ex = make_executor()
    ex.add_node(node)
    # the whole ring must be matched: probe until a message comes back
    t_end = time.monotonic() + 60.0
    while not got and time.monotonic() < t_end and not signalled():
        pub.publish(out)
        t_probe = time.monotonic()
        while not got and time.monotonic() - t_probe < 0.5:
            ex.spin_once(timeout_sec=0.05)
    if not got:
        print("dds_ring: the ring never closed", file=sys.stderr)
        return 1
    time.sleep(0.5)
    for _ in range(20):
        ex.spin_once(timeout_sec=0.01)
    lat = []
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    for _ in range(cycles):
        n0 = len(got)
        t0 = time.perf_counter()
        pub.publish(out)
        while len(got) == n0:
            ex.spin_once(timeout_sec=1.0)
        lat.append(got[-1] - t0)
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    lat.sort()
    print(f"median_ms: {1e3 * lat[len(lat) // 2]:.4f}")
    print(f"cpu_us_per_hop: {1e6 * cpu / cycles:.1f}")
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    role = sys.argv[1]
    if role == "member":
        sys.exit(member(int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])))
    sys.exit(leader(int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])))
