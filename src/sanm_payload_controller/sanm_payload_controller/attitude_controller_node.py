"""attitude_controller node: geometric attitude control of one quadrotor
(paper Sec. 3.7). One node per vehicle: parameter ``vehicle_id`` (1..n)
and the namespace ``/quad<i>`` (``-r __ns:=/quad<i>``).

Subscribes ``odom`` (nav_msgs/Odometry, this vehicle's state feed from the
plant: R_i and Omega_i [rad/s, body]) and ``cable_setpoint`` (u_i of the same
step; steps are matched by stamp); publishes ``command`` (sanm_msgs/QuadrotorCommand:
f_i, M_i, and R_ic, Omega_ic, e_Ri, e_Omegai for diagnostics). Fixed-layout
message path (:mod:`sanm_common.wire`): the command is one buffer refilled
every step.
"""
from __future__ import annotations

import sys

import numpy as np
from nav_msgs.msg import Odometry

from sanm_common import prototypes as proto
from sanm_common import topics
from sanm_common.errors import ConfigError, InputRejected
from sanm_common.so3 import quat_to_rot_to, rots_to_quats
from sanm_common.wire import STAMP, Outgoing, subscribe
from sanm_msgs.msg import CableSetpoint, QuadrotorCommand

from .attitude_control import AttitudeController
from .node_common import LockstepControllerNode, run_node
from .params import as_controller_params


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
        self._R = np.empty((3, 3))
        self._Rc = np.empty((1, 3, 3))
        self._qc = np.empty((1, 4))
        # the command's floats from the controller's flat outputs: f, M | q_c | W_c, e_R, e_W
        self._ix_fM = self.ctrl.packed_index(["f", "M"])
        self._ix_Rc = self.ctrl.packed_index(["R_c"])
        self._ix_rest = self.ctrl.packed_index(["W_c", "e_R", "e_W"])
        subscribe(self, Odometry, topics.ODOM, lambda m: self.offer("state", self.step_of(m), m), self.in_qos,
                  floats={"quat": "pose.pose.orientation", "W": "twist.twist.angular"}, scalars=STAMP)
        subscribe(self, CableSetpoint, topics.CABLE_SETPOINT, lambda m: self.offer("setpoint", m["step"], m),
                  self.in_qos, floats={"u": "u"}, scalars={"step": "step"})

    def compute(self, step, t, dt, inputs):
        m, sp = inputs["state"], inputs["setpoint"]
        self.unit_quaternion(m["quat"], "odom pose.pose.orientation")
        u = float(np.sqrt(np.dot(sp["u"], sp["u"])))
        if u > self.max_thrust:
            raise InputRejected(f"cable setpoint |u| = {u:.4g} N beyond sim.max_thrust {self.max_thrust:g} N")
        quat_to_rot_to(m["quat"], self._R)
        self.ctrl.step(t, dt, self._R, m["W"], sp["u"])
        b = self.ctrl.packed
        self._Rc[0] = b[self._ix_Rc].reshape(3, 3)
        rots_to_quats(self._Rc, self._qc)
        self.w_cmd.write_flat(self.o_cmd.buf, np.concatenate((b[self._ix_fM], self._qc[0], b[self._ix_rest])))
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
