"""Fixed-step explicit Runge-Kutta integration on the plant's manifold.

Methods (Butcher tableaus below):

* ``'ode3'`` - Bogacki-Shampine 3rd order (P. Bogacki, L. F. Shampine,
  Appl. Math. Lett. 2(4), 1989), the fixed-step solver of the paper's
  Simulink runs (Sec. 5, "ODE3 Bogacki-Shampine"): 3 derivative evaluations
  per step (the 4th, FSAL stage only serves the error estimate of the
  variable-step ode23 and is not used here).
* ``'rk4'`` - classic 4th order Runge-Kutta: 4 evaluations per step.

The state is integrated in its embedding (R as 9 numbers, q as 3) and
re-projected after every step: R0, R_i onto SO(3) (polar factor, by
Newton-Schulz iteration - the same matrix as the SVD projection of
``sanm_common.so3.project_so3`` for a nearly orthogonal input), q_i onto S^2,
and the component of omega_i along q_i removed (the kernels
``sanm_common.so3.polar_in_place`` and ``unit_and_tangent_in_place``, which the
ground station's predictor calls too). The projection error is
of the order of the local truncation error, so the method order is kept.

Inputs are held (zero-order hold) over the step; disturbances are given as
a table with one row per stage evaluation, at times ``t_k + c_j h``
(see :func:`stage_times`).

Numba: kernels are ``@njit(cache=True)`` (see :mod:`cable_sim.dynamics`).
"""
from __future__ import annotations

import numpy as np

from .disturbances import Disturbances, as_table, table_dtype
from .dynamics import (derivative_dtype, eval_kernel, hybrid_of, njit, plant_constants,
                       refresh_slack_kernel)
from sanm_common import records
from sanm_common.so3 import polar_in_place, unit_and_tangent_in_place
from .params import PlantParams
# the Butcher tableaus live in .tableaus (dynamics reads them too: no import cycle)
from .state import OR0, vehicle_offsets
from .tableaus import TABLEAUS, Tableau  # noqa: F401 (re-exported)


#: a slack cable is past its length when d_i - l_i > GAP_TOL l_i (rounding of |C_i - x_i|
#: right after a taut -> slack switch, where d_i = l_i, stays far below it)
GAP_TOL = 1e-12


def stage_nodes(method: str) -> np.ndarray:
    """c_j of the method (fractions of the step at which stages are evaluated)."""
    return TABLEAUS[method][2]


def stage_times(t: float, h: float, nsteps: int, method: str) -> np.ndarray:
    """(nsteps*stages,) times t + (k + c_j) h of every stage evaluation, in
    the row order the kernels read the disturbance table."""
    c = stage_nodes(method)
    return (t + (np.arange(nsteps)[:, None] + c[None, :]) * h).reshape(-1)


@njit(cache=True)
def reproject_kernel(y, n):
    """Project the flat state onto SO(3) x S^2 (in place); see module docstring (the
    kernels of sanm_common.so3, shared with the ground station's predictor)."""
    polar_in_place(y, OR0)
    oq, ow, oR, _, _, _ = vehicle_offsets(n)
    for i in range(n):
        polar_in_place(y, oR + 9 * i)
        unit_and_tangent_in_place(y, oq + 3 * i, ow + 3 * i)


@njit(cache=True)
def crossed_kernel(taut, T, gap, l):
    """True when an event function of this evaluation has crossed (docs/equations.md
    §P4): a taut cable's tension T_i < 0, or a slack cable longer than its length,
    l_i - d_i < -GAP_TOL l_i (``gap`` = l_i - d_i, :func:`cable_sim.dynamics.eval_kernel`)."""
    for i in range(taut.shape[0]):
        if taut[i] != 0:
            if T[i] < 0.0:
                return True
        elif gap[i] < -GAP_TOL * l[i]:
            return True
    return False


@njit(cache=True)
def integrate_kernel(y, taut, h, k0, nsteps, f, M, tables, constants, work, yprev, detect):
    """Advance the hybrid state y (in place, cable_sim.state) through the fixed steps
    k0 .. nsteps-1 of size h [s] with f (n,) [N], M (n,3) [N m] held and the cable
    modes ``taut`` (n,) fixed, by the method whose tableau the plant record
    ``constants`` holds (cable_sim.dynamics.constants_dtype).

    ``tables``: a disturbance table (cable_sim.disturbances.as_table) of
    nsteps*S + 1 records: row k*S + j is stage j of step k (S stages), the last the
    disturbances at the end of the last step. Every step's end is evaluated (it is
    stage 0 of the next step, so it costs one evaluation per call): with ``detect``,
    the kernel stops at the first event (:func:`crossed_kernel`). Returns (code, tmin):
    code -1 when every step ran; 2k when the state at the start of step k (y) already
    has a taut cable in tension < 0 (nothing of step k was integrated); 2k+1 when step
    k crossed an event (y its end, ``yprev`` its start). tmin [N] is the smallest
    tension of the step boundaries passed (a boundary where an event crossed is not). ``work``: a record of
    dynamics.derivative_dtype, left holding the last boundary's evaluation."""
    c = constants[0]
    tabA, tabB, l, rho = c.tab_A, c.tab_b, c.l, c.rho
    S = tabB.shape[0]
    N = y.shape[0]
    n = f.shape[0]
    K = np.empty((S, N))
    ys = np.empty(N)
    o = work[0]
    T, gap = o.tension, o.gap
    eval_kernel(y, taut, f, M, tables, k0 * S, constants, work)
    tmin = np.inf
    if detect and crossed_kernel(taut, T, gap, l):
        return 2 * k0, tmin
    for i in range(n):
        tmin = min(tmin, T[i])
    dy = o.dy
    for p in range(N):
        K[0, p] = dy[p]
    for k in range(k0, nsteps):
        for p in range(N):
            yprev[p] = y[p]
        for j in range(1, S):
            for p in range(N):
                s = y[p]
                for q in range(j):
                    s += h * tabA[j, q] * K[q, p]
                ys[p] = s
            eval_kernel(ys, taut, f, M, tables, k * S + j, constants, work)
            for p in range(N):
                K[j, p] = dy[p]
        for p in range(N):
            s = 0.0
            for j in range(S):
                s += tabB[j] * K[j, p]
            y[p] += h * s
        reproject_kernel(y, n)
        refresh_slack_kernel(y, taut, rho)
        # the end of step k = stage 0 of step k + 1 (or the last row: the end of the call)
        eval_kernel(y, taut, f, M, tables, (k + 1) * S, constants, work)
        if detect and crossed_kernel(taut, T, gap, l):
            return 2 * k + 1, tmin
        for i in range(n):
            tmin = min(tmin, T[i])
        for p in range(N):
            K[0, p] = dy[p]
    return -1, tmin


@njit(cache=True)
def invariant_errors(y, n):
    """(max over i of | |q_i| - 1 |, max over R0, R_i of max |R^T R - I|) of the flat
    state y: how far the re-projection lets the state drift off S^2 and SO(3)."""
    oq, _, oR, _, _, _ = vehicle_offsets(n)
    eq = 0.0
    for i in range(n):
        a = oq + 3 * i
        eq = max(eq, abs(np.sqrt(y[a] ** 2 + y[a + 1] ** 2 + y[a + 2] ** 2) - 1.0))
    eR = 0.0
    for k in range(n + 1):
        base = OR0 if k == 0 else oR + 9 * (k - 1)
        for r in range(3):
            for c in range(3):
                s = 0.0
                for j in range(3):
                    s += y[base + 3 * j + r] * y[base + 3 * j + c]
                eR = max(eR, abs(s - (1.0 if r == c else 0.0)))
    return eq, eR


def zero_tables(rows: int, n: int) -> np.ndarray:
    """A disturbance table of zeros (``rows`` stage evaluations)."""
    return records.table(table_dtype(n), rows)


def integrate(y: np.ndarray, h: float, nsteps: int, f: np.ndarray, M: np.ndarray,
              tables: Disturbances | None, params: PlantParams,
              method: str | None = None, taut=None) -> float:
    """Advance a state IN PLACE by nsteps steps of h [s] with f (n,), M (n,3) held
    and the cable modes fixed (no events: Plant.step locates them): y the flat state
    (18+18n,, every cable taut) or, with ``taut`` (n,), the hybrid state
    (cable_sim.state). tables: disturbance tables as from
    :meth:`DisturbanceModel.tables` at :func:`stage_times` (None: none); their rows
    stand for the end of the last step too (the last row repeated). method defaults
    to ``params.integrator``. Returns the minimum tension over the step boundaries
    [N]. Inputs are trusted (see Plant.step)."""
    method = params.integrator if method is None else method
    tab = TABLEAUS[method]
    rows = nsteps * tab.b.size
    if tables is None:
        tables = zero_tables(rows + 1, params.n)
    else:
        t = as_table(Disturbances(*tables), params.n)
        tables = np.concatenate([t, t[-1:]])
    z, tt = (hybrid_of(y, params) if taut is None
             else (y, np.asarray(taut, dtype=np.int64)))
    work = records.record(derivative_dtype(params.n))
    _, tmin = integrate_kernel(z, tt, float(h), 0, int(nsteps), f, M, tables,
                               plant_constants(params, tab), work, np.empty_like(z), False)
    if taut is None:
        y[:] = z[:y.size]
    return tmin
