"""Per-message cost of the ways to turn CDR into arrays and back, SystemState
with n = 3 (median): rclpy's Python message classes, the rosbags CDR
(de)serializer, and the fixed-layout path the nodes use (sanm_common.cdr):

    rclpy_deserialize_state_us, rosbags_deserialize_state_us, layout_read_state_us
    (the payload controller's fields: matches + float gather + step/stamp),
    rclpy_serialize_state_us, rosbags_serialize_state_us, layout_write_state_us
    (the plant's: one float scatter + scalars + bytes), vector3_construct_us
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
    import numpy as np
    from sanm_common import prototypes
    from sanm_common.cdr import Layout
    lay = Layout.of("sanm_msgs/msg/SystemState", prototypes.system_state(3))
    raw = bytes(ts.serialize_cdr(ts.deserialize_cdr(serialize_message(prototypes.system_state(3)),
                                                     "sanm_msgs/msg/SystemState"), "sanm_msgs/msg/SystemState"))
    rd = lay.floats(x0="payload_pose.position", quat0="payload_pose.orientation", v0="payload_twist.linear",
                    W0="payload_twist.angular", q="cables[*].q")
    sc = lay.scalars("header.stamp.sec", "header.stamp.nanosec", "step")

    def layout_read():
        lay.matches(raw)
        rd.read(raw)
        sc.read(raw)
    print(f"layout_read_state_us: {median_us(layout_read):.1f} us")
    # every float64 of the state, as the plant writes them (cable_sim/step_messages.py); the
    # cables' taut flags are bools, written with the scalars
    allf = lay.floats(x="payload_pose", t="payload_twist", q="cables[*].q", w="cables[*].omega",
                      T="cables[*].tension", d="cables[*].length", impulse="cables[*].impulse",
                      qp="quadrotors[*].position", qv="quadrotors[*].velocity", qo="quadrotors[*].orientation",
                      qw="quadrotors[*].angular_velocity", mt="min_tension")
    vals = np.arange(len(allf.index), dtype=float)
    buf = lay.new_buffer()
    ws = lay.scalars("header.stamp.sec", "header.stamp.nanosec", "step", "slack", *[f"cables[{i}].taut" for i in range(3)])

    def layout_write():
        allf.write_flat(buf, vals)
        ws.write(buf, 1, 2, 3, False, True, True, True)
        bytes(buf)
    print(f"layout_write_state_us: {median_us(layout_write):.1f} us")
    print(f"vector3_construct_us: {median_us(lambda: Vector3(x=1.0, y=2.0, z=3.0), 20000):.2f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
