"""The plant simulator object: parameters + state + disturbances + integrator.

``Plant.step(t, f, M, period)`` integrates one control period [s] (an
integer multiple of ``params.physics_dt``) with the commands held
(zero-order hold) and the disturbances evaluated at every stage time.
The cables are unilateral (docs/equations.md §P): a physics step in which a
cable's mode changes (a taut cable's tension would go below zero, a slack
one reaches its length) is split at the event's time, located to
``EVENT_TIME_TOL``; the switch or the impact (cable_sim.hybrid) is applied
there and the step goes on from it.
Commands are validated first: a wrong shape or a NaN/inf raises
InputRejected and leaves the plant untouched (the node holds its last
valid command). ``outputs()`` gives what a node publishes.

Inputs: f (n,) thrust along R_i e3 [N], applied clipped to
``params.thrust_range`` (what the rotors can produce); M (n,3) moment [N m,
quadrotor body]. Time t [s] is the simulation time at the start of the period.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from sanm_common.config import readonly, section
from sanm_common.errors import ConfigError, InputRejected

from .disturbances import Disturbances, DisturbanceModel, DisturbanceSchedule, row_of
from sanm_common import records

from . import hybrid
from .dynamics import derivative_dtype, eval_kernel, lengths_kernel, plant_constants, quad_kinematics_kernel
from .initial import state_on_reference
from .integrators import (GAP_TOL, integrate_kernel, invariant_errors, stage_times, zero_tables,
                          TABLEAUS)
from .params import PlantParams
from .period_kernel import PERIOD_STATE, PlantArrays
from .state import PlantState, hybrid_size, state_size

# a period counts as a multiple of physics_dt when within this relative
# distance of one (periods are computed from rates, e.g. 1/400 s)
_PERIOD_RTOL = 1e-9
#: [s] an event is located to this (the bracket around its time; docs/equations.md §P4)
EVENT_TIME_TOL = 1e-11
#: more mode changes than this in one physics step end the run (a chattering model)
MAX_EVENTS_PER_STEP = 64
#: a slack vehicle closer than this fraction of l_i to its attachment point ends the run
#: (the cable direction is undefined at d_i = 0)
MIN_LENGTH_FRACTION = 1e-3


class PlantDiverged(RuntimeError):
    """The integration produced a non-finite state (the step was rejected)."""


class _Tally:
    """What the cables did in one period: impulses (n,) [N s], slack time (n,) [s] (None
    until there is one: a period of taut cables allocates nothing), taut -> slack switches;
    and the event log when the plant keeps one."""

    def __init__(self, log: list | None):
        self.impulse = None
        self.slack_time = None
        self.episodes = 0
        self.max_impulse = 0.0
        self.log = log

    def slack_for(self, dt: float, taut: np.ndarray) -> None:
        """``dt`` [s] passed with the modes ``taut``."""
        if self.slack_time is None:
            self.slack_time = np.zeros(taut.size)
        self.slack_time += dt * (taut == 0)

    def impact(self, P: np.ndarray) -> None:
        self.impulse = P.copy() if self.impulse is None else self.impulse + P
        self.max_impulse = max(self.max_impulse, float(P.max()))


class Plant:
    """Simulated cable-suspended payload transport system (true plant)."""

    def __init__(self, params: PlantParams, state: PlantState | None = None,
                 disturbances: DisturbanceModel | None = None, t: float = 0.0,
                 control_period: float | None = None) -> None:
        self.params = params
        self.disturbances = DisturbanceModel.none(params.n) if disturbances is None else disturbances
        if self.disturbances.n != params.n:
            raise ValueError("disturbance model is for a different number of quadrotors")
        self.control_period = params.physics_dt if control_period is None else control_period
        try:
            self._substeps(self.control_period)
        except InputRejected as exc:
            raise ConfigError(f"control_period: {exc}") from None
        n = params.n
        self._tab = TABLEAUS[params.integrator]
        self._nsub = self._substeps(self.control_period)
        self._zero_tabs: dict[int, tuple] = {}
        self._f = np.zeros(n)
        self._M = np.zeros((n, 3))
        # the kernels' constants record and output buffers, once
        self._constants = plant_constants(params, self._tab)
        self._deriv = records.record(derivative_dtype(n))            # outputs_view's
        self._work = records.record(derivative_dtype(n))             # the integrator's scratch
        d = self._deriv[0]
        self._dy, self._T, self._acc, self._xdd = d["dy"], d["tension"], d["acc"], d["xdd"]
        self._xq = np.empty((n, 3))
        self._vq = np.empty((n, 3))
        self._zprev = np.empty(hybrid_size(n))
        self._zero_n = readonly(np.zeros(n))
        self._d = np.empty(n)                # lengths d_i [m] and rates [m/s] (lengths_kernel)
        self._d_rate = np.empty(n)
        self._S = state_size(n)
        self._zc = np.empty(hybrid_size(n))       # the compiled period's trial state
        self._period = records.record(PERIOD_STATE)
        self._period_arrays: PlantArrays | None = None     # period_arrays' (while its arrays are the plant's)
        #: a list of the cable events (dicts, see :meth:`_log`) when not None (tests, studies)
        self.event_log: list | None = None
        if state is None:   # payload at rest at the origin, cables as planned
            z = np.zeros(3)
            state = state_on_reference(params, z, z, z, np.eye(3), z, z)
        self.reset(state, t)

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any], state: PlantState | None = None,
                    t: float = 0.0, control_period: float | None = None) -> "Plant":
        """Plant from a scenario dict with a ``plant`` and an optional
        ``disturbances`` section."""
        params = PlantParams.from_dict(section(cfg, "plant"))
        dist = DisturbanceModel.from_dict(cfg.get("disturbances"), params.n)
        return cls(params, state, dist, t, control_period)

    # -- state ---------------------------------------------------------------
    def reset(self, state: PlantState, t: float = 0.0) -> None:
        """Set the state (validated, re-projected) and the time [s]."""
        n = self.params.n
        st = state.copy().validate(n).reproject()
        self._z = st.hybrid(self.params)
        self._y = self._z[:self._S]
        self._taut = st.taut.astype(np.int64)
        self._all_taut = bool(st.all_taut)
        self.t = float(t)
        self.k = 0                   # control periods since reset (the schedule's index)
        self._tmin_step = np.inf
        self._tmin_run = np.inf
        self._slack_ever = not st.all_taut
        #: since reset: taut -> slack switches, slack time per cable [s], largest impulse [N s]
        self.slack_episodes = 0
        self.slack_time = np.zeros(n)
        self.max_impulse = 0.0
        self.n_events = 0
        self._impulse = np.zeros(n)          # of the last period, per cable [N s]
        #: the largest | |q_i| - 1 | and max |R^T R - I| (R0, R_i) after any step since reset
        self.max_q_error, self.max_R_error = invariant_errors(self._y, n)
        self._schedule = None if self.disturbances.is_zero else DisturbanceSchedule(
            self.disturbances, self.t, self.params.physics_dt, self._nsub, self._tab.c)
        self._on_grid = True         # t is t_k of the schedule's grid

    @property
    def state(self) -> PlantState:
        """A copy of the current state (with the cable modes, lengths and rates)."""
        return PlantState.from_hybrid(self._z, self._taut, self.params)

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return self._nsub

    @property
    def state_view(self) -> np.ndarray:
        """The current flat state itself (no copy; read only: the next step replaces it).
        A slack cable's q_i, omega_i are its geometry's (cable_sim.state)."""
        return self._y

    @property
    def state_vector(self) -> np.ndarray:
        """A copy of the current flat state (layout: :mod:`cable_sim.state`; the cable
        modes and a slack vehicle's own state are in :attr:`state`)."""
        return self._y.copy()

    @property
    def hybrid_view(self) -> np.ndarray:
        """The hybrid state the plant integrates (cable_sim.state; read only)."""
        return self._z

    @property
    def taut(self) -> np.ndarray:
        """(n,) bool: cable i taut now."""
        return self._taut != 0

    # -- stepping ------------------------------------------------------------
    def _substeps(self, period: float) -> int:
        dt = self.params.physics_dt
        try:
            k = float(period) / dt
        except (TypeError, ValueError):
            raise InputRejected(f"control period must be a number, got {period!r}") from None
        kr = round(k) if np.isfinite(k) else 0
        if kr < 1 or abs(k - kr) > _PERIOD_RTOL * max(kr, 1):
            raise InputRejected(
                f"control period {period!r} s is not a positive multiple of physics_dt {dt} s")
        return int(kr)

    def _check_command(self, f, M) -> tuple[np.ndarray, np.ndarray]:
        n = self.params.n
        try:
            f = np.array(f, dtype=np.float64)
            M = np.array(M, dtype=np.float64)
        except (TypeError, ValueError):
            raise InputRejected("command must be numeric") from None
        if f.shape != (n,):
            raise InputRejected(f"thrusts f must have shape ({n},), got {f.shape}")
        if M.shape != (n, 3):
            raise InputRejected(f"moments M must have shape ({n}, 3), got {M.shape}")
        if not (np.isfinite(f).all() and np.isfinite(M).all()):
            raise InputRejected("command contains NaN or inf")
        return f, M

    def _tables(self, t: float, nsub: int, on_grid: bool) -> np.ndarray:
        """The disturbance table (disturbances.as_table) of a period's stage evaluations
        and, in its last row, of the period's end (integrators.integrate_kernel)."""
        rows = nsub * self._tab.b.size + 1
        if self.disturbances.is_zero:
            return self._zeros(rows)
        if on_grid:
            return self._schedule.tables(self.k, end=True)
        times = np.append(stage_times(t, self.params.physics_dt, nsub, self.params.integrator),
                          t + nsub * self.params.physics_dt)
        return self.disturbances.table(times)

    def _zeros(self, rows: int) -> np.ndarray:
        if rows not in self._zero_tabs:
            self._zero_tabs[rows] = zero_tables(rows, self.params.n)
        return self._zero_tabs[rows]

    def step(self, t: float, f, M, period: float | None = None) -> None:
        """Integrate one control period [s] (default ``control_period``)
        from time t [s] with f (n,) [N], M (n,3) [N m] held.

        Raises InputRejected for a bad command or period (plant untouched),
        PlantDiverged if the result is not finite, or the cable model cannot go on
        (a vehicle at its attachment point, a chattering mode) (plant untouched)."""
        f, M = self._check_command(f, M)
        lo, hi = self.params.thrust_range               # what the rotors can produce (§P7)
        np.minimum(np.maximum(f, lo, out=f), hi, out=f)  # (f is _check_command's own copy)
        nsub = self._nsub if period is None else self._substeps(period)
        t = float(t)
        # on the control grid (the normal case) the disturbances come from the schedule
        on_grid = self._on_grid and nsub == self._nsub and t == self.t
        tabs = self._tables(t, nsub, on_grid)
        z = self._z.copy()
        tally = None
        if self._all_taut:
            # every cable taut: one kernel call for the period; only a period with an event
            # (rare) goes the general way below, from the start again
            code, tmin = integrate_kernel(z, self._taut, self.params.physics_dt, 0, nsub, f, M, tabs,
                                          self._constants, self._work, self._zprev, True)
            taut, all_taut = self._taut, True
            if code >= 0:
                z = self._z.copy()
                tally = _Tally(self.event_log)
        if tally is not None or not self._all_taut:
            taut = self._taut.copy()
            tally = tally or _Tally(self.event_log)
            tmin, all_taut = self._integrate(z, taut, t, nsub, f, M, tabs, tally)
        if not np.isfinite(z).all():
            raise PlantDiverged(f"plant state became non-finite in the step from t = {t} s")
        if not all_taut and lengths_kernel(z, taut, self.params.rho, self.params.l, self._d,
                                           self._d_rate) < MIN_LENGTH_FRACTION:
            i = int(np.argmin(np.where(taut == 0, self._d / self.params.l, np.inf)))
            raise PlantDiverged(f"quad{i + 1} reached its cable's attachment point "
                                f"(d = {self._d[i]:.3g} m) in the step from t = {t} s")
        self._z, self._taut, self._all_taut = z, taut, all_taut
        self._y = z[:self._S]
        eq, eR = invariant_errors(self._y, self.params.n)
        self.max_q_error, self.max_R_error = max(self.max_q_error, eq), max(self.max_R_error, eR)
        self._f, self._M = f, M
        self.t = t + nsub * self.params.physics_dt
        if on_grid:
            self.k += 1
        self._on_grid = on_grid
        self._tmin_step = tmin
        self._tmin_run = min(self._tmin_run, tmin)
        if tally is None:                  # the all-taut period: nothing happened to the cables
            self._slack_ever = self._slack_ever or tmin < 0.0
            self._impulse = self._zero_n
            return
        self._slack_ever = self._slack_ever or tmin < 0.0 or not all_taut or tally.episodes > 0
        self._impulse = self._zero_n if tally.impulse is None else tally.impulse
        if tally.slack_time is not None:
            self.slack_time = self.slack_time + tally.slack_time
        self.slack_episodes += tally.episodes
        self.max_impulse = max(self.max_impulse, tally.max_impulse)

    # -- the hybrid integration ------------------------------------------------
    def _integrate(self, z, taut, t, nsub, f, M, tabs, tally: _Tally) -> tuple[float, bool]:
        """Advance z through the period's nsub physics steps of the grid t + k h, through
        every cable event; returns (the smallest tension at the step boundaries [N],
        every cable taut at the end)."""
        h, S = self.params.physics_dt, self._tab.b.size
        k, tmin, all_taut = 0, np.inf, self._all_taut
        while k < nsub:
            code, tm = integrate_kernel(z, taut, h, k, nsub, f, M, tabs, self._constants,
                                        self._work, self._zprev, True)
            tmin = min(tmin, tm)
            stop = nsub if code < 0 else code // 2
            if not all_taut:
                tally.slack_for((stop - k) * h, taut)
            if code < 0:
                break
            all_taut = False                       # (recomputed below, after the events)
            if code % 2 == 0:                      # a taut cable in tension < 0 at the step's start
                tmin = min(tmin, self._settle(z, taut, t + stop * h, f, M, tabs[stop * S:stop * S + 1],
                                              tally))
                k = stop
                continue
            z[:] = self._zprev                     # the step crossed an event: split it
            tmin = min(tmin, self._event_step(z, taut, t + stop * h, h, f, M,
                                              tabs[stop * S:(stop + 1) * S + 1], tally))
            k = stop + 1
        if not all_taut:
            all_taut = bool(taut.all())
        return tmin, all_taut

    def _sub_table(self, t0: float, s: float, tau: float, h: float, grid: np.ndarray,
                   row0: np.ndarray) -> np.ndarray:
        """The table of the sub-step [t0 + s, t0 + s + tau] of the physics step [t0, t0 + h]:
        its stages and its end. The whole step (s = 0, tau = h) is the grid's own rows
        ``grid``; a sub-step that ends the step ends on the grid's last row; stage 0 is
        ``row0`` (the row its start was settled with)."""
        S = self._tab.b.size
        if s == 0.0 and tau == h:
            return grid
        if self.disturbances.is_zero:
            return self._zeros(S + 1)
        end = s + tau >= h
        times = np.append((t0 + s) + self._tab.c * tau, t0 + (s + tau))
        tab = self.disturbances.table(times[:S] if end else times)
        if end:
            tab = np.concatenate([tab, grid[S:]])
        tab[:1] = row0
        return tab

    def _phi(self, taut) -> float:
        """The event function of the work record's evaluation (integrators.crossed_kernel):
        min over cables of T_i / (m_i g) (taut) and (l_i - d_i + GAP_TOL l_i) / l_i (slack);
        < 0 exactly when an event has crossed."""
        w, p = self._work[0], self.params
        v = np.where(taut != 0, w["tension"] / (p.m * max(p.g, 1.0)), (w["gap"] + GAP_TOL * p.l) / p.l)
        return float(np.min(v))

    def _trial(self, z0, taut, f, M, tau, tab):
        """One sub-step of size tau [s] from z0 with the table tab: (code, tmin, state, event function)."""
        zt = z0.copy()
        code, tm = integrate_kernel(zt, taut, tau, 0, 1, f, M, tab, self._constants, self._work,
                                    self._zprev, True)
        return code, tm, zt, self._phi(taut)

    def _event_step(self, z, taut, t0, h, f, M, grid, tally: _Tally) -> float:
        """The physics step [t0, t0 + h] from z, split at each of its events (located to
        EVENT_TIME_TOL by bracketing the event function with the Illinois method, bisecting
        when it stalls); ``grid`` the step's rows of the period's table (and its end)."""
        s, tmin, row0 = 0.0, np.inf, grid[:1]
        for _ in range(MAX_EVENTS_PER_STEP):
            tau = h - s
            tab = self._sub_table(t0, s, tau, h, grid, row0)
            code, tm, zb, fb = self._trial(z, taut, f, M, tau, tab)
            if code == 0:                          # inconsistent at the start: settle, try again
                tmin = min(tmin, self._settle(z, taut, t0 + s, f, M, row0, tally))
                continue
            if code < 0:
                z[:] = zb
                tally.slack_for(tau, taut)
                return min(tmin, tm)
            # bracket [a, b] (fractions of tau): the event function >= 0 at a, < 0 at b
            eval_kernel(z, taut, f, M, row0, 0, self._constants, self._work)
            a, fa, b, tab_b = 0.0, self._phi(taut), 1.0, tab
            side, hist = 0, []
            while (b - a) * tau > EVENT_TIME_TOL:
                hist.append(b - a)
                th = (a * fb - b * fa) / (fb - fa) if fb != fa else 0.5 * (a + b)
                if not (a < th < b) or (len(hist) >= 3 and hist[-1] > 0.5 * hist[-3]):
                    th = 0.5 * (a + b)             # regula falsi stalled: bisect
                tab_t = self._sub_table(t0, s, th * tau, h, grid, row0)
                c2, tm2, zt, ft = self._trial(z, taut, f, M, th * tau, tab_t)
                if not np.isfinite(ft):
                    raise PlantDiverged(f"plant state became non-finite near t = {t0 + s + th * tau} s")
                if c2 != -1:                       # crossed by th
                    b, fb, zb, tm, tab_b = th, ft, zt, tm2, tab_t
                    if side == -1:
                        fa *= 0.5                  # Illinois
                    side = -1
                else:
                    a, fa = th, ft
                    if side == 1:
                        fb *= 0.5
                    side = 1
            tmin = min(tmin, tm)
            tb = tau if b == 1.0 else b * tau
            z[:] = zb
            tally.slack_for(tb, taut)
            s = h if b == 1.0 else s + tb
            row0 = tab_b[-1:]
            tmin = min(tmin, self._settle(z, taut, t0 + s, f, M, row0, tally))
            if s >= h:
                return tmin
        raise PlantDiverged(f"more than {MAX_EVENTS_PER_STEP} cable events in the physics step "
                            f"from t = {t0} s: the cable modes chatter")

    def _settle(self, z, taut, t_ev, f, M, row, tally: _Tally) -> float:
        """Make the modes consistent at this instant (time t_ev [s], disturbances ``row``),
        in place: every slack cable past its length comes taut in one impact (hybrid.impact,
        with the slack ones within hybrid.NEAR_TOL of theirs and closing); then, while a
        taut cable's tension is < 0, the most negative goes slack (hybrid.to_slack).
        Returns the smallest tension [N] of the settled state."""
        p = self.params
        w = self._work[0]
        for _ in range(4 * p.n + 4):
            # the event functions as the integrator's kernel computes them (crossed_kernel)
            eval_kernel(z, taut, f, M, row, 0, self._constants, self._work)
            slack = taut == 0
            over = slack & (w["gap"] < -GAP_TOL * p.l)
            if over.any():
                rate = hybrid.lengths(z, taut, p)[1]
                hit = over | (slack & (w["gap"] < hybrid.NEAR_TOL * p.l) & (rate > 0.0))
                was = taut.copy()
                before = [] if tally.log is not None else None
                P = hybrid.impact(z, taut, hit, p, before)
                tally.impact(P)
                tally.episodes += int(np.sum((was != 0) & (taut == 0)))
                self.n_events += 1
                if before is not None:
                    tally.log.append({"t": t_ev, "kind": "impact", "cables": np.flatnonzero(hit),
                                      "impulse": P, "before": before[0], "after": (z.copy(), taut.copy())})
                continue
            T = w["tension"]
            neg = (taut != 0) & (T < 0.0)
            if not neg.any():
                return float(T.min())
            i = int(np.argmin(np.where(neg, T, np.inf)))
            hybrid.to_slack(z, taut, i, p)
            tally.episodes += 1
            self.n_events += 1
            if tally.log is not None:
                tally.log.append({"t": t_ev, "kind": "slack", "cables": np.array([i]), "tension": float(T[i]),
                                  "after": (z.copy(), taut.copy())})
        raise PlantDiverged(f"the cable modes did not settle at t = {t_ev} s")

    # -- the compiled period (cable_sim.period_kernel) ------------------------------
    def period_arrays(self) -> PlantArrays | None:
        """The arrays :func:`cable_sim.period_kernel.taut_period` steps this plant on (its
        own, with its scalars copied into ``state``), or None when the next period is not
        one it takes (a cable slack now, or off the control grid: :meth:`step` then). Hand
        the result to :meth:`end_periods` before the plant is used again: a Python step
        replaces the arrays (take them again after one)."""
        if not (self._all_taut and self._on_grid):
            return None
        s = self._period
        s["t"], s["k"], s["tmin_step"], s["tmin_run"] = self.t, self.k, self._tmin_step, self._tmin_run
        s["slack_ever"], s["max_q_error"], s["max_R_error"] = self._slack_ever, self.max_q_error, self.max_R_error
        p = self._period_arrays
        if p is None or p.z is not self._z or p.taut is not self._taut:
            # (kept while the plant's arrays are the same ones: a node takes them every period)
            p = self._period_arrays = PlantArrays(
                self._z, self._taut, self._constants, self._work, self._deriv, self._zprev, self._zc,
                self.params.rho, self.params.l, self._xq, self._vq, self._f.copy(), self._M.copy(), self._period)
        return p

    def next_period_table(self) -> tuple[np.ndarray, np.ndarray]:
        """(table, end): the disturbance table :meth:`step` takes for the next control period
        on the grid (its stage rows and its end: :meth:`period_tables`' rows of it), and the
        end row's floats - what :meth:`outputs_view`'s ``disturbances_flat`` is after that
        period. Views (read only)."""
        tab = self._tables(self.t, self._nsub, True)
        return tab, tab[-1:].view(np.float64)

    def end_periods(self, p: PlantArrays) -> None:
        """The scalars and the held command after the compiled periods on ``p`` (of
        :meth:`period_arrays`; the arrays were stepped in place), as :meth:`step` leaves
        them after an all-taut period."""
        s = p.state
        if int(s["k"][0]) == self.k:
            return                                 # no period was taken
        self.t, self.k = float(s["t"][0]), int(s["k"][0])
        self._tmin_step, self._tmin_run = float(s["tmin_step"][0]), float(s["tmin_run"][0])
        self._slack_ever = bool(s["slack_ever"][0])
        self.max_q_error, self.max_R_error = float(s["max_q_error"][0]), float(s["max_R_error"][0])
        self._f, self._M = p.f.copy(), p.M.copy()
        self._impulse = self._zero_n

    def period_tables(self, k: int) -> tuple[np.ndarray, int, int, int]:
        """(table, first, stride, last): the disturbance table of control periods first ..
        last - 1 around period ``k``, period j's stage rows and its end at (j - first) *
        stride .. + stages + 1 (the rows :meth:`step` takes on the control grid); stride 0
        with no disturbances (one zero table for every period)."""
        rows = self._nsub * self._tab.b.size
        if self.disturbances.is_zero:
            return self._zeros(rows + 1), k, 0, 2 ** 62
        table, first = self._schedule.block_of(k)
        return table, first, rows, first + self._schedule.block

    def hold(self, f, M) -> None:
        """Set the held command (f (n,) [N], M (n,3) [N m]) that :meth:`outputs`
        reports before the first step, e.g. the inputs consistent with the
        initial state (validated like a step's command)."""
        f, self._M = self._check_command(f, M)
        self._f = np.clip(f, *self.params.thrust_range)

    # -- outputs -------------------------------------------------------------
    def _table_now(self) -> np.ndarray:
        """The one-row disturbance table of the current time (a view: read only)."""
        if self.disturbances.is_zero:
            return self._zeros(1)
        if self._on_grid:
            return self._schedule.now(self.k)
        return self.disturbances.table(np.array([self.t]))

    def disturbance_now(self) -> Disturbances:
        """Ground-truth disturbances at the current time."""
        return Disturbances(*(a.copy() for a in row_of(self._table_now(), 0)))

    def outputs(self) -> dict:
        """What a node publishes, at the current state and time, with the
        last applied command held:

        ``t`` [s]; ``tensions`` (n,) [N] (0 for a slack cable); ``min_tension`` [N]
        (now); ``min_tension_step`` [N] over the physics-step boundaries of the last
        period and now; ``min_tension_run`` [N] since reset; ``taut`` (n,) bool;
        ``lengths`` (n,) d_i [m] and ``length_rates`` (n,) [m/s] (l_i and 0 when taut);
        ``impulses`` (n,) [N s] of the impacts in the last period; ``slack`` (some
        cable slack now); ``slack_ever`` (since reset); ``slack_episodes`` (taut -> slack
        switches since reset), ``slack_time`` [s] (summed over the cables),
        ``max_impulse`` [N s] (since reset); ``quad_positions``, ``quad_velocities``
        (n,3) [m, m/s, inertial]; ``x0_ddot`` [m/s^2, inertial]; ``W0_dot`` [rad/s^2,
        payload body]; ``x_ddot`` (n,3) [m/s^2, inertial]; ``disturbances``
        (Disturbances); ``command`` (f, M) held. Arrays are fresh copies."""
        out, tab = self._evaluate()
        for k in ("tensions", "quad_positions", "quad_velocities", "x0_ddot", "W0_dot", "x_ddot",
                  "taut", "lengths", "length_rates", "impulses"):
            out[k] = out[k].copy()
        out["disturbances"] = row_of(tab.copy(), 0)      # (one copy of the row, then views of it)
        out["command"] = (self._f.copy(), self._M.copy())
        return out

    def outputs_view(self) -> dict:
        """:meth:`outputs` without the copies: the arrays are the plant's own buffers
        (valid until the next step or outputs call; read only), ``disturbances`` is the
        tuple (Dx0, DR0, Dxi, DRi, phi_x, phi_R) and there is no ``command``. What a
        node that publishes at once takes; ``disturbances_flat`` is the same values as
        one float64 view in that order (what /disturbances carries)."""
        out, tab = self._evaluate()
        out["disturbances"], out["disturbances_flat"] = row_of(tab, 0), tab.view(np.float64)
        return out

    def _evaluate(self) -> tuple[dict, np.ndarray]:
        """The outputs but the disturbances (views of the plant's buffers), and the
        one-row disturbance table of now."""
        tab = self._table_now()
        eval_kernel(self._z, self._taut, self._f, self._M, tab, 0, self._constants, self._deriv)
        quad_kinematics_kernel(self._z, self._taut, self.params.rho, self.params.l, self._xq, self._vq)
        tmin_now = float(self._T.min())
        tmin_step = min(self._tmin_step, tmin_now)
        self._tmin_run = min(self._tmin_run, tmin_now)
        self._slack_ever = self._slack_ever or tmin_now < 0.0
        taut = self._taut != 0
        if taut.all():
            lengths, rates = self.params.l, self._zero_n
        else:
            lengths_kernel(self._z, self._taut, self.params.rho, self.params.l, self._d, self._d_rate)
            lengths, rates = self._d, self._d_rate
        return {
            "t": self.t, "tensions": self._T, "min_tension": tmin_now,
            "min_tension_step": tmin_step, "min_tension_run": self._tmin_run,
            "taut": taut, "lengths": lengths, "length_rates": rates, "impulses": self._impulse,
            "slack": bool(not taut.all()), "slack_ever": bool(self._slack_ever),
            "slack_episodes": self.slack_episodes, "slack_time": float(np.sum(self.slack_time)),
            "max_impulse": self.max_impulse,
            "quad_positions": self._xq, "quad_velocities": self._vq,
            "x0_ddot": self._acc[:3], "W0_dot": self._acc[3:], "x_ddot": self._xdd,
        }, tab
