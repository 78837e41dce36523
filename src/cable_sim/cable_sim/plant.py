"""The plant simulator object: parameters + state + disturbances + integrator.

``Plant.step(t, f, M, period)`` integrates one control period [s] (an
integer multiple of ``params.physics_dt``) with the commands held
(zero-order hold) and the disturbances evaluated at every stage time.
Commands are validated first: a wrong shape or a NaN/inf raises
InputRejected and leaves the plant untouched (the node holds its last
valid command). ``outputs()`` gives what a node publishes.

Inputs: f (n,) thrust along R_i e3 [N]; M (n,3) moment [N m, quadrotor
body]. Time t [s] is the simulation time at the start of the period.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from sanm_common.config import section
from sanm_common.errors import ConfigError, InputRejected

from .disturbances import Disturbances, DisturbanceModel, DisturbanceSchedule, row_of
from sanm_common import records

from .dynamics import derivative_dtype, eval_kernel, plant_constants, quad_kinematics_kernel
from .initial import state_on_reference
from .integrators import integrate_kernel, invariant_errors, stage_times, zero_tables, TABLEAUS
from .params import PlantParams
from .state import PlantState

# a period counts as a multiple of physics_dt when within this relative
# distance of one (periods are computed from rates, e.g. 1/400 s)
_PERIOD_RTOL = 1e-9


class PlantDiverged(RuntimeError):
    """The integration produced a non-finite state (the step was rejected)."""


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
        st = state.copy().validate(self.params.n).reproject()
        self._y = st.pack()
        self.t = float(t)
        self.k = 0                   # control periods since reset (the schedule's index)
        self._tmin_step = np.inf
        self._tmin_run = np.inf
        self._slack_ever = False
        #: the largest | |q_i| - 1 | and max |R^T R - I| (R0, R_i) after any step since reset
        self.max_q_error, self.max_R_error = invariant_errors(self._y, self.params.n)
        self._schedule = None if self.disturbances.is_zero else DisturbanceSchedule(
            self.disturbances, self.t, self.params.physics_dt, self._nsub, self._tab.c)
        self._on_grid = True         # t is t_k of the schedule's grid

    @property
    def state(self) -> PlantState:
        """A copy of the current state."""
        return PlantState.unpack(self._y, self.params.n)

    @property
    def state_view(self) -> np.ndarray:
        """The current flat state itself (no copy; read only: the next step replaces it)."""
        return self._y

    @property
    def state_vector(self) -> np.ndarray:
        """A copy of the current flat state (layout: :mod:`cable_sim.state`)."""
        return self._y.copy()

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
        """The disturbance table (disturbances.as_table) of a period's stage evaluations."""
        rows = nsub * self._tab.b.size
        if self.disturbances.is_zero:
            if rows not in self._zero_tabs:
                self._zero_tabs[rows] = zero_tables(rows, self.params.n)
            return self._zero_tabs[rows]
        if on_grid:
            return self._schedule.tables(self.k)
        return self.disturbances.table(stage_times(t, self.params.physics_dt, nsub, self.params.integrator))

    def step(self, t: float, f, M, period: float | None = None) -> None:
        """Integrate one control period [s] (default ``control_period``)
        from time t [s] with f (n,) [N], M (n,3) [N m] held.

        Raises InputRejected for a bad command or period (plant untouched),
        PlantDiverged if the result is not finite (plant untouched)."""
        f, M = self._check_command(f, M)
        nsub = self._nsub if period is None else self._substeps(period)
        t = float(t)
        # on the control grid (the normal case) the disturbances come from the schedule
        on_grid = self._on_grid and nsub == self._nsub and t == self.t
        y = self._y.copy()
        tmin = integrate_kernel(y, self.params.physics_dt, nsub, f, M, self._tables(t, nsub, on_grid),
                                self._constants, self._work)
        if not np.isfinite(y).all():
            raise PlantDiverged(f"plant state became non-finite in the step from t = {t} s")
        self._y = y
        eq, eR = invariant_errors(y, self.params.n)
        self.max_q_error, self.max_R_error = max(self.max_q_error, eq), max(self.max_R_error, eR)
        self._f, self._M = f, M
        self.t = t + nsub * self.params.physics_dt
        if on_grid:
            self.k += 1
        self._on_grid = on_grid
        self._tmin_step = tmin
        self._tmin_run = min(self._tmin_run, tmin)
        self._slack_ever = self._slack_ever or tmin < 0.0

    def hold(self, f, M) -> None:
        """Set the held command (f (n,) [N], M (n,3) [N m]) that :meth:`outputs`
        reports before the first step, e.g. the inputs consistent with the
        initial state (validated like a step's command)."""
        self._f, self._M = self._check_command(f, M)

    # -- outputs -------------------------------------------------------------
    def _table_now(self) -> np.ndarray:
        """The one-row disturbance table of the current time (a view: read only)."""
        if self.disturbances.is_zero:
            return self._tables(self.t, 1, False)[:1]
        if self._on_grid:
            return self._schedule.now(self.k)
        return self.disturbances.table(np.array([self.t]))

    def disturbance_now(self) -> Disturbances:
        """Ground-truth disturbances at the current time."""
        return Disturbances(*(a.copy() for a in row_of(self._table_now(), 0)))

    def outputs(self) -> dict:
        """What a node publishes, at the current state and time, with the
        last applied command held:

        ``t`` [s]; ``tensions`` (n,) [N]; ``min_tension`` [N] (now);
        ``min_tension_step`` [N] over the physics steps of the last period
        and now; ``min_tension_run`` [N] since reset; ``slack`` (any
        T_i < 0 in the last period or now); ``slack_ever`` (since reset);
        ``quad_positions``, ``quad_velocities`` (n,3) [m, m/s, inertial];
        ``x0_ddot`` [m/s^2, inertial]; ``W0_dot`` [rad/s^2, payload body];
        ``x_ddot`` (n,3) [m/s^2, inertial]; ``disturbances`` (Disturbances);
        ``command`` (f, M) held. Arrays are fresh copies."""
        out, tab = self._evaluate()
        for k in ("tensions", "quad_positions", "quad_velocities", "x0_ddot", "W0_dot", "x_ddot"):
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
        eval_kernel(self._y, self._f, self._M, tab, 0, self._constants, self._deriv)
        quad_kinematics_kernel(self._y, self.params.rho, self.params.l, self._xq, self._vq)
        tmin_now = float(self._T.min())
        tmin_step = min(self._tmin_step, tmin_now)
        self._tmin_run = min(self._tmin_run, tmin_now)
        self._slack_ever = self._slack_ever or tmin_now < 0.0
        return {
            "t": self.t, "tensions": self._T, "min_tension": tmin_now,
            "min_tension_step": tmin_step, "min_tension_run": self._tmin_run,
            "slack": bool(tmin_step < 0.0), "slack_ever": bool(self._slack_ever),
            "quad_positions": self._xq, "quad_velocities": self._vq,
            "x0_ddot": self._acc[:3], "W0_dot": self._acc[3:], "x_ddot": self._xdd,
        }, tab
