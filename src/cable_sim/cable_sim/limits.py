"""The run's physical limits: when a run ends early although its plant is fine
(docs/equations.md §P7). Plain Python, no rclpy: the ROS-free loop
(sanm_bringup.analysis.numpy_loop) and the plant node check the same limits.

Parameters (section ``plant``; defaults here and in config/base_sim.yaml):

* ``collision_distance`` [m] (0.3): two vehicles closer than this (centre to
  centre) end the run (``collision``).
* ``cable.max_tension`` [N] (200): a cable tension above this ends the run
  (``max_tension``).
* ``saturation_time`` [s] (0.5): a commanded thrust outside ``thrust_range``
  (cable_sim.params: what a vehicle's rotors can produce; the plant applies the
  command clipped to it) for longer than this ends the run (``saturation``): the
  controller has then asked for what the vehicle cannot do for too long to call
  the run a result.

* ``max_position_error`` [m] (3): the payload farther than this from its
  reference (||x0 - x0d(t)||, the plant node's check; the ROS-free loop's
  ``stop_err`` is the same bound, 3 m in the sweeps and long runs) ends the run
  (``diverged``): the payload is lost.

A slack cable does not end a run (the plant models it).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from sanm_common.config import field_defaults, number
from sanm_common.errors import ConfigError

from .params import DEFAULT_THRUST_RANGE, parse_thrust_range


@dataclass(frozen=True)
class RunLimits:
    """The limits (module docstring); the defaults are the module's :data:`DEFAULTS`."""
    collision_distance: float = 0.3         # [m]
    max_tension: float = 200.0              # [N] (plant.cable.max_tension)
    saturation_time: float = 0.5            # [s]
    max_position_error: float = 3.0         # [m]
    thrust_range: tuple = DEFAULT_THRUST_RANGE   # [N] (cable_sim.params)

    @classmethod
    def from_dict(cls, plant: Mapping) -> "RunLimits":
        """From the ``plant`` section (the keys are optional)."""
        cable = plant.get("cable", {}) or {}
        vals = {}
        for key, src in (("collision_distance", plant), ("saturation_time", plant), ("max_position_error", plant),
                         ("max_tension", cable)):
            name = f"plant.{'cable.' if src is cable else ''}{key}"
            v = number(src.get(key, DEFAULTS[key]), name)
            if not (np.isfinite(v) and v >= 0.0):
                raise ConfigError(f"{name} must be a number >= 0, got {v!r}")
            vals[key] = float(v)
        return cls(thrust_range=parse_thrust_range(plant.get("thrust_range", DEFAULTS["thrust_range"])), **vals)


#: {key: default} of the limits (config/base_sim.yaml has the same)
DEFAULTS = field_defaults(RunLimits)


def reference_of(params: Mapping):
    """The payload's reference (sanm_common.reference.Reference) of a run's parameters,
    or None when they have none (a plant tested on its own)."""
    from sanm_common.reference import Reference
    ref = params.get("reference")
    return Reference.from_dict(ref) if isinstance(ref, Mapping) and ref else None


@dataclass(frozen=True)
class LimitHit:
    """A limit passed: ``kind`` (collision, max_tension, saturation, diverged), ``detail`` one line."""
    kind: str
    detail: str


class LimitMonitor:
    """Checks the limits once per control period of ``dt`` [s] for n vehicles;
    ``reference`` (sanm_common.reference.Reference, or None: no position bound) the
    payload's, for ``max_position_error``."""

    def __init__(self, limits: RunLimits, n: int, dt: float, reference=None):
        self.limits, self.dt = limits, float(dt)
        self.reference = reference
        self._out_of_range = np.zeros(n)      # [s] how long each thrust has been outside its range
        self._pairs = np.triu_indices(n, 1)
        #: the compiled check (cable_sim.period_kernel.within_limits) and its records, or None: numba off, or a
        #: reference without a compiled twin (sanm_common.reference.reference_to)
        self._compiled = None
        from sanm_common.jit import COMPILED
        ref_c = None if reference is None else reference.kernel_constants()
        if COMPILED and (reference is None or ref_c is not None):
            from .period_kernel import within_limits
            self._compiled = (within_limits, self.kernel_record(), ref_c if ref_c is not None else _no_reference())
            # compile / load it now, not at a run's first step (on copies: nothing changes)
            z = np.zeros((n, 3))
            within_limits(z, z[:, 0].copy(), z[:, 0].copy(), self.dt, self._compiled[1], z[:, 0].copy(), True, 0.0,
                          np.zeros(3), self._compiled[2], np.inf)

    def kernel_record(self) -> np.ndarray:
        """The limits as the compiled checks take them (cable_sim.period_kernel.limit_hit)."""
        from sanm_common.records import record_of
        L = self.limits
        return record_of([("collision_distance", L.collision_distance), ("max_tension", L.max_tension),
                          ("saturation_time", L.saturation_time),
                          ("thrust_range", np.array(L.thrust_range, dtype=float))])

    def kernel_args(self) -> tuple | None:
        """(dt, record, out_of_range, bound, ref_c, max_err): period_kernel.within_limits'
        arguments but the period's values (cable_sim.node_kernel.node_step), the position
        bound checked when there is a reference; None when the compiled check is off. Take
        them each period (the readable check replaces the saturation clocks' array)."""
        if self._compiled is None:
            return None
        _within, rec, ref_c = self._compiled
        return (self.dt, rec, self._out_of_range, self.reference is not None, ref_c, self.limits.max_position_error)

    def check(self, outputs: Mapping, f: np.ndarray, t: float | None = None, x0=None) -> LimitHit | None:
        """After a period: ``outputs`` the plant's (Plant.outputs / outputs_view: quad_positions,
        tensions), ``f`` (n,) the thrusts [N] commanded for it, ``t`` [s] and ``x0`` (3,) [m,
        world] the payload's time and position after it (for the position bound; None: not
        checked). The first limit passed, or None.

        The compiled check (cable_sim.period_kernel.within_limits) answers the common case, no limit passed; when
        it sees one, :meth:`readable_check` (its readable twin) says which, from the same
        values (the saturation clocks advance only once)."""
        if self._compiled is not None:
            within, rec, ref_c = self._compiled
            bound = self.reference is not None and x0 is not None
            if within(outputs["quad_positions"], outputs["tensions"], np.asarray(f, dtype=float), self.dt, rec,
                       self._out_of_range, bound, float(t) if bound else 0.0,
                       np.asarray(x0, dtype=float) if bound else _ZERO3, ref_c, self.limits.max_position_error):
                return None
        return self.readable_check(outputs, f, t, x0)

    def readable_check(self, outputs: Mapping, f: np.ndarray, t: float | None = None, x0=None) -> LimitHit | None:
        """:meth:`check` in numpy (the readable twin of the compiled check; it names the limit)."""
        L = self.limits
        if self.reference is not None and x0 is not None:
            e = float(np.linalg.norm(np.asarray(x0, dtype=float) - self.reference.evaluate(float(t))["x"]))
            if not e <= L.max_position_error:
                return LimitHit("diverged", f"||e_x|| = {e:.3g} m (> plant.max_position_error "
                                            f"{L.max_position_error:g} m)")
        x = outputs["quad_positions"]
        i, j = self._pairs
        if i.size:
            dist = np.linalg.norm(x[i] - x[j], axis=1)
            k = int(np.argmin(dist))
            if dist[k] < L.collision_distance:
                return LimitHit("collision", f"quad{i[k] + 1} and quad{j[k] + 1} {dist[k]:.3g} m apart "
                                             f"(< plant.collision_distance {L.collision_distance:g} m)")
        T = outputs["tensions"]
        k = int(np.argmax(T))
        if T[k] > L.max_tension:
            return LimitHit("max_tension", f"cable {k + 1} tension {T[k]:.4g} N "
                                           f"(> plant.cable.max_tension {L.max_tension:g} N)")
        lo, hi = L.thrust_range
        f = np.asarray(f, dtype=float)
        self._out_of_range = np.where((f < lo) | (f > hi), self._out_of_range + self.dt, 0.0)
        k = int(np.argmax(self._out_of_range))
        if self._out_of_range[k] > L.saturation_time:
            return LimitHit("saturation", f"quad{k + 1} thrust {f[k]:.4g} N outside plant.thrust_range "
                                          f"[{lo:g}, {hi:g}] N for {self._out_of_range[k]:.3g} s "
                                          f"(> plant.saturation_time {L.saturation_time:g} s)")
        return None


_ZERO3 = np.zeros(3)


def _no_reference() -> np.ndarray:
    """A reference record for the compiled check when there is no position bound (not read)."""
    from sanm_common.records import record
    from sanm_common.reference import KERNEL_DTYPE
    return record(KERNEL_DTYPE)
