"""Test-only helpers for the control-chain tests (not the project's plant).

``RigidCablePlant`` is a small, independent constrained Newton-Euler model
of n quadrotors carrying a rigid payload on taut massless rigid cables
(written from first principles here so that the closed-loop tests check
the controller's signs against physics, not against the project's own
plant, which is developed in parallel in ``cable_sim``):

    payload:  m0 v0' = -m0 g e3 - sum T_i q_i + Dx0
              J0 Omega0' = -Omega0 x J0 Omega0 + sum rho_i x R0^T (-T_i q_i) + DR0
    quad i:   m_i x_i'' = f_i R_i e3 - m_i g e3 + T_i q_i + Dxi,
              x_i = x0 + R0 rho_i - l_i q_i,   q_i . q_i'' = -|q_i'|^2
              J_i Omega_i' = M_i - Omega_i x J_i Omega_i

T_i eliminated -> one 6x6 SPD solve for (v0', Omega0'), then T_i and
q_i'' = (a_Ci - x_i'')/l_i. RK4 with re-normalisation after each step.
"""
from __future__ import annotations

import copy

import numpy as np

from sanm_common.config import load_params_file
from sanm_common.so3 import hat, project_so3

CONFIG = __import__("pathlib").Path(__file__).resolve().parents[2] / "config" / "base_controller.yaml"


def base_params() -> dict:
    """Nested dict of config/base_controller.yaml (a fresh deep copy)."""
    return copy.deepcopy(load_params_file(CONFIG))


def random_rotation(rng) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _cross(a, b):
    """np.cross for (..., 3) arrays without np.cross's axis bookkeeping (~20x faster)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _hat_n(W):
    """(n,3) -> (n,3,3) skew matrices."""
    H = np.zeros(W.shape[:-1] + (3, 3))
    H[..., 0, 1], H[..., 0, 2], H[..., 1, 2] = -W[..., 2], W[..., 1], -W[..., 0]
    H[..., 1, 0], H[..., 2, 0], H[..., 2, 1] = W[..., 2], -W[..., 1], W[..., 0]
    return H


class RigidCablePlant:
    def __init__(self, m0, J0, rho, l, m, J, g=9.81):
        self.m0, self.J0 = float(m0), np.diag(J0) if np.ndim(J0) == 1 else np.asarray(J0)
        self.rho = np.asarray(rho, float).reshape(-1, 3)
        self.n = self.rho.shape[0]
        self.l = np.asarray(l, float)
        self.m = np.asarray(m, float)
        J = np.asarray(J, float)
        self.J = np.tile(np.diag(J), (self.n, 1, 1)) if J.shape == (3,) else J
        self.J_inv = np.linalg.inv(self.J)
        self.g = g
        self.Dx0 = lambda t: np.zeros(3)
        self.DR0 = lambda t: np.zeros(3)

    # state: dict x0 v0 R0 W0 q w R W
    def deriv(self, t, s, f, M):
        g = self.g
        R0, W0, q, w = s["R0"], s["W0"], s["q"], s["w"]
        e3 = np.array([0.0, 0.0, 1.0])
        F = f[:, None] * s["R"][:, :, 2] - (self.m * g)[:, None] * e3       # thrust + weight
        qdot = _cross(w, q)
        Wr = _cross(W0, self.rho)
        cen = (R0 @ _cross(W0, Wr).T).T                                   # R0 [W]^2 rho
        qTR = q @ R0                                                        # rows R0^T q_i
        b = _cross(self.rho, qTR)                                         # rho x R0^T q
        c = self.m * (np.einsum("ij,ij->i", q, cen) + self.l * np.einsum("ij,ij->i", qdot, qdot)) \
            - np.einsum("ij,ij->i", q, F)
        A = np.zeros((6, 6))
        A[:3, :3] = self.m0 * np.eye(3) + np.einsum("i,ij,ik->jk", self.m, q, q)
        A[:3, 3:] = np.einsum("i,ij,ik->jk", self.m, q, b)
        A[3:, :3] = A[:3, 3:].T
        A[3:, 3:] = self.J0 + np.einsum("i,ij,ik->jk", self.m, b, b)
        rhs = np.concatenate([-self.m0 * g * e3 + self.Dx0(t) - c @ q,
                              -_cross(W0, self.J0 @ W0) + self.DR0(t) - c @ b])
        acc = np.linalg.solve(A, rhs)
        a0, Wd0 = acc[:3], acc[3:]
        T = self.m * (q @ a0 + b @ Wd0) + c
        aC = a0 + (R0 @ _cross(Wd0, self.rho).T).T + cen
        xdd = (F + T[:, None] * q) / self.m[:, None]
        qdd = (aC - xdd) / self.l[:, None]
        wdot = _cross(q, qdd)
        JW = np.einsum("ijk,ik->ij", self.J, s["W"])
        Wdot = np.einsum("ijk,ik->ij", self.J_inv, M - _cross(s["W"], JW))
        return {"x0": s["v0"], "v0": a0, "R0": R0 @ hat(W0), "W0": Wd0,
                "q": qdot, "w": wdot, "R": s["R"] @ _hat_n(s["W"]), "W": Wdot,
                "T": T}

    @staticmethod
    def _axpy(s, k, h):
        return {key: s[key] + h * k[key] for key in s}

    def step(self, t, s, f, M, h):
        k1 = self.deriv(t, s, f, M)
        k2 = self.deriv(t + h / 2, self._axpy(s, k1, h / 2), f, M)
        k3 = self.deriv(t + h / 2, self._axpy(s, k2, h / 2), f, M)
        k4 = self.deriv(t + h, self._axpy(s, k3, h), f, M)
        out = {key: s[key] + h / 6 * (k1[key] + 2 * k2[key] + 2 * k3[key] + k4[key]) for key in s}
        out["R0"] = project_so3(out["R0"])
        out["R"] = project_so3(out["R"])
        out["q"] /= np.linalg.norm(out["q"], axis=1)[:, None]
        out["w"] -= np.einsum("ij,ij->i", out["w"], out["q"])[:, None] * out["q"]
        return out, k1["T"]


def initial_on_reference(params: dict, ref, plant: RigidCablePlant, t0: float = 0.0):
    """Payload on x0d(t0) moving with it, cables along q_id(t0), quads at R_ic(t0)."""
    from sanm_payload_controller import AttitudeController, CableController, PayloadController
    r = ref.evaluate(t0)
    n = plant.n
    s = {"x0": r["x"].copy(), "v0": r["v"].copy(), "R0": r["R"].copy(),
         "W0": r["W"].copy(), "q": np.tile([0.0, 0.0, -1.0], (n, 1)), "w": np.zeros((n, 3)),
         "R": np.tile(np.eye(3), (n, 1, 1)), "W": np.zeros((n, 3))}
    pc, cc = PayloadController(params), CableController(params)
    o = pc.update(t0, 1 / 400, s, r)           # q_id(t0) does not depend on q (Delta_bar = 0)
    c = cc.update(t0, 1 / 400, s, o["F_d"], o["M_d"], o["delta_xi"], payload=o)
    s["q"] = c["q_d"].copy()
    pc.reset()
    cc.reset()
    o = pc.update(t0, 1 / 400, s, r)
    c = cc.update(t0, 1 / 400, s, o["F_d"], o["M_d"], o["delta_xi"], payload=o)
    for i in range(n):
        a = AttitudeController(params, i).update(t0, 1 / 400, np.eye(3), np.zeros(3), c["u"][i])
        s["R"][i] = a["R_c"]
    return s


def simulate(params: dict, ref, plant: RigidCablePlant, duration: float, dt: float = 1 / 400,
             substeps: int = 5, state=None, record_every: int = 4):
    """Closed loop: payload -> cable -> attitude controllers at dt, plant RK4 at dt/substeps."""
    from sanm_payload_controller import AttitudeController, CableController, PayloadController
    pc, cc = PayloadController(params), CableController(params)
    ac = [AttitudeController(params, i) for i in range(plant.n)]
    s = initial_on_reference(params, ref, plant) if state is None else state
    log = {"t": [], "e_x": [], "e_R": [], "T": [], "e_q": [], "m0_hat": [], "J0_hat": [],
           "eRi": [], "F_d": []}
    cable_err = None
    h = dt / substeps
    steps = int(round(duration / dt))
    for k in range(steps):
        t = k * dt
        r = ref.evaluate(t)
        o = pc.update(t, dt, s, r, cable_err)
        c = cc.update(t, dt, s, o["F_d"], o["M_d"], o["delta_xi"], payload=o)
        cable_err = (c["e_q"], c["e_w"])
        f = np.empty(plant.n)
        M = np.empty((plant.n, 3))
        eRi = 0.0
        for i in range(plant.n):
            a = ac[i].update(t, dt, s["R"][i], s["W"][i], c["u"][i])
            f[i], M[i] = a["f"], a["M"]
            eRi = max(eRi, float(np.linalg.norm(a["e_R"])))
        Tmin = np.inf
        for j in range(substeps):
            s, T = plant.step(t + j * h, s, f, M, h)
            Tmin = min(Tmin, float(T.min()))
        if not all(np.all(np.isfinite(v)) for v in s.values()):
            raise FloatingPointError(f"plant state not finite at t = {t}")
        if k % record_every == 0:
            log["t"].append(t)
            log["e_x"].append(np.linalg.norm(o["e_x"]))
            log["e_R"].append(np.linalg.norm(o["e_R"]))
            log["T"].append(Tmin)
            log["e_q"].append(float(np.max(np.linalg.norm(c["e_q"], axis=1))))
            log["m0_hat"].append(o["m0_hat"].copy())
            log["J0_hat"].append(o["J0_hat"].copy())
            log["eRi"].append(eRi)
            log["F_d"].append(o["F_d"].copy())
    return {k: np.asarray(v) for k, v in log.items()}, s
