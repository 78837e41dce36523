"""Cable control {u_i^par, u_i^perp} (paper Sec. 2.1 Eq. (14), Sec. 3.6).

Per cable i (all vectors inertial ENU unless noted):

    mu_i  = (q_i q_i^T) mu_id                                  (Sec. 2.1)         [N]
    q_id  = -mu_id / ||mu_id||                                 (Sec. 3.6)         [-]
    e_qi  = q_id x q_i,   e_wi = w_i + [q_i]x^2 w_id           (Eq. e_qi and e_omegai)
    a_i   = x0'' + g e3 + R0 [Omega0]x^2 rho_i - R0 [rho_i]x Omega0'   (Eq. a_i)   [m/s^2]
    u_i^par  = mu_i + m_i l_i ||w_i||^2 q_i + m_i (q_i q_i^T) a_i      (Eq. (14), CORRECTED sign)
    u_i^perp = m_i l_i [q_i]x {-kq e_qi - kw e_wi - (q_i . w_id) q_i' - [q_i]x^2 w_id'}
               - m_i [q_i]x^2 a_i - Delta_bar_xi^perp                  (Eq. ui_normal)
    u_i   = u_i^par + u_i^perp                                         [N]

with Delta_bar_xi^perp = -[q_i]x^2 Delta_bar_xi (normal part of the integral
estimate from the payload controller) and q_i' = w_i x q_i.

Eq. (14) is printed with ``- m_i (q_i q_i^T) a_i``; the paper's own ENU
model gives ``+`` (docs/equations.md §2: at hover a_i = g e3 and the
quadrotor must lift its own weight, u^par = mu + m g e3, not mu - m g e3).

Quantities no sensor gives (documented choices, docs/equations.md §6F):

* w_id = q_id x q_id', w_id': ``controller.cable_feedforward = 'filtered'``
  takes the S^2 log-map difference of q_id over the last period and passes
  it through the exact-discretised 2nd-order low-pass of ``filters.py``
  (``cable_ff_hz``, ``cable_ff_zeta``); the filtered rate is projected
  perpendicular to q_id (w_id . q_id = 0 by definition) and its filtered
  derivative is w_id'. ``'none'`` sets both to zero. Unfiltered differences
  are *not* offered: they destabilise the loop (q_id carries the stiff
  vertical gains kd_z = 200 directly).
* x0'', Omega0' in a_i (``controller.accel_estimate``):
  ``'command'`` (default): the accelerations the payload controller
  commands, x0'' = U_x / m0_bar - g e3 = x0d'' - kp e_x - kd e_v - phi_x_bar
  and Omega0' = U_R / J0_bar (componentwise; needs ``payload=`` with U_x,
  U_R, m0_hat, J0_hat - the PayloadController output or the
  PayloadWrenchCommand fields). Algebraic (no extra loop) and right in
  steady tracking whatever the true mass.
  ``'model'``: the reference model, x0'' = F_d/m0' - g e3,
  Omega0' = J0'^-1 (M_d - Omega0 x J0' Omega0): identical to 'command' in
  the model-matched case without integral terms, but off by about
  (m0/m0' - 1) g in hover when the payload is heavier than m0'.
  ``'filtered'``: low-passed differences of the measured v0, Omega0
  (model-free). It closes a fast loop measured acceleration -> u_i ->
  tension -> acceleration that went unstable together with the cable
  feedforward in every test (docs/equations.md §6F.3); kept for experiments.
* ||mu_id|| < ``controller.mu_min``: q_id is undefined; it is held at its
  last value (at the measured q_i before any valid step) and the cable is
  flagged in ``q_d_hold``. Never NaN.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from sanm_common.errors import InputRejected

from . import _inputs as _in
from ._jit import njit
from ._vec import check_finite, check_rotation, check_unit_rows
from .filters import LowPassCoefficients, lowpass_step, s2_rate
from .params import ControllerParams, as_controller_params
from .tension_planner import plan_tensions_to, tension_pinv


# ============================================================================ equation kernels
@njit
def cable_errors_to(q, q_d, w_perp, w_d, e_q, e_w):
    """Eq. e_qi and e_omegai for all cables (n,3), inertial.

    q, q_d : (n,3) actual / desired directions [-];  w_perp : (n,3) cable rate [rad/s]
    (component perpendicular to q_i);  w_d : (n,3) w_id [rad/s]
    e_q = q_d x q [-];  e_w = w + [q]x^2 w_d = w - (w_d - (q . w_d) q) [rad/s]"""
    for i in range(q.shape[0]):
        e_q[i, 0] = q_d[i, 1] * q[i, 2] - q_d[i, 2] * q[i, 1]
        e_q[i, 1] = q_d[i, 2] * q[i, 0] - q_d[i, 0] * q[i, 2]
        e_q[i, 2] = q_d[i, 0] * q[i, 1] - q_d[i, 1] * q[i, 0]
        p = q[i, 0] * w_d[i, 0] + q[i, 1] * w_d[i, 1] + q[i, 2] * w_d[i, 2]
        for r in range(3):
            e_w[i, r] = w_perp[i, r] - (w_d[i, r] - p * q[i, r])


@njit
def attachment_acceleration_to(R0, W0, a0, W0_dot, rho, g, a):
    """Eq. a_i: a_i = x0'' + g e3 + R0 [Omega0]x^2 rho_i - R0 [rho_i]x Omega0'  (n,3) [m/s^2, I].

    R0 (3,3); W0 = Omega0 (3,) [rad/s, body]; a0 = x0'' (3,) [m/s^2, inertial];
    W0_dot = Omega0' (3,) [rad/s^2, body]; rho (n,3) [m, body]; g [m/s^2]."""
    for i in range(rho.shape[0]):
        r0, r1, r2 = rho[i, 0], rho[i, 1], rho[i, 2]
        # c = Omega0 x rho ; d = Omega0 x c = [Omega0]x^2 rho ; e = rho x Omega0'
        c0 = W0[1] * r2 - W0[2] * r1
        c1 = W0[2] * r0 - W0[0] * r2
        c2 = W0[0] * r1 - W0[1] * r0
        d0 = W0[1] * c2 - W0[2] * c1
        d1 = W0[2] * c0 - W0[0] * c2
        d2 = W0[0] * c1 - W0[1] * c0
        e0 = r1 * W0_dot[2] - r2 * W0_dot[1]
        e1 = r2 * W0_dot[0] - r0 * W0_dot[2]
        e2 = r0 * W0_dot[1] - r1 * W0_dot[0]
        b0, b1, b2 = d0 - e0, d1 - e1, d2 - e2
        for r in range(3):
            a[i, r] = a0[r] + R0[r, 0] * b0 + R0[r, 1] * b1 + R0[r, 2] * b2
        a[i, 2] += g


@njit
def parallel_component_to(mu_d, q, w_perp, a, m, l, mu, u_par):
    """mu_i = (q q^T) mu_id and corrected Eq. (14), all cables (n,3) [N, inertial].

    u_par = mu_i + m_i l_i ||w_i||^2 q_i + m_i (q_i q_i^T) a_i
    mu_d (n,3) [N]; q (n,3); w_perp (n,3) [rad/s]; a (n,3) [m/s^2]; m (n,) [kg]; l (n,) [m]"""
    for i in range(q.shape[0]):
        qx, qy, qz = q[i, 0], q[i, 1], q[i, 2]
        pm = qx * mu_d[i, 0] + qy * mu_d[i, 1] + qz * mu_d[i, 2]
        pa = qx * a[i, 0] + qy * a[i, 1] + qz * a[i, 2]
        ww = w_perp[i, 0] ** 2 + w_perp[i, 1] ** 2 + w_perp[i, 2] ** 2
        s = pm + m[i] * l[i] * ww + m[i] * pa
        mu[i, 0], mu[i, 1], mu[i, 2] = pm * qx, pm * qy, pm * qz
        u_par[i, 0], u_par[i, 1], u_par[i, 2] = s * qx, s * qy, s * qz


@njit
def normal_component_to(q, w_perp, e_q, e_w, w_d, w_d_dot, a, d_xi, m, l, kq, kw, u_perp):
    """Eq. ui_normal, all cables (n,3) [N, inertial].

    u_perp = m l [q]x {-kq e_q - kw e_w - (q . w_d) q' - [q]x^2 w_d'} - m [q]x^2 a - Delta^perp
    with q' = w x q, [q]x^2 v = (q . v) q - v, Delta^perp = d_xi - (q . d_xi) q.
    q, w_perp [rad/s], e_q [-], e_w [rad/s], w_d [rad/s], w_d_dot [rad/s^2], a [m/s^2],
    d_xi = Delta_bar_xi [N] : (n,3);  m (n,) [kg], l (n,) [m];  kq [1/s^2], kw [1/s]"""
    for i in range(q.shape[0]):
        qx, qy, qz = q[i, 0], q[i, 1], q[i, 2]
        wx, wy, wz = w_perp[i, 0], w_perp[i, 1], w_perp[i, 2]
        qd0 = wy * qz - wz * qy                          # q' = w x q
        qd1 = wz * qx - wx * qz
        qd2 = wx * qy - wy * qx
        pw = qx * w_d[i, 0] + qy * w_d[i, 1] + qz * w_d[i, 2]           # q . w_d
        pwd = qx * w_d_dot[i, 0] + qy * w_d_dot[i, 1] + qz * w_d_dot[i, 2]
        # inner = -kq e_q - kw e_w - (q . w_d) q' - [q]x^2 w_d' ; -[q]x^2 v = v - (q . v) q
        n0 = -kq * e_q[i, 0] - kw * e_w[i, 0] - pw * qd0 + (w_d_dot[i, 0] - pwd * qx)
        n1 = -kq * e_q[i, 1] - kw * e_w[i, 1] - pw * qd1 + (w_d_dot[i, 1] - pwd * qy)
        n2 = -kq * e_q[i, 2] - kw * e_w[i, 2] - pw * qd2 + (w_d_dot[i, 2] - pwd * qz)
        ml = m[i] * l[i]
        pa = qx * a[i, 0] + qy * a[i, 1] + qz * a[i, 2]
        pd = qx * d_xi[i, 0] + qy * d_xi[i, 1] + qz * d_xi[i, 2]
        # m l (q x inner) + m (a - (q . a) q) - (d_xi - (q . d_xi) q)
        u_perp[i, 0] = ml * (qy * n2 - qz * n1) + m[i] * (a[i, 0] - pa * qx) - (d_xi[i, 0] - pd * qx)
        u_perp[i, 1] = ml * (qz * n0 - qx * n2) + m[i] * (a[i, 1] - pa * qy) - (d_xi[i, 1] - pd * qy)
        u_perp[i, 2] = ml * (qx * n1 - qy * n0) + m[i] * (a[i, 2] - pa * qz) - (d_xi[i, 2] - pd * qz)


# ============================================================================ fused step
ACC_COMMAND, ACC_MODEL, ACC_FILTERED = 0, 1, 2


@njit
def _cable_step(dt, v0, R0, W0, q, w, F_d, M_d, d_xi, U_x, U_R, m_hat, J_hat,
                pinv, rho, m, l, kq, kw, g, ff_on, acc_mode, m0_ref, J0_ref, mu_min,
                Ad_ff, Bd_ff, Ad_acc, Bd_acc,
                qd_prev, wf, wfd, v0_prev, W0_prev, af, afd, Wdf, Wdfd, flags,
                mu_d, mu, q_d, w_d, w_d_dot, u_par, u_perp, u, e_q, e_w, a, mu_norm,
                a0_hat, W0_dot_hat, hold):
    """Tension planner + all cables, one period. Returns 0 or a status code (nothing mutated)."""
    st = check_finite(v0, 1)
    if st == 0:
        st = check_rotation(R0, 2)
    if st == 0:
        st = check_finite(W0, 3)
    if st == 0:
        st = check_unit_rows(q, 4)
    if st == 0:
        st = check_finite(w, 5)
    if st == 0:
        st = check_finite(F_d, 6)
    if st == 0:
        st = check_finite(M_d, 7)
    if st == 0:
        st = check_finite(d_xi, 8)
    if st == 0 and acc_mode == ACC_COMMAND:
        st = check_finite(U_x, 9) or check_finite(U_R, 10)
        if st == 0:
            for r in range(3):
                if not (m_hat[r] > 0.0 and J_hat[r] > 0.0):
                    st = 114 if not m_hat[r] > 0.0 else 124
                    break
    if st != 0:
        return st
    n = q.shape[0]
    has_prev = flags[0] != 0
    # ---- Sec. 3.5 tension planner
    plan_tensions_to(pinv, R0, F_d, M_d, mu_d)
    # ---- q_id = -mu_id/||mu_id|| (held when ||mu_id|| < mu_min)
    for i in range(n):
        nm = math.sqrt(mu_d[i, 0] ** 2 + mu_d[i, 1] ** 2 + mu_d[i, 2] ** 2)
        mu_norm[i] = nm
        if nm >= mu_min:
            hold[i] = 0
            for r in range(3):
                q_d[i, r] = -mu_d[i, r] / nm
        else:
            hold[i] = 1
            for r in range(3):
                q_d[i, r] = qd_prev[i, r] if has_prev else q[i, r]
    # ---- feedforward w_id, w_id' (filtered S^2 difference of q_id)
    if ff_on:
        raw = np.zeros((n, 3))
        if has_prev:
            for i in range(n):
                raw[i] = s2_rate(qd_prev[i], q_d[i], dt)
        lowpass_step(Ad_ff, Bd_ff, wf, wfd, raw)
        for i in range(n):
            p = wf[i, 0] * q_d[i, 0] + wf[i, 1] * q_d[i, 1] + wf[i, 2] * q_d[i, 2]
            for r in range(3):
                w_d[i, r] = wf[i, r] - p * q_d[i, r]
                w_d_dot[i, r] = wfd[i, r]
    else:
        for i in range(n):
            for r in range(3):
                w_d[i, r] = 0.0
                w_d_dot[i, r] = 0.0
    # ---- payload accelerations for a_i
    if acc_mode == ACC_COMMAND:
        # commanded accelerations: U_x/m_bar - g e3 = x0d'' - kp e_x - kd e_v - phi_x,
        # U_R/J_bar = commanded Omega0' (exact for the reference model)
        for r in range(3):
            a0_hat[r] = U_x[r] / m_hat[r]
            W0_dot_hat[r] = U_R[r] / J_hat[r]
        a0_hat[2] -= g
    elif acc_mode == ACC_FILTERED:
        ra = np.zeros(3)
        rW = np.zeros(3)
        if has_prev:
            for r in range(3):
                ra[r] = (v0[r] - v0_prev[r]) / dt
                rW[r] = (W0[r] - W0_prev[r]) / dt
        lowpass_step(Ad_acc, Bd_acc, af, afd, ra)
        lowpass_step(Ad_acc, Bd_acc, Wdf, Wdfd, rW)
        for r in range(3):
            a0_hat[r] = af[r]
            W0_dot_hat[r] = Wdf[r]
    else:
        for r in range(3):
            a0_hat[r] = F_d[r] / m0_ref
        a0_hat[2] -= g
        # Omega0' = J0'^-1 (M_d - Omega0 x J0' Omega0)
        h0, h1, h2 = J0_ref[0] * W0[0], J0_ref[1] * W0[1], J0_ref[2] * W0[2]
        W0_dot_hat[0] = (M_d[0] - (W0[1] * h2 - W0[2] * h1)) / J0_ref[0]
        W0_dot_hat[1] = (M_d[1] - (W0[2] * h0 - W0[0] * h2)) / J0_ref[1]
        W0_dot_hat[2] = (M_d[2] - (W0[0] * h1 - W0[1] * h0)) / J0_ref[2]
    attachment_acceleration_to(R0, W0, a0_hat, W0_dot_hat, rho, g, a)
    # ---- cable rates perpendicular to q (the parallel part does not move q)
    w_perp = np.empty((n, 3))
    for i in range(n):
        p = w[i, 0] * q[i, 0] + w[i, 1] * q[i, 1] + w[i, 2] * q[i, 2]
        for r in range(3):
            w_perp[i, r] = w[i, r] - p * q[i, r]
    parallel_component_to(mu_d, q, w_perp, a, m, l, mu, u_par)
    cable_errors_to(q, q_d, w_perp, w_d, e_q, e_w)
    normal_component_to(q, w_perp, e_q, e_w, w_d, w_d_dot, a, d_xi, m, l, kq, kw, u_perp)
    for i in range(n):
        for r in range(3):
            u[i, r] = u_par[i, r] + u_perp[i, r]
    # ---- memory for the next period
    for i in range(n):
        for r in range(3):
            qd_prev[i, r] = q_d[i, r]
    for r in range(3):
        v0_prev[r] = v0[r]
        W0_prev[r] = W0[r]
    flags[0] = 1
    return 0


# ============================================================================ controller class
class CableController:
    """Tension planner + cable controllers of all n cables (paper Secs. 3.5, 3.6).

    ``CableController(params)`` with :class:`ControllerParams`, ``Params`` or the
    nested dict. Raises ConfigError for n < 3 or collinear rho_i (tension planner).

    ``update(t, dt, state, F_d, M_d, delta_xi=None) -> dict``

    Inputs
        t, dt : sim time [s], control period [s] (> 0; the filters' sample period)
        state : mapping/object with v0 (3,) [m/s, I], R0 (3,3), W0 (3,) [rad/s, body],
                q (n,3) unit [I], w (n,3) [rad/s, I] (x0, R, W may be present; unused)
        F_d (3,) [N, I], M_d (3,) [N m, body] : payload controller output
        delta_xi (n,3) [N, I] : Delta_bar_xi from the payload controller (None = 0)
        payload : mapping with U_x (3,) [N], U_R (3,) [N m], m0_hat (3,) [kg],
                J0_hat (3,) [kg m^2] - required when accel_estimate = 'command'
                (pass the PayloadController output dict), ignored otherwise

    Output dict (fresh arrays; all (n,3) inertial unless noted)
        mu_d [N] desired tensions, mu [N] = (q q^T) mu_d, q_d [-], w_d [rad/s], w_d_dot
        [rad/s^2], u_par [N], u_perp [N], u [N] control force of each quadrotor,
        e_q [-], e_w [rad/s] (feed to PayloadController.update(cable_errors=...)),
        a (n,3) [m/s^2] a_i estimate, mu_d_norm (n,) [N], x0_ddot_hat (3,) [m/s^2, I],
        W0_dot_hat (3,) [rad/s^2, body], q_d_hold (n,) bool (q_d held: ||mu_d|| < mu_min)

    Raises InputRejected (state untouched) for missing keys, wrong shapes,
    NaN/inf, non-unit q_i, non-rotation R0, missing ``payload`` in 'command'
    mode or m0_hat / J0_hat <= 0.
    """

    _NAMES = ("state.v0", "state.R0", "state.W0", "state.q", "state.w", "F_d", "M_d", "delta_xi",
              "payload.U_x", "payload.U_R", "payload.m0_hat", "payload.J0_hat")

    def __init__(self, params: ControllerParams | Mapping) -> None:
        c = as_controller_params(params)
        self.params = c
        self.n = c.n
        self.pinv = tension_pinv(c.rho)
        f = np.ascontiguousarray
        self._ff = LowPassCoefficients(c.cable_ff_hz, c.cable_ff_zeta)
        self._acc = LowPassCoefficients(c.accel_filter_hz, c.accel_filter_zeta)
        self._const = (self.pinv, f(c.rho), f(c.m_ref), f(c.l), c.kq, c.kw, c.g,
                       c.cable_feedforward == "filtered",
                       {"command": ACC_COMMAND, "model": ACC_MODEL,
                        "filtered": ACC_FILTERED}[c.accel_estimate],
                       c.m0_ref, f(c.J0_ref), c.mu_min)
        self._zeros = np.zeros((self.n, 3))
        self._ones3 = np.ones(3)
        self._accel_command = c.accel_estimate == "command"
        self.reset()

    def reset(self) -> None:
        """Forget filter states and the previous q_id / v0 / Omega0."""
        n = self.n
        self._qd_prev = np.zeros((n, 3))
        self._wf = np.zeros((n, 3))
        self._wfd = np.zeros((n, 3))
        self._v0_prev = np.zeros(3)
        self._W0_prev = np.zeros(3)
        self._af = np.zeros(3)
        self._afd = np.zeros(3)
        self._Wdf = np.zeros(3)
        self._Wdfd = np.zeros(3)
        self._flags = np.zeros(1, dtype=np.int64)
        self.steps = 0

    #: the (n, 3) outputs in the order of the packed buffer's row blocks
    PACKED = ("mu_d", "mu", "q_d", "w_d", "w_d_dot", "u_par", "u_perp", "u", "e_q", "e_w", "a")

    def packed_index(self, names, vehicle: int | None = None) -> np.ndarray:
        """Flat indices into ``self.packed.ravel()`` (the last update's output buffer) of
        the named (n, 3) outputs, concatenated (each (n, 3) in C order), or only row
        ``vehicle`` (0-based) of each."""
        n = self.n
        parts = []
        for name in names:
            r0 = self.PACKED.index(name) * n
            rows = np.arange(r0, r0 + n) if vehicle is None else np.array([r0 + vehicle])
            parts.append((rows[:, None] * 3 + np.arange(3)[None, :]).ravel())
        return np.concatenate(parts).astype(np.intp)

    def warm_up(self) -> None:
        """Compile / load the kernel with a dummy hover step, then :meth:`reset`
        (first call: ~10 s cold, fast from the numba cache). Call at start-up."""
        n = self.n
        hover = {"v0": np.zeros(3), "R0": np.eye(3), "W0": np.zeros(3),
                 "q": np.tile([0.0, 0.0, -1.0], (n, 1)), "w": np.zeros((n, 3))}
        F = np.array([0.0, 0.0, self.params.m0_ref * self.params.g])
        payload = {"U_x": F, "U_R": np.zeros(3), "m0_hat": np.full(3, self.params.m0_ref),
                   "J0_hat": np.array(self.params.J0_ref)}
        self.update(0.0, 0.0025, hover, F, np.zeros(3), np.zeros((n, 3)), payload=payload)
        self.update(0.0025, 0.0025, hover, F, np.zeros(3), np.zeros((n, 3)), payload=payload)
        self.reset()

    def update(self, t: float, dt: float, state: Any, F_d, M_d, delta_xi=None,
               payload: Any = None) -> dict:
        """One control period (see the class docstring); returns the output dict."""
        self.step(t, dt, state, F_d, M_d, delta_xi, payload)
        n, buf = self.n, self.packed
        o = [buf[k * n:(k + 1) * n] for k in range(11)]
        return {"mu_d": o[0], "mu": o[1], "q_d": o[2], "w_d": o[3], "w_d_dot": o[4],
                "u_par": o[5], "u_perp": o[6], "u": o[7], "e_q": o[8], "e_w": o[9], "a": o[10],
                "mu_d_norm": self.mu_norm, "x0_ddot_hat": buf[11 * n], "W0_dot_hat": buf[11 * n + 1],
                "q_d_hold": self.hold}

    def step(self, t: float, dt: float, state: Any, F_d, M_d, delta_xi=None, payload: Any = None) -> None:
        """:meth:`update` without building the output dict: the outputs are in
        ``self.packed`` (:meth:`packed_index`), ``self.mu_norm`` and ``self.hold``."""
        _in.scalar(t, "t")
        dt = _in.scalar(dt, "dt", positive=True)
        n = self.n
        A, fld = _in.array, _in.field
        v0 = A(fld(state, "v0", "state"), (3,), "state.v0")
        R0 = A(fld(state, "R0", "state"), (3, 3), "state.R0")
        W0 = A(fld(state, "W0", "state"), (3,), "state.W0")
        q = A(fld(state, "q", "state"), (n, 3), "state.q")
        w = A(fld(state, "w", "state"), (n, 3), "state.w")
        F_d = A(F_d, (3,), "F_d")
        M_d = A(M_d, (3,), "M_d")
        d_xi = self._zeros if delta_xi is None else A(delta_xi, (n, 3), "delta_xi")
        if self._accel_command:
            if payload is None:
                raise InputRejected("controller.accel_estimate = 'command' needs payload= (the "
                                    "payload controller's output or a mapping with U_x, U_R, "
                                    "m0_hat, J0_hat)")
            U_x = A(fld(payload, "U_x", "payload"), (3,), "payload.U_x")
            U_R = A(fld(payload, "U_R", "payload"), (3,), "payload.U_R")
            m_hat = A(fld(payload, "m0_hat", "payload"), (3,), "payload.m0_hat")
            J_hat = A(fld(payload, "J0_hat", "payload"), (3,), "payload.J0_hat")
        else:
            U_x = U_R = m_hat = J_hat = self._ones3
        Ad_ff, Bd_ff = self._ff.get(dt)
        Ad_acc, Bd_acc = self._acc.get(dt)
        buf = np.empty((11 * n + 2, 3))   # one fresh buffer, one view per output
        o = [buf[k * n:(k + 1) * n] for k in range(11)]
        a0_hat = buf[11 * n]
        W0_dot_hat = buf[11 * n + 1]
        mu_norm = np.empty(n)
        hold = np.zeros(n, dtype=np.bool_)
        st = _cable_step(dt, v0, R0, W0, q, w, F_d, M_d, d_xi, U_x, U_R, m_hat, J_hat,
                         *self._const,
                         Ad_ff, Bd_ff, Ad_acc, Bd_acc,
                         self._qd_prev, self._wf, self._wfd, self._v0_prev, self._W0_prev,
                         self._af, self._afd, self._Wdf, self._Wdfd, self._flags,
                         *o, mu_norm, a0_hat, W0_dot_hat, hold)
        if st:
            raise _in.reject(st, self._NAMES)
        self.packed, self.mu_norm, self.hold = buf, mu_norm, hold   # the last valid outputs
        self.steps += 1

