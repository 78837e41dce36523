"""cable_controller node: tension planner + cable control (paper Secs. 3.5, 3.6).

Subscribes ``/system_state`` and ``/payload/wrench_command`` (same step k);
publishes ``/cable_setpoints`` (all cables; the payload controller's
Delta_bar_xi law and the recorder use it) and ``/quad<i>/cable_setpoint``
(sanm_msgs/CableSetpoint) for each vehicle i = 1..n.
"""
from __future__ import annotations

import sys

from sanm_common import conversions as cv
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
        self.pub_all = self.create_publisher(CableSetpoints, "/cable_setpoints", self.qos)
        self.pub_one = [self.create_publisher(CableSetpoint, f"/quad{i + 1}/cable_setpoint", self.qos)
                        for i in range(self.n)]
        self.create_subscription(SystemState, "/system_state", lambda m: self.offer("state", m.step, m), self.qos)
        self.create_subscription(PayloadWrenchCommand, "/payload/wrench_command",
                                 lambda m: self.offer("wrench", m.step, m), self.qos)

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
        msg = CableSetpoints(step=m.step)
        msg.header = m.header
        cols = {field: cv.vecs(out[key]) for field, key in _FIELDS}
        for i in range(self.n):
            c = CableSetpoint(step=m.step, vehicle_id=i + 1, status=CableSetpoint.STATUS_OK,
                              **{field: v[i] for field, v in cols.items()})
            c.header = m.header
            msg.cables.append(c)
        return msg

    def hold(self, step, t, inputs):
        m = inputs["state"]
        msg = CableSetpoints(step=m.step)
        msg.header = m.header
        prev = self.held.cables if self.held is not None else [CableSetpoint(vehicle_id=i + 1) for i in range(self.n)]
        for c in prev:
            h = CableSetpoint()
            for f in h.get_fields_and_field_types():
                setattr(h, f, getattr(c, f))
            h.header, h.step, h.status = m.header, m.step, CableSetpoint.STATUS_HOLD
            msg.cables.append(h)
        return msg

    def _publish_all(self, msg) -> None:
        for i, c in enumerate(msg.cables):
            self.pub_one[i].publish(c)
        self.pub_all.publish(msg)


def main(args=None) -> int:
    return run_node(CableControllerNode, "cable_controller")


if __name__ == "__main__":
    sys.exit(main())
