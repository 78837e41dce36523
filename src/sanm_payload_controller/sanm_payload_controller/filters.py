"""Derivative estimation for the feedforward terms (no sensor gives them).

They stand in for rates the paper defines analytically: w_id = q_id x q_id'
(Eq. (47) omega_id) and Omega_ic = (R_ic^T R_ic')^vee (Eq. (52) Omega_ic),
with their derivatives (printed equation numbers, docs/equations.md).
Two ingredients, used by the cable, attitude and (optionally) acceleration
estimators:

1. **Log-map differences** on S^2 / SO(3): the average angular velocity
   over the last control period,

       SO(3):  Omega_raw = log(R_prev^T R)^vee / dt        [rad/s, body frame of R]
       S^2  :  omega_raw = angle(q_prev, q) * axis / dt     [rad/s, inertial],
               axis = (q_prev x q)/||q_prev x q||, omega_raw perpendicular to q_prev and q

   (exact for a constant rate over the period; no chordal O(dt) bias).

2. A **second-order low-pass** ``y'' = wn^2 (u - y) - 2 zeta wn y'`` on that
   raw rate, discretised *exactly* (zero-order hold of ``u`` over the
   period): ``x_k = Ad x_{k-1} + Bd u_k`` with ``x = (y, y')``,
   ``Ad = expm(A dt)``, ``Bd = A^-1 (Ad - I) B``. Its poles map to
   ``exp(lambda dt)`` inside the unit circle for every dt > 0, so it cannot
   go unstable at any control rate. ``u_k`` is the difference over
   ``[t_{k-1}, t_k]`` and is applied over that same interval, so the chain
   "difference + filter" has a half-period transport lag plus the filter's
   group delay ``2 zeta / wn`` at low frequency. ``y`` estimates the rate
   (relative degree 2 w.r.t. the raw rate), ``y'`` its derivative (relative
   degree 1) - both strictly proper, so sampling-rate content is attenuated
   by 40 / 20 dB per decade above ``wn``.

The bandwidths are parameters (``controller.*_hz``, ``*_zeta``); the
choices are justified in docs/equations.md §6F.
"""
from __future__ import annotations

import math

import numpy as np

from sanm_common.so3 import so3_log

from ._jit import njit
from ._vec import cross, dot, norm


def lowpass_matrices(wn: float, zeta: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation of y'' = wn^2 (u - y) - 2 zeta wn y'.

    wn   : natural frequency [rad/s] (> 0)
    zeta : damping ratio [-] (> 0)
    dt   : sample period [s] (> 0)
    returns Ad (2,2), Bd (2,) with (y, y')_k = Ad (y, y')_{k-1} + Bd u_k.

    Closed form for a 2x2 matrix: with s = tr(A)/2 and d^2 = s^2 - det(A),
    expm(A t) = e^{s t} [c(t) I + g(t) (A - s I)], c = cosh(d t) | cos(|d| t) | 1,
    g = sinh(d t)/d | sin(|d| t)/|d| | t for d^2 > 0 | < 0 | = 0."""
    if not (wn > 0.0 and zeta > 0.0 and dt > 0.0):
        raise ValueError(f"lowpass_matrices needs wn, zeta, dt > 0, got {wn}, {zeta}, {dt}")
    A = np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]])
    B = np.array([0.0, wn * wn])
    s = -zeta * wn
    d2 = s * s - wn * wn
    if d2 > 1e-12 * wn * wn:
        d = math.sqrt(d2)
        c, gfac = math.cosh(d * dt), math.sinh(d * dt) / d
    elif d2 < -1e-12 * wn * wn:
        d = math.sqrt(-d2)
        c, gfac = math.cos(d * dt), math.sin(d * dt) / d
    else:
        c, gfac = 1.0, dt
    Ad = math.exp(s * dt) * (c * np.eye(2) + gfac * (A - s * np.eye(2)))
    Bd = np.linalg.solve(A, (Ad - np.eye(2)) @ B)
    return Ad, Bd


class LowPassCoefficients:
    """Caches (Ad, Bd) of :func:`lowpass_matrices` for the current dt.

    Recomputed only when dt changes by more than ``rtol`` (sim-time periods
    may jitter in the last bits)."""

    def __init__(self, hz: float, zeta: float, rtol: float = 1e-6) -> None:
        self.wn = 2.0 * math.pi * float(hz)
        self.zeta = float(zeta)
        self.rtol = rtol
        self._dt = -1.0
        self.Ad = np.eye(2)
        self.Bd = np.zeros(2)

    def get(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        if abs(dt - self._dt) > self.rtol * dt:
            self.Ad, self.Bd = lowpass_matrices(self.wn, self.zeta, dt)
            self._dt = dt
        return self.Ad, self.Bd


@njit
def lowpass_step(Ad, Bd, y, yd, u):
    """One exact-discretised step of the 2nd-order low-pass, elementwise, in place.

    Ad (2,2), Bd (2,) : from :func:`lowpass_matrices`
    y, yd : (...,) filter state (estimate of u and of du/dt), updated in place
    u     : (...,) input sample held over the last period"""
    yf = y.ravel()
    ydf = yd.ravel()
    uf = u.ravel()
    for k in range(yf.size):
        a = yf[k]
        b = ydf[k]
        yf[k] = Ad[0, 0] * a + Ad[0, 1] * b + Bd[0] * uf[k]
        ydf[k] = Ad[1, 0] * a + Ad[1, 1] * b + Bd[1] * uf[k]


@njit
def so3_rate(R_prev, R, dt):
    """Omega_raw = log(R_prev^T R)^vee / dt [rad/s, body frame]: average body rate."""
    D = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            D[r, c] = R_prev[0, r] * R[0, c] + R_prev[1, r] * R[1, c] + R_prev[2, r] * R[2, c]
    return so3_log(D) / dt


@njit
def s2_rate(q_prev, q, dt):
    """omega_raw [rad/s, inertial]: the minimal rotation taking q_prev to q in dt.

    omega_raw = atan2(||q_prev x q||, q_prev . q) (q_prev x q)/||q_prev x q|| / dt;
    0 when q_prev = q (antiparallel vectors: no unique axis -> 0, documented)."""
    c = cross(q_prev, q)
    s = norm(c)
    if s < 1e-12:
        return np.zeros(3)
    return c * (math.atan2(s, dot(q_prev, q)) / (s * dt))
