"""cable_controller node: tension planner + cable control (paper Secs. 3.5, 3.6), or
the plug-in ``controller.cable_kind`` names (sanm_payload_controller.plugins: loaded here).

Subscribes ``/system_state`` and ``/payload/wrench_command`` (same step k);
publishes ``/cable_setpoints`` (every output of every cable; the payload controller's
Delta_bar_xi law and the recorder use it) and ``/quad<i>/cable_setpoint``
(sanm_msgs/VehicleSetpoint: u_i [N, inertial ENU] and the status, what vehicle i's
attitude controller acts on; the downlink's payload) for each vehicle i = 1..n.
Fixed-layout message path (:mod:`sanm_common.wire`): the n + 1 outgoing messages are
buffers made once and refilled every step. With the built-in controller and neither a
radio uplink nor delay prediction configured, the step from the two inputs' bytes to the
outgoing floats (gathering the fields, the checks, R0 from its quaternion, the tension
planner and cable control, scattering into the n + 1 buffers) is one compiled call,
``CableController.step_wire``; otherwise (a plug-in, a link) the inputs arrive as arrays
and the readable path below runs: the two are held equal byte for byte by
tests/sanm_payload_controller/test_nodes.py.
"""
from __future__ import annotations

import sys

import numpy as np

from sanm_common import prototypes as proto
from sanm_common import topics
from sanm_common.errors import InputRejected
from sanm_common.so3 import quat_to_rot_to
from sanm_common.wire import STAMP, Outgoing, seconds, subscribe
from sanm_common.wire_kernels import Scatter
from sanm_msgs.msg import CableSetpoint, CableSetpoints, PayloadWrenchCommand, SystemState, VehicleSetpoint

from .cable_control import STATE_WIRE, WIRE_LABELS, WRENCH_WIRE, CableController
from .node_common import QUAT_TOL, LinkReport, LockstepControllerNode, run_node
from .plugins import cable_controller

#: CableSetpoint float fields <- CableController.update outputs (each (n, 3)), in this order
_FIELDS = (("mu_d", "mu_d"), ("mu", "mu"), ("q_d", "q_d"), ("omega_d", "w_d"),
           ("omega_d_dot", "w_d_dot"), ("u_par", "u_par"), ("u_perp", "u_perp"), ("u", "u"),
           ("e_q", "e_q"), ("e_omega", "e_w"))


#: take the compiled step where it applies (False: always the readable path; tests compare them)
WIRE = True


class CableControllerNode(LockstepControllerNode):
    def __init__(self, **kwargs):
        super().__init__("cable_controller", ["state", "wrench"], **kwargs)
        # the built-in or a plug-in; it acts on what the radio uplink delivered
        self.ctrl = self.ground_station(cable_controller)
        n = self.n = self.ctrl.n
        hdr = ("header.stamp.sec", "header.stamp.nanosec")
        self.o_all = Outgoing(self, CableSetpoints, topics.CABLE_SETPOINTS, self.qos, proto.cable_setpoints(n))
        # (n, 3) per field, cables in order: the outputs' layout
        self.w_all = self.o_all.floats(**{key: f"cables[*].{field}" for field, key in _FIELDS})
        self.w_all_s = self.o_all.scalars(*hdr, "step", *[p for i in range(n) for p in (
            f"cables[{i}].header.stamp.sec", f"cables[{i}].header.stamp.nanosec", f"cables[{i}].step",
            f"cables[{i}].status")])
        self.o_one = [Outgoing(self, VehicleSetpoint, topics.quad_cable_setpoint(i + 1), self.qos,
                               proto.vehicle_setpoint(i + 1))
                      for i in range(n)]
        self.w_one = [o.floats(u="u") for o in self.o_one]
        self.w_one_s = [o.scalars(*hdr, "step", "status") for o in self.o_one]
        # each message's floats in one gather from the controller's packed output buffer
        self._all_ix = self.ctrl.packed_index([key for _, key in _FIELDS])
        self._one_ix = [self.ctrl.packed_index(["u"], vehicle=i) for i in range(n)]
        self._R0 = np.empty((3, 3))
        #: the ground station's end of the uplink as a diagnostic topic (with a link)
        if self.uplink is not None:
            self.link_report = LinkReport(self, topics.LINK_UPLINK, 0, self.uplink.end, list(range(n + 1)))
        #: the compiled step on the bytes (built-in controller, no uplink, no prediction)
        self.wire = WIRE and isinstance(self.ctrl, CableController) and self.uplink is None \
            and self.predictor is None
        if self.wire:
            self._max_force = self.n * self.max_thrust
            # the stamps (sec, nanosec, step, status) go in by the layouts' integer-leaf plans
            self._stamp_v = np.zeros(4, np.int64)
            self._stamp_v[3] = CableSetpoint.STATUS_OK
            plan = self.w_one_s[0].int_plan
            assert all(np.array_equal(w.int_plan, plan) for w in self.w_one_s)
            self._all_msg = tuple(Scatter(self.w_all.view(self.o_all.buf), self._all_ix, self.w_all.index,
                                          np.frombuffer(self.o_all.buf, np.uint8), self.w_all_s.int_plan))
            self._one_msgs = tuple(Scatter(tuple(w.view(o.buf) for o, w in zip(self.o_one, self.w_one)),
                                           np.stack(self._one_ix), np.stack([w.index for w in self.w_one]),
                                           tuple(np.frombuffer(o.buf, np.uint8) for o in self.o_one), plan))
            subscribe(self, SystemState, topics.SYSTEM_STATE, lambda v: self.offer("state", v[2][2], v),
                      self.in_qos, floats=dict(STATE_WIRE), scalars={**STAMP, "step": "step"}, view=True)
            subscribe(self, PayloadWrenchCommand, topics.WRENCH_COMMAND, lambda v: self.offer("wrench", v[2][0], v),
                      self.in_qos, floats=dict(WRENCH_WIRE), scalars={"step": "step"}, view=True)
            return
        state = {"quat0": "payload_pose.orientation", "v0": "payload_twist.linear",
                 "W0": "payload_twist.angular", "q": "cables[*].q", "w": "cables[*].omega"}
        if self.predictor is not None:
            state["x0"] = "payload_pose.position"      # the prediction integrates x0 too
            self._u_ix = self.ctrl.packed_index(["u"])
        subscribe(self, SystemState, topics.SYSTEM_STATE, lambda m: self.offer("state", m["step"], m),
                  self.in_qos, floats=state, scalars={**STAMP, "step": "step"})
        subscribe(self, PayloadWrenchCommand, topics.WRENCH_COMMAND, lambda m: self.offer("wrench", m["step"], m),
                  self.in_qos, floats={"F_d": "wrench.force", "M_d": "wrench.torque", "delta_xi": "delta_xi[*]",
                                       "U_x": "u_x", "U_R": "u_r", "m0_hat": "m0_hat", "J0_hat": "j0_hat"},
                  scalars={"step": "step"})

    def input_time(self, inputs) -> float:
        return seconds(*inputs["state"][2][:2]) if self.wire else super().input_time(inputs)

    def compute(self, step, t, dt, inputs):
        if self.wire:
            (state, state_at, sc), (wrench, wrench_at, _) = inputs["state"], inputs["wrench"]
            self._stamp_v[:3] = sc
            self.ctrl.step_wire(t, dt, (state, state_at, wrench, wrench_at, QUAT_TOL), self._max_force, self._stamp_v,
                                self._all_msg, self._one_msgs, WIRE_LABELS)
            return True
        m, w = inputs["state"], inputs["wrench"]
        self.unit_quaternion(m["quat0"], "state payload_pose.orientation")
        # n cables cannot pull harder than n vehicles can lift: such a wrench is corrupt
        f = float(np.sqrt(np.dot(w["F_d"], w["F_d"])))
        if f > self.n * self.max_thrust:
            raise InputRejected(f"wrench command |F_d| = {f:.4g} N beyond n * sim.max_thrust "
                                f"= {self.n * self.max_thrust:g} N")
        quat_to_rot_to(m["quat0"], self._R0)
        s = {"v0": m["v0"], "R0": self._R0, "W0": m["W0"], "q": m["q"], "w": m["w"]}
        if self.predictor is not None:
            s["x0"] = m["x0"]
            s, t = self.predict(s, t, self.t_now)
        # U_x, U_R and the SANM estimates feed the a_i acceleration estimate
        d_xi = w["delta_xi"]
        self.ctrl.step(t, dt, s, w["F_d"], w["M_d"], d_xi if d_xi.shape == (self.n, 3) else None, payload=w)
        packed = self.ctrl.packed.ravel()
        if self.predictor is not None:
            self.predictor.record_command(int(step), packed[self._u_ix].reshape(self.n, 3))
        self.w_all.write_flat(self.o_all.buf, packed[self._all_ix])
        for i in range(self.n):
            self.w_one[i].write_flat(self.o_one[i].buf, packed[self._one_ix[i]])
        return self._stamp(m["sec"], m["nsec"], m["step"], CableSetpoint.STATUS_OK)

    def hold(self, step, t, inputs):
        # the buffers still hold the last valid setpoints (zeros before any)
        m = inputs["state"]
        sc = m[2] if self.wire else (m["sec"], m["nsec"], m["step"])
        return self._stamp(*sc, CableSetpoint.STATUS_HOLD)

    def _stamp(self, sec, nsec, step, status) -> bool:
        self.report_link(step, sec, nsec)
        self.w_all_s.write(self.o_all.buf, sec, nsec, step, *((sec, nsec, step, status) * self.n))
        for o, w in zip(self.o_one, self.w_one_s):
            w.write(o.buf, sec, nsec, step, status)
        return True

    def publish_outputs(self, _out) -> None:
        for o in self.o_one:
            o.publish()
        self.o_all.publish()


def main(args=None) -> int:
    return run_node(CableControllerNode, "cable_controller")


if __name__ == "__main__":
    sys.exit(main())
