"""cable_controller node: tension planner + cable control (paper Secs. 3.5, 3.6).

Subscribes ``/system_state`` and ``/payload/wrench_command`` (same step k);
publishes ``/cable_setpoints`` (all cables; the payload controller's
Delta_bar_xi law and the recorder use it) and ``/quad<i>/cable_setpoint``
(sanm_msgs/CableSetpoint) for each vehicle i = 1..n. Raw CDR path
(:mod:`sanm_common.wire`); the setpoint messages are built once and
refilled every step.
"""
from __future__ import annotations

import sys

from sanm_common import conversions as cv
from sanm_common.wire import Codec, RawPublisher, subscribe
from sanm_msgs.msg import CableSetpoint, CableSetpoints, PayloadWrenchCommand, SystemState

from .cable_control import CableController
from .node_common import LockstepControllerNode, run_node

_FIELDS = (("mu_d", "mu_d"), ("mu", "mu"), ("q_d", "q_d"), ("omega_d", "w_d"),
           ("omega_d_dot", "w_d_dot"), ("u_par", "u_par"), ("u_perp", "u_perp"), ("u", "u"),
           ("e_q", "e_q"), ("e_omega", "e_w"))


class CableControllerNode(LockstepControllerNode):
    def __init__(self, **kwargs):
        super().__init__("cable_controller", ["state", "wrench"], **kwargs)
        self.ctrl = CableController(self.params)
        self.ctrl.warm_up()     # JIT-compile before the graph starts stepping
        self.n = self.ctrl.n
        self.pub_all = RawPublisher(self, CableSetpoints, "/cable_setpoints", self.qos)
        self.pub_one = [RawPublisher(self, CableSetpoint, f"/quad{i + 1}/cable_setpoint", self.qos)
                        for i in range(self.n)]
        self.one = Codec.of(CableSetpoint)
        self.msg = self.pub_all.codec.new(CableSetpoints(
            cables=[CableSetpoint(vehicle_id=i + 1) for i in range(self.n)]))
        subscribe(self, SystemState, "/system_state", lambda m: self.offer("state", m.step, m), self.in_qos)
        subscribe(self, PayloadWrenchCommand, "/payload/wrench_command",
                  lambda m: self.offer("wrench", m.step, m), self.in_qos)

    def input_time(self, inputs: dict) -> float:
        return cv.to_sec(inputs["state"].header.stamp)

    def compute(self, step, t, dt, inputs):
        m, w = inputs["state"], inputs["wrench"]
        s = cv.state_from_msg(m, quadrotors=False)
        # U_x, U_R and the SANM estimates feed the a_i acceleration estimate
        payload = {"U_x": cv.arr(w.u_x), "U_R": cv.arr(w.u_r), "m0_hat": cv.arr(w.m0_hat),
                   "J0_hat": cv.arr(w.j0_hat)}
        out = self.ctrl.update(t, dt, s, cv.arr(w.wrench.force), cv.arr(w.wrench.torque),
                               cv.arrs(w.delta_xi) if len(w.delta_xi) == self.n else None,
                               payload=payload)
        for field, key in _FIELDS:
            cv.set_vecs([getattr(c, field) for c in self.msg.cables], out[key])
        return self._encode(m.step, m.header, CableSetpoint.STATUS_OK)

    def hold(self, step, t, inputs):
        # the setpoint objects still hold the last valid values (zeros before any)
        return self._encode(inputs["state"].step, inputs["state"].header, CableSetpoint.STATUS_HOLD)

    def _encode(self, step, header, status) -> tuple[bytes, list[bytes]]:
        """(/cable_setpoints, [/quad<i>/cable_setpoint]) as CDR bytes."""
        msg = self.msg
        msg.step, msg.header = step, header
        for c in msg.cables:
            c.step, c.header, c.status = step, header, status
        return self.pub_all.codec.encode(msg), [self.one.encode(c) for c in msg.cables]

    def _publish_all(self, out) -> None:
        all_raw, each = out
        for pub, raw in zip(self.pub_one, each):
            pub.publish(raw)
        self.pub_all.publish(all_raw)


def main(args=None) -> int:
    return run_node(CableControllerNode, "cable_controller")


if __name__ == "__main__":
    sys.exit(main())
