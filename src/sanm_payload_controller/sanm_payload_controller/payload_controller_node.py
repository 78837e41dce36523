"""payload_controller node: state -> desired payload wrench {F_d, M_d} with
SANM (paper Secs. 3.1-3.4); ``sanm.enabled: false`` is the existing
geometric method (baseline).

Subscribes ``/system_state`` (step k) and ``/cable_setpoints`` (step k-1:
the cable errors e_qi, e_omegai that the Delta_bar_xi law needs, one control
period old because the cable controller is another node). Publishes
``/payload/wrench_command`` (sanm_msgs/PayloadWrenchCommand), ``/sanm/diagnostics``
(sanm_msgs/SanmDiagnostics) and ``/payload/wrench`` (geometry_msgs/WrenchStamped,
force and torque in the payload frame, for standard tools).
"""
from __future__ import annotations

import sys

import numpy as np
from geometry_msgs.msg import WrenchStamped

from sanm_common import conversions as cv
from sanm_common.config import section
from sanm_common.reference import Reference
from sanm_msgs.msg import CableSetpoints, PayloadWrenchCommand, SanmDiagnostics, SystemState

from .node_common import LockstepControllerNode, run_node
from .payload_control import PayloadController


class PayloadControllerNode(LockstepControllerNode):
    def __init__(self, **kwargs):
        super().__init__("payload_controller", ["state", "cables"], **kwargs)
        self.ctrl = PayloadController(self.params)
        self.ctrl.warm_up()     # JIT-compile before the graph starts stepping
        self.ref = Reference.from_dict(section(self.params, "reference"))
        self.sanm_enabled = bool(self.ctrl.params.sanm.enabled)
        c = self.ctrl.params.controller
        self.hover_wrench = (np.array([0.0, 0.0, c.m0_ref * c.g]), np.zeros(3))
        self.pub_cmd = self.create_publisher(PayloadWrenchCommand, "/payload/wrench_command", self.qos)
        self.pub_diag = self.create_publisher(SanmDiagnostics, "/sanm/diagnostics", self.qos)
        self.pub_wrench = self.create_publisher(WrenchStamped, "/payload/wrench", self.qos)
        self.create_subscription(SystemState, "/system_state", lambda m: self.offer("state", m.step, m), self.qos)
        # the cable errors of step k-1 complete step k
        self.create_subscription(CableSetpoints, "/cable_setpoints",
                                 lambda m: self.offer("cables", m.step + 1, m), self.qos)
        self.offer("cables", 0, None)   # step 0 has no previous cable errors

    def input_time(self, inputs: dict) -> float:
        return cv.to_sec(inputs["state"].header.stamp)

    def compute(self, step, t, dt, inputs):
        m = inputs["state"]
        s = cv.state_from_msg(m, quadrotors=False)
        cab = inputs["cables"]
        errors = None
        if cab is not None:
            errors = (cv.arrs([c.e_q for c in cab.cables]), cv.arrs([c.e_omega for c in cab.cables]))
        ref = self.ref.evaluate(t)
        out = self.ctrl.update(t, dt, s, ref, errors)
        return self._messages(m, s, ref, out, PayloadWrenchCommand.STATUS_OK)

    def hold(self, step, t, inputs):
        m = inputs["state"]
        if self.held is None:   # nothing valid yet: carry the reference model's weight
            cmd = PayloadWrenchCommand(step=m.step, status=PayloadWrenchCommand.STATUS_HOLD,
                                       sanm_enabled=self.sanm_enabled)
            cmd.header = m.header
            cmd.wrench.force, cmd.wrench.torque = cv.vec(self.hover_wrench[0]), cv.vec(self.hover_wrench[1])
            return cmd, None, None
        cmd, _, wr = self.held
        held = PayloadWrenchCommand()
        for f in held.get_fields_and_field_types():
            setattr(held, f, getattr(cmd, f))
        held.header, held.step, held.status = m.header, m.step, PayloadWrenchCommand.STATUS_HOLD
        return held, None, None

    def _messages(self, m, s, ref, o, status):
        cmd = PayloadWrenchCommand(step=m.step, status=status, sanm_enabled=self.sanm_enabled)
        cmd.header = m.header
        cmd.wrench.force, cmd.wrench.torque = cv.vec(o["F_d"]), cv.vec(o["M_d"])
        cmd.u_x, cmd.u_r = cv.vec(o["U_x"]), cv.vec(o["U_R"])
        cmd.delta_x0, cmd.delta_r0 = cv.vec(o["delta_x0"]), cv.vec(o["delta_R0"])
        cmd.delta_xi = cv.vecs(o["delta_xi"])
        cmd.m0_hat, cmd.j0_hat = cv.vec(o["m0_hat"]), cv.vec(o["J0_hat"])
        cmd.phi_x, cmd.phi_r = cv.vec(o["phi_x"]), cv.vec(o["phi_R"])
        cmd.e_x, cmd.e_v, cmd.e_r, cmd.e_omega = (cv.vec(o["e_x"]), cv.vec(o["e_v"]),
                                                  cv.vec(o["e_R"]), cv.vec(o["e_W"]))
        cmd.reference = cv.pose(ref["x"], ref["R"])
        d = SanmDiagnostics(step=m.step, neurons=int(o["W_x"].shape[1]))
        d.header = m.header
        d.w_x, d.w_r = o["W_x"].ravel().tolist(), o["W_R"].ravel().tolist()
        d.h_x, d.h_r = o["h_x"].ravel().tolist(), o["h_R"].ravel().tolist()
        sp = self.ctrl.params.sanm
        d.w_x_norm, d.w_r_norm = o["W_x_norm"].tolist(), o["W_R_norm"].tolist()
        d.r_x, d.r_r = list(map(float, sp.r_x)), list(map(float, sp.r_R))
        d.m0_hat, d.j0_hat = o["m0_hat"].tolist(), o["J0_hat"].tolist()
        d.m_case, d.j_case = [int(v) for v in o["m_case"]], [int(v) for v in o["J_case"]]
        d.phi_x, d.phi_r = o["phi_x"].tolist(), o["phi_R"].tolist()
        w = WrenchStamped()
        w.header.stamp, w.header.frame_id = m.header.stamp, "payload"
        w.wrench.force = cv.vec(s["R0"].T @ o["F_d"])
        w.wrench.torque = cv.vec(o["M_d"])
        return cmd, d, w

    def _publish_all(self, out) -> None:
        cmd, diag, wrench = out
        self.pub_cmd.publish(cmd)
        if diag is not None:
            self.pub_diag.publish(diag)
        if wrench is not None:
            self.pub_wrench.publish(wrench)


def main(args=None) -> int:
    return run_node(PayloadControllerNode, "payload_controller")


if __name__ == "__main__":
    sys.exit(main())
