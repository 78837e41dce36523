"""A plain PD + gravity feedforward payload wrench: an example plug-in, not the paper's.

    controller.kind: sanm_payload_controller.examples.pd_wrench:PDWrench

    F_d = m0' (-kp e_x - kd e_v + x0d'' + g e3)         [N, inertial ENU]
    M_d = J0' (-kR e_R - kW e_Omega)                   [N m, payload body]

with e_x = x0 - x0d [m], e_v = v0 - x0d' [m/s] (inertial), e_R = 1/2 (R0d^T R0 - R0^T R0d)^vee
[-] and e_Omega = Omega0 - R0^T R0d Omega0d [rad/s] (payload body); m0' [kg], J0' (3,) [kg m^2]
the nominal model (controller.m0_ref, J0_ref); the gains are plugins.pd_wrench in
config/base_controller.yaml: kp (3,) [1/s^2], kd (3,) [1/s] per inertial axis, kR [1/s^2],
kW [1/s]. No adaptation, no integral terms, no estimate of the true mass. Plain numpy: the
contract is sanm_payload_controller.plugins.PayloadStage.
"""
from __future__ import annotations

import numpy as np


def _vee(S: np.ndarray) -> np.ndarray:
    """The vector of a skew-symmetric 3x3 matrix."""
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


class PDWrench:
    def __init__(self, params: dict) -> None:
        c, own = params["controller"], params["plugins"]["pd_wrench"]
        self.m0 = float(c["m0_ref"])                       # [kg]
        self.J0 = np.asarray(c["J0_ref"], dtype=float)     # (3,) [kg m^2]
        self.g = float(c["g"])                             # [m/s^2]
        self.kp = np.broadcast_to(np.asarray(own["kp"], dtype=float), (3,))    # [1/s^2]
        self.kd = np.broadcast_to(np.asarray(own["kd"], dtype=float), (3,))    # [1/s]
        self.kR, self.kW = float(own["kR"]), float(own["kW"])                 # [1/s^2], [1/s]
        if not (np.all(self.kp > 0) and np.all(self.kd > 0) and self.kR > 0 and self.kW > 0):
            raise ValueError("plugins.pd_wrench: every gain must be > 0")

    def update(self, t, state, reference) -> dict:
        x0, v0, R0, W0 = state["x0"], state["v0"], state["R0"], state["W0"]
        xd, vd, ad, Rd, Wd = reference["x"], reference["v"], reference["a"], reference["R"], reference["W"]
        e_x, e_v = x0 - xd, v0 - vd                                   # [m], [m/s] inertial
        e_R = 0.5 * _vee(Rd.T @ R0 - R0.T @ Rd)                       # [-] body
        e_W = W0 - R0.T @ Rd @ Wd                                     # [rad/s] body
        F_d = self.m0 * (-self.kp * e_x - self.kd * e_v + ad + np.array([0.0, 0.0, self.g]))
        M_d = self.J0 * (-self.kR * e_R - self.kW * e_W)
        return {"F_d": F_d, "M_d": M_d}
