"""attitude_controller node: geometric attitude control of one quadrotor
(paper Sec. 3.7). One process per vehicle: parameter ``vehicle_id`` (1..n)
and the namespace ``/quad<i>`` (``-r __ns:=/quad<i>``).

Subscribes ``odom`` (nav_msgs/Odometry, this vehicle's state feed from the
plant: R_i and Omega_i [rad/s, body]) and ``cable_setpoint`` (u_i of the same
step; steps are matched by stamp); publishes ``command`` (sanm_msgs/QuadrotorCommand:
f_i, M_i, and R_ic, Omega_ic, e_Ri, e_Omegai for diagnostics). Messages go
over the raw CDR path of :mod:`sanm_common.wire`; the command is one
message object refilled every step.
"""
from __future__ import annotations

import sys

from nav_msgs.msg import Odometry

from sanm_common import conversions as cv
from sanm_common.errors import ConfigError
from sanm_common.wire import RawPublisher, subscribe

from sanm_msgs.msg import CableSetpoint, QuadrotorCommand

from .attitude_control import AttitudeController
from .params import as_controller_params
from .node_common import LockstepControllerNode, run_node


class AttitudeControllerNode(LockstepControllerNode):
    def __init__(self, **kwargs):
        super().__init__("attitude_controller", ["state", "setpoint"], **kwargs)
        vid = self.params.get("vehicle_id")
        if isinstance(vid, bool) or not isinstance(vid, int) or vid < 1:
            raise ConfigError(f"vehicle_id must be an integer 1..n (one per quadrotor), got {vid!r}")
        self.vid = vid
        ctrl_params = as_controller_params(self.params)
        if vid > ctrl_params.n:
            raise ConfigError(f"vehicle_id must be an integer 1..n = 1..{ctrl_params.n} (one per quadrotor), "
                              f"got {vid}")
        self.ctrl = AttitudeController(ctrl_params, vid - 1)
        self.ctrl.warm_up()     # JIT-compile before the graph starts stepping
        self.pub = RawPublisher(self, QuadrotorCommand, "command", self.qos)
        self.cmd = self.pub.codec.new(QuadrotorCommand(vehicle_id=vid))
        subscribe(self, Odometry, "odom", lambda m: self.offer("state", self.step_of(m.header), m), self.in_qos)
        subscribe(self, CableSetpoint, "cable_setpoint", lambda m: self.offer("setpoint", m.step, m), self.in_qos)

    def input_time(self, inputs: dict) -> float:
        return cv.to_sec(inputs["state"].header.stamp)

    def compute(self, step, t, dt, inputs):
        m, sp = inputs["state"], inputs["setpoint"]
        out = self.ctrl.update(t, dt, cv.rot(m.pose.pose.orientation), cv.arr(m.twist.twist.angular),
                               cv.arr(sp.u))
        c = self.cmd
        c.thrust = float(out["f"])
        cv.set_vec(c.moment, out["M"])
        cv.set_quat(c.attitude_command, out["R_c"])
        cv.set_vec(c.omega_command, out["W_c"])
        cv.set_vec(c.e_r, out["e_R"])
        cv.set_vec(c.e_omega, out["e_W"])
        return self._encode(step, m.header, QuadrotorCommand.STATUS_OK)

    def hold(self, step, t, inputs):
        # the command object still holds the last valid f_i, M_i (zero thrust before any)
        return self._encode(step, inputs["state"].header, QuadrotorCommand.STATUS_HOLD)

    def _encode(self, step, header, status) -> bytes:
        c = self.cmd
        c.step, c.status = step, status
        c.header = header
        return self.pub.codec.encode(c)

    def _publish_all(self, raw: bytes) -> None:
        self.pub.publish(raw)


def main(args=None) -> int:
    return run_node(AttitudeControllerNode, "attitude_controller")


if __name__ == "__main__":
    sys.exit(main())
