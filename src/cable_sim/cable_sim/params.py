"""Physical and numerical parameters of the plant (the TRUE system).

Symbols (paper Table I / Lee 2018 notation; frames: inertial ENU ``I``,
payload body ``B0``, quadrotor body ``Bi``):

* ``n``           number of quadrotors / cables [-]
* ``g``           gravitational acceleration, gravity is ``-g e3`` [m/s^2]
* ``m0``          payload mass [kg]
* ``J0``  (3,3)   payload inertia about its centre of mass [kg m^2, B0]
* ``rho`` (n,3)   attachment point C_i of cable i [m, B0]
* ``l``   (n,)    cable lengths [m]
* ``m``   (n,)    quadrotor masses [kg]
* ``J``   (n,3,3) quadrotor inertias [kg m^2, Bi]
* ``physics_dt``  fixed physics step [s]
* ``integrator``  ``'ode3'`` (Bogacki-Shampine, the paper's Simulink ODE3) or ``'rk4'``
* ``restitution`` (``plant.cable.restitution``) coefficient e of the impact when a
  slack cable comes taut [-], 0 (inelastic, default) .. 1 (elastic)
* ``min_rebound_speed`` (``plant.cable.min_rebound_speed``) [m/s]: an impact whose
  ends would rebound slower than this is inelastic (ends a sequence of ever smaller
  bounces when e > 0), and a taut cable that another's impact would leave with its
  ends approaching slower than this stays taut (docs/equations.md §P5)
* ``thrust_range`` (2,) [N]: what a vehicle's rotors can produce, [f_min, f_max]; the
  plant applies a commanded thrust clipped to it (docs/equations.md §P7)

The run's limits (``plant.collision_distance``, ``plant.saturation_time``, ``plant.max_position_error``,
``plant.cable.max_tension``, and how long a command may stay outside
``thrust_range``) are read by :class:`cable_sim.limits.RunLimits` from the same section.

``PlantParams.from_dict`` takes the nested ``plant`` section of a scenario:
``J0`` as 3 diagonal values or 9 row-major values, ``rho`` as a flat list of
3n values, ``J`` as 3n diagonal values or 9n row-major values.
Every validation failure raises :class:`ConfigError` naming the parameter.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from sanm_common.config import check_known, floats, readonly, require
from sanm_common.errors import ConfigError

INTEGRATORS = ("ode3", "rk4")
DEFAULT_INTEGRATOR = "ode3"   # the paper's Simulink solver (Sec. 5)
_WHERE = "plant"
# Validation tolerances, relative to the largest inertia entry: inertias
# typed as decimals are symmetric / satisfy the triangle inequality only
# up to rounding (a thin rod sits exactly on the triangle boundary).
_INERTIA_RTOL = 1e-9


#: keys of ``plant.cable`` (the cable model here; max_tension: cable_sim.limits)
CABLE_KEYS = ("restitution", "min_rebound_speed", "max_tension")
#: the run's limits in ``plant`` (cable_sim.limits.RunLimits)
LIMIT_KEYS = ("collision_distance", "saturation_time", "max_position_error")
#: [N] a vehicle's thrust range (plant.thrust_range; docs/equations.md §P7)
DEFAULT_THRUST_RANGE = (0.0, 100.0)


def parse_thrust_range(value: Any) -> tuple:
    """(f_min, f_max) [N] of ``plant.thrust_range``, f_min < f_max, finite."""
    lo, hi = floats(value, _name("thrust_range"), (2,))
    if not lo < hi:
        raise ConfigError(f"{_name('thrust_range')} must be [min, max] with min < max [N], got {[lo, hi]}")
    return float(lo), float(hi)


def _name(key: str, index: int | None = None) -> str:
    return f"{_WHERE}.{key}" if index is None else f"{_WHERE}.{key}[{index}]"


def _floats(key: str, value: Any, sizes: tuple[int, ...]) -> np.ndarray:
    """Flat float64 array from a scalar/list, length one of ``sizes``."""
    return floats(value, _name(key), sizes)


def _inertia(key: str, value: Any, count: int) -> np.ndarray:
    """(count,3,3) inertias from 3*count diagonal or 9*count row-major values."""
    arr = _floats(key, value, (3 * count, 9 * count))
    if arr.size == 3 * count:
        out = np.zeros((count, 3, 3))
        d = arr.reshape(count, 3)
        for k in range(3):
            out[:, k, k] = d[:, k]
        return out
    return arr.reshape(count, 3, 3)


def _check_inertia(key: str, Js: np.ndarray, indexed: bool) -> None:
    """Symmetric, positive definite, principal moments obey the triangle inequality."""
    for i, Ji in enumerate(Js):
        name = _name(key, i if indexed else None)
        scale = float(np.max(np.abs(Ji)))
        tol = _INERTIA_RTOL * max(scale, np.finfo(float).tiny)
        if np.max(np.abs(Ji - Ji.T)) > tol:
            raise ConfigError(f"{name} must be symmetric, got {Ji.tolist()}")
        lam = np.linalg.eigvalsh(0.5 * (Ji + Ji.T))
        if lam[0] <= 0.0:
            raise ConfigError(
                f"{name} must be positive definite, got principal moments {lam.tolist()}")
        # sorted ascending: the only binding inequality is lam0 + lam1 >= lam2
        if lam[0] + lam[1] < lam[2] - tol:
            raise ConfigError(
                f"{name} violates the triangle inequality of principal moments "
                f"({lam[0]:g} + {lam[1]:g} < {lam[2]:g})")




@dataclass(frozen=True, eq=False)
class PlantParams:
    """True plant parameters (see module docstring for symbols and units).

    Arrays are stored as read-only contiguous float64 copies. ``J_inv`` is
    derived. Construction validates everything (ConfigError)."""

    n: int
    g: float
    m0: float
    J0: np.ndarray
    rho: np.ndarray
    l: np.ndarray
    m: np.ndarray
    J: np.ndarray
    physics_dt: float
    integrator: str = DEFAULT_INTEGRATOR
    restitution: float = 0.0
    min_rebound_speed: float = 1e-3
    thrust_range: tuple = DEFAULT_THRUST_RANGE
    J_inv: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = self.n
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ConfigError(f"{_name('n')} must be an integer >= 1, got {n!r}")
        n = int(n)
        set_ = lambda k, v: object.__setattr__(self, k, v)  # frozen dataclass
        set_("n", n)
        for key in ("g", "m0", "physics_dt"):
            val = _floats(key, getattr(self, key), (1,))[0]
            set_(key, float(val))
        if self.g < 0.0:
            raise ConfigError(f"{_name('g')} must be >= 0, got {self.g}")
        if self.m0 <= 0.0:
            raise ConfigError(f"{_name('m0')} must be > 0, got {self.m0}")
        if self.physics_dt <= 0.0:
            raise ConfigError(f"{_name('physics_dt')} must be > 0, got {self.physics_dt}")
        for key, name in (("restitution", "cable.restitution"), ("min_rebound_speed", "cable.min_rebound_speed")):
            val = _floats(name, getattr(self, key), (1,))[0]
            set_(key, float(val))
        if not 0.0 <= self.restitution <= 1.0:
            raise ConfigError(f"{_name('cable.restitution')} must be in [0, 1], got {self.restitution}")
        if self.min_rebound_speed < 0.0:
            raise ConfigError(f"{_name('cable.min_rebound_speed')} must be >= 0, got {self.min_rebound_speed}")
        set_("thrust_range", parse_thrust_range(self.thrust_range))
        if self.integrator not in INTEGRATORS:
            raise ConfigError(
                f"{_name('integrator')} must be one of {list(INTEGRATORS)}, got {self.integrator!r}")

        J0 = np.asarray(self.J0, dtype=float)
        J0 = _inertia("J0", J0.reshape(-1), 1)[0] if J0.shape != (3, 3) else J0
        if not np.all(np.isfinite(J0)):
            raise ConfigError(f"{_name('J0')} must be finite, got {J0.tolist()}")
        _check_inertia("J0", J0[None], indexed=False)

        rho = _floats("rho", self.rho, (3 * n,)).reshape(n, 3)
        l = _floats("l", self.l, (n,))
        m = _floats("m", self.m, (n,))
        for key, arr in (("l", l), ("m", m)):
            bad = np.flatnonzero(arr <= 0.0)
            if bad.size:
                raise ConfigError(f"{_name(key, int(bad[0]))} must be > 0, got {arr[bad[0]]}")
        J = np.asarray(self.J, dtype=float)
        J = J if J.shape == (n, 3, 3) else _inertia("J", J.reshape(-1), n)
        if not np.all(np.isfinite(J)):
            raise ConfigError(f"{_name('J')} must be finite")
        _check_inertia("J", J, indexed=True)

        set_("J0", readonly(J0))
        set_("rho", readonly(rho))
        set_("l", readonly(l))
        set_("m", readonly(m))
        set_("J", readonly(J))
        set_("J_inv", readonly(np.linalg.inv(J)))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "PlantParams":
        """Parameters from the nested ``plant`` section of a scenario."""
        if not isinstance(d, Mapping):
            raise ConfigError(f"parameter section '{_WHERE}' must be a mapping")
        check_known(d, ("n", "g", "m0", "J0", "rho", "l", "m", "J", "physics_dt", "integrator", "cable",
                        "thrust_range", "actuator_delay") + LIMIT_KEYS, _WHERE)
        cable = d.get("cable", {})
        if not isinstance(cable, Mapping):
            raise ConfigError(f"parameter section '{_WHERE}.cable' must be a mapping")
        check_known(cable, CABLE_KEYS, f"{_WHERE}.cable")
        n = require(d, "n", _WHERE)
        if isinstance(n, float) and n.is_integer():
            n = int(n)
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ConfigError(f"{_name('n')} must be an integer >= 1, got {n!r}")
        n = int(n)
        J0 = _inertia("J0", require(d, "J0", _WHERE), 1)[0]
        J = _inertia("J", require(d, "J", _WHERE), n)
        return cls(n=n, g=require(d, "g", _WHERE), m0=require(d, "m0", _WHERE), J0=J0,
                   rho=require(d, "rho", _WHERE), l=require(d, "l", _WHERE),
                   m=require(d, "m", _WHERE), J=J,
                   physics_dt=require(d, "physics_dt", _WHERE),
                   integrator=d.get("integrator", DEFAULT_INTEGRATOR),
                   restitution=cable.get("restitution", 0.0),
                   min_rebound_speed=cable.get("min_rebound_speed", 1e-3),
                   thrust_range=d.get("thrust_range", DEFAULT_THRUST_RANGE))

    @property
    def total_mass(self) -> float:
        """m0 + sum m_i [kg]."""
        return self.m0 + float(np.sum(self.m))
