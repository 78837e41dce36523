"""The closed loop without ROS: plant + the ground-station chain, called in
the same order and with the same data the nodes exchange (lockstep: state k
-> wrench k -> cable setpoints k -> commands k -> plant step; the payload
controller sees the cable errors of step k-1). For analysis and tuning
(microseconds per step instead of a DDS round trip); the node graph must
reproduce its numbers (tests/integration compare them).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cable_sim.plant import Plant
from cable_sim.run_config import initial_state
from sanm_common.reference import Reference
from sanm_payload_controller.attitude_control import AttitudeController
from sanm_payload_controller.cable_control import CableController
from sanm_payload_controller.payload_control import PayloadController


@dataclass
class Trace:
    t: list = field(default_factory=list)
    e_x: list = field(default_factory=list)
    e_R: list = field(default_factory=list)
    e_q: list = field(default_factory=list)
    min_T: list = field(default_factory=list)
    m0_hat: list = field(default_factory=list)
    J0_hat: list = field(default_factory=list)

    def arrays(self) -> dict:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


class NumpyLoop:
    def __init__(self, params: dict):
        self.params = params
        self.dt = 1.0 / float(params["sim"]["control_rate"])
        self.plant = Plant.from_config(params, state=initial_state(params), control_period=self.dt)
        self.n = self.plant.params.n
        self.ref = Reference.from_dict(params["reference"])
        self.pc = PayloadController(params)
        self.cc = CableController(params)
        self.ac = [AttitudeController(params, i) for i in range(self.n)]
        self.k = 0
        self.cable_errors = None
        self.trace = Trace()

    def state_dict(self) -> dict:
        st = self.plant.state
        return {"x0": st.x0, "v0": st.v0, "R0": st.R0, "W0": st.W0, "q": st.q, "w": st.w,
                "R": st.R, "W": st.W}

    def control(self):
        """The ground-station chain at the current state, in the nodes' order:
        returns (t, payload output, cable output, f (n,) [N], M (n,3) [N m])."""
        t = self.k * self.dt
        s = self.state_dict()
        ref = self.ref.evaluate(t)
        po = self.pc.update(t, self.dt, s, ref, self.cable_errors)
        co = self.cc.update(t, self.dt, s, po["F_d"], po["M_d"], po["delta_xi"], payload=po)
        self.cable_errors = (co["e_q"], co["e_w"])
        f = np.empty(self.n)
        M = np.empty((self.n, 3))
        for i, a in enumerate(self.ac):
            ao = a.update(t, self.dt, s["R"][i], s["W"][i], co["u"][i])
            f[i], M[i] = ao["f"], ao["M"]
        return t, po, co, f, M

    def record(self, t: float, po: dict, co: dict) -> float:
        """Append this period to the trace (after the plant step); returns the
        minimum tension [N] over the period."""
        tr = self.trace
        tr.t.append(t)
        tr.e_x.append(po["e_x"])
        tr.e_R.append(po["e_R"])
        tr.e_q.append(np.linalg.norm(co["e_q"], axis=1))
        tr.m0_hat.append(po["m0_hat"])
        tr.J0_hat.append(po["J0_hat"])
        tmin = self.plant.outputs()["min_tension_step"]
        tr.min_T.append(tmin)
        return tmin

    def step(self) -> None:
        t, po, co, f, M = self.control()
        self.plant.step(self.plant.t, f, M)
        self.record(t, po, co)
        self.k += 1

    def run(self, duration: float, stop_err: float = 50.0) -> dict:
        steps = int(round(duration / self.dt))
        for _ in range(steps):
            self.step()
            if np.linalg.norm(self.trace.e_x[-1]) > stop_err:
                break
        return self.trace.arrays()
