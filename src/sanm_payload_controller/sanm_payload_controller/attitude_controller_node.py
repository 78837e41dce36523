"""attitude_controller node: geometric attitude control of one quadrotor
(paper Sec. 3.7). One node per vehicle: parameter ``vehicle_id`` (1..n)
and the namespace ``/quad<i>`` (``-r __ns:=/quad<i>``).

Subscribes ``odom`` (nav_msgs/Odometry, this vehicle's state feed from the
plant: R_i and Omega_i [rad/s, body]) and ``cable_setpoint`` (sanm_msgs/VehicleSetpoint:
u_i [N, inertial ENU] of the same step; steps are matched by stamp); publishes ``command`` (sanm_msgs/QuadrotorCommand:
f_i, M_i, and R_ic, Omega_ic, e_Ri, e_Omegai for diagnostics). Fixed-layout
message path (:mod:`sanm_common.wire`): the command is one buffer refilled
every step; the step from the two inputs' bytes to the command's floats
(gathering q_i, Omega_i and u_i, the checks, R_i from its quaternion, the
controller, R_ic to a quaternion, scattering the floats into the command's
buffer) is one compiled call, ``AttitudeController.command_wire``.

The setpoint comes over the radio downlink (``link.downlink``, sanm_common.link): the
node acts on the newest one its end delivered, on its own current state (the attitude
loop never crosses the radio). Lockstep: the setpoint of step k leaves at step k; real
time: when it arrives, and the node takes what was delivered at each odometry.
"""
from __future__ import annotations

import sys

from nav_msgs.msg import Odometry

from sanm_common import prototypes as proto
from sanm_common import topics
from sanm_common.errors import ConfigError
from sanm_common.link import ReceivingEnd
from sanm_common.wire import STAMP, Outgoing, seconds, subscribe
from sanm_msgs.msg import QuadrotorCommand, VehicleSetpoint

from .attitude_control import AttitudeController
from .node_common import QUAT_TOL, LinkReport, LockstepControllerNode, run_node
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
        # the command's floats in its buffer, in COMMAND order (AttitudeController.command_wire)
        self._cmd_view, self._cmd_at = self.w_cmd.view(self.o_cmd.buf), self.w_cmd.index
        # inputs as (float64 view, field elements, scalars) of their bytes (wire.Incoming.view)
        subscribe(self, Odometry, topics.ODOM, lambda v: self.offer("state", self.step_at(*v[2]), v), self.in_qos,
                  floats={"quat": "pose.pose.orientation", "W": "twist.twist.angular"}, scalars=STAMP, view=True)
        #: this vehicle's end of the downlink, endpoint vid - 1 (None: no link configured)
        self.downlink = None
        if not self.link.is_ideal:
            self.downlink = ReceivingEnd(self.link.channel("downlink", self.link_period), self.link_period,
                                         self.link_slack)
            self.link_report = LinkReport(self, topics.LINK, 1, self.downlink, [vid - 1])
        on_setpoint = lambda v: self.offer("setpoint", v[2][0], v)      # noqa: E731
        if self.downlink is not None and self.realtime:
            # real time: the setpoint leaves the ground station as it arrives here; each odometry
            # (this vehicle's own rate) acts on the newest the link delivered by then
            self.join.keys = ["state"]
            on_setpoint = self._setpoint_sent
        subscribe(self, VehicleSetpoint, topics.CABLE_SETPOINT, on_setpoint,
                  self.in_qos, floats={"u": "u"}, scalars={"step": "step"}, view=True)

    def _setpoint_sent(self, v) -> None:
        self.downlink.send(self.vid - 1, (v[0].copy(), v[1], v[2]), self.link_now(0))

    def receive(self, step: int, inputs: dict) -> bool:
        """Replace this step's setpoint by the one the downlink delivered; False while none
        has (real time, before the first setpoint arrived)."""
        i, end = self.vid - 1, self.downlink
        if not self.realtime:
            sp = inputs["setpoint"]
            inputs["setpoint"] = end.deliver(i, (sp[0].copy(), sp[1], sp[2]), step)
            return True
        sp = end.take(i, self.link_now(step))
        if sp is None:
            return False
        inputs["setpoint"] = sp
        return True

    def input_time(self, inputs) -> float:
        return seconds(*inputs["state"][2])

    def compute(self, step, t, dt, inputs):
        if self.downlink is not None and not self.receive(step, inputs):
            return None                        # no command has reached this vehicle yet
        (odom, odom_at, stamp), (sp, sp_at, _) = inputs["state"], inputs["setpoint"]
        self.ctrl.command_wire(t, dt, odom, odom_at, sp, sp_at, self._cmd_view, self._cmd_at, QUAT_TOL,
                               self.max_thrust, LABELS)
        return self._stamp(step, stamp, QuadrotorCommand.STATUS_OK)

    def hold(self, step, t, inputs):
        # the command buffer still holds the last valid f_i, M_i (zero thrust before any)
        return self._stamp(step, inputs["state"][2], QuadrotorCommand.STATUS_HOLD)

    def _stamp(self, step, stamp, status) -> bool:
        self.w_cmd_s.write(self.o_cmd.buf, stamp[0], stamp[1], step, status)
        self.report_link(step, stamp[0], stamp[1])
        return True

    def publish_outputs(self, _out) -> None:
        self.o_cmd.publish()


def main(args=None) -> int:
    return run_node(AttitudeControllerNode, "attitude_controller")


if __name__ == "__main__":
    sys.exit(main())
