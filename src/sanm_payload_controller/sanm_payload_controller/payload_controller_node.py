"""payload_controller node: state -> desired payload wrench {F_d, M_d} with
SANM (paper Secs. 3.1-3.4); ``sanm.enabled: false`` is the existing
geometric method (baseline).

Subscribes ``/system_state`` (step k) and ``/cable_setpoints`` (step k-1:
the cable errors e_qi, e_omegai that the Delta_bar_xi law needs, one control
period old because the cable controller is another node). Publishes
``/payload/wrench_command`` (sanm_msgs/PayloadWrenchCommand), ``/sanm/diagnostics``
(sanm_msgs/SanmDiagnostics) and ``/payload/wrench`` (geometry_msgs/WrenchStamped,
force and torque in the payload frame, for standard tools). Raw CDR path
(:mod:`sanm_common.wire`); the three outgoing messages are built once and
refilled every step.
"""
from __future__ import annotations

import sys

import numpy as np
from geometry_msgs.msg import Vector3, WrenchStamped

from sanm_common import conversions as cv
from sanm_common.config import section
from sanm_common.reference import Reference
from sanm_common.wire import RawPublisher, subscribe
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
        self.pub_cmd = RawPublisher(self, PayloadWrenchCommand, "/payload/wrench_command", self.qos)
        self.pub_diag = RawPublisher(self, SanmDiagnostics, "/sanm/diagnostics", self.qos)
        self.pub_wrench = RawPublisher(self, WrenchStamped, "/payload/wrench", self.qos)
        n = self.ctrl.n
        self.cmd = self.pub_cmd.codec.new(PayloadWrenchCommand(
            delta_xi=[Vector3() for _ in range(n)], sanm_enabled=self.sanm_enabled))
        # before any valid step the held command carries the reference model's weight, and
        # says so consistently: U_x = m0' g e3 with m0_hat = m0' (the cable controller's a_i
        # estimate then reads zero payload acceleration), U_R = 0, J0_hat = J0'
        cv.set_vec(self.cmd.wrench.force, self.hover_wrench[0])
        cv.set_vec(self.cmd.wrench.torque, self.hover_wrench[1])
        cv.set_vec(self.cmd.u_x, self.hover_wrench[0])
        cv.set_vec(self.cmd.m0_hat, np.full(3, c.m0_ref))
        cv.set_vec(self.cmd.j0_hat, c.J0_ref)
        # non-empty float64[] in the prototype (see wire.Codec.new); refilled every step
        self.diag = self.pub_diag.codec.new(SanmDiagnostics(w_x=[0.0], w_r=[0.0], h_x=[0.0], h_r=[0.0]))
        sp = self.ctrl.params.sanm
        self.diag.r_x, self.diag.r_r = np.array(sp.r_x, dtype=float), np.array(sp.r_R, dtype=float)
        self.wrench = self.pub_wrench.codec.new()
        self.wrench.header.frame_id = "payload"
        subscribe(self, SystemState, "/system_state", lambda m: self.offer("state", m.step, m), self.in_qos)
        # the cable errors of step k-1 complete step k
        if self.realtime:
            # the plant does not wait for the chain: step k takes the latest cable errors
            # there are (normally k-1, older when the chain lags) instead of joining on k-1
            self.join.keys = ["state"]
            self.latest_cables = None
            subscribe(self, CableSetpoints, "/cable_setpoints", lambda m: setattr(self, "latest_cables", m),
                      self.in_qos)
        else:
            subscribe(self, CableSetpoints, "/cable_setpoints", lambda m: self.offer("cables", m.step + 1, m),
                      self.in_qos)
            self.offer("cables", 0, None)   # step 0 has no previous cable errors

    def input_time(self, inputs: dict) -> float:
        return cv.to_sec(inputs["state"].header.stamp)

    def compute(self, step, t, dt, inputs):
        m = inputs["state"]
        s = cv.state_from_msg(m, quadrotors=False)
        cab = self.latest_cables if self.realtime else inputs["cables"]
        errors = None
        if cab is not None:
            errors = (cv.arrs([c.e_q for c in cab.cables]), cv.arrs([c.e_omega for c in cab.cables]))
        ref = self.ref.evaluate(t)
        out = self.ctrl.update(t, dt, s, ref, errors)
        return self._messages(m, s, ref, out, PayloadWrenchCommand.STATUS_OK)

    def hold(self, step, t, inputs):
        # the command object still holds the last valid wrench (the hover wrench before any);
        # no diagnostics and no standard wrench for a held step
        c = self.cmd
        c.header, c.step, c.status = inputs["state"].header, inputs["state"].step, PayloadWrenchCommand.STATUS_HOLD
        return self.pub_cmd.codec.encode(c), None, None

    def _messages(self, m, s, ref, o, status):
        """Fill the three outgoing messages; returns their CDR bytes."""
        c = self.cmd
        c.header, c.step, c.status = m.header, m.step, status
        for field, key in (("u_x", "U_x"), ("u_r", "U_R"), ("delta_x0", "delta_x0"), ("delta_r0", "delta_R0"),
                           ("m0_hat", "m0_hat"), ("j0_hat", "J0_hat"), ("phi_x", "phi_x"), ("phi_r", "phi_R"),
                           ("e_x", "e_x"), ("e_v", "e_v"), ("e_r", "e_R"), ("e_omega", "e_W")):
            cv.set_vec(getattr(c, field), o[key])
        cv.set_vec(c.wrench.force, o["F_d"])
        cv.set_vec(c.wrench.torque, o["M_d"])
        cv.set_vecs(c.delta_xi, o["delta_xi"])
        cv.set_vec(c.reference.position, ref["x"])
        cv.set_quat(c.reference.orientation, ref["R"])
        d = self.diag
        d.header, d.step, d.neurons = m.header, m.step, int(o["W_x"].shape[1])
        d.w_x, d.w_r = _f64(o["W_x"]), _f64(o["W_R"])
        d.h_x, d.h_r = _f64(o["h_x"]), _f64(o["h_R"])
        d.w_x_norm, d.w_r_norm = _f64(o["W_x_norm"]), _f64(o["W_R_norm"])
        d.m0_hat, d.j0_hat = _f64(o["m0_hat"]), _f64(o["J0_hat"])
        d.m_case, d.j_case = np.asarray(o["m_case"], dtype=np.uint8), np.asarray(o["J_case"], dtype=np.uint8)
        d.phi_x, d.phi_r = _f64(o["phi_x"]), _f64(o["phi_R"])
        w = self.wrench
        cv.copy_stamp(w.header.stamp, m.header.stamp)
        cv.set_vec(w.wrench.force, s["R0"].T @ o["F_d"])
        cv.set_vec(w.wrench.torque, o["M_d"])
        return (self.pub_cmd.codec.encode(c), self.pub_diag.codec.encode(d),
                self.pub_wrench.codec.encode(w))

    def _publish_all(self, out) -> None:
        cmd, diag, wrench = out
        self.pub_cmd.publish(cmd)
        if diag is not None:
            self.pub_diag.publish(diag)
        if wrench is not None:
            self.pub_wrench.publish(wrench)


def _f64(a) -> np.ndarray:
    """A flat float64 array (what rosbags serializes for float64[] / float64[3])."""
    return np.ascontiguousarray(a, dtype=np.float64).ravel()


def main(args=None) -> int:
    return run_node(PayloadControllerNode, "payload_controller")


if __name__ == "__main__":
    sys.exit(main())
