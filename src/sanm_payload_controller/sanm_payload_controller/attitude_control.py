"""Quadrotor geometric attitude control {f_i, M_i} (paper Sec. 3.7; Lee 2010/2011).

    b_i3  = u_i / ||u_i||                                          [-, inertial]   (Eq. (50))
    R_ic  = [ -[b_i3]x^2 b_i1d / ||.||,  [b_i3]x b_i1d / ||.||,  b_i3 ]               (Eq. (51))
    Omega_ic = (R_ic^T R_ic')^vee                  [rad/s, R_ic body]   (Eq. (52) Omega_ic)
    e_Ri  = 1/2 (R_ic^T R_i - R_i^T R_ic)^vee,  e_Omegai = Omega_i - R_i^T R_ic Omega_ic
                                                                                   (Eq. (53))
    f_i   = u_i . R_i e3                                            [N]            (Eq. (54))
    M_i   = -kR e_Ri - kOmega e_Omegai + Omega_i x J_i Omega_i
            - J_i ([Omega_i]x R_i^T R_ic Omega_ic - R_i^T R_ic Omega_ic')   [N m, quad body]
                                                                                   (Eq. (55))

(Printed equation numbers; only Omega_ic has a LaTeX label: docs/equations.md.)

Omega_ic, Omega_ic' (``controller.attitude_feedforward``): ``'filtered'``
(default) takes the SO(3) log-map difference log(R_ic,prev^T R_ic)^vee/dt
(the average body rate of R_ic over the last period) through the
exact-discretised 2nd-order low-pass of ``filters.py`` (``attitude_ff_hz``,
``attitude_ff_zeta``): the filter state is Omega_ic, its derivative
Omega_ic'. An analytic Omega_ic would need u_i' and u_i'', i.e. the time
derivatives of the whole payload/cable chain - not available. ``'none'``:
Omega_ic = Omega_ic' = 0.

Degenerate inputs (documented safe fallbacks, never NaN):

* ||u_i|| < ``controller.u_min``: b_i3 is held at the previous command's
  third axis (the vehicle's current R_i e3 before any command); f_i = u_i . R_i e3 ~ 0.
  Flagged ``b3_hold``.
* b_i3 parallel to b_i1d (||b_i3 x b_i1d|| < 1e-6): the heading falls back
  to the previous command's first axis, then R_i e1, then e1, then e2 -
  the first that is not parallel to b_i3. Flagged ``heading_fallback``.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from sanm_common.errors import ConfigError

from . import _inputs as _in
from ._jit import njit
from ._vec import attitude_error_to, check_finite, check_rotation
from .filters import LowPassCoefficients, lowpass_step, so3_rate
from .params import ControllerParams, as_controller_params

#: ||b3 x b1d|| below which the heading direction is treated as undefined
HEADING_EPS = 1e-6


@njit
def commanded_attitude_to(u, b1d, u_min, R_i, Rc_prev, has_prev, R_c):
    """R_ic from b_i3 = u/||u|| and the heading b_i1d, written into R_c (3,3).

    u (3,) [N, inertial]; b1d (3,) unit; u_min [N]; R_i (3,3) current attitude;
    Rc_prev (3,3) previous command (valid when has_prev).
    returns (b3_held, heading_fallback) flags."""
    nu = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    b3 = np.empty(3)
    b3_held = nu < u_min
    if not b3_held:
        for r in range(3):
            b3[r] = u[r] / nu
    else:
        for r in range(3):
            b3[r] = Rc_prev[r, 2] if has_prev else R_i[r, 2]
    # heading candidates in order of preference
    fallback = False
    c = np.empty(3)
    h0 = h1 = h2 = 0.0
    nc = 1.0
    for k in range(5):
        if k == 0:
            h0, h1, h2 = b1d[0], b1d[1], b1d[2]
        elif k == 1:
            if not has_prev:
                continue
            h0, h1, h2 = Rc_prev[0, 0], Rc_prev[1, 0], Rc_prev[2, 0]
        elif k == 2:
            h0, h1, h2 = R_i[0, 0], R_i[1, 0], R_i[2, 0]
        elif k == 3:
            h0, h1, h2 = 1.0, 0.0, 0.0
        else:
            h0, h1, h2 = 0.0, 1.0, 0.0
        c[0] = b3[1] * h2 - b3[2] * h1               # b3 x b1d
        c[1] = b3[2] * h0 - b3[0] * h2
        c[2] = b3[0] * h1 - b3[1] * h0
        nc = math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2])
        if nc >= HEADING_EPS:
            break
        fallback = True
    for r in range(3):
        c[r] /= nc
    # b1c = -[b3]x^2 b1d/||.|| = (b3 x b1d)/||.|| x b3 = b2c x b3
    R_c[0, 0] = c[1] * b3[2] - c[2] * b3[1]
    R_c[1, 0] = c[2] * b3[0] - c[0] * b3[2]
    R_c[2, 0] = c[0] * b3[1] - c[1] * b3[0]
    for r in range(3):
        R_c[r, 1] = c[r]
        R_c[r, 2] = b3[r]
    return b3_held, fallback


@njit
def attitude_moment_to(R, W, R_c, W_c, W_c_dot, J, kR, kW, e_R, e_W, M):
    """e_Ri, e_Omegai and M_i (Sec. 3.7, Eqs. (53), (55)), written in place.

    R (3,3), W = Omega_i (3,) [rad/s, body]; R_c (3,3); W_c, W_c_dot (3,) Omega_ic [rad/s],
    Omega_ic' [rad/s^2] in the R_c frame; J (3,) diagonal J_i [kg m^2]; kR [N m], kW [N m s].
    e_R [-], e_W [rad/s], M [N m] : (3,) quadrotor body"""
    attitude_error_to(R, R_c, e_R)
    Wc_b = np.empty(3)                            # R^T R_c Omega_c
    Wcd_b = np.empty(3)                           # R^T R_c Omega_c'
    for j in range(3):
        s1 = 0.0
        s2 = 0.0
        for k in range(3):
            rk = R[0, j] * R_c[0, k] + R[1, j] * R_c[1, k] + R[2, j] * R_c[2, k]
            s1 += rk * W_c[k]
            s2 += rk * W_c_dot[k]
        Wc_b[j] = s1
        Wcd_b[j] = s2
        e_W[j] = W[j] - s1
    h0, h1, h2 = J[0] * W[0], J[1] * W[1], J[2] * W[2]
    g0 = W[1] * h2 - W[2] * h1                   # Omega x J Omega
    g1 = W[2] * h0 - W[0] * h2
    g2 = W[0] * h1 - W[1] * h0
    x0 = W[1] * Wc_b[2] - W[2] * Wc_b[1] - Wcd_b[0]   # [Omega]x R^T R_c Omega_c - R^T R_c Omega_c'
    x1 = W[2] * Wc_b[0] - W[0] * Wc_b[2] - Wcd_b[1]
    x2 = W[0] * Wc_b[1] - W[1] * Wc_b[0] - Wcd_b[2]
    M[0] = -kR * e_R[0] - kW * e_W[0] + g0 - J[0] * x0
    M[1] = -kR * e_R[1] - kW * e_W[1] + g1 - J[1] * x1
    M[2] = -kR * e_R[2] - kW * e_W[2] + g2 - J[2] * x2


@njit
def _attitude_step(dt, R, W, u, J, kR, kW, b1d, ff_on, Ad, Bd, u_min,
                   Rc_prev, Wc_f, Wc_fd, flags, out):
    """One period for one vehicle. Returns 0 or a status code (nothing mutated)."""
    st = check_rotation(R, 1)
    if st == 0:
        st = check_finite(W, 2)
    if st == 0:
        st = check_finite(u, 3)
    if st != 0:
        return st
    has_prev = flags[0] != 0
    R_c = np.empty((3, 3))
    held, fb = commanded_attitude_to(u, b1d, u_min, R, Rc_prev, has_prev, R_c)
    W_c = np.zeros(3)
    W_cd = np.zeros(3)
    if ff_on:
        raw = so3_rate(Rc_prev, R_c, dt) if has_prev else np.zeros(3)
        lowpass_step(Ad, Bd, Wc_f, Wc_fd, raw)
        for r in range(3):
            W_c[r] = Wc_f[r]
            W_cd[r] = Wc_fd[r]
    e_R = np.empty(3)
    e_W = np.empty(3)
    M = np.empty(3)
    attitude_moment_to(R, W, R_c, W_c, W_cd, J, kR, kW, e_R, e_W, M)
    # f = u . R e3
    out[0] = u[0] * R[0, 2] + u[1] * R[1, 2] + u[2] * R[2, 2]
    for r in range(3):
        out[1 + r] = M[r]
        out[4 + 3 * r] = R_c[r, 0]
        out[5 + 3 * r] = R_c[r, 1]
        out[6 + 3 * r] = R_c[r, 2]
        out[13 + r] = W_c[r]
        out[16 + r] = W_cd[r]
        out[19 + r] = e_R[r]
        out[22 + r] = e_W[r]
    out[25] = 1.0 if held else 0.0
    out[26] = 1.0 if fb else 0.0
    for r in range(3):
        for c in range(3):
            Rc_prev[r, c] = R_c[r, c]
    flags[0] = 1
    return 0


#: where each output lies in ``AttitudeController.packed`` (27,): f, M_i, R_ic (row-major),
#: Omega_ic, Omega_ic', e_Ri, e_Omegai, then the two flags
PACKED = {"f": slice(0, 1), "M": slice(1, 4), "R_c": slice(4, 13), "W_c": slice(13, 16),
          "W_c_dot": slice(16, 19), "e_R": slice(19, 22), "e_W": slice(22, 25)}


class AttitudeController:
    """Geometric attitude controller of quadrotor ``vehicle_id`` (paper Sec. 3.7).

    ``AttitudeController(params, vehicle_id)``; params: ControllerParams, Params or
    the nested dict (uses J_ref[vehicle_id], kR, kOmega, b1d, attitude filter settings).

    ``update(t, dt, R_i, W_i, u_i) -> dict``
        R_i (3,3) body -> inertial; W_i (3,) Omega_i [rad/s, body]; u_i (3,) [N, inertial]
        returns f (float) [N], M (3,) [N m, body], R_c (3,3) R_ic, W_c (3,) Omega_ic
        [rad/s], W_c_dot (3,) Omega_ic' [rad/s^2] (R_ic frame), e_R (3,) [-],
        e_W (3,) [rad/s] (body), b3_hold (bool), heading_fallback (bool).

    Raises InputRejected (state untouched) for NaN/inf, wrong shapes, non-rotation R_i.
    """

    _NAMES = ("R_i", "W_i", "u_i")

    def __init__(self, params: ControllerParams | Mapping, vehicle_id: int) -> None:
        c = as_controller_params(params)
        if isinstance(vehicle_id, bool) or not isinstance(vehicle_id, (int, np.integer)) \
                or not 0 <= vehicle_id < c.n:
            raise ConfigError(f"vehicle_id must be an integer in 0..{c.n - 1}, got {vehicle_id!r}")
        self.params = c
        self.vehicle_id = int(vehicle_id)
        self.J = np.ascontiguousarray(c.J_ref[self.vehicle_id])
        self._lp = LowPassCoefficients(c.attitude_ff_hz, c.attitude_ff_zeta)
        self._const = (self.J, c.kR, c.kOmega, np.ascontiguousarray(c.b1d),
                       c.attitude_feedforward == "filtered")
        self.reset()

    def reset(self) -> None:
        self._Rc_prev = np.eye(3)
        self._Wc_f = np.zeros(3)
        self._Wc_fd = np.zeros(3)
        self._flags = np.zeros(1, dtype=np.int64)
        self.steps = 0

    def warm_up(self) -> None:
        """Compile / load the kernel with two dummy steps, then :meth:`reset`."""
        for k in range(2):
            self.update(k * 0.0025, 0.0025, np.eye(3), np.zeros(3), np.array([0.0, 0.0, 10.0]))
        self.reset()

    def update(self, t: float, dt: float, R_i, W_i, u_i) -> dict:
        """One control period (see the class docstring); returns the output dict."""
        self.step(t, dt, R_i, W_i, u_i)
        buf = self.packed
        return {"f": float(buf[0]), "M": buf[1:4], "R_c": buf[4:13].reshape(3, 3),
                "W_c": buf[13:16], "W_c_dot": buf[16:19], "e_R": buf[19:22], "e_W": buf[22:25],
                "b3_hold": bool(buf[25]), "heading_fallback": bool(buf[26])}

    def step(self, t: float, dt: float, R_i, W_i, u_i) -> None:
        """:meth:`update` without building the output dict: the outputs are in
        ``self.packed`` (layout :data:`PACKED`)."""
        _in.scalar(t, "t")
        dt = _in.scalar(dt, "dt", positive=True)
        R = _in.array(R_i, (3, 3), "R_i")
        W = _in.array(W_i, (3,), "W_i")
        u = _in.array(u_i, (3,), "u_i")
        Ad, Bd = self._lp.get(dt)
        buf = np.empty(27)
        st = _attitude_step(dt, R, W, u, *self._const, Ad, Bd, self.params.u_min,
                            self._Rc_prev, self._Wc_f, self._Wc_fd, self._flags, buf)
        if st:
            raise _in.reject(st, self._NAMES)
        self.packed = buf      # the last valid outputs
        self.steps += 1
