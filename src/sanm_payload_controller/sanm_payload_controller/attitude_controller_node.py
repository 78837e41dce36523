"""attitude_controller node: geometric attitude control of one quadrotor
(paper Sec. 3.7). One node per vehicle: parameter ``vehicle_id`` (1..n)
and the namespace ``/quad<i>`` (``-r __ns:=/quad<i>``).

Subscribes ``odom`` (nav_msgs/Odometry, this vehicle's state feed from the
plant: R_i and Omega_i [rad/s, body]) and ``cable_setpoint`` (u_i of the same
step; steps are matched by stamp); publishes ``command`` (sanm_msgs/QuadrotorCommand:
f_i, M_i, and R_ic, Omega_ic, e_Ri, e_Omegai for diagnostics). Fixed-layout
message path (:mod:`sanm_common.wire`): the command is one buffer refilled
every step; the step from the decoded odometry and setpoint to the command's
floats (checks, R_i from its quaternion, the controller, R_ic to a
quaternion) is one compiled call, ``AttitudeController.command``.
"""
from __future__ import annotations

import sys

import numpy as np
from nav_msgs.msg import Odometry

from sanm_common import prototypes as proto
from sanm_common import topics
from sanm_common.errors import ConfigError
from sanm_common.wire import STAMP, Outgoing, subscribe
from sanm_msgs.msg import CableSetpoint, QuadrotorCommand

from .attitude_control import COMMAND_SIZE, AttitudeController
from .node_common import QUAT_TOL, LockstepControllerNode, run_node
from .params import as_controller_params

#: who a reject names: the odometry's quaternion, the cable setpoint, the thrust bound
LABELS = ("odom pose.pose.orientation", "cable setpoint", "sim.max_thrust")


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
        self.o_cmd = Outgoing(self, QuadrotorCommand, topics.COMMAND, self.qos, proto.command(vid))
        self.w_cmd = self.o_cmd.floats(f="thrust", M="moment", q_c="attitude_command", W_c="omega_command",
                                       e_R="e_r", e_W="e_omega")
        self.w_cmd_s = self.o_cmd.scalars("header.stamp.sec", "header.stamp.nanosec", "step", "status")
        # the command's floats, in the order of w_cmd's fields (AttitudeController.command)
        self._cmd = np.zeros(COMMAND_SIZE)
        subscribe(self, Odometry, topics.ODOM, lambda m: self.offer("state", self.step_of(m), m), self.in_qos,
                  floats={"quat": "pose.pose.orientation", "W": "twist.twist.angular"}, scalars=STAMP)
        subscribe(self, CableSetpoint, topics.CABLE_SETPOINT, lambda m: self.offer("setpoint", m["step"], m),
                  self.in_qos, floats={"u": "u"}, scalars={"step": "step"})

    def compute(self, step, t, dt, inputs):
        m, sp = inputs["state"], inputs["setpoint"]
        self.ctrl.command(t, dt, m["quat"], m["W"], sp["u"], self._cmd, QUAT_TOL, self.max_thrust, LABELS)
        self.w_cmd.write_flat(self.o_cmd.buf, self._cmd)
        return self._stamp(step, m, QuadrotorCommand.STATUS_OK)

    def hold(self, step, t, inputs):
        # the command buffer still holds the last valid f_i, M_i (zero thrust before any)
        return self._stamp(step, inputs["state"], QuadrotorCommand.STATUS_HOLD)

    def _stamp(self, step, m, status) -> bool:
        self.w_cmd_s.write(self.o_cmd.buf, m["sec"], m["nsec"], step, status)
        return True

    def _publish_all(self, _out) -> None:
        self.o_cmd.publish()


def main(args=None) -> int:
    return run_node(AttitudeControllerNode, "attitude_controller")


if __name__ == "__main__":
    sys.exit(main())
