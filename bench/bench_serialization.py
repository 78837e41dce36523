"""Why the graph is slow: per-message cost of rclpy's Python message handling
against the rosbags CDR (de)serializer, SystemState with n = 3 (median):

    rclpy_deserialize_state_us, rosbags_deserialize_state_us,
    rclpy_serialize_state_us, rosbags_serialize_state_us, vector3_construct_us
"""
from __future__ import annotations

import statistics
import sys
import time


def median_us(fn, n: int = 2000) -> float:
    ts = []
    for _ in range(n):
        t0 = time.perf_counter_ns()
        fn()
        ts.append(time.perf_counter_ns() - t0)
    return statistics.median(ts) / 1e3


def main() -> int:
    from geometry_msgs.msg import Vector3
    from rclpy.serialization import deserialize_message, serialize_message
    from sanm_common.typestore import typestore
    from sanm_msgs.msg import CableState, QuadrotorState, SystemState

    ts = typestore()
    m = SystemState(cables=[CableState() for _ in range(3)], quadrotors=[QuadrotorState() for _ in range(3)])
    raw = serialize_message(m)
    d = ts.deserialize_cdr(raw, "sanm_msgs/msg/SystemState")
    print(f"rclpy_deserialize_state_us: {median_us(lambda: deserialize_message(raw, SystemState)):.1f} us")
    print(f"rosbags_deserialize_state_us: {median_us(lambda: ts.deserialize_cdr(raw, 'sanm_msgs/msg/SystemState')):.1f} us")
    print(f"rclpy_serialize_state_us: {median_us(lambda: serialize_message(m)):.1f} us")
    print(f"rosbags_serialize_state_us: {median_us(lambda: ts.serialize_cdr(d, 'sanm_msgs/msg/SystemState')):.1f} us")
    print(f"vector3_construct_us: {median_us(lambda: Vector3(x=1.0, y=2.0, z=3.0), 20000):.2f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
