"""Payload control {F_d, M_d} with the SANM compensator (paper Secs. 3.1-3.4).

Per step (explicit Euler, "output then update"): the wrench is computed
with the estimates of step k, then every adaptive / integral state moves
to k+1 with the drives of step k.

Equations (paper names; frames: inertial ENU ``I``, payload body ``B0``):

    e_x0 = x0 - x0d,  e_v0 = v0 - x0d'                          (Eqs. (16), (17) e_x0, e_v0)  [m], [m/s], I
    e_R0 = 1/2 (R0d^T R0 - R0^T R0d)^vee                       (Eq. (18) e_R0)    [-], B0
    e_Omega0 = Omega0 - R0^T R0d Omega0d                        (Eq. (19) e_Omega0) [rad/s], B0
    U_x^[j] = m_bar^[j] (-kp_j e_x^[j] - kd_j e_v^[j] + x0d''^[j] + g delta_j3 - phi_x_bar^[j])
                                                   (Eq. (22) Translational Adaptive-Neuro Control) [N], I
    U_R^[j] = J_bar^[j] {-kR0 e_R^[j] - kOmega0 e_Omega^[j] - ([Omega0]x R0^T R0d Omega0d)^[j]
                         + (R0^T R0d Omega0d')^[j] - phi_R_bar^[j]}
                                                   (Eq. (23) Rotational Adaptive-Neuro Control) [N m], B0
    F_d = U_x - Delta_bar_x0 - sum_i Delta_bar_xi^par           (Eq. (24) Payload Translational Control) [N], I
    M_d = U_R - Delta_bar_R0 - sum_i [rho_i]x R0^T Delta_bar_xi^par
                                                   (Eq. (25) Payload Rotational Control) [N m], B0

``controller.kind = baseline`` (SanmParams.enabled false; ``sanm.enabled = false`` is its
older spelling) is the paper's baseline: m_bar = m0', J_bar = J0', phi_bar = 0 (no weight
or estimate updates), the integral terms are kept.
Optional (``controller.gyro_feedforward``, default off = paper Remark 1):
U_R += Omega0 x (J_bar Omega0).
"""
from __future__ import annotations

from enum import IntEnum
from typing import Any, Mapping, NamedTuple

import numpy as np

from sanm_common.errors import InputRejected
from sanm_common.wire_kernels import Scatter, plan_fits, put_ints
from sanm_common.reference import reference_to
from sanm_common.so3 import rot_to_quat_of

from . import _inputs as _in
from sanm_common import records as _rec
from ._jit import njit
from ._kernel import KernelController
from ._wire_kernels import gather, rotation_at
from ._vec import attitude_error_to, check_finite, check_rotation, check_unit_rows, matTmat
from . import robust_adaptation as _rb
from .integral_compensation import delta_R0_rate_to, delta_x0_rate_to, delta_xi_rate_to
from .lyapunov import lyapunov_matrices, pb_coefficients
from .params import Params, as_params
from .rbf_slice import rbf_activation_to, rbf_output


# ============================================================================ equation kernels
@njit
def payload_errors_to(i, o, Wd_b, Wdd_b):
    """Eqs. (16)-(19) e_x0, e_v0, e_R0, e_Omega0 (all outputs written in place).

    ``i`` (a :class:`PayloadInputs`, or anything with these fields):
    x0, v0 : (3,) payload position [m] / velocity [m/s], inertial
    R0     : (3,3) payload attitude, body -> inertial;  W0 : (3,) Omega0 [rad/s, body]
    xd, vd : (3,) x0d [m], x0d' [m/s] inertial;  Rd : (3,3) R0d
    Wd, Wd_dot : (3,) Omega0d [rad/s], Omega0d' [rad/s^2] in the R0d body frame
    ``o`` (the outputs record): e_x [m], e_v [m/s] (inertial); e_R [-], e_W [rad/s] (payload body)
    Wd_b  : R0^T R0d Omega0d  [rad/s, body]  (reused by U_R)
    Wdd_b : R0^T R0d Omega0d' [rad/s^2, body]"""
    x0, v0, R0, W0, xd, vd, Rd, Wd, Wd_dot = i.x0, i.v0, i.R0, i.W0, i.xd, i.vd, i.Rd, i.Wd, i.Wd_dot
    e_x, e_v, e_R, e_W = o.e_x, o.e_v, o.e_R, o.e_W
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
    """Eq. (22) Translational Adaptive-Neuro Control: U_x (3,) [N, inertial].

    m_bar : (3,) m0_bar^[j] [kg];  kp [1/s^2], kd [1/s] : (3,)
    e_x [m], e_v [m/s], ad = x0d'' [m/s^2] : (3,) inertial;  g [m/s^2]
    phi_x : (3,) phi_x_bar^[j] [m/s^2]"""
    for j in range(3):
        gj = g if j == 2 else 0.0
        out[j] = m_bar[j] * (-kp[j] * e_x[j] - kd[j] * e_v[j] + ad[j] + gj - phi_x[j])


@njit
def rotational_control_to(J_bar, kR0, kW0, e_R, e_W, W0, Wd_b, Wdd_b, phi_R, gyro, out):
    """Eq. (23) Rotational Adaptive-Neuro Control: U_R (3,) [N m, payload body].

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
    """Eqs. (24), (25) Payload Translational / Rotational Control: F_d [N, inertial], M_d [N m, body].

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


# ============================================================================ kernel contract
class PayloadInputs(NamedTuple):
    """One period's inputs of :func:`_payload_step` (frames and units as in
    :class:`PayloadController`); the order names the inputs in reject messages."""
    x0: np.ndarray         # (3,) [m, I]
    v0: np.ndarray         # (3,) [m/s, I]
    R0: np.ndarray         # (3,3) payload attitude
    W0: np.ndarray         # (3,) Omega0 [rad/s, body]
    q: np.ndarray          # (n,3) cable directions, unit [I]
    xd: np.ndarray         # (3,) x0d [m, I]
    vd: np.ndarray         # (3,) [m/s, I]
    ad: np.ndarray         # (3,) [m/s^2, I]
    Rd: np.ndarray         # (3,3) R0d
    Wd: np.ndarray         # (3,) Omega0d [rad/s, R0d body]
    Wd_dot: np.ndarray     # (3,) [rad/s^2, R0d body]
    e_q_prev: np.ndarray   # (n,3) the cable controller's e_qi of the last period [-]
    e_w_prev: np.ndarray   # (n,3) e_omegai [rad/s]
    has_cable: bool        # e_q_prev / e_w_prev given (False on the first step)


#: input numbers of the kernel's status codes (1 + the field's position)
PayloadArg = IntEnum("PayloadArg", PayloadInputs._fields)
INPUT_NAMES = ("state.x0", "state.v0", "state.R0", "state.W0", "state.q", "ref.x", "ref.v", "ref.a",
               "ref.R", "ref.W", "ref.W_dot", "cable_errors.e_q", "cable_errors.e_w")


def constants_record(p: Params, p12, p22) -> np.ndarray:
    """What stays fixed over a run, generated from the parameters (sanm_common.records
    .record_of): every numeric field of ``controller``, ``sanm`` (but its ``l``, the
    neurons per slice, which the arrays' shapes carry; ``controller.l`` is the cable
    lengths) and ``sanm.robust``, under the params' own names (units as in params.py),
    then what is derived from them: E_xj^T P_j B = p12 e_x + p22 e_v, the remedy's kind
    code and the leak gains it uses (robust_adaptation.py)."""
    c, s = p.controller, p.sanm
    r = s.robust
    return _rec.record_of(
        _rec.params_fields(c) + _rec.params_fields(s, skip=("l",)) + _rec.params_fields(r)
        + [("p12", p12), ("p22", p22), ("rb_kind", r.code),
           ("lk_m", r.leak("m")), ("lk_J", r.leak("J")), ("lk_Wx", r.leak("W_x")),
           ("lk_WR", r.leak("W_R")), ("lk_d", float(r.leak("delta")))])


def memory_dtype(n: int, l: int) -> np.dtype:
    """The estimates one period leaves for the next (PayloadController.state())."""
    return np.dtype([("m_bar", "f8", (3,)), ("J_bar", "f8", (3,)),      # adaptive-law slices
                     ("W_x", "f8", (3, l)), ("W_R", "f8", (3, l)),      # RBF weights
                     ("delta_x0", "f8", (3,)), ("delta_R0", "f8", (3,)),
                     ("delta_xi", "f8", (n, 3))])                       # integral estimates


def outputs_dtype(n: int, l: int) -> np.dtype:
    """The outputs of a period, float64 only (see PayloadController for units)."""
    v3 = ("f8", (3,))
    return np.dtype([("F_d", *v3), ("M_d", *v3), ("U_x", *v3), ("U_R", *v3),
                     ("delta_x0", *v3), ("delta_R0", *v3), ("delta_xi", "f8", (n, 3)),
                     ("m0_hat", *v3), ("J0_hat", *v3), ("phi_x", *v3), ("phi_R", *v3),
                     ("e_x", *v3), ("e_v", *v3), ("e_R", *v3), ("e_W", *v3),
                     ("W_x", "f8", (3, l)), ("W_R", "f8", (3, l)), ("W_x_norm", *v3), ("W_R_norm", *v3),
                     ("h_x", "f8", (3, l)), ("h_R", "f8", (3, l)), ("y_x", *v3), ("s_R", *v3),
                     ("m_case", *v3), ("J_case", *v3)])   # switching case 1/2/3 (0: SANM off)


# ============================================================================ fused step
@njit
def _check_inputs(i):
    A = PayloadArg
    st = check_finite(i.x0, A.x0) or check_finite(i.v0, A.v0) or check_rotation(i.R0, A.R0) \
        or check_finite(i.W0, A.W0) or check_unit_rows(i.q, A.q) or check_finite(i.xd, A.xd) \
        or check_finite(i.vd, A.vd) or check_finite(i.ad, A.ad) or check_rotation(i.Rd, A.Rd) \
        or check_finite(i.Wd, A.Wd) or check_finite(i.Wd_dot, A.Wd_dot)
    if st == 0 and i.has_cable:
        st = check_finite(i.e_q_prev, A.e_q_prev) or check_finite(i.e_w_prev, A.e_w_prev)
    return st


@njit
def _norm(v):
    return np.sqrt(np.sum(v * v))


@njit
def _payload_step(dt, i, constants, memory, outputs):
    """One payload-controller period [dt s]: ``i`` a PayloadInputs, the rest records of
    constants_record / memory_dtype / outputs_dtype. Returns 0, or a status code
    (_inputs.reject) with nothing written."""
    st = _check_inputs(i)
    if st != 0:
        return st
    c, m, o = constants[0], memory[0], outputs[0]
    n = i.q.shape[0]
    e_x, e_v, e_R, e_W = o.e_x, o.e_v, o.e_R, o.e_W
    # ---- errors (Eqs. (16)-(19) e_x0 .. e_Omega0) and the slice drives
    Wd_b = np.empty(3)
    Wdd_b = np.empty(3)
    payload_errors_to(i, o, Wd_b, Wdd_b)
    y_x, s_R = o.y_x, o.s_R      # E_xj^T P_j B [m/s];  e_Omega0 + c_R e_R0 [rad/s]
    for j in range(3):
        y_x[j] = c.p12[j] * e_x[j] + c.p22[j] * e_v[j]
        s_R[j] = e_W[j] + c.c_R * e_R[j]
    # ---- SANM outputs with the estimates of this step (the outputs record what was used)
    hx, hR, phi_x, phi_R, m_hat, J_hat = o.h_x, o.h_R, o.phi_x, o.phi_R, o.m0_hat, o.J0_hat
    for j in range(3):
        rbf_activation_to(e_x[j], e_v[j], c.x_centres[j], c.x_widths[j], hx[j])
        rbf_activation_to(e_R[j], e_W[j], c.R_centres[j], c.R_widths[j], hR[j])
        if c.enabled:
            phi_x[j] = rbf_output(m.W_x[j], hx[j])
            phi_R[j] = rbf_output(m.W_R[j], hR[j])
            m_hat[j] = m.m_bar[j]
            J_hat[j] = m.J_bar[j]
        else:
            phi_x[j] = 0.0
            phi_R[j] = 0.0
            m_hat[j] = c.m0_ref
            J_hat[j] = c.J0_ref[j]
    # ---- control laws
    translational_control_to(m_hat, c.kp, c.kd, e_x, e_v, i.ad, c.g, phi_x, o.U_x)
    rotational_control_to(J_hat, c.kR0, c.kOmega0, e_R, e_W, i.W0, Wd_b, Wdd_b, phi_R, c.gyro_feedforward,
                          o.U_R)
    payload_wrench_to(o.U_x, o.U_R, m.delta_x0, m.delta_R0, m.delta_xi, i.q, c.rho, i.R0, o.F_d, o.M_d)
    # ---- the estimates used at this step
    for j in range(3):
        o.delta_x0[j] = m.delta_x0[j]
        o.delta_R0[j] = m.delta_R0[j]
        o.W_x_norm[j] = np.sqrt(np.sum(m.W_x[j] * m.W_x[j]))
        o.W_R_norm[j] = np.sqrt(np.sum(m.W_R[j] * m.W_R[j]))
        o.m_case[j] = 0.0
        o.J_case[j] = 0.0
    o.delta_xi[:, :] = m.delta_xi
    o.W_x[:, :] = m.W_x
    o.W_R[:, :] = m.W_R
    # ---- explicit-Euler updates to step k+1 (the remedy of sanm.robust where chosen)
    kind = c.rb_kind if c.enabled else _rb.NONE
    ikind = kind if c.integral else _rb.NONE       # the integral terms: only if asked
    r3 = np.empty(3)
    delta_x0_rate_to(y_x, c.h_x0, c.m0_ref, r3)
    _rb.robust_vector_step(m.delta_x0, r3, dt, ikind, _rb.leak_rate(ikind, c.lk_d, _norm(y_x)),
                           c.delta_x0_max, c.epsilon)
    delta_R0_rate_to(s_R, c.h_R0, c.J0_ref, r3)
    _rb.robust_vector_step(m.delta_R0, r3, dt, ikind, _rb.leak_rate(ikind, c.lk_d, _norm(s_R)),
                           c.delta_R0_max, c.epsilon)
    rxi = np.empty((n, 3))
    delta_xi_rate_to(i.q, y_x, s_R, i.R0, c, i.e_q_prev, i.e_w_prev, i.has_cable, rxi)
    for k in range(n):           # each cable's learning signal: its rate without h_xi
        _rb.robust_vector_step(m.delta_xi[k], rxi[k], dt, ikind,
                               _rb.leak_rate(ikind, c.lk_d, _norm(rxi[k]) / c.h_xi), c.delta_xi_max, c.epsilon)
    if c.enabled:
        for j in range(3):
            m.m_bar[j], case_m = _rb.robust_law_step(
                m.m_bar[j], y_x[j] * o.U_x[j], c.eta_m[j], c.s_m[j], c.m0_max, c.m0_min, dt, kind,
                _rb.leak_rate(kind, c.lk_m[j], y_x[j]), c.m0_ref, c.epsilon)
            m.J_bar[j], case_J = _rb.robust_law_step(
                m.J_bar[j], s_R[j] * o.U_R[j], c.eta_J[j], c.s_J[j], c.J0_max[j], c.J0_min[j], dt, kind,
                _rb.leak_rate(kind, c.lk_J[j], s_R[j]), c.J0_ref[j], c.epsilon)
            o.m_case[j] = case_m
            o.J_case[j] = case_J
            _rb.robust_weight_step(m.W_x[j], y_x[j], hx[j], c.gamma_x[j], c.r_x[j], dt, kind,
                                   _rb.leak_rate(kind, c.lk_Wx[j], y_x[j]), c.epsilon)
            _rb.robust_weight_step(m.W_R[j], s_R[j], hR[j], c.gamma_R[j], c.r_R[j], dt, kind,
                                   _rb.leak_rate(kind, c.lk_WR[j], s_R[j]), c.epsilon)
    return 0


def payload_inputs(n: int, t, dt, state: Any, ref: Any, cable_errors, zeros_n3: np.ndarray
                   ) -> tuple[float, PayloadInputs]:
    """(dt [s], :class:`PayloadInputs`) of one period's arguments of
    :meth:`PayloadController.update` (``zeros_n3``: (n,3) zeros, the cable errors of the
    first step); InputRejected naming the input for a missing key or a wrong shape (the
    values are checked by the kernel: :func:`_check_inputs`)."""
    _in.scalar(t, "t")
    dt = _in.scalar(dt, "dt", positive=True)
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
        e_q = e_w = zeros_n3
        has_cable = False
    else:
        try:
            e_q_raw, e_w_raw = cable_errors
        except (TypeError, ValueError):
            raise InputRejected("cable_errors must be a pair (e_q, e_w) or None") from None
        e_q = A(e_q_raw, (n, 3), "cable_errors.e_q")
        e_w = A(e_w_raw, (n, 3), "cable_errors.e_w")
        has_cable = True
    return dt, PayloadInputs(x0, v0, R0, W0, q, xd, vd, ad, Rd, Wd, Wdd, e_q, e_w, has_cable)


@njit
def plugin_prelude(i, m0_ref, J0_ref, outputs):
    """What a plug-in of the payload wrench stage does not compute (sanm_payload_controller
    .plugins): checks the inputs as :func:`_payload_step` does (returns its status code,
    nothing written, or 0), writes e_x, e_v, e_R, e_W (Eqs. (16)-(19), the existing error
    code), m0_hat = m0' [kg], J0_hat = J0_ref (3,) [kg m^2], and zeros every SANM output
    (U_x, U_R, F_d, M_d too: the adapter writes the plug-in's)."""
    st = _check_inputs(i)
    if st != 0:
        return st
    o = outputs[0]
    Wd_b = np.empty(3)
    Wdd_b = np.empty(3)
    payload_errors_to(i, o, Wd_b, Wdd_b)
    for j in range(3):
        o.F_d[j] = o.M_d[j] = o.U_x[j] = o.U_R[j] = 0.0
        o.delta_x0[j] = o.delta_R0[j] = o.phi_x[j] = o.phi_R[j] = 0.0
        o.W_x_norm[j] = o.W_R_norm[j] = o.y_x[j] = o.s_R[j] = o.m_case[j] = o.J_case[j] = 0.0
        o.m0_hat[j] = m0_ref
        o.J0_hat[j] = J0_ref[j]
    o.delta_xi[:, :] = 0.0
    o.W_x[:, :] = 0.0
    o.W_R[:, :] = 0.0
    o.h_x[:, :] = 0.0
    o.h_R[:, :] = 0.0
    return 0


# ============================================================================ the node's step
#: status codes of the payload node's step, checked before anything else (negative: they
#: are not an input's ``10 * (index + 1) + reason``): the payload quaternion is not unit;
#: the reference is undefined at t (Reference.evaluate raises ValueError); a stamp plan
#: does not fit its message's bytes (the caller's error: ValueError)
Q0_NOT_UNIT, REF_UNDEFINED, PLAN_MISFIT = -1, -2, -3
#: what ``state_at`` of :func:`_payload_wire` holds, in this order: q0 (4) R0 as a
#: quaternion [x, y, z, w], x0 (3) [m, I], v0 (3) [m/s, I], Omega0 (3) [rad/s, body],
#: q (n,3) [-, I]; and ``cables_at``: e_q (n,3) [-], e_omega (n,3) [rad/s] of step k-1
STATE_WIRE = (("quat0", "payload_pose.orientation"), ("x0", "payload_pose.position"),
              ("v0", "payload_twist.linear"), ("W0", "payload_twist.angular"), ("q", "cables[*].q"))
CABLES_WIRE = (("e_q", "cables[*].e_q"), ("e_w", "cables[*].e_omega"))


@njit
def _payload_wire(dt, t, ref_c, inputs, stamp, R0, cmd_msg, diag_msg, constants, memory, outputs, packed):
    """The payload node's step from its inputs' bytes to its messages' floats in one call
    (:meth:`PayloadController.step_wire`; the readable twin is the node's gather ->
    quat_to_rot -> Reference.evaluate -> :meth:`PayloadController.step` -> scatter, tests
    hold them equal).

    ``inputs`` (state, state_at, cables, cables_at, has_cable, quat_tol): the float64 views
    of /system_state's and (step k-1's) /cable_setpoints' CDR bytes (element m at byte
    4 + 8m, sanm_common.wire.Incoming.view), state_at (13 + 3n,) and cables_at (6n,) the
    elements of STATE_WIRE's and CABLES_WIRE's fields in them (``has_cable`` False: none
    yet, the cable part of Delta_bar_xi skipped); the payload quaternion must be unit to
    quat_tol. ref_c the reference's record (Reference.kernel_constants), evaluated at t [s];
    R0 (3,3) receives the payload's rotation. Then :func:`_payload_step` into ``outputs``
    (``packed``: its flat float64 view) and the scatter (sanm_common.wire_kernels.Scatter
    tuples): /payload/wrench_command's floats ``cmd_msg`` (out[at[k]] = packed[src[k]],
    then the reference x0d (3) and R0d as a quaternion (4) in the last 7 elements of at),
    /sanm/diagnostics' ``diag_msg``. ``stamp`` (4,) int64 (sec, nanosec, step, status) goes
    into cmd_msg's plan (header, step, status) and (sec, nanosec, step, m_case (3),
    j_case (3)) into diag_msg's. Returns 0, Q0_NOT_UNIT, REF_UNDEFINED, PLAN_MISFIT or
    _payload_step's status; nothing is written unless 0 but R0 (once the quaternion
    passed)."""
    state, state_at, cables, cables_at, has_cable, quat_tol = inputs
    cmd_out, cmd_src, cmd_at, cmd_u8, cmd_plan = cmd_msg
    diag_out, diag_src, diag_at, diag_u8, diag_plan = diag_msg
    n = (state_at.shape[0] - 13) // 3
    if not (plan_fits(cmd_u8, cmd_plan) and plan_fits(diag_u8, diag_plan)):
        return PLAN_MISFIT
    if not rotation_at(state, state_at, quat_tol, R0):
        return Q0_NOT_UNIT
    P, Rd, Wd, Wdd = np.empty((5, 3)), np.empty((3, 3)), np.empty(3), np.empty(3)
    if reference_to(t, ref_c, P, Rd, Wd, Wdd) != 0:
        return REF_UNDEFINED
    x0, v0 = gather(state, state_at, 4, np.empty(3)), gather(state, state_at, 7, np.empty(3))
    W0, q = gather(state, state_at, 10, np.empty(3)), gather(state, state_at, 13, np.empty((n, 3)))
    e_q, e_w = np.zeros((n, 3)), np.zeros((n, 3))
    if has_cable:
        gather(cables, cables_at, 0, e_q)
        gather(cables, cables_at, 3 * n, e_w)
    st = _payload_step(dt, PayloadInputs(x0, v0, R0, W0, q, P[0].copy(), P[1].copy(), P[2].copy(), Rd, Wd, Wdd,
                                         e_q, e_w, has_cable), constants, memory, outputs)
    if st != 0:
        return st
    m = cmd_src.shape[0]
    for k in range(m):
        cmd_out[cmd_at[k]] = packed[cmd_src[k]]
    for k in range(3):
        cmd_out[cmd_at[m + k]] = P[0, k]
    qx, qy, qz, qw = rot_to_quat_of(Rd)
    cmd_out[cmd_at[m + 3]], cmd_out[cmd_at[m + 4]], cmd_out[cmd_at[m + 5]], cmd_out[cmd_at[m + 6]] = qx, qy, qz, qw
    for k in range(diag_src.shape[0]):
        diag_out[diag_at[k]] = packed[diag_src[k]]
    put_ints(cmd_u8, cmd_plan, stamp)
    o = outputs[0]
    d = np.empty(9, np.int64)
    d[:3] = stamp[:3]
    for j in range(3):
        d[3 + j] = np.int64(o.m_case[j])
        d[6 + j] = np.int64(o.J_case[j])
    put_ints(diag_u8, diag_plan, d)
    return 0


#: who a reject of the node's policy names: the payload quaternion
WIRE_LABELS = ("state payload_pose.orientation",)


def _wire_reject(st: int, names: tuple, q0, quat_tol: float, t: float, labels: tuple) -> InputRejected:
    if st == Q0_NOT_UNIT:
        return _in.not_unit_quaternion(q0, labels[0], quat_tol)
    if st == REF_UNDEFINED:
        raise ValueError(f"the reference is undefined at t = {t} (zero velocity)")
    if st == PLAN_MISFIT:
        raise ValueError("step_wire: a stamp plan reaches beyond its message's bytes")
    return _in.reject(st, names)


# ============================================================================ controller class
class PayloadController(KernelController):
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

    def __init__(self, params: Params | Mapping) -> None:
        p = as_params(params)
        self.params = p
        c, s = p.controller, p.sanm
        self.n, self.l = c.n, s.l
        #: (3,2,2) Lyapunov matrices P_j (Eq. (72) Lyapunov equations)
        self.P = lyapunov_matrices(c.kp, c.kd, s.Q)
        p12, p22 = pb_coefficients(self.P)
        n, l = self.n, self.l
        self.constants = constants_record(p, p12, p22)
        self._out_dtype = outputs_dtype(n, l)
        self._zeros_n3 = np.zeros((n, 3))
        self.reset()


    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to the initial estimates: m_bar = m0', J_bar = J0', W = W_init, Delta_bar = 0."""
        c, s = self.params.controller, self.params.sanm
        m = self.memory = _rec.record(memory_dtype(self.n, self.l))
        m["m_bar"], m["J_bar"], m["W_x"], m["W_R"] = c.m0_ref, c.J0_ref, s.W_x_init, s.W_R_init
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
        s = self.state()
        return {"m0_bar": s["m_bar"], "J0_bar": s["J_bar"], "W_x": s["W_x"], "W_R": s["W_R"],
                "delta_x0": s["delta_x0"], "delta_R0": s["delta_R0"], "delta_xi": s["delta_xi"]}

    # ------------------------------------------------------------------ step
    def update(self, t: float, dt: float, state: Any, ref: Any,
               cable_errors: tuple | None = None) -> dict:
        """One control period (see the class docstring); returns the output dict."""
        self.step(t, dt, state, ref, cable_errors)
        out = self.output_views()
        out["m_case"] = out["m_case"].astype(np.int64)
        out["J_case"] = out["J_case"].astype(np.int64)
        return out

    def step(self, t: float, dt: float, state: Any, ref: Any, cable_errors: tuple | None = None) -> None:
        """:meth:`update` without building the output dict: the outputs are in
        ``self.outputs`` (a record of outputs_dtype), flat in ``self.packed``
        (:meth:`packed_index`), the switching cases in ``self.cases``."""
        dt, i = payload_inputs(self.n, t, dt, state, ref, cable_errors, self._zeros_n3)
        self._run(_payload_step, (dt, i), INPUT_NAMES)

    def step_wire(self, t: float, dt: float, ref_c, inputs: tuple, stamp, R0, cmd_msg: tuple, diag_msg: tuple,
                  labels: tuple = WIRE_LABELS) -> None:
        """The payload node's step on the messages' bytes, one compiled call
        (:func:`_payload_wire`, which documents the arguments; ``ref_c``: the reference's
        Reference.kernel_constants; ``cmd_msg``, ``diag_msg``: sanm_common.wire_kernels.Scatter
        tuples, their ``src`` :meth:`packed_index` of the fields the messages carry). The
        checks of :meth:`step` after the node's unit quaternion (``labels``: who it names);
        InputRejected with nothing written or changed."""
        _in.scalar(t, "t")
        dt = _in.scalar(dt, "dt", positive=True)
        n = self.n
        state, state_at, _cables, cables_at, has_cable, quat_tol = inputs
        _cmd_out, cmd_src, cmd_at, _cmd_u8, cmd_plan = cmd_msg
        _diag_out, diag_src, diag_at, _diag_u8, diag_plan = diag_msg
        if has_cable and cables_at.shape != (6 * n,):
            raise InputRejected(f"cable_errors.e_q must have shape {(n, 3)}, got {(cables_at.shape[0] // 6, 3)}")
        if state_at.shape != (13 + 3 * n,) or cmd_at.shape != (cmd_src.shape[0] + 7,) \
                or diag_at.shape != diag_src.shape or cmd_plan.shape != (4, 2) or diag_plan.shape != (9, 2):
            raise ValueError(f"step_wire: index shapes {state_at.shape}, {cmd_src.shape} / {cmd_at.shape}, "
                             f"{diag_src.shape} / {diag_at.shape}, plans {cmd_plan.shape}, {diag_plan.shape} "
                             f"do not fit n = {n}")
        self._run(_payload_wire, (dt, t, ref_c, inputs, stamp, R0, cmd_msg, diag_msg), INPUT_NAMES,
                  lambda st, names: _wire_reject(st, names, state[state_at[:4]], quat_tol, t, labels),
                  packed_too=True)

    def warm_up_wire(self, ref_c) -> None:
        """Compile / load :meth:`step_wire`'s kernel for the reference record ``ref_c``, typed
        as the node calls it (inputs and their indices read-only: views of received bytes),
        with two dummy hover steps, then :meth:`reset`."""
        n, ro = self.n, _in.readonly
        state = np.concatenate(([0.0, 0.0, 0.0, 1.0], np.zeros(9), np.tile([0.0, 0.0, -1.0], n)))
        st_at, cab, cab_at = ro(np.arange(state.size)), ro(np.zeros(6 * n)), ro(np.arange(6 * n))
        k_cmd, k_diag = 8, 8
        plans = [ro(np.column_stack((8 * np.arange(m), np.full(m, 8)))) for m in (4, 9)]
        cmd = tuple(Scatter(np.zeros(k_cmd + 7), np.arange(k_cmd), ro(np.arange(k_cmd + 7)), np.zeros(72, np.uint8),
                            plans[0]))
        diag = tuple(Scatter(np.zeros(k_diag), np.arange(k_diag), ro(np.arange(k_diag)), np.zeros(72, np.uint8),
                             plans[1]))
        for k in range(2):
            self.step_wire(k * 0.0025, 0.0025, ref_c, (ro(state), st_at, cab, cab_at, k > 0, 1e-6),
                           np.zeros(4, np.int64), np.empty((3, 3)), cmd, diag)
        self.reset()

    @property
    def cases(self) -> np.ndarray:
        """(6,) int64: m_case then J_case of the last update (0 when SANM is off)."""
        o = self.outputs[0]
        return np.concatenate([o["m_case"], o["J_case"]]).astype(np.int64)
