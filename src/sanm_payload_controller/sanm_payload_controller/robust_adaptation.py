"""Bounded adaptation for SANM's adaptive quantities (not in the paper: docs/equations.md §3.6).

The paper's laws (Eqs. (31), (32) adaptive laws of mass / inertia, Eqs. (37), (38)
estimated weights, Eqs. (26), (27) integral compensations) are pure gradient laws
p' = r with a learning signal r built from the payload errors. Under any error that
the laws cannot explain (a disturbance, noise, a delay) a gradient law drifts: its
error-feedback part alone correlates negatively with the error, so the mass and
inertia slices grow and the weights wander until a bound stops them
(docs/closed_loop.md §4.7). ``sanm.robust.kind`` selects one standard remedy of
robust adaptive control (Ioannou & Sun, *Robust Adaptive Control*, ch. 8;
Lavretsky & Wise, *Robust and Adaptive Control*, ch. 11), applied to every
adaptive quantity alike (the integral terms only with ``sanm.robust.integral``):

    kind         p' =                                  bounds / cost
    none         r  (as printed, + the printed bounds)  -
    projection   Proj_S(p, r)                           p stays in the convex set S; no bias
                                                        while the ideal value lies inside S
    sigma        r - sigma (p - p0)                     uniformly bounded; forgets towards the
                                                        prior p0 at rate sigma [1/s]: bias
                                                        |p - p0| = |r| / sigma at steady state
    e_mod        r - e |eps| (p - p0)                   uniformly bounded; the leak vanishes with
                                                        the learning error eps: no bias at zero
                                                        error, the estimate freezes there

Coordinates: the mass and inertia slices adapt theta = 1/m0_bar^[j] (1/J0_bar^[j]),
the coordinates in which the paper writes their Lyapunov term eta m~^2/2
(m~ = 1/m0 - 1/m0_bar, Eq. (33)), so every remedy acts on theta; the prior is the
reference model (theta0 = 1/m0', 1/J0'^[j]). Weights and integral terms: p0 = 0.

Projection sets:
  * theta of a mass / inertia slice: [1/max, 1/min] (sanm.m0_max, m0_min, J0_max,
    J0_min), with a multiplicative boundary layer of relative width ``eps`` on each
    side in the physical estimate: the outward rate is scaled by 1 - f, f rising
    linearly from 0 at max/(1+eps) (min (1+eps)) to 1 at the bound. (A layer of
    constant width in theta would start at 2.6 kg for the printed [0.1, 6] kg: the
    set is far from symmetric in 1/m.)
  * a weight vector: the ball ||W|| <= r (sanm.r_x, r_R), Lavretsky-Wise's convex
    f(W) = ((1 + eps) ||W||^2 - r^2) / (eps r^2): Proj(W, r) = r - f (W.r) W/||W||^2
    when f > 0 and W.r > 0, else r.
  * integral terms: balls of radius sanm.robust.delta_x0_max [N], delta_R0_max [N m],
    delta_xi_max [N] (each cable's Delta_bar_xi its own ball), as for the weights.
In every case (p - p*) (Proj(p, r) - r) <= 0 for an ideal value p* inside the inner
set, so the Lyapunov derivative is never made larger (no bias), and the set is
forward invariant in continuous time; the explicit-Euler step may overshoot the
bound by O(dt), which a final clamp to S removes.

Discretisation: explicit Euler at the control period, as every other state of the
controller; the leak is evaluated at the current value (sigma dt and e |eps| dt are
far below 1 for every shipped value: the parameters refuse sigma >= 100 1/s).
"""
from __future__ import annotations

import math

from ._jit import njit
from .adaptive_slice import switching_law_step
from .rbf_slice import clamp_ball, weight_step

#: sanm.robust.kind, in the order of their integer codes in the kernel constants
KINDS = ("none", "projection", "sigma", "e_mod")
NONE, PROJECTION, SIGMA, E_MOD = 0, 1, 2, 3


@njit
def leak_rate(kind, gain, signal):
    """The leak rate [1/s] of one quantity: sigma (``gain``) for kind sigma,
    e |signal| for e_mod, 0 otherwise."""
    if kind == SIGMA:
        return gain
    if kind == E_MOD:
        return gain * abs(signal)
    return 0.0


@njit
def projected_scalar_rate(theta, rate, lo, hi, eps):
    """Proj of a scalar rate on [lo, hi] with multiplicative boundary layers (module
    doc): returns (rate', active). theta = 1/estimate, so the upper bound of the
    estimate is theta = lo (layer lo .. lo (1 + eps)) and its floor theta = hi."""
    if rate < 0.0:
        f = (lo * (1.0 + eps) - theta) / (eps * lo)
        if f > 0.0:
            return rate * (1.0 - min(f, 1.0)), True
    elif rate > 0.0:
        inner = hi / (1.0 + eps)
        f = (theta - inner) / (hi - inner)
        if f > 0.0:
            return rate * (1.0 - min(f, 1.0)), True
    return rate, False


@njit
def project_ball_rate(p, rate, radius, eps):
    """Lavretsky-Wise projection of ``rate`` (in place) for ``p`` in the ball
    ||p|| <= radius (module doc). Returns True when it acted."""
    pp = 0.0
    pr = 0.0
    for k in range(p.size):
        pp += p[k] * p[k]
        pr += p[k] * rate[k]
    r2 = radius * radius
    f = ((1.0 + eps) * pp - r2) / (eps * r2)
    if f > 0.0 and pr > 0.0:
        c = f * pr / pp
        for k in range(p.size):
            rate[k] -= c * p[k]
        return True
    return False


@njit
def robust_law_step(est, chi, eta, s, est_max, est_min, dt, kind, leak, est0, eps):
    """One step of a mass / inertia slice (Eqs. (31), (32)) with the remedy ``kind``.

    est, chi, eta, s, est_max, est_min, dt : as :func:`adaptive_slice.switching_law_step`
    kind  : NONE | PROJECTION | SIGMA | E_MOD
    leak  : the leak rate [1/s] (:func:`leak_rate`; sigma and e_mod)
    est0  : the prior (the reference model m0' or J0'^[j])
    eps   : projection boundary layer [-]
    returns (est_next, case): cases 1, 2 as the paper's (chi > 0, chi <= 0), 3 = the
    bound acts (the printed case 3, or the projection's boundary layer)."""
    if kind == PROJECTION:
        theta = 1.0 / est
        lo, hi = 1.0 / est_max, 1.0 / est_min
        rate, active = projected_scalar_rate(theta, chi / eta, lo, hi, eps)
        theta = min(max(theta + dt * rate, lo), hi)
        case = 3 if active else (1 if chi > 0.0 else 2)
        return 1.0 / theta, case
    if kind == SIGMA or kind == E_MOD:
        return switching_law_step(est, chi, eta, s, est_max, est_min, dt, leak, est0)
    return switching_law_step(est, chi, eta, s, est_max, est_min, dt)


@njit
def robust_weight_step(W, drive, h, gamma, r, dt, kind, leak, eps):
    """One step of an RBF slice's weights (Eqs. (37), (38)) with the remedy ``kind``,
    in place; W' = gamma drive h (+ remedy), then the ball ||W|| <= r.
    returns ||W|| after the step (kind NONE: :func:`rbf_slice.weight_step`, bit for bit)."""
    if kind == NONE:
        return weight_step(W, drive, h, gamma, r, dt)
    l = W.size
    rate = gamma * drive * h            # (l,) printed rate
    if kind == PROJECTION:
        project_ball_rate(W, rate, r, eps)
    elif kind == SIGMA or kind == E_MOD:
        for k in range(l):
            rate[k] -= leak * W[k]
    for k in range(l):
        W[k] += dt * rate[k]
    return clamp_ball(W, r)


@njit
def robust_vector_step(p, rate, dt, kind, leak, radius, eps):
    """One step of an integral term (Eqs. (26), (27)) p' = rate (+ remedy), in place;
    ``rate`` is overwritten. kind NONE: the printed explicit Euler (no bound), bit for bit;
    PROJECTION: Proj on the ball ||p|| <= radius and the clamp."""
    if kind == PROJECTION:
        project_ball_rate(p, rate, radius, eps)
    elif kind == SIGMA or kind == E_MOD:
        for k in range(p.size):
            rate[k] -= leak * p[k]
    for k in range(p.size):
        p[k] += dt * rate[k]
    if kind == PROJECTION:
        clamp_ball(p, radius)
