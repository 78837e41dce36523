"""Cable control {u_i^par, u_i^perp} (paper Sec. 2.1 Eq. (14), Sec. 3.6).

Per cable i (all vectors inertial ENU unless noted):

    mu_i  = (q_i q_i^T) mu_id                                  (Sec. 2.1)         [N]
    q_id  = -mu_id / ||mu_id||                                 (Sec. 3.6)         [-]
    e_qi  = q_id x q_i,   e_wi = w_i + [q_i]x^2 w_id           (Eq. (49) e_qi and e_omegai)
    a_i   = x0'' + g e3 + R0 [Omega0]x^2 rho_i - R0 [rho_i]x Omega0'   (Eq. (15) a_i) [m/s^2]
    u_i^par  = mu_i + m_i l_i ||w_i||^2 q_i + m_i (q_i q_i^T) a_i      (Eq. (14), CORRECTED sign)
    u_i^perp = m_i l_i [q_i]x {-kq e_qi - kw e_wi - (q_i . w_id) q_i' - [q_i]x^2 w_id'}
               - m_i [q_i]x^2 a_i - Delta_bar_xi^perp                  (Eq. (46) ui_normal)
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
from enum import IntEnum
from typing import Any, Mapping, NamedTuple

import numpy as np

from sanm_common.errors import InputRejected
from sanm_common.wire_kernels import Scatter, plan_fits, put_ints

from . import _inputs as _in
from sanm_common import records as _rec
from ._jit import njit
from ._kernel import KernelController
from ._wire_kernels import gather, rotation_at
from ._vec import OUT_OF_RANGE, check_finite, check_rotation, check_unit_rows
from .filters import LowPassCoefficients, lowpass_step, s2_rate
from .params import ControllerParams, as_controller_params
from .tension_planner import plan_tensions_to, tension_pinv


# ============================================================================ equation kernels
@njit
def cable_errors_to(q, q_d, w_perp, w_d, e_q, e_w):
    """Eq. (49) e_qi and e_omegai for all cables (n,3), inertial.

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
    """Eq. (15) a_i: a_i = x0'' + g e3 + R0 [Omega0]x^2 rho_i - R0 [rho_i]x Omega0'  (n,3) [m/s^2, I].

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
def normal_component_to(q, w_perp, e_q, e_w, w_d, w_d_dot, a, d_xi, c, u_perp):
    """Eq. (46) ui_normal, all cables (n,3) [N, inertial].

    u_perp = m l [q]x {-kq e_q - kw e_w - (q . w_d) q' - [q]x^2 w_d'} - m [q]x^2 a - Delta^perp
    with q' = w x q, [q]x^2 v = (q . v) q - v, Delta^perp = d_xi - (q . d_xi) q.
    q, w_perp [rad/s], e_q [-], e_w [rad/s], w_d [rad/s], w_d_dot [rad/s^2], a [m/s^2],
    d_xi = Delta_bar_xi [N] : (n,3);  ``c`` the constants (a record, or anything with
    these fields): m_ref (n,) m_i [kg], l (n,) l_i [m], kq [1/s^2], kw [1/s]"""
    m, l, kq, kw = c.m_ref, c.l, c.kq, c.kw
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


@njit
def floor_tensions_to(q, R0, rho, t_min, t_max, mu_d, floored, dF, dM):
    """Tension floor (docs/equations.md §5.1, not in the paper), in place on mu_d (n,3) [N, I].

    T_i = -q_i . mu_id is the planned tension along the measured cable (q_i from the
    vehicle to C_i). Where T_i < t_min: mu_id += (t_min - T_i)(-q_i), so that
    -q_i . mu_id = t_min exactly, floored[i] = 1 (else 0). The per-cable change is the
    Euclidean (least-squares) projection of the stacked mu_d onto {T_i >= t_min for all i}
    (a product of half-spaces). Returns in dF (3,) [N, I] and dM (3,) [N m, payload body]
    the wrench the projection added: sum dmu_i and sum rho_i x R0^T dmu_i; and T_i > t_max
    is lowered to t_max the same way (not flagged: the direction stays well defined).
    Returns the number of cables changed (0: mu_d, dF, dM untouched)."""
    changed = 0
    for k in range(q.shape[0]):
        T = -(q[k, 0] * mu_d[k, 0] + q[k, 1] * mu_d[k, 1] + q[k, 2] * mu_d[k, 2])
        if T < t_min or T > t_max:
            floored[k] = 1.0 if T < t_min else 0.0
            changed += 1
            s = (t_min if T < t_min else t_max) - T
            d0, d1, d2 = -s * q[k, 0], -s * q[k, 1], -s * q[k, 2]
            mu_d[k, 0] += d0
            mu_d[k, 1] += d1
            mu_d[k, 2] += d2
            dF[0] += d0
            dF[1] += d1
            dF[2] += d2
            b0 = R0[0, 0] * d0 + R0[1, 0] * d1 + R0[2, 0] * d2          # R0^T dmu
            b1 = R0[0, 1] * d0 + R0[1, 1] * d1 + R0[2, 1] * d2
            b2 = R0[0, 2] * d0 + R0[1, 2] * d1 + R0[2, 2] * d2
            dM[0] += rho[k, 1] * b2 - rho[k, 2] * b1
            dM[1] += rho[k, 2] * b0 - rho[k, 0] * b2
            dM[2] += rho[k, 0] * b1 - rho[k, 1] * b0
        else:
            floored[k] = 0.0
    return changed


# ============================================================================ kernel contract
ACC_COMMAND, ACC_MODEL, ACC_FILTERED = 0, 1, 2
#: controller.tension_floor -> constants floor_on
FLOOR_MODES = {"off": 0, "project": 1}


class CableInputs(NamedTuple):
    """One period's inputs of :func:`_cable_step` (frames and units as in
    :class:`CableController`); the order names the inputs in reject messages."""
    v0: np.ndarray        # (3,) [m/s, I]
    R0: np.ndarray        # (3,3) payload attitude
    W0: np.ndarray        # (3,) Omega0 [rad/s, body]
    q: np.ndarray         # (n,3) cable directions, unit [I]
    w: np.ndarray         # (n,3) cable rates [rad/s, I]
    F_d: np.ndarray       # (3,) [N, I]
    M_d: np.ndarray       # (3,) [N m, body]
    d_xi: np.ndarray      # (n,3) Delta_bar_xi [N, I]
    U_x: np.ndarray       # (3,) [N]     (accel_estimate 'command')
    U_R: np.ndarray       # (3,) [N m]   (accel_estimate 'command')
    m_hat: np.ndarray     # (3,) m0_bar [kg]
    J_hat: np.ndarray     # (3,) J0_bar [kg m^2]


INPUT_NAMES = ("state.v0", "state.R0", "state.W0", "state.q", "state.w", "F_d", "M_d", "delta_xi",
               "payload.U_x", "payload.U_R", "payload.m0_hat", "payload.J0_hat")


#: input numbers of the kernel's status codes (1 + the field's position)
CableArg = IntEnum("CableArg", CableInputs._fields)


def constants_record(c: ControllerParams, pinv: np.ndarray) -> np.ndarray:
    """What stays fixed over a run, generated from the parameters (sanm_common.records
    .record_of): every numeric field of ``controller`` under its own name (units as in
    params.py), then the derived ones: ``pinv`` A^+ of the tension planner, ``ff_on``
    (cable_feedforward == 'filtered'), ``acc_mode`` (ACC_COMMAND | ACC_MODEL |
    ACC_FILTERED), and the low-passes at the current dt (filters.lowpass_matrices; set by
    step()): Ad_ff, Bd_ff the cable feedforward's, Ad_acc, Bd_acc the acceleration estimate's."""
    acc = {"command": ACC_COMMAND, "model": ACC_MODEL, "filtered": ACC_FILTERED}[c.accel_estimate]
    return _rec.record_of(_rec.params_fields(c) + [
        ("pinv", pinv), ("ff_on", c.cable_feedforward == "filtered"), ("acc_mode", acc),
        ("floor_on", FLOOR_MODES[c.tension_floor]),
        ("Ad_ff", np.zeros((2, 2))), ("Bd_ff", np.zeros(2)), ("Ad_acc", np.zeros((2, 2))), ("Bd_acc", np.zeros(2))])


def memory_dtype(n: int) -> np.dtype:
    """What one period leaves for the next (CableController.state())."""
    return np.dtype([("has_prev", "i8"),
                     ("qd_prev", "f8", (n, 3)),      # q_id of the last period
                     ("wf", "f8", (n, 3)), ("wfd", "f8", (n, 3)),   # cable ff filter (y, y')
                     ("v0_prev", "f8", (3,)), ("W0_prev", "f8", (3,)),
                     ("af", "f8", (3,)), ("afd", "f8", (3,)),        # accel filter of v0
                     ("Wdf", "f8", (3,)), ("Wdfd", "f8", (3,))])     # accel filter of Omega0


#: the (n, 3) outputs, in this order first (nodes gather rows of them)
PACKED = ("mu_d", "mu", "q_d", "w_d", "w_d_dot", "u_par", "u_perp", "u", "e_q", "e_w", "a")


def outputs_dtype(n: int) -> np.dtype:
    """The outputs of a period, float64 only (see CableController for units)."""
    return np.dtype([(k, "f8", (n, 3)) for k in PACKED]
                    + [("x0_ddot_hat", "f8", (3,)), ("W0_dot_hat", "f8", (3,)),
                       ("mu_d_norm", "f8", (n,)), ("q_d_hold", "f8", (n,)), ("floored", "f8", (n,))])


# ============================================================================ fused step
@njit
def _check_inputs(i, acc_mode):
    A = CableArg
    st = check_finite(i.v0, A.v0) or check_rotation(i.R0, A.R0) or check_finite(i.W0, A.W0) \
        or check_unit_rows(i.q, A.q) or check_finite(i.w, A.w) or check_finite(i.F_d, A.F_d) \
        or check_finite(i.M_d, A.M_d) or check_finite(i.d_xi, A.d_xi)
    if st == 0 and acc_mode == ACC_COMMAND:
        st = check_finite(i.U_x, A.U_x) or check_finite(i.U_R, A.U_R)
        if st == 0:
            for r in range(3):
                if not i.m_hat[r] > 0.0:
                    return 10 * A.m_hat + OUT_OF_RANGE
                if not i.J_hat[r] > 0.0:
                    return 10 * A.J_hat + OUT_OF_RANGE
    return st


@njit
def _cable_step(dt, i, constants, memory, outputs):
    """Tension planner + all cables, one period [dt s]: ``i`` a CableInputs, the rest
    records of constants_record / memory_dtype / outputs_dtype. Returns 0, or a status
    code (_inputs.reject) with nothing written."""
    c, m, o = constants[0], memory[0], outputs[0]
    st = _check_inputs(i, c.acc_mode)
    if st != 0:
        return st
    n = i.q.shape[0]
    q, mu_d, q_d, w_d, w_d_dot, a = i.q, o.mu_d, o.q_d, o.w_d, o.w_d_dot, o.a
    # ---- Sec. 3.5 tension planner
    plan_tensions_to(c.pinv, i.R0, i.F_d, i.M_d, mu_d)
    # ---- tension floor (not in the paper, docs/equations.md §5.1): T_id = -q_i . mu_id
    # below T_min is raised to it along q_i (the least-squares projection onto the
    # cables' half-spaces) and q_id is held; dF [N, I], dM [N m, body] what that adds
    dF = np.zeros(3)
    dM = np.zeros(3)
    n_floor = 0
    if c.floor_on:
        n_floor = floor_tensions_to(q, i.R0, c.rho, c.tension_min, c.tension_max, mu_d, o.floored, dF, dM)
    else:
        for k in range(n):
            o.floored[k] = 0.0
    # ---- q_id = -mu_id/||mu_id|| (held when ||mu_id|| < mu_min or the tension was floored)
    for k in range(n):
        nm = math.sqrt(mu_d[k, 0] ** 2 + mu_d[k, 1] ** 2 + mu_d[k, 2] ** 2)
        o.mu_d_norm[k] = nm
        if nm >= c.mu_min and o.floored[k] == 0.0:
            o.q_d_hold[k] = 0.0
            for r in range(3):
                q_d[k, r] = -mu_d[k, r] / nm
        else:
            o.q_d_hold[k] = 1.0
            for r in range(3):
                q_d[k, r] = m.qd_prev[k, r] if m.has_prev else q[k, r]
    # ---- feedforward w_id, w_id' (filtered S^2 difference of q_id)
    if c.ff_on:
        raw = np.zeros((n, 3))
        if m.has_prev:
            for k in range(n):
                raw[k] = s2_rate(m.qd_prev[k], q_d[k], dt)
        lowpass_step(c.Ad_ff, c.Bd_ff, m.wf, m.wfd, raw)
        for k in range(n):
            p = m.wf[k, 0] * q_d[k, 0] + m.wf[k, 1] * q_d[k, 1] + m.wf[k, 2] * q_d[k, 2]
            for r in range(3):
                w_d[k, r] = m.wf[k, r] - p * q_d[k, r]
                w_d_dot[k, r] = m.wfd[k, r]
    else:
        for k in range(n):
            for r in range(3):
                w_d[k, r] = 0.0
                w_d_dot[k, r] = 0.0
    # ---- payload accelerations for a_i
    a0_hat, W0_dot_hat, W0 = o.x0_ddot_hat, o.W0_dot_hat, i.W0
    if c.acc_mode == ACC_COMMAND:
        # commanded accelerations: U_x/m_bar - g e3 = x0d'' - kp e_x - kd e_v - phi_x,
        # U_R/J_bar = commanded Omega0' (exact for the reference model)
        for r in range(3):
            a0_hat[r] = i.U_x[r] / i.m_hat[r]
            W0_dot_hat[r] = i.U_R[r] / i.J_hat[r]
        a0_hat[2] -= c.g
    elif c.acc_mode == ACC_FILTERED:
        ra = np.zeros(3)
        rW = np.zeros(3)
        if m.has_prev:
            for r in range(3):
                ra[r] = (i.v0[r] - m.v0_prev[r]) / dt
                rW[r] = (W0[r] - m.W0_prev[r]) / dt
        lowpass_step(c.Ad_acc, c.Bd_acc, m.af, m.afd, ra)
        lowpass_step(c.Ad_acc, c.Bd_acc, m.Wdf, m.Wdfd, rW)
        a0_hat[:] = m.af
        W0_dot_hat[:] = m.Wdf
    else:
        for r in range(3):
            a0_hat[r] = i.F_d[r] / c.m0_ref
        a0_hat[2] -= c.g
        # Omega0' = J0'^-1 (M_d - Omega0 x J0' Omega0)
        J0 = c.J0_ref
        h0, h1, h2 = J0[0] * W0[0], J0[1] * W0[1], J0[2] * W0[2]
        W0_dot_hat[0] = (i.M_d[0] - (W0[1] * h2 - W0[2] * h1)) / J0[0]
        W0_dot_hat[1] = (i.M_d[1] - (W0[2] * h0 - W0[0] * h2)) / J0[1]
        W0_dot_hat[2] = (i.M_d[2] - (W0[0] * h1 - W0[1] * h0)) / J0[2]
    # ---- the accelerations of the wrench actually planned (tension floor: + dF, dM)
    if n_floor > 0 and c.acc_mode != ACC_FILTERED:
        for r in range(3):
            if c.acc_mode == ACC_COMMAND:
                a0_hat[r] += dF[r] / i.m_hat[r]
                W0_dot_hat[r] += dM[r] / i.J_hat[r]
            else:
                a0_hat[r] += dF[r] / c.m0_ref
                W0_dot_hat[r] += dM[r] / c.J0_ref[r]
    attachment_acceleration_to(i.R0, W0, a0_hat, W0_dot_hat, c.rho, c.g, a)
    # ---- cable rates perpendicular to q (the parallel part does not move q)
    w_perp = np.empty((n, 3))
    for k in range(n):
        p = i.w[k, 0] * q[k, 0] + i.w[k, 1] * q[k, 1] + i.w[k, 2] * q[k, 2]
        for r in range(3):
            w_perp[k, r] = i.w[k, r] - p * q[k, r]
    parallel_component_to(mu_d, q, w_perp, a, c.m_ref, c.l, o.mu, o.u_par)
    cable_errors_to(q, q_d, w_perp, w_d, o.e_q, o.e_w)
    normal_component_to(q, w_perp, o.e_q, o.e_w, w_d, w_d_dot, a, i.d_xi, c, o.u_perp)
    for k in range(n):
        for r in range(3):
            o.u[k, r] = o.u_par[k, r] + o.u_perp[k, r]
    # ---- memory for the next period
    for k in range(n):
        for r in range(3):
            m.qd_prev[k, r] = q_d[k, r]
    for r in range(3):
        m.v0_prev[r] = i.v0[r]
        m.W0_prev[r] = W0[r]
    m.has_prev = 1
    return 0


def cable_inputs(n: int, t, dt, state: Any, wrench: tuple, payload: Any, need_payload: bool,
                 zeros_n3: np.ndarray, ones3: np.ndarray) -> tuple[float, CableInputs]:
    """(dt [s], :class:`CableInputs`) of one period's arguments of
    :meth:`CableController.update` (``wrench``: (F_d, M_d, delta_xi or None);
    ``need_payload``: the payload's U_x, U_R, m0_hat, J0_hat are read, else ``ones3``
    stands for them; ``zeros_n3``: delta_xi None); InputRejected naming the input for a
    missing key or a wrong shape (the values are checked by the kernel)."""
    _in.scalar(t, "t")
    dt = _in.scalar(dt, "dt", positive=True)
    A, fld = _in.array, _in.field
    v0 = A(fld(state, "v0", "state"), (3,), "state.v0")
    R0 = A(fld(state, "R0", "state"), (3, 3), "state.R0")
    W0 = A(fld(state, "W0", "state"), (3,), "state.W0")
    q = A(fld(state, "q", "state"), (n, 3), "state.q")
    w = A(fld(state, "w", "state"), (n, 3), "state.w")
    F_d, M_d, delta_xi = wrench
    F_d = A(F_d, (3,), "F_d")
    M_d = A(M_d, (3,), "M_d")
    d_xi = zeros_n3 if delta_xi is None else A(delta_xi, (n, 3), "delta_xi")
    if need_payload:
        if payload is None:
            raise InputRejected("controller.accel_estimate = 'command' needs payload= (the "
                                "payload controller's output or a mapping with U_x, U_R, "
                                "m0_hat, J0_hat)")
        U_x = A(fld(payload, "U_x", "payload"), (3,), "payload.U_x")
        U_R = A(fld(payload, "U_R", "payload"), (3,), "payload.U_R")
        m_hat = A(fld(payload, "m0_hat", "payload"), (3,), "payload.m0_hat")
        J_hat = A(fld(payload, "J0_hat", "payload"), (3,), "payload.J0_hat")
    else:
        U_x = U_R = m_hat = J_hat = ones3
    return dt, CableInputs(v0, R0, W0, q, w, F_d, M_d, d_xi, U_x, U_R, m_hat, J_hat)


@njit
def check_cable_inputs(i, command: bool) -> int:
    """:func:`_check_inputs` of the cable kernel for a plug-in's adapter (``command``: check the
    payload's U_x, U_R, m0_hat, J0_hat too): 0 or the status code."""
    return _check_inputs(i, ACC_COMMAND if command else ACC_MODEL)


# ============================================================================ the node's step
#: status codes of the cable node's input policy, checked before anything else (negative:
#: they are not an input's ``10 * (index + 1) + reason``)
Q0_NOT_UNIT, F_BEYOND_MAX = -1, -2
#: a stamp plan that does not fit its message's bytes (the caller's error: ValueError)
PLAN_MISFIT = -3
#: what ``state_at`` of :func:`_cable_wire` holds, in this order: q0 (4) R0 as a quaternion
#: [x, y, z, w], v0 (3) [m/s, I], Omega0 (3) [rad/s, body], q (n,3) [-, I], w (n,3) [rad/s, I]
STATE_WIRE = (("quat0", "payload_pose.orientation"), ("v0", "payload_twist.linear"),
              ("W0", "payload_twist.angular"), ("q", "cables[*].q"), ("w", "cables[*].omega"))
#: and ``wrench_at``: F_d [N, I], M_d [N m, body], U_x [N], U_R [N m], m0_hat [kg],
#: J0_hat [kg m^2] (3 each), then Delta_bar_xi (n,3) [N, I] when the command carries it
WRENCH_WIRE = (("F_d", "wrench.force"), ("M_d", "wrench.torque"), ("U_x", "u_x"), ("U_R", "u_r"),
               ("m0_hat", "m0_hat"), ("J0_hat", "j0_hat"), ("delta_xi", "delta_xi[*]"))


@njit
def _cable_wire(dt, inputs, max_force, stamp, all_msg, one_msgs, constants, memory, outputs, packed):
    """The cable node's step from its inputs' bytes to its outputs' bytes in one call
    (:meth:`CableController.step_wire`; the readable twin is the node's gather ->
    quat_to_rot -> :meth:`CableController.step` -> scatter, tests hold them equal).

    ``inputs`` (state, state_at, wrench, wrench_at, quat_tol): the float64 views of
    /system_state's and /payload/wrench_command's CDR bytes (element m at byte 4 + 8m,
    sanm_common.wire.Incoming.view), state_at (10 + 6n,) and wrench_at (18 + 3k,) the
    elements of STATE_WIRE's and WRENCH_WIRE's fields in them (a command whose
    Delta_bar_xi has k != n rows: zeros, as in the node's readable path); the payload
    quaternion must be unit to quat_tol and ||F_d|| <= max_force [N] (n cables cannot pull
    harder than n vehicles lift). Then :func:`_cable_step` into ``outputs`` (``packed``:
    its flat float64 view) and the scatter (sanm_common.wire_kernels.Scatter tuples):
    /cable_setpoints' floats ``all_msg`` (out[at[k]] = packed[src[k]]) and, for each
    vehicle i, its /quad<i>/cable_setpoint's u_i ``one_msgs`` (out[i][at[i, k]] =
    packed[src[i, k]]); ``stamp`` (4,) int64 (sec, nanosec, step, status) into the integer
    leaves of all_msg's plan (header, step, then each cable's header, step, status) and of
    one_msgs' (header, step, status of each). Returns 0, PLAN_MISFIT, Q0_NOT_UNIT,
    F_BEYOND_MAX or _cable_step's status; nothing is written unless 0."""
    state, state_at, wrench, wrench_at, quat_tol = inputs
    all_out, all_src, all_at, all_u8, all_plan = all_msg
    one_out, one_src, one_at, one_u8, one_plan = one_msgs
    n = (state_at.shape[0] - 10) // 6
    if not plan_fits(all_u8, all_plan):
        return PLAN_MISFIT
    for i in range(len(one_u8)):
        if not plan_fits(one_u8[i], one_plan):
            return PLAN_MISFIT
    R0 = np.empty((3, 3))
    if not rotation_at(state, state_at, quat_tol, R0):
        return Q0_NOT_UNIT
    F_d = gather(wrench, wrench_at, 0, np.empty(3))
    if math.sqrt(F_d[0] * F_d[0] + F_d[1] * F_d[1] + F_d[2] * F_d[2]) > max_force:
        return F_BEYOND_MAX
    v0, W0 = gather(state, state_at, 4, np.empty(3)), gather(state, state_at, 7, np.empty(3))
    q, w = gather(state, state_at, 10, np.empty((n, 3))), gather(state, state_at, 10 + 3 * n, np.empty((n, 3)))
    M_d = gather(wrench, wrench_at, 3, np.empty(3))
    d_xi = np.zeros((n, 3))
    if wrench_at.shape[0] == 18 + 3 * n:
        gather(wrench, wrench_at, 18, d_xi)
    U_x, U_R, m_hat, J_hat = np.ones(3), np.ones(3), np.ones(3), np.ones(3)
    if constants[0].acc_mode == ACC_COMMAND:     # else unread: ones, as cable_inputs
        for a, first in ((U_x, 6), (U_R, 9), (m_hat, 12), (J_hat, 15)):
            gather(wrench, wrench_at, first, a)
    st = _cable_step(dt, CableInputs(v0, R0, W0, q, w, F_d, M_d, d_xi, U_x, U_R, m_hat, J_hat),
                     constants, memory, outputs)
    if st != 0:
        return st
    for k in range(all_at.shape[0]):
        all_out[all_at[k]] = packed[all_src[k]]
    for i in range(len(one_out)):
        o = one_out[i]
        for k in range(one_at.shape[1]):
            o[one_at[i, k]] = packed[one_src[i, k]]
    vals = np.empty(3 + 4 * n, np.int64)
    vals[:3] = stamp[:3]
    for j in range(n):
        vals[3 + 4 * j:7 + 4 * j] = stamp
    put_ints(all_u8, all_plan, vals)
    for i in range(len(one_u8)):
        put_ints(one_u8[i], one_plan, stamp)
    return 0


#: who a reject of the node's policy names: the payload quaternion, the wrench bound
WIRE_LABELS = ("state payload_pose.orientation", "n * sim.max_thrust")


def _wire_reject(st: int, names: tuple, q0, F_d, quat_tol: float, max_force: float,
                 labels: tuple) -> InputRejected:
    if st == Q0_NOT_UNIT:
        return _in.not_unit_quaternion(q0, labels[0], quat_tol)
    if st == F_BEYOND_MAX:
        return InputRejected(f"wrench command |F_d| = {float(np.sqrt(np.dot(F_d, F_d))):.4g} N beyond "
                             f"{labels[1]} = {max_force:g} N")
    if st == PLAN_MISFIT:
        raise ValueError("step_wire: a stamp plan reaches beyond its message's bytes")
    return _in.reject(st, names)


# ============================================================================ controller class
class CableController(KernelController):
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

    The memory between periods is :meth:`state` / :meth:`set_state` (a dict of
    the fields of :func:`memory_dtype`).
    """

    PACKED = PACKED

    def __init__(self, params: ControllerParams | Mapping) -> None:
        c = as_controller_params(params)
        self.params = c
        n = self.n = c.n
        self.pinv = tension_pinv(c.rho)
        self._ff = LowPassCoefficients(c.cable_ff_hz, c.cable_ff_zeta)
        self._acc = LowPassCoefficients(c.accel_filter_hz, c.accel_filter_zeta)
        self.constants = constants_record(c, self.pinv)
        self._out_dtype = outputs_dtype(n)
        self._coef_of = (None, None)      # the (Ad_ff, Ad_acc) objects the constants hold
        self._zeros = np.zeros((n, 3))
        self._ones3 = np.ones(3)
        self._accel_command = c.accel_estimate == "command"
        self.reset()

    def reset(self) -> None:
        """Forget filter states and the previous q_id / v0 / Omega0."""
        self.memory = _rec.record(memory_dtype(self.n))
        self.steps = 0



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
        # the node's step_wire, typed as the node calls it: inputs and their indices read-only
        # (views of received bytes), the outgoing views and the gathers writable
        state = np.concatenate(([0.0, 0.0, 0.0, 1.0], np.zeros(6), hover["q"].ravel(), np.zeros(3 * n)))
        wrench = np.concatenate((F, np.zeros(3), F, np.zeros(3), payload["m0_hat"], payload["J0_hat"],
                                 np.zeros(3 * n)))
        ro = [_in.readonly(a) for a in (state, wrench, np.arange(state.size), np.arange(wrench.size),
                                     np.arange(3 * n))]
        at = np.arange(3 * n).reshape(n, 3)
        plan = [_in.readonly(np.column_stack((8 * np.arange(m), np.full(m, 8)))) for m in (3 + 4 * n, 4)]
        u8 = tuple(np.zeros(8 * (3 + 4 * n), np.uint8) for _ in range(n + 1))      # (each plan fits)
        all_msg = tuple(Scatter(np.zeros(3 * n), np.arange(3 * n), ro[4], u8[0], plan[0]))
        one_msgs = tuple(Scatter(tuple(np.zeros(3) for _ in range(n)), at.copy(), at % 3, u8[1:], plan[1]))
        for k, w_at in enumerate((ro[3], _in.readonly(np.arange(18)))):
            self.step_wire(k * 0.0025, 0.0025, (ro[0], ro[2], ro[1], w_at, 1e-6), 1e9, np.zeros(4, np.int64),
                           all_msg, one_msgs)
        self.reset()

    def update(self, t: float, dt: float, state: Any, F_d, M_d, delta_xi=None,
               payload: Any = None) -> dict:
        """One control period (see the class docstring); returns the output dict."""
        self.step(t, dt, state, F_d, M_d, delta_xi, payload)
        out = self.output_views()
        out["q_d_hold"] = out["q_d_hold"] != 0.0
        out["floored"] = out["floored"] != 0.0
        return out

    def step(self, t: float, dt: float, state: Any, F_d, M_d, delta_xi=None, payload: Any = None) -> None:
        """:meth:`update` without building the output dict: the outputs are in
        ``self.outputs`` (a record of outputs_dtype) and flat in ``self.packed``."""
        dt, i = cable_inputs(self.n, t, dt, state, (F_d, M_d, delta_xi), payload, self._accel_command,
                             self._zeros, self._ones3)
        self._filter_at(dt)
        self._run(_cable_step, (dt, i), INPUT_NAMES)

    def step_wire(self, t: float, dt: float, inputs: tuple, max_force: float, stamp, all_msg: tuple,
                  one_msgs: tuple, labels: tuple = WIRE_LABELS) -> None:
        """The cable node's step on the messages' bytes, one compiled call
        (:func:`_cable_wire`, which documents the arguments; ``all_msg``, ``one_msgs``:
        sanm_common.wire_kernels.Scatter tuples, their ``src`` :meth:`packed_index` of the
        fields they carry). The checks of :meth:`step`, after the node's two (``labels``: who
        they name); InputRejected with nothing written or changed."""
        _in.scalar(t, "t")
        dt = _in.scalar(dt, "dt", positive=True)
        n = self.n
        state, state_at, wrench, wrench_at, quat_tol = inputs
        _all_out, all_src, all_at, _all_u8, all_plan = all_msg
        one_out, one_src, one_at, one_u8, one_plan = one_msgs
        if state_at.shape != (10 + 6 * n,) or wrench_at.ndim != 1 or wrench_at.shape[0] < 18 \
                or all_src.shape != all_at.shape or one_src.shape != one_at.shape or len(one_out) != n \
                or len(one_u8) != n or all_plan.shape != (3 + 4 * n, 2) or one_plan.shape != (4, 2):
            raise ValueError(f"step_wire: index shapes {state_at.shape}, {wrench_at.shape}, {all_src.shape} "
                             f"/ {all_at.shape}, {one_src.shape} / {one_at.shape} and {len(one_out)} vehicles "
                             f"do not fit n = {n}")
        self._filter_at(dt)
        self._run(_cable_wire, (dt, inputs, max_force, stamp, all_msg, one_msgs), INPUT_NAMES,
                  lambda st, names: _wire_reject(st, names, state[state_at[:4]], wrench[wrench_at[:3]], quat_tol,
                                                 max_force, labels), packed_too=True)

    def _filter_at(self, dt: float) -> None:
        """The low-passes' coefficients at ``dt`` [s] in the constants (once per dt; the
        compiled loop sets them before its periods, sanm_bringup.analysis.loop_kernel)."""
        Ad_ff, Bd_ff = self._ff.get(dt)
        Ad_acc, Bd_acc = self._acc.get(dt)
        if Ad_ff is not self._coef_of[0] or Ad_acc is not self._coef_of[1]:   # dt changed
            k = self.constants
            k["Ad_ff"], k["Bd_ff"], k["Ad_acc"], k["Bd_acc"] = Ad_ff, Bd_ff, Ad_acc, Bd_acc
            self._coef_of = (Ad_ff, Ad_acc)

    @property
    def mu_norm(self) -> np.ndarray:
        """||mu_id|| (n,) [N] of the last update."""
        return self.outputs["mu_d_norm"][0]

    @property
    def hold(self) -> np.ndarray:
        """q_id held (n,) bool of the last update."""
        return self.outputs["q_d_hold"][0] != 0.0
