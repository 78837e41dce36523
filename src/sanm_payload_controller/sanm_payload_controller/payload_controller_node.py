"""payload_controller node: state -> desired payload wrench {F_d, M_d} with
SANM (paper Secs. 3.1-3.4); ``controller.kind: baseline`` (or the older
``sanm.enabled: false``) is the existing geometric method, ``controller.kind:
package.module:Class`` a plug-in (sanm_payload_controller.plugins: loaded here, in
whichever process runs this node). It is the node that runs the controller: what it
runs is the run's (its /sanm/node_params says it; sanm_common.run_params).

Subscribes ``/system_state`` (step k) and ``/cable_setpoints`` (step k-1:
the cable errors e_qi, e_omegai that the Delta_bar_xi law needs, one control
period old because the cable controller is another node). Publishes
``/payload/wrench_command`` (sanm_msgs/PayloadWrenchCommand) every step,
``/sanm/diagnostics`` (sanm_msgs/SanmDiagnostics) every ``sim.diagnostics_decimation``
steps and at the run's end (the last step it computed, so the final values are exact:
:meth:`PayloadControllerNode._diagnostics_due`) and, every ``sim.wrench_decimation``
steps, ``/payload/wrench`` (geometry_msgs/WrenchStamped, force and torque in the
payload frame: a view for standard tools). Messages go over the
fixed-layout path of :mod:`sanm_common.wire`: the three outgoing messages are buffers
made once and refilled every step. With the built-in controller, a reference that has a
compiled twin (sanm_common.reference.reference_to) and neither a radio uplink nor delay
prediction, the step from the inputs' bytes to the command's and the diagnostics' bytes
(gathering the fields, the checks, R0 from its quaternion, the reference, the controller,
R0d to a quaternion, scattering the floats and the stamps) is one compiled call,
``PayloadController.step_wire``; otherwise (a plug-in, a link) the inputs arrive as
arrays and the readable path below runs: the two are held equal byte for byte by
tests/sanm_payload_controller/test_nodes.py.
"""
from __future__ import annotations

import sys

import numpy as np
from geometry_msgs.msg import WrenchStamped

from sanm_common import prototypes as proto
from sanm_common import topics
from sanm_common.config import section
from sanm_common.reference import Reference
from sanm_common.so3 import quat_to_rot_to, rots_to_quats
from sanm_common.wire import STAMP, Outgoing, seconds, subscribe
from sanm_common.wire_kernels import Scatter
from sanm_msgs.msg import CableSetpoints, PayloadWrenchCommand, SanmDiagnostics, SystemState

from ._inputs import readonly
from .node_common import QUAT_TOL, LockstepControllerNode, run_node
from .payload_control import CABLES_WIRE, STATE_WIRE, WIRE_LABELS, PayloadController
from .plugins import payload_controller

#: /payload/wrench_command float fields <- PayloadController.update outputs (in this order)
_CMD = (("wrench.force", "F_d"), ("wrench.torque", "M_d"), ("u_x", "U_x"), ("u_r", "U_R"),
        ("delta_x0", "delta_x0"), ("delta_r0", "delta_R0"), ("delta_xi[*]", "delta_xi"),
        ("m0_hat", "m0_hat"), ("j0_hat", "J0_hat"), ("phi_x", "phi_x"), ("phi_r", "phi_R"),
        ("e_x", "e_x"), ("e_v", "e_v"), ("e_r", "e_R"), ("e_omega", "e_W"))
#: /sanm/diagnostics float fields <- outputs ((3, l) arrays row-major; r_x, r_r are constant)
_DIAG = (("w_x", "W_x"), ("w_r", "W_R"), ("w_x_norm", "W_x_norm"), ("w_r_norm", "W_R_norm"),
         ("h_x", "h_x"), ("h_r", "h_R"), ("m0_hat", "m0_hat"), ("j0_hat", "J0_hat"),
         ("phi_x", "phi_x"), ("phi_r", "phi_R"))


#: take the compiled step where it applies (False: always the readable path; tests compare them)
WIRE = True


class PayloadControllerNode(LockstepControllerNode):
    RUNS_CONTROLLER = True

    def __init__(self, **kwargs):
        super().__init__("payload_controller", ["state", "cables"], **kwargs)
        # SANM, the baseline or a plug-in; it acts on what the radio uplink delivered
        self.ctrl = self.ground_station(payload_controller)
        self.ref = Reference.from_dict(section(self.params, "reference"))
        self.sanm_enabled = bool(self.ctrl.params.sanm.enabled)
        c, sp = self.ctrl.params.controller, self.ctrl.params.sanm
        n, l = self.ctrl.n, self.ctrl.l
        sim = section(self.params, "sim")
        dec = topics.Decimations.from_sim(sim)
        #: [steps] /payload/wrench every this many (0: never); /sanm/diagnostics every this
        #: many (>= 1), and the run's last
        self.wrench_decimation, self.diagnostics_decimation = dec.wrench, dec.diagnostics
        #: [ns] stamp of the diagnostics in the buffer that are not published yet (None: none)
        self._diag_unsent: int | None = None
        self.run_end.on_end(self._flush_diagnostics)
        # -- outgoing messages
        self.o_cmd = Outgoing(self, PayloadWrenchCommand, topics.WRENCH_COMMAND, self.qos,
                              proto.wrench_command(n, self.sanm_enabled))
        self.w_cmd = self.o_cmd.floats(**{f"f{j}": path for j, (path, _) in enumerate(_CMD)},
                                       ref="reference")
        self.w_cmd_s = self.o_cmd.scalars("header.stamp.sec", "header.stamp.nanosec", "step", "status")
        # before any valid step the held command carries the reference model's weight, and
        # says so consistently: U_x = m0' g e3 with m0_hat = m0' (the cable controller's a_i
        # estimate then reads zero payload acceleration), U_R = 0, J0_hat = J0'
        hover = np.array([0.0, 0.0, c.m0_ref * c.g])
        self.o_cmd.floats(force="wrench.force", u_x="u_x", m0_hat="m0_hat", j0_hat="j0_hat").write_flat(
            self.o_cmd.buf, np.concatenate((hover, hover, np.full(3, c.m0_ref), c.J0_ref)))
        # r_x, r_r and neurons are constant
        self.o_diag = Outgoing(self, SanmDiagnostics, topics.DIAGNOSTICS, self.qos,
                               proto.diagnostics(l, sp.r_x, sp.r_R))
        self.w_diag = self.o_diag.floats(**{f"f{j}": path for j, (path, _) in enumerate(_DIAG)})
        self.w_diag_s = self.o_diag.scalars("header.stamp.sec", "header.stamp.nanosec", "step",
                                            "m_case", "j_case")
        self.o_wrench = Outgoing(self, WrenchStamped, topics.PAYLOAD_WRENCH, self.qos, proto.payload_wrench())
        self.w_wrench = self.o_wrench.floats(force="wrench.force", torque="wrench.torque")
        self.w_wrench_s = self.o_wrench.scalars("header.stamp.sec", "header.stamp.nanosec")
        # each message's floats in one gather from the controller's packed output buffer
        self._cmd_ix = self.ctrl.packed_index([key for _, key in _CMD])
        self._diag_ix = self.ctrl.packed_index([key for _, key in _DIAG])
        self._R0 = np.empty((3, 3))
        self._Rd = np.empty((1, 3, 3))
        self._qd = np.empty((1, 4))
        # -- inputs
        #: the compiled step on the bytes (built-in controller, a compiled reference, no uplink,
        #: no prediction)
        self.ref_c = self.ref.kernel_constants()
        self.wire = WIRE and isinstance(self.ctrl, PayloadController) and self.ref_c is not None \
            and self.uplink is None and self.predictor is None
        if self.wire:
            self._wire_setup(n)
            return
        state = {"x0": "payload_pose.position", "quat0": "payload_pose.orientation",
                 "v0": "payload_twist.linear", "W0": "payload_twist.angular", "q": "cables[*].q"}
        cables = {"floats": {"e_q": "cables[*].e_q", "e_w": "cables[*].e_omega"}, "scalars": {"step": "step"}}
        if self.predictor is not None:
            # the prediction integrates the cables' omega_i too, with the commands u_i sent
            state["w"] = "cables[*].omega"
            cables["floats"]["u"] = "cables[*].u"
        subscribe(self, SystemState, topics.SYSTEM_STATE, lambda m: self.offer("state", m["step"], m),
                  self.in_qos, floats=state, scalars={**STAMP, "step": "step"})
        # the cable errors of step k-1 complete step k
        if self.realtime:
            # the plant does not wait for the chain: step k takes the latest cable errors
            # there are (normally k-1, older when the chain lags) instead of joining on k-1
            self.join.keys = ["state"]
            self.latest_cables = None
            subscribe(self, CableSetpoints, topics.CABLE_SETPOINTS, lambda m: setattr(self, "latest_cables", m),
                      self.in_qos, **cables)
        else:
            subscribe(self, CableSetpoints, topics.CABLE_SETPOINTS,
                      lambda m: self.offer("cables", m["step"] + 1, m), self.in_qos, **cables)
            self.offer("cables", 0, None)   # step 0 has no previous cable errors

    def _wire_setup(self, n: int) -> None:
        """The compiled step's views, indices and stamp plans; its subscriptions (view=True)."""
        self.ctrl.warm_up_wire(self.ref_c)
        o_cmd, o_diag = self.o_cmd, self.o_diag
        self._cmd_msg = tuple(Scatter(self.w_cmd.view(o_cmd.buf), self._cmd_ix, self.w_cmd.index,
                                      np.frombuffer(o_cmd.buf, np.uint8), self.w_cmd_s.int_plan))
        self._diag_msg = tuple(Scatter(self.w_diag.view(o_diag.buf), self._diag_ix, self.w_diag.index,
                                       np.frombuffer(o_diag.buf, np.uint8), self.w_diag_s.int_plan))
        self._stamp_v = np.zeros(4, np.int64)
        self._stamp_v[3] = PayloadWrenchCommand.STATUS_OK
        #: step 0 has no cable errors: arrays of the right types, not read
        self._no_cables = (readonly(np.zeros(6 * n)), readonly(np.arange(6 * n)))
        self._fd_ix = self._cmd_ix[:6]           # F_d [N, world], M_d [N m, payload]
        subscribe(self, SystemState, topics.SYSTEM_STATE, lambda v: self.offer("state", v[2][2], v),
                  self.in_qos, floats=dict(STATE_WIRE), scalars={**STAMP, "step": "step"}, view=True)
        cables = {"floats": dict(CABLES_WIRE), "scalars": {"step": "step"}, "view": True}
        if self.realtime:
            self.join.keys = ["state"]
            self.latest_cables = None
            subscribe(self, CableSetpoints, topics.CABLE_SETPOINTS, lambda v: setattr(self, "latest_cables", v),
                      self.in_qos, **cables)
        else:
            subscribe(self, CableSetpoints, topics.CABLE_SETPOINTS,
                      lambda v: self.offer("cables", v[2][0] + 1, v), self.in_qos, **cables)
            self.offer("cables", 0, None)   # step 0 has no previous cable errors

    def input_time(self, inputs) -> float:
        return seconds(*inputs["state"][2][:2]) if self.wire else super().input_time(inputs)

    def _compute_wire(self, step, t, dt, inputs):
        _state, _at, (sec, nsec, _step) = m = inputs["state"]
        cab = self.latest_cables if self.realtime else inputs["cables"]
        cables, cables_at = self._no_cables if cab is None else cab[:2]
        self._stamp_v[:3] = m[2]
        self.ctrl.step_wire(t, dt, self.ref_c, (m[0], m[1], cables, cables_at, cab is not None, QUAT_TOL),
                            self._stamp_v, self._R0, self._cmd_msg, self._diag_msg, WIRE_LABELS)
        diag = self._diagnostics_due(step, sec * 1_000_000_000 + nsec)
        wrench = self.wrench_decimation and step % self.wrench_decimation == 0
        if wrench:
            self._standard_wrench(self.ctrl.packed.ravel()[self._fd_ix], sec, nsec)
        return (diag, wrench)

    def _standard_wrench(self, cmd, sec: int, nsec: int) -> None:
        """/payload/wrench: F_d in the payload frame and M_d (cmd: F_d, M_d, ...)."""
        self.w_wrench.write_flat(self.o_wrench.buf, np.concatenate((self._R0.T @ cmd[0:3], cmd[3:6])))
        self.w_wrench_s.write(self.o_wrench.buf, sec, nsec)

    def compute(self, step, t, dt, inputs):
        if self.wire:
            return self._compute_wire(step, t, dt, inputs)
        m = inputs["state"]
        self.unit_quaternion(m["quat0"], "state payload_pose.orientation")
        quat_to_rot_to(m["quat0"], self._R0)
        s = {"x0": m["x0"], "v0": m["v0"], "R0": self._R0, "W0": m["W0"], "q": m["q"]}
        cab = self.latest_cables if self.realtime else inputs["cables"]
        errors = None if cab is None else (cab["e_q"], cab["e_w"])
        if self.predictor is not None:
            if cab is not None:          # the commands of the step before (the cable controller's)
                self.predictor.record_command(int(cab["step"]), cab["u"])
            s["w"] = m["w"]
            s, t = self.predict(s, t, self.t_now)
        ref = self.ref.evaluate(t)
        self.ctrl.step(t, dt, s, ref, errors)
        # the three messages, filled now (published by publish_outputs)
        sec, nsec = m["sec"], m["nsec"]
        buf = self.o_cmd.buf
        self._Rd[0] = ref["R"]
        rots_to_quats(self._Rd, self._qd)
        packed = self.ctrl.packed.ravel()
        cmd = packed[self._cmd_ix]          # starts with F_d [N, world], M_d [N m, payload]
        self.w_cmd.write_flat(buf, np.concatenate((cmd, ref["x"], self._qd[0])))
        self.w_cmd_s.write(buf, sec, nsec, step, PayloadWrenchCommand.STATUS_OK)
        buf = self.o_diag.buf
        self.w_diag.write_flat(buf, packed[self._diag_ix])
        self.w_diag_s.write(buf, sec, nsec, step, *self.ctrl.cases.tolist())
        diag = self._diagnostics_due(step, sec * 1_000_000_000 + nsec)
        wrench = self.wrench_decimation and step % self.wrench_decimation == 0
        if wrench:
            self._standard_wrench(cmd, sec, nsec)
        return (diag, wrench)

    def _diagnostics_due(self, step: int, stamp: int) -> bool:
        """Does this step's /sanm/diagnostics (stamp [ns]) go out now? Every
        ``sim.diagnostics_decimation``-th step, and the run's last: the step of the
        plant's final status when it came first (else :meth:`_flush_diagnostics`
        publishes it when it comes), so the bag ends on the final values."""
        final = self.run_end.final_stamp
        due = step % self.diagnostics_decimation == 0 or (final is not None and stamp >= final)
        self._diag_unsent = None if due else stamp
        return due

    def _flush_diagnostics(self) -> None:
        """At the run's end (sanm_common.run_end.RunEnd.on_end): the diagnostics of the
        last step computed, if decimation held them back."""
        if self._diag_unsent is not None:
            self._diag_unsent = None
            self.o_diag.publish()

    def hold(self, step, t, inputs):
        # the command buffer still holds the last valid wrench (the hover wrench before any);
        # no diagnostics and no standard wrench for a held step
        m = inputs["state"]
        sc = m[2] if self.wire else (m["sec"], m["nsec"], m["step"])
        self.w_cmd_s.write(self.o_cmd.buf, *sc, PayloadWrenchCommand.STATUS_HOLD)
        return (False, False)

    def publish_outputs(self, out) -> None:
        diag, wrench = out
        self.o_cmd.publish()
        if diag:
            self.o_diag.publish()
        if wrench:
            self.o_wrench.publish()


def main(args=None) -> int:
    return run_node(PayloadControllerNode, "payload_controller")


if __name__ == "__main__":
    sys.exit(main())
