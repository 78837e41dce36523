"""The plant's side of one control period in compiled code: the command hold, an
all-taut period of the plant with its outputs, and the run's limits - the compiled
twins of :class:`cable_sim.scheduler.CommandHold`, :meth:`cable_sim.plant.Plant.step`
(+ :meth:`~cable_sim.plant.Plant.outputs`) and :meth:`cable_sim.limits.LimitMonitor.check`,
for the ROS-free loop's compiled path (sanm_bringup.analysis.loop_kernel, which calls
them every period; tests/sanm_bringup/test_loop_kernel.py holds that path equal to the
readable loop, sanm_bringup.analysis.numpy_loop).

What they leave to the readable code (by returning a status, nothing of the part
changed): a period in which a cable's mode changes (:data:`EVENT`: Plant.step's
hybrid path locates the event), a state that is not finite (:data:`NON_FINITE`), and
the lines: a rejected command's warning, a limit's detail (LimitMonitor.check says it
again from the same values).

Units and frames as in the readable twins: f (n,) thrust [N], M (n, 3) moment
[N m, quadrotor body], times [s], tensions [N], positions [m, inertial].
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sanm_common.reference import reference_to

from ._jit import njit
from .dynamics import eval_kernel, quad_kinematics_kernel
from .integrators import integrate_kernel, invariant_errors

#: :func:`taut_period`'s results
DONE, EVENT, NON_FINITE = 0, 1, 2
#: :func:`limit_hit`'s results (0: none): the first passed, in LimitMonitor.check's order
COLLISION, MAX_TENSION, SATURATION = 1, 2, 3

#: the plant's scalars an all-taut period moves (Plant's attributes of the same names, but
#: t, k: Plant.t [s], Plant.k; slack_ever 0/1): :meth:`Plant.period_state` /
#: :meth:`Plant.set_period_state` carry them between the object and a record
PERIOD_STATE = np.dtype([("t", "f8"), ("k", "i8"), ("tmin_step", "f8"), ("tmin_run", "f8"),
                         ("slack_ever", "i8"), ("max_q_error", "f8"), ("max_R_error", "f8")])


class PlantArrays(NamedTuple):
    """What :func:`taut_period` works on: the plant's own arrays (Plant._z, _taut, its
    kernels' constants and scratch records, params.rho, params.l) and the period's."""
    z: np.ndarray           # (18 + 24 n,) the hybrid state (cable_sim.state), in place
    taut: np.ndarray        # (n,) int64 cable modes (all 1 here)
    constants: np.ndarray   # the record of cable_sim.dynamics.plant_constants
    work: np.ndarray        # derivative_dtype record: the integrator's scratch
    deriv: np.ndarray       # derivative_dtype record: the outputs' evaluation (tensions)
    zprev: np.ndarray       # (18 + 24 n,) scratch
    zc: np.ndarray          # (18 + 24 n,) scratch: the period's trial state
    rho: np.ndarray         # (n, 3) params.rho [m, payload body]
    l: np.ndarray           # (n,) params.l [m]
    xq: np.ndarray          # (n, 3) quadrotor positions [m, I] after the period
    vq: np.ndarray          # (n, 3) their velocities [m/s, I]
    f: np.ndarray           # (n,) the command applied in the last period (clipped) [N]
    M: np.ndarray           # (n, 3) [N m]
    state: np.ndarray       # a record of PERIOD_STATE


class HoldArrays(NamedTuple):
    """CommandHold's arrays (its own: f (n,) [N], M (n, 3) [N m], step (n,) int64), this
    period's commands offered to it (f_in, M_in) and ``flags`` (n,) int64: 1 where one was
    rejected."""
    f: np.ndarray
    M: np.ndarray
    step: np.ndarray
    f_in: np.ndarray
    M_in: np.ndarray
    flags: np.ndarray


@njit
def hold_commands(k, max_thrust, max_moment, hold):
    """CommandHold.accept for every vehicle in order, step ``k``, of the commands
    hold.f_in, hold.M_in: one that is not finite, has |f| > max_thrust [N] or a moment
    component beyond max_moment [N m] is rejected (flags[i] = 1, the held one kept); the
    others are held. Returns the number rejected."""
    rejected = 0
    M_new = hold.M_in
    for i in range(hold.f_in.shape[0]):
        f = hold.f_in[i]
        ok = np.isfinite(f)
        big = 0.0
        for r in range(3):
            m = M_new[i, r]
            if not np.isfinite(m):
                ok = False
            elif abs(m) > big:
                big = abs(m)
        if ok and (abs(f) > max_thrust or big > max_moment):
            ok = False
        if ok:
            hold.f[i] = f
            for r in range(3):
                hold.M[i, r] = M_new[i, r]
            hold.step[i] = max(hold.step[i], k)
            hold.flags[i] = 0
        else:
            rejected += 1
            hold.flags[i] = 1
    return rejected


@njit
def taut_period(f_held, M_held, tables, h, nsub, thrust_range, p):
    """Plant.step of a period whose cables are all taut at its start and stay so, then
    Plant.outputs' evaluation: the commands f_held (n,) [N] (applied clipped to
    thrust_range (2,) [N]), M_held (n, 3) [N m] held over ``nsub`` physics steps of ``h``
    [s], the disturbances ``tables`` (the period's rows of the plant's schedule and its
    end). On DONE the plant's arrays ``p`` (PlantArrays) hold the new state, p.deriv the
    outputs' evaluation (tensions), p.xq / p.vq the quadrotors, p.state the scalars as
    Plant.step and Plant.outputs leave them; on EVENT or NON_FINITE nothing changed."""
    n = f_held.shape[0]
    f = np.empty(n)
    M = np.empty((n, 3))
    lo, hi = thrust_range[0], thrust_range[1]
    for i in range(n):
        f[i] = min(max(f_held[i], lo), hi)
        for r in range(3):
            M[i, r] = M_held[i, r]
    zc = p.zc
    zc[:] = p.z
    code, tmin = integrate_kernel(zc, p.taut, h, 0, nsub, f, M, tables, p.constants, p.work, p.zprev, True)
    if code >= 0:
        return EVENT
    for j in range(zc.shape[0]):
        if not np.isfinite(zc[j]):
            return NON_FINITE
    p.z[:] = zc
    s = p.state[0]
    S = p.z.shape[0] - 6 * n                     # the flat state's length (cable_sim.state)
    eq, eR = invariant_errors(p.z[:S], n)
    s.max_q_error = max(s.max_q_error, eq)
    s.max_R_error = max(s.max_R_error, eR)
    p.f[:] = f
    p.M[:, :] = M
    s.t = s.t + nsub * h
    s.k += 1
    s.tmin_step = tmin
    s.tmin_run = min(s.tmin_run, tmin)
    if tmin < 0.0:
        s.slack_ever = 1
    # Plant.outputs: the state now, the table's last row (the period's end = now)
    eval_kernel(p.z, p.taut, f, M, tables, tables.shape[0] - 1, p.constants, p.deriv)
    quad_kinematics_kernel(p.z, p.taut, p.rho, p.l, p.xq, p.vq)
    T = p.deriv[0].tension
    tnow = np.inf
    for i in range(n):
        tnow = min(tnow, T[i])
    s.tmin_run = min(s.tmin_run, tnow)
    if tnow < 0.0:
        s.slack_ever = 1
    return DONE


@njit
def limit_hit(xq, T, f, dt, limits, out_of_range):
    """LimitMonitor.check after a period (no position bound): the first limit passed, in
    its order (COLLISION: two quadrotors (xq (n, 3) [m]) closer than
    limits.collision_distance; MAX_TENSION: a tension T (n,) [N] above limits.max_tension;
    SATURATION: a commanded thrust f (n,) [N] outside limits.thrust_range for longer than
    limits.saturation_time [s]), or 0. ``out_of_range`` (n,) [s] the saturation clocks,
    advanced by ``dt`` [s] in place only when no limit was passed (LimitMonitor.check then
    says the limit, clocks included, from the same values). ``limits`` a record of
    collision_distance, max_tension, saturation_time, thrust_range (2,)."""
    c = limits[0]
    n = xq.shape[0]
    best = np.inf
    for i in range(n):                           # np.triu_indices(n, 1)'s order
        for j in range(i + 1, n):
            d = np.sqrt((xq[i, 0] - xq[j, 0]) ** 2 + (xq[i, 1] - xq[j, 1]) ** 2 + (xq[i, 2] - xq[j, 2]) ** 2)
            best = min(best, d)
    if best < c.collision_distance:
        return COLLISION
    for i in range(n):
        if T[i] > c.max_tension:
            return MAX_TENSION
    lo, hi = c.thrust_range[0], c.thrust_range[1]
    clocks = np.empty(n)
    for i in range(n):
        clocks[i] = out_of_range[i] + dt if (f[i] < lo or f[i] > hi) else 0.0
        if clocks[i] > c.saturation_time:
            return SATURATION
    out_of_range[:] = clocks
    return 0


@njit
def within_limits(xq, T, f, dt, limits, out_of_range, bound, t, x0, ref_c, max_err):
    """LimitMonitor.check's common case compiled: no limit passed (True; the saturation
    clocks advanced) or one was (False; nothing changed: the readable check then says
    which). The position bound ||x0 - x0d(t)|| <= max_err [m] when ``bound`` (x0 (3,)
    [m, inertial]; x0d from ``ref_c``, Reference.kernel_constants, at t [s]; an undefined
    reference: False), then :func:`limit_hit`'s collision, tension and saturation."""
    if bound:
        P, R, W, Wd = np.empty((5, 3)), np.empty((3, 3)), np.empty(3), np.empty(3)
        if reference_to(t, ref_c, P, R, W, Wd) != 0:
            return False
        e = np.sqrt((x0[0] - P[0, 0]) ** 2 + (x0[1] - P[0, 1]) ** 2 + (x0[2] - P[0, 2]) ** 2)
        if not e <= max_err:
            return False
    return limit_hit(xq, T, f, dt, limits, out_of_range) == 0
