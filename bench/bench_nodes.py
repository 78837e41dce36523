"""Per-update cost of each controller node *with* message conversion
(messages -> arrays -> math -> messages; no DDS), median over a recorded-like
sequence of inputs from the ROS-free closed loop (Group A, SANM enabled):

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

    p = scenario_params("group_a", {"sanm": {"enabled": True}})
    loop = NumpyLoop(p)
    states = []
    for k in range(STEPS):          # a realistic input sequence
        st = loop.plant.state
        out = loop.plant.outputs()
        states.append(cv.state_to_msg({"t": loop.plant.t, "step": k, "x0": st.x0, "v0": st.v0, "R0": st.R0,
                                       "W0": st.W0, "q": st.q, "w": st.w, "T": out["tensions"],
                                       "xq": out["quad_positions"], "vq": out["quad_velocities"],
                                       "R": st.R, "W": st.W}))
        loop.step()
    with InProcessGraph() as g:
        ov = overrides(p)
        pn = g.add(PayloadControllerNode, parameter_overrides=ov)
        cn = g.add(CableControllerNode, parameter_overrides=ov)
        an = g.add(AttitudeControllerNode, namespace="/quad1", parameter_overrides=ov + overrides({"vehicle_id": 1}))
        tp, tc, ta = [], [], []
        cables = None
        for k, sm in enumerate(states):
            t0 = time.perf_counter_ns()
            wr = pn._complete(k, {"state": sm, "cables": cables})[0]
            t1 = time.perf_counter_ns()
            cables = cn._complete(k, {"state": sm, "wrench": wr})
            t2 = time.perf_counter_ns()
            q = sm.quadrotors[0]
            od = Odometry()
            od.header = sm.header
            od.pose.pose.orientation, od.twist.twist.angular = q.orientation, q.angular_velocity
            t3 = time.perf_counter_ns()
            an._complete(k, {"state": od, "setpoint": cables.cables[0]})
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
