"""attitude_controller node: geometric attitude control of one quadrotor
(paper Sec. 3.7). One process per vehicle: parameter ``vehicle_id`` (1..n)
and the namespace ``/quad<i>`` (``-r __ns:=/quad<i>``).

Subscribes ``odom`` (nav_msgs/Odometry, this vehicle's state feed from the
plant: R_i and Omega_i [rad/s, body]) and ``cable_setpoint`` (u_i of the same
step; steps are matched by stamp); publishes ``command`` (sanm_msgs/QuadrotorCommand:
f_i, M_i, and R_ic, Omega_ic, e_Ri, e_Omegai for diagnostics).
"""
from __future__ import annotations

import sys

from sanm_common import conversions as cv
from sanm_common.errors import ConfigError
from nav_msgs.msg import Odometry

from sanm_msgs.msg import CableSetpoint, QuadrotorCommand

from .attitude_control import AttitudeController
from .node_common import LockstepControllerNode, run_node


class AttitudeControllerNode(LockstepControllerNode):
    def __init__(self, **kwargs):
        super().__init__("attitude_controller", ["state", "setpoint"], **kwargs)
        vid = self.params.get("vehicle_id")
        if isinstance(vid, bool) or not isinstance(vid, int) or vid < 1:
            raise ConfigError(f"vehicle_id must be an integer 1..n (one per quadrotor), got {vid!r}")
        self.vid = vid
        self.ctrl = AttitudeController(self.params, vid - 1)
        self.ctrl.warm_up()     # JIT-compile before the graph starts stepping
        self.pub = self.create_publisher(QuadrotorCommand, "command", self.qos)
        self.create_subscription(Odometry, "odom", lambda m: self.offer("state", self.step_of(m.header), m), self.qos)
        self.create_subscription(CableSetpoint, "cable_setpoint", lambda m: self.offer("setpoint", m.step, m), self.qos)

    def input_time(self, inputs: dict) -> float:
        return cv.to_sec(inputs["state"].header.stamp)

    def compute(self, step, t, dt, inputs):
        m, sp = inputs["state"], inputs["setpoint"]
        out = self.ctrl.update(t, dt, cv.rot(m.pose.pose.orientation), cv.arr(m.twist.twist.angular),
                               cv.arr(sp.u))
        c = QuadrotorCommand(step=step, vehicle_id=self.vid, thrust=out["f"], moment=cv.vec(out["M"]),
                             attitude_command=cv.quat(out["R_c"]), omega_command=cv.vec(out["W_c"]),
                             e_r=cv.vec(out["e_R"]), e_omega=cv.vec(out["e_W"]),
                             status=QuadrotorCommand.STATUS_OK)
        c.header = m.header
        return c

    def hold(self, step, t, inputs):
        m = inputs["state"]
        c = QuadrotorCommand(step=step, vehicle_id=self.vid, status=QuadrotorCommand.STATUS_HOLD)
        if self.held is not None:
            c.thrust, c.moment = self.held.thrust, self.held.moment
            c.attitude_command, c.omega_command = self.held.attitude_command, self.held.omega_command
        c.header = m.header
        return c

    def _publish_all(self, msg) -> None:
        self.pub.publish(msg)


def main(args=None) -> int:
    return run_node(AttitudeControllerNode, "attitude_controller")


if __name__ == "__main__":
    sys.exit(main())
