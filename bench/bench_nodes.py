"""Per-update cost of each controller node *with* message conversion
(CDR bytes in -> decode -> arrays -> math -> messages -> CDR bytes out, as the
nodes' raw path does it; no DDS), median over a recorded-like sequence of
inputs from the ROS-free closed loop (Group A, SANM enabled):

    payload_controller_msg_us: <v> us
    cable_controller_msg_us: <v> us
    attitude_controller_msg_us: <v> us

(the math-only figures are bench/bench_controllers.py).
"""
from __future__ import annotations

import statistics
import sys
import time

STEPS = 400


def main() -> int:
    from nav_msgs.msg import Odometry
    from rclpy.node import Node  # noqa: F401
    from sanm_bringup.graph import InProcessGraph
    from sanm_bringup.numpy_loop import NumpyLoop
    from sanm_bringup.scenarios import scenario_params
    from sanm_common import conversions as cv
    from sanm_common.ros_params import overrides
    from sanm_payload_controller.attitude_controller_node import AttitudeControllerNode
    from sanm_payload_controller.cable_controller_node import CableControllerNode
    from sanm_payload_controller.payload_controller_node import PayloadControllerNode
    from sanm_common.wire import Codec
    from sanm_msgs.msg import CableSetpoint, CableSetpoints, PayloadWrenchCommand, SystemState
    from rclpy.serialization import serialize_message

    p = scenario_params("group_a", {"sanm": {"enabled": True}})
    loop = NumpyLoop(p)
    states = []
    for k in range(STEPS):          # a realistic input sequence
        st = loop.plant.state
        out = loop.plant.outputs()
        states.append(serialize_message(cv.state_to_msg({"t": loop.plant.t, "step": k, "x0": st.x0, "v0": st.v0, "R0": st.R0,
                                       "W0": st.W0, "q": st.q, "w": st.w, "T": out["tensions"],
                                       "xq": out["quad_positions"], "vq": out["quad_velocities"],
                                       "R": st.R, "W": st.W})))
        loop.step()
    with InProcessGraph() as g:
        ov = overrides(p)
        pn = g.add(PayloadControllerNode, parameter_overrides=ov)
        cn = g.add(CableControllerNode, parameter_overrides=ov)
        an = g.add(AttitudeControllerNode, namespace="/quad1", parameter_overrides=ov + overrides({"vehicle_id": 1}))
        c_state, c_cables, c_wrench, c_one, c_odom = (Codec.of(t) for t in (
            SystemState, CableSetpoints, PayloadWrenchCommand, CableSetpoint, Odometry))
        tp, tc, ta = [], [], []
        cables_raw = None
        for k, raw in enumerate(states):
            t0 = time.perf_counter_ns()
            cab = c_cables.decode(cables_raw) if cables_raw is not None else None
            wr_raw = pn._complete(k, {"state": c_state.decode(raw), "cables": cab})[0]
            t1 = time.perf_counter_ns()
            cables_raw, each = cn._complete(k, {"state": c_state.decode(raw), "wrench": c_wrench.decode(wr_raw)})
            t2 = time.perf_counter_ns()
            sm = c_state.decode(raw)
            od = Odometry()
            od.header.stamp.sec, od.header.stamp.nanosec = sm.header.stamp.sec, sm.header.stamp.nanosec
            q = sm.quadrotors[0]
            o, w = od.pose.pose.orientation, od.twist.twist.angular
            o.x, o.y, o.z, o.w = q.orientation.x, q.orientation.y, q.orientation.z, q.orientation.w
            w.x, w.y, w.z = q.angular_velocity.x, q.angular_velocity.y, q.angular_velocity.z
            od_raw = serialize_message(od)
            t3 = time.perf_counter_ns()
            an._complete(k, {"state": c_odom.decode(od_raw), "setpoint": c_one.decode(each[0])})
            t4 = time.perf_counter_ns()
            if k >= 20:
                tp.append(t1 - t0)
                tc.append(t2 - t1)
                ta.append(t4 - t3)
    print(f"payload_controller_msg_us: {statistics.median(tp) / 1e3:.1f} us")
    print(f"cable_controller_msg_us: {statistics.median(tc) / 1e3:.1f} us")
    print(f"attitude_controller_msg_us: {statistics.median(ta) / 1e3:.1f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
