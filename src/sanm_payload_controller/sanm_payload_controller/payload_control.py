"""Payload control {F_d, M_d} with the SANM compensator (paper Secs. 3.1-3.4).

Per step (explicit Euler, "output then update"): the wrench is computed
with the estimates of step k, then every adaptive / integral state moves
to k+1 with the drives of step k.

Equations (paper names; frames: inertial ENU ``I``, payload body ``B0``):

    e_x0 = x0 - x0d,  e_v0 = v0 - x0d'                          (Eqs. e_x0, e_v0)  [m], [m/s], I
    e_R0 = 1/2 (R0d^T R0 - R0^T R0d)^vee                       (Eq. e_R0)         [-], B0
    e_Omega0 = Omega0 - R0^T R0d Omega0d                        (Eq. e_Omega0)     [rad/s], B0
    U_x^[j] = m_bar^[j] (-kp_j e_x^[j] - kd_j e_v^[j] + x0d''^[j] + g delta_j3 - phi_x_bar^[j])
                                                   (Eq. Translational Adaptive-Neuro Control) [N], I
    U_R^[j] = J_bar^[j] {-kR0 e_R^[j] - kOmega0 e_Omega^[j] - ([Omega0]x R0^T R0d Omega0d)^[j]
                         + (R0^T R0d Omega0d')^[j] - phi_R_bar^[j]}
                                                   (Eq. Rotational Adaptive-Neuro Control) [N m], B0
    F_d = U_x - Delta_bar_x0 - sum_i Delta_bar_xi^par           (Eq. Payload Translational Control) [N], I
    M_d = U_R - Delta_bar_R0 - sum_i [rho_i]x R0^T Delta_bar_xi^par
                                                   (Eq. Payload Rotational Control) [N m], B0

``sanm.enabled = false`` is the paper's baseline: m_bar = m0', J_bar = J0',
phi_bar = 0 (no weight or estimate updates), the integral terms are kept.
Optional (``controller.gyro_feedforward``, default off = paper Remark 1):
U_R += Omega0 x (J_bar Omega0).
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from sanm_common.errors import InputRejected

from . import _inputs as _in
from ._jit import njit
from ._vec import attitude_error_to, check_finite, check_rotation, check_unit_rows, matTmat
from .adaptive_slice import inertia_law_step, mass_law_step
from .integral_compensation import delta_R0_rate_to, delta_x0_rate_to, delta_xi_rate_to
from .lyapunov import lyapunov_matrices, pb_coefficients
from .params import Params, as_params
from .rbf_slice import rbf_activation_to, rbf_output, weight_step


# ============================================================================ equation kernels
@njit
def payload_errors_to(x0, v0, R0, W0, xd, vd, Rd, Wd, Wd_dot, e_x, e_v, e_R, e_W, Wd_b, Wdd_b):
    """Eqs. e_x0, e_v0, e_R0, e_Omega0 (all outputs written in place).

    x0, v0 : (3,) payload position [m] / velocity [m/s], inertial
    R0     : (3,3) payload attitude, body -> inertial;  W0 : (3,) Omega0 [rad/s, body]
    xd, vd : (3,) x0d [m], x0d' [m/s] inertial;  Rd : (3,3) R0d
    Wd, Wd_dot : (3,) Omega0d [rad/s], Omega0d' [rad/s^2] in the R0d body frame
    e_x [m], e_v [m/s] (inertial); e_R [-], e_W [rad/s] (payload body)
    Wd_b  : R0^T R0d Omega0d  [rad/s, body]  (reused by U_R)
    Wdd_b : R0^T R0d Omega0d' [rad/s^2, body]"""
    for j in range(3):
        e_x[j] = x0[j] - xd[j]
        e_v[j] = v0[j] - vd[j]
    attitude_error_to(R0, Rd, e_R)
    RtRd = matTmat(R0, Rd)
    for j in range(3):
        Wd_b[j] = RtRd[j, 0] * Wd[0] + RtRd[j, 1] * Wd[1] + RtRd[j, 2] * Wd[2]
        Wdd_b[j] = RtRd[j, 0] * Wd_dot[0] + RtRd[j, 1] * Wd_dot[1] + RtRd[j, 2] * Wd_dot[2]
        e_W[j] = W0[j] - Wd_b[j]


@njit
def translational_control_to(m_bar, kp, kd, e_x, e_v, ad, g, phi_x, out):
    """Eq. Translational Adaptive-Neuro Control: U_x (3,) [N, inertial].

    m_bar : (3,) m0_bar^[j] [kg];  kp [1/s^2], kd [1/s] : (3,)
    e_x [m], e_v [m/s], ad = x0d'' [m/s^2] : (3,) inertial;  g [m/s^2]
    phi_x : (3,) phi_x_bar^[j] [m/s^2]"""
    for j in range(3):
        gj = g if j == 2 else 0.0
        out[j] = m_bar[j] * (-kp[j] * e_x[j] - kd[j] * e_v[j] + ad[j] + gj - phi_x[j])


@njit
def rotational_control_to(J_bar, kR0, kW0, e_R, e_W, W0, Wd_b, Wdd_b, phi_R, gyro, out):
    """Eq. Rotational Adaptive-Neuro Control: U_R (3,) [N m, payload body].

    J_bar : (3,) J0_bar^[j] [kg m^2];  kR0 [1/s^2], kW0 [1/s]
    e_R [-], e_W [rad/s], W0 = Omega0 [rad/s] : (3,) body
    Wd_b = R0^T R0d Omega0d [rad/s], Wdd_b = R0^T R0d Omega0d' [rad/s^2] : (3,) body
    phi_R : (3,) phi_R_bar^[j] [rad/s^2];  gyro : add Omega0 x J_bar Omega0 (not in the paper)"""
    c0 = W0[1] * Wd_b[2] - W0[2] * Wd_b[1]          # [Omega0]x R0^T R0d Omega0d
    c1 = W0[2] * Wd_b[0] - W0[0] * Wd_b[2]
    c2 = W0[0] * Wd_b[1] - W0[1] * Wd_b[0]
    out[0] = J_bar[0] * (-kR0 * e_R[0] - kW0 * e_W[0] - c0 + Wdd_b[0] - phi_R[0])
    out[1] = J_bar[1] * (-kR0 * e_R[1] - kW0 * e_W[1] - c1 + Wdd_b[1] - phi_R[1])
    out[2] = J_bar[2] * (-kR0 * e_R[2] - kW0 * e_W[2] - c2 + Wdd_b[2] - phi_R[2])
    if gyro:
        h0, h1, h2 = J_bar[0] * W0[0], J_bar[1] * W0[1], J_bar[2] * W0[2]
        out[0] += W0[1] * h2 - W0[2] * h1
        out[1] += W0[2] * h0 - W0[0] * h2
        out[2] += W0[0] * h1 - W0[1] * h0


@njit
def payload_wrench_to(U_x, U_R, d_x0, d_R0, d_xi, q, rho, R0, F_d, M_d):
    """Eqs. Payload Translational / Rotational Control: F_d [N, inertial], M_d [N m, body].

    U_x [N, I], U_R [N m, B0], d_x0 = Delta_bar_x0 [N, I], d_R0 = Delta_bar_R0 [N m, B0] : (3,)
    d_xi : (n,3) Delta_bar_xi [N, inertial]; only its parallel part (q_i q_i^T) d_xi enters
    q : (n,3) cable directions;  rho : (n,3) [m, body];  R0 : (3,3)"""
    for j in range(3):
        F_d[j] = U_x[j] - d_x0[j]
        M_d[j] = U_R[j] - d_R0[j]
    for i in range(q.shape[0]):
        p = q[i, 0] * d_xi[i, 0] + q[i, 1] * d_xi[i, 1] + q[i, 2] * d_xi[i, 2]
        a0, a1, a2 = p * q[i, 0], p * q[i, 1], p * q[i, 2]     # Delta_bar_xi^par, inertial
        F_d[0] -= a0
        F_d[1] -= a1
        F_d[2] -= a2
        b0 = R0[0, 0] * a0 + R0[1, 0] * a1 + R0[2, 0] * a2      # R0^T Delta^par (body)
        b1 = R0[0, 1] * a0 + R0[1, 1] * a1 + R0[2, 1] * a2
        b2 = R0[0, 2] * a0 + R0[1, 2] * a1 + R0[2, 2] * a2
        M_d[0] -= rho[i, 1] * b2 - rho[i, 2] * b1
        M_d[1] -= rho[i, 2] * b0 - rho[i, 0] * b2
        M_d[2] -= rho[i, 0] * b1 - rho[i, 1] * b0


# ============================================================================ fused step
@njit
def _put(out, pos, a):
    """Copy a (3,) or (k,3) array into rows pos.. of the (rows,3) buffer; returns next row."""
    f = a.ravel()
    o = out.ravel()
    for k in range(f.size):
        o[3 * pos + k] = f[k]
    return pos + f.size // 3


@njit
def _put_T(out, pos, a):
    """Copy a (3,k) array transposed into rows pos..pos+k-1 of the (rows,3) buffer."""
    for k in range(a.shape[1]):
        for j in range(3):
            out[pos + k, j] = a[j, k]
    return pos + a.shape[1]


@njit
def _payload_step(dt, x0, v0, R0, W0, q, xd, vd, ad, Rd, Wd, Wd_dot, e_q_prev, e_w_prev,
                  has_cable,
                  g, kp, kd, kR0, kW0, p12, p22, c_R, m0_ref, J0_ref, m_ref, l, rho,
                  h_x0, h_R0, h_xi, cq, gyro, enabled,
                  eta_m, eta_J, s_m, s_J, m0_max, J0_max, m0_min, J0_min,
                  xc, xb, Rc, Rb, gamma_x, gamma_R, r_x, r_R,
                  m_bar, J_bar, Wx, WR, dx0, dR0, dxi, out, cases):
    """One payload-controller period. Returns 0, or a status code (nothing mutated)."""
    # ---- validation first: nothing below runs on bad input
    st = check_finite(x0, 1) or check_finite(v0, 2) or check_rotation(R0, 3) \
        or check_finite(W0, 4) or check_unit_rows(q, 5) or check_finite(xd, 6) \
        or check_finite(vd, 7) or check_finite(ad, 8) or check_rotation(Rd, 9) \
        or check_finite(Wd, 10) or check_finite(Wd_dot, 11)
    if st == 0 and has_cable:
        st = check_finite(e_q_prev, 12) or check_finite(e_w_prev, 13)
    if st != 0:
        return st
    n = q.shape[0]
    L = Wx.shape[1]
    # ---- errors (Eqs. e_x0 .. e_Omega0) and the slice drives
    e_x = np.empty(3)
    e_v = np.empty(3)
    e_R = np.empty(3)
    e_W = np.empty(3)
    Wd_b = np.empty(3)
    Wdd_b = np.empty(3)
    payload_errors_to(x0, v0, R0, W0, xd, vd, Rd, Wd, Wd_dot, e_x, e_v, e_R, e_W, Wd_b, Wdd_b)
    y_x = np.empty(3)        # E_xj^T P_j B [m/s]
    s_R = np.empty(3)        # e_Omega0 + c_R e_R0 [rad/s]
    for j in range(3):
        y_x[j] = p12[j] * e_x[j] + p22[j] * e_v[j]
        s_R[j] = e_W[j] + c_R * e_R[j]
    # ---- SANM outputs with the estimates of this step
    hx = np.empty((3, L))
    hR = np.empty((3, L))
    phi_x = np.zeros(3)
    phi_R = np.zeros(3)
    m_hat = np.empty(3)
    J_hat = np.empty(3)
    for j in range(3):
        rbf_activation_to(e_x[j], e_v[j], xc[j], xb[j], hx[j])
        rbf_activation_to(e_R[j], e_W[j], Rc[j], Rb[j], hR[j])
        if enabled:
            phi_x[j] = rbf_output(Wx[j], hx[j])
            phi_R[j] = rbf_output(WR[j], hR[j])
            m_hat[j] = m_bar[j]
            J_hat[j] = J_bar[j]
        else:
            m_hat[j] = m0_ref
            J_hat[j] = J0_ref[j]
    # ---- control laws
    U_x = np.empty(3)
    U_R = np.empty(3)
    translational_control_to(m_hat, kp, kd, e_x, e_v, ad, g, phi_x, U_x)
    rotational_control_to(J_hat, kR0, kW0, e_R, e_W, W0, Wd_b, Wdd_b, phi_R, gyro, U_R)
    F_d = np.empty(3)
    M_d = np.empty(3)
    payload_wrench_to(U_x, U_R, dx0, dR0, dxi, q, rho, R0, F_d, M_d)
    # ---- outputs (estimates *used* at this step); order == PayloadController._SPEC
    Wxn = np.empty(3)
    WRn = np.empty(3)
    for j in range(3):
        Wxn[j] = np.sqrt(np.sum(Wx[j] * Wx[j]))
        WRn[j] = np.sqrt(np.sum(WR[j] * WR[j]))
    pos = 0
    pos = _put(out, pos, F_d)
    pos = _put(out, pos, M_d)
    pos = _put(out, pos, U_x)
    pos = _put(out, pos, U_R)
    pos = _put(out, pos, dx0)
    pos = _put(out, pos, dR0)
    pos = _put(out, pos, dxi)
    pos = _put(out, pos, m_hat)
    pos = _put(out, pos, J_hat)
    pos = _put(out, pos, phi_x)
    pos = _put(out, pos, phi_R)
    pos = _put(out, pos, e_x)
    pos = _put(out, pos, e_v)
    pos = _put(out, pos, e_R)
    pos = _put(out, pos, e_W)
    pos = _put_T(out, pos, Wx)
    pos = _put_T(out, pos, WR)
    pos = _put(out, pos, Wxn)
    pos = _put(out, pos, WRn)
    pos = _put_T(out, pos, hx)
    pos = _put_T(out, pos, hR)
    pos = _put(out, pos, y_x)
    pos = _put(out, pos, s_R)
    # ---- explicit-Euler updates to step k+1
    r3 = np.empty(3)
    delta_x0_rate_to(y_x, h_x0, m0_ref, r3)
    for j in range(3):
        dx0[j] += dt * r3[j]
    delta_R0_rate_to(s_R, h_R0, J0_ref, r3)
    for j in range(3):
        dR0[j] += dt * r3[j]
    rxi = np.empty((n, 3))
    delta_xi_rate_to(q, y_x, s_R, R0, rho, J0_ref, m0_ref, m_ref, l, h_xi, cq,
                     e_q_prev, e_w_prev, has_cable, rxi)
    for i in range(n):
        for j in range(3):
            dxi[i, j] += dt * rxi[i, j]
    for j in range(6):
        cases[j] = 0
    if enabled:
        for j in range(3):
            m_bar[j], cases[j] = mass_law_step(m_bar[j], y_x[j], U_x[j], eta_m[j], s_m[j],
                                               m0_max, m0_min, dt)
            J_bar[j], cases[3 + j] = inertia_law_step(J_bar[j], s_R[j], U_R[j], eta_J[j], s_J[j],
                                                      J0_max[j], J0_min[j], dt)
            weight_step(Wx[j], y_x[j], hx[j], gamma_x[j], r_x[j], dt)
            weight_step(WR[j], s_R[j], hR[j], gamma_R[j], r_R[j], dt)
    return 0


# ============================================================================ controller class
class PayloadController:
    """Ground-station payload controller: {F_d, M_d} with SANM (paper Secs. 3.1-3.4).

    ``PayloadController(params)`` with a :class:`~sanm_payload_controller.params.Params`
    or the nested scenario dict (sections ``controller`` and ``sanm``).

    ``update(t, dt, state, ref, cable_errors=None) -> dict``

    Inputs
        t     : sim time [s] (only validated; the laws are time-invariant)
        dt    : control period [s] (> 0); Euler step of every adaptive/integral state
        state : mapping (or object) with x0 (3,) [m, I], v0 (3,) [m/s, I],
                R0 (3,3) body->I, W0 (3,) [rad/s, body], q (n,3) unit, quad -> C_i [I]
                (w, R, W may be present and are ignored here)
        ref   : mapping with x (3,) [m], v (3,) [m/s], a (3,) [m/s^2] (inertial),
                R (3,3) R0d, W (3,) Omega0d [rad/s], W_dot (3,) [rad/s^2] (R0d body frame);
                e.g. ``sanm_common.reference.Reference.evaluate(t)``
        cable_errors : (e_q (n,3) [-], e_w (n,3) [rad/s]) from the cable controller's
                previous step, or None (first step: the cable part of the Delta_bar_xi
                law is skipped). The one-period delay is the explicit-Euler use of the
                latest available errors.

    Output dict (fresh arrays every call; estimates are those *used* for this output)
        F_d (3,) [N, I]            desired payload force
        M_d (3,) [N m, body]       desired payload moment
        U_x (3,) [N, I], U_R (3,) [N m, body]   adaptive-neuro PD parts
        delta_x0 (3,) [N, I], delta_R0 (3,) [N m, body], delta_xi (n,3) [N, I]
                                   integral estimates (full vectors; F_d uses the parallel
                                   parts, the cable controller the normal parts)
        m0_hat (3,) [kg], J0_hat (3,) [kg m^2]  adaptive-law slices (m0', J0' if disabled)
        phi_x (3,) [m/s^2, I], phi_R (3,) [rad/s^2, body]  RBF slices (0 if disabled)
        e_x (3,) [m], e_v (3,) [m/s] (I); e_R (3,) [-], e_W (3,) [rad/s] (body)
        W_x (3,l), W_R (3,l)       RBF weights; W_x_norm (3,), W_R_norm (3,) their norms
        h_x (3,l), h_R (3,l)       Gaussian activations (the (3,l) arrays are transposed
                                   views, not C-contiguous; np.ascontiguousarray if needed)
        m_case (3,), J_case (3,)   active switching case 1/2/3 of this step's update
                                   (0 when SANM is disabled)
        y_x (3,) [m/s]             E_xj^T P_j B;  s_R (3,) [rad/s] e_Omega0 + c_R e_R0

    Raises InputRejected (state untouched) for missing keys, wrong shapes,
    NaN/inf, non-unit q_i or non-rotation R0 / R0d.
    """

    _STATE_NAMES = ("state.x0", "state.v0", "state.R0", "state.W0", "state.q", "ref.x",
                    "ref.v", "ref.a", "ref.R", "ref.W", "ref.W_dot", "cable_errors.e_q",
                    "cable_errors.e_w")

    def __init__(self, params: Params | Mapping) -> None:
        p = as_params(params)
        self.params = p
        c, s = p.controller, p.sanm
        self.n, self.l = c.n, s.l
        #: (3,2,2) Lyapunov matrices P_j (Eq. Lyapunov equations)
        self.P = lyapunov_matrices(c.kp, c.kd, s.Q)
        p12, p22 = pb_coefficients(self.P)
        f = np.ascontiguousarray
        self._const = (
            c.g, f(c.kp), f(c.kd), c.kR0, c.kOmega0, p12, p22, s.c_R, c.m0_ref, f(c.J0_ref),
            f(c.m_ref), f(c.l), f(c.rho), c.h_x0, c.h_R0, c.h_xi, c.cq, bool(c.gyro_feedforward),
            bool(s.enabled), f(s.eta_m), f(s.eta_J), f(s.s_m), f(s.s_J), s.m0_max, f(s.J0_max),
            s.m0_min, f(s.J0_min), f(s.x_centres), f(s.x_widths), f(s.R_centres),
            f(s.R_widths), f(s.gamma_x), f(s.gamma_R), f(s.r_x), f(s.r_R))
        n, l = self.n, self.l
        spec = [("F_d", (3,)), ("M_d", (3,)), ("U_x", (3,)), ("U_R", (3,)),
                ("delta_x0", (3,)), ("delta_R0", (3,)), ("delta_xi", (n, 3)),
                ("m0_hat", (3,)), ("J0_hat", (3,)), ("phi_x", (3,)), ("phi_R", (3,)),
                ("e_x", (3,)), ("e_v", (3,)), ("e_R", (3,)), ("e_W", (3,)),
                ("W_x", (3, l)), ("W_R", (3, l)), ("W_x_norm", (3,)), ("W_R_norm", (3,)),
                ("h_x", (3, l)), ("h_R", (3, l)), ("y_x", (3,)), ("s_R", (3,))]
        self._layout, self._size = _in.layout(spec)
        self._zeros_n3 = np.zeros((n, 3))
        self.reset()

    def packed_index(self, names) -> np.ndarray:
        """Flat indices into ``self.packed.ravel()`` (the last update's output buffer, of
        which the output dict's arrays are views) of the named outputs, concatenated in
        the C order of their documented shapes (``m_case``/``J_case`` are in ``self.cases``)."""
        return _in.packed_index(self._layout, names)

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to the initial estimates: m_bar = m0', J_bar = J0', W = W_init, Delta_bar = 0."""
        c, s = self.params.controller, self.params.sanm
        self._m_bar = np.full(3, c.m0_ref)
        self._J_bar = np.array(c.J0_ref, dtype=float)
        self._Wx = np.array(s.W_x_init, dtype=float)
        self._WR = np.array(s.W_R_init, dtype=float)
        self._dx0 = np.zeros(3)
        self._dR0 = np.zeros(3)
        self._dxi = np.zeros((self.n, 3))
        self.steps = 0

    def warm_up(self) -> None:
        """Compile / load the kernel (first call: ~10 s cold, ~0.2 s from the numba
        cache) with a dummy hover step, then :meth:`reset`. Call at node start-up,
        before the first real control step."""
        n = self.n
        hover = {"x0": np.zeros(3), "v0": np.zeros(3), "R0": np.eye(3), "W0": np.zeros(3),
                 "q": np.tile([0.0, 0.0, -1.0], (n, 1))}
        ref = {"x": np.zeros(3), "v": np.zeros(3), "a": np.zeros(3), "R": np.eye(3),
               "W": np.zeros(3), "W_dot": np.zeros(3)}
        self.update(0.0, 0.0025, hover, ref, (np.zeros((n, 3)), np.zeros((n, 3))))
        self.reset()

    @property
    def estimates(self) -> dict:
        """Copies of the internal states that the *next* update will use."""
        return {"m0_bar": self._m_bar.copy(), "J0_bar": self._J_bar.copy(),
                "W_x": self._Wx.copy(), "W_R": self._WR.copy(), "delta_x0": self._dx0.copy(),
                "delta_R0": self._dR0.copy(), "delta_xi": self._dxi.copy()}

    # ------------------------------------------------------------------ step
    def update(self, t: float, dt: float, state: Any, ref: Any,
               cable_errors: tuple | None = None) -> dict:
        """One control period (see the class docstring); returns the output dict."""
        self.step(t, dt, state, ref, cable_errors)
        out = _in.unpack(self.packed, self._layout)
        out["m_case"] = self.cases[:3]
        out["J_case"] = self.cases[3:]
        return out

    def step(self, t: float, dt: float, state: Any, ref: Any, cable_errors: tuple | None = None) -> None:
        """:meth:`update` without building the output dict: the outputs are in
        ``self.packed`` (:meth:`packed_index`) and ``self.cases`` (what a node reads)."""
        _in.scalar(t, "t")
        dt = _in.scalar(dt, "dt", positive=True)
        n = self.n
        A = _in.array
        fld = _in.field
        x0 = A(fld(state, "x0", "state"), (3,), "state.x0")
        v0 = A(fld(state, "v0", "state"), (3,), "state.v0")
        R0 = A(fld(state, "R0", "state"), (3, 3), "state.R0")
        W0 = A(fld(state, "W0", "state"), (3,), "state.W0")
        q = A(fld(state, "q", "state"), (n, 3), "state.q")
        xd = A(fld(ref, "x", "ref"), (3,), "ref.x")
        vd = A(fld(ref, "v", "ref"), (3,), "ref.v")
        ad = A(fld(ref, "a", "ref"), (3,), "ref.a")
        Rd = A(fld(ref, "R", "ref"), (3, 3), "ref.R")
        Wd = A(fld(ref, "W", "ref"), (3,), "ref.W")
        Wdd = A(fld(ref, "W_dot", "ref"), (3,), "ref.W_dot")
        if cable_errors is None:
            e_q = e_w = self._zeros_n3
            has_cable = False
        else:
            try:
                e_q_raw, e_w_raw = cable_errors
            except (TypeError, ValueError):
                raise InputRejected("cable_errors must be a pair (e_q, e_w) or None") from None
            e_q = A(e_q_raw, (n, 3), "cable_errors.e_q")
            e_w = A(e_w_raw, (n, 3), "cable_errors.e_w")
            has_cable = True
        buf = np.empty((self._size, 3))
        cases = np.zeros(6, dtype=np.int64)
        st = _payload_step(dt, x0, v0, R0, W0, q, xd, vd, ad, Rd, Wd, Wdd, e_q, e_w, has_cable,
                           *self._const, self._m_bar, self._J_bar, self._Wx, self._WR,
                           self._dx0, self._dR0, self._dxi, buf, cases)
        if st:
            raise _in.reject(st, self._STATE_NAMES)
        self.packed, self.cases = buf, cases      # the last valid outputs
        self.steps += 1
