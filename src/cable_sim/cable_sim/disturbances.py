"""External disturbances of the plant, named as in the paper (Sec. 2.1).

Channels (key in the ``disturbances`` section -> symbol, units, frame):

* ``payload_force``  -> Delta_x0  (3,)   [N, inertial ENU], on the payload CoM
* ``payload_moment`` -> Delta_R0  (3,)   [N m, payload body]
* ``quad_force``     -> Delta_xi  (n,3)  [N, inertial], on quadrotor i's CoM
* ``quad_moment``    -> Delta_Ri  (n,3)  [N m, quadrotor i body]
* ``phi_x``          -> phi_x     (3,)   [m/s^2, inertial], paper Eq. 1
* ``phi_r``          -> phi_R     (3,)   [rad/s^2, payload body], paper Eq. 2

(:mod:`cable_sim.dynamics` says how each enters the equations.) A missing
channel is ``none``. Each channel is a mapping with a ``type``:

* ``none``
* ``constant``   ``value`` (3)
* ``step``       ``value`` (3), ``t_start`` [s]: value for t >= t_start, else 0
* ``sinusoid``   ``amplitude`` (3), ``frequency_hz`` (3) [Hz], optional
  ``phase`` (3) [rad], ``offset`` (3), ``t_start`` [s] (default 0):
  ``offset + amplitude sin(2 pi f (t - t_start) + phase)`` for t >= t_start, else 0
* ``noise``      ``std`` (3), ``bandwidth_hz`` [Hz], ``seed`` (int), optional
  ``n_sines`` (default :data:`DEFAULT_NOISE_SINES`): a seeded band-limited
  random signal, the sum of ``n_sines`` sinusoids per axis with random
  frequencies uniform in (0, bandwidth] and random phases, amplitudes
  ``std sqrt(2 / n_sines)`` so that the time-averaged standard deviation
  is ``std``. It is a smooth function of t (RK stages stay consistent),
  deterministic for a seed, and |d/dt| <= 2 pi bandwidth sqrt(2 n_sines) std.
* ``paper_group_b`` (``payload_force`` only) the Group B force of Sec. 5:
  Delta_x0 = (15 sin(sin(0.02 t) t) + cos(0.5 t),
              15 sin(cos(0.04 t + pi) t) + 5 cos(0.5 t),
              -25 sin(1.5 t) + cos(0.5 t)) N
* ``paper_group_c`` (``payload_moment`` only) the Group C moment of Sec. 5:
  Delta_R0 = (10 sin(t - 5), 0, 0) N m for t >= 5 s, zero before.

Instead of ``type`` a channel may hold ``components``: a list of channel
mappings, or a mapping of named ones (ROS 2 parameter files cannot hold a
list of mappings), summed. Quadrotor channels apply the same signal to
every vehicle, except ``noise``, which vehicle i draws with ``seed + i``.
Time ``t`` is simulation time [s]. Bad configurations raise ConfigError
naming the key.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from sanm_common.config import check_known, require
from sanm_common.errors import ConfigError

DEFAULT_NOISE_SINES = 64   # enough sinusoids for a noise-like, near-Gaussian signal

CHANNELS = ("payload_force", "payload_moment", "quad_force", "quad_moment", "phi_x", "phi_r")
_PER_VEHICLE = ("quad_force", "quad_moment")
_ONLY_ON = {"paper_group_b": "payload_force", "paper_group_c": "payload_moment"}

# Paper Sec. 5, Group B / Group C formulas (printed constants)
_GB_AMP = (15.0, 15.0, -25.0)      # [N]
_GB_COS_AMP = (1.0, 5.0, 1.0)      # [N] of cos(0.5 t)
_GB_W = (0.02, 0.04, 1.5, 0.5)     # [rad/s]
_GC_AMP = 10.0                     # [N m]
_GC_T0 = 5.0                       # [s]

Signal = Callable[[np.ndarray], np.ndarray]   # times (K,) -> values (K,3)


@dataclass
class Disturbances:
    """Disturbance values at one time (see module docstring for frames/units).

    payload_force (3,) [N, inertial]; payload_moment (3,) [N m, payload
    body]; quad_force (n,3) [N, inertial]; quad_moment (n,3) [N m,
    quadrotor body]; phi_x (3,) [m/s^2, inertial]; phi_r (3,) [rad/s^2,
    payload body]."""

    payload_force: np.ndarray
    payload_moment: np.ndarray
    quad_force: np.ndarray
    quad_moment: np.ndarray
    phi_x: np.ndarray
    phi_r: np.ndarray

    @classmethod
    def zeros(cls, n: int) -> "Disturbances":
        return cls(np.zeros(3), np.zeros(3), np.zeros((n, 3)), np.zeros((n, 3)),
                   np.zeros(3), np.zeros(3))


# -- parsing helpers ---------------------------------------------------------

def _vec3(spec: Mapping, key: str, where: str, default: Any = None) -> np.ndarray:
    val = require(spec, key, where) if default is None else spec.get(key, default)
    try:
        arr = np.asarray(val, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}.{key} must be 3 numbers, got {val!r}") from None
    if arr.size != 3 or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{where}.{key} must be 3 finite numbers, got {val!r}")
    return arr


def _scalar(spec: Mapping, key: str, where: str, default: float | None = None) -> float:
    val = require(spec, key, where) if default is None else spec.get(key, default)
    if (isinstance(val, bool) or not isinstance(val, (int, float, np.integer, np.floating))
            or not np.isfinite(val)):
        raise ConfigError(f"{where}.{key} must be a finite number, got {val!r}")
    return float(val)


def _integer(spec: Mapping, key: str, where: str) -> int:
    val = require(spec, key, where)
    if isinstance(val, bool) or not isinstance(val, (int, np.integer)):
        raise ConfigError(f"{where}.{key} must be an integer, got {val!r}")
    return int(val)


def _check_keys(spec: Mapping, allowed: set[str], where: str) -> None:
    check_known(spec, set(allowed) | {"type"}, where)


# -- signal builders (each returns times (K,) -> (K,3)) ----------------------

def _constant(value: np.ndarray) -> Signal:
    return lambda t: np.broadcast_to(value, (t.size, 3))


def _step(value: np.ndarray, t0: float) -> Signal:
    return lambda t: (t >= t0)[:, None] * value


def _sinusoid(amp, freq, phase, offset, t0) -> Signal:
    w = 2.0 * np.pi * freq
    return lambda t: (t >= t0)[:, None] * (offset + amp * np.sin(np.outer(t - t0, w) + phase))


def _noise(std: np.ndarray, bandwidth: float, seed: int, n_sines: int) -> Signal:
    rng = np.random.default_rng(seed)
    freq = rng.uniform(0.0, bandwidth, size=(3, n_sines))       # [Hz]
    phase = rng.uniform(0.0, 2.0 * np.pi, size=(3, n_sines))    # [rad]
    amp = std[:, None] * np.sqrt(2.0 / n_sines) * np.ones((3, n_sines))
    w = 2.0 * np.pi * freq

    # The plant asks for the same stage offsets t - t[0] every control period:
    # sin(w t0 + phase + w d) = sin(w t0 + phase) cos(w d) + cos(w t0 + phase) sin(w d),
    # with cos(w d), sin(w d) cached per offset set, costs 2 * 3 * n_sines sines per
    # call instead of len(t) * 3 * n_sines (same values to rounding).
    cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def sig(t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        t0 = t[0]
        d = t - t0
        key = d.tobytes()
        cs = cache.get(key)
        if cs is None:
            if len(cache) > 8:
                cache.clear()
            wd = d[:, None, None] * w[None]
            cs = cache[key] = (np.cos(wd), np.sin(wd))
        a = w * t0 + phase
        return (np.einsum("ak,tak->ta", amp * np.sin(a), cs[0])
                + np.einsum("ak,tak->ta", amp * np.cos(a), cs[1]))
    return sig


def _group_b(t: np.ndarray) -> np.ndarray:
    w1, w2, w3, wc = _GB_W
    c = np.cos(wc * t)
    return np.stack([_GB_AMP[0] * np.sin(np.sin(w1 * t) * t) + _GB_COS_AMP[0] * c,
                     _GB_AMP[1] * np.sin(np.cos(w2 * t + np.pi) * t) + _GB_COS_AMP[1] * c,
                     _GB_AMP[2] * np.sin(w3 * t) + _GB_COS_AMP[2] * c], axis=1)


def _group_c(t: np.ndarray) -> np.ndarray:
    out = np.zeros((t.size, 3))
    out[:, 0] = (t >= _GC_T0) * _GC_AMP * np.sin(t - _GC_T0)
    return out


def _build(spec: Any, where: str, channel: str, vehicle: int) -> list[Signal]:
    """Signals of one channel mapping (a list: components are summed)."""
    if not isinstance(spec, Mapping):
        raise ConfigError(f"{where} must be a mapping with a 'type', got {spec!r}")
    if "components" in spec:
        if "type" in spec:
            raise ConfigError(f"{where}: give either 'type' or 'components', not both")
        _check_keys(spec, {"components"}, where)
        comps = spec["components"]
        if isinstance(comps, Mapping):
            items = [(f"{where}.components.{k}", v) for k, v in comps.items()]
        elif isinstance(comps, (list, tuple)):
            items = [(f"{where}.components[{k}]", v) for k, v in enumerate(comps)]
        else:
            raise ConfigError(f"{where}.components must be a list or a mapping")
        return [s for w, c in items for s in _build(c, w, channel, vehicle)]

    kind = require(spec, "type", where)
    if kind in _ONLY_ON and _ONLY_ON[kind] != channel:
        raise ConfigError(f"{where}.type '{kind}' is defined for {_ONLY_ON[kind]} only")
    if kind == "none":
        _check_keys(spec, set(), where)
        return []
    if kind == "constant":
        _check_keys(spec, {"value"}, where)
        return [_constant(_vec3(spec, "value", where))]
    if kind == "step":
        _check_keys(spec, {"value", "t_start"}, where)
        return [_step(_vec3(spec, "value", where), _scalar(spec, "t_start", where))]
    if kind == "sinusoid":
        _check_keys(spec, {"amplitude", "frequency_hz", "phase", "offset", "t_start"}, where)
        return [_sinusoid(_vec3(spec, "amplitude", where), _vec3(spec, "frequency_hz", where),
                          _vec3(spec, "phase", where, np.zeros(3)),
                          _vec3(spec, "offset", where, np.zeros(3)),
                          _scalar(spec, "t_start", where, 0.0))]
    if kind == "noise":
        _check_keys(spec, {"std", "bandwidth_hz", "seed", "n_sines"}, where)
        std = _vec3(spec, "std", where)
        if np.any(std < 0.0):
            raise ConfigError(f"{where}.std must be >= 0, got {std.tolist()}")
        bw = _scalar(spec, "bandwidth_hz", where)
        if bw <= 0.0:
            raise ConfigError(f"{where}.bandwidth_hz must be > 0, got {bw}")
        n_sines = spec.get("n_sines", DEFAULT_NOISE_SINES)
        if (isinstance(n_sines, bool) or not isinstance(n_sines, (int, np.integer))
                or n_sines < 1):
            raise ConfigError(f"{where}.n_sines must be an integer >= 1, got {n_sines!r}")
        return [_noise(std, bw, _integer(spec, "seed", where) + vehicle, int(n_sines))]
    if kind == "paper_group_b":
        _check_keys(spec, set(), where)
        return [_group_b]
    if kind == "paper_group_c":
        _check_keys(spec, set(), where)
        return [_group_c]
    raise ConfigError(
        f"{where}.type: unknown disturbance type {kind!r} (expected one of "
        "none, constant, step, sinusoid, noise, paper_group_b, paper_group_c)")


class DisturbanceModel:
    """Time-varying disturbances of all channels, for n quadrotors."""

    def __init__(self, n: int, signals: Mapping[str, list]) -> None:
        self.n = int(n)
        # payload channels: list of Signals; quad channels: per-vehicle lists
        self._sig = {ch: signals.get(ch, [] if ch not in _PER_VEHICLE else [[]] * self.n)
                     for ch in CHANNELS}
        self.is_zero = all(
            not (any(s) if ch in _PER_VEHICLE else s) for ch, s in self._sig.items())

    @classmethod
    def none(cls, n: int) -> "DisturbanceModel":
        return cls(n, {})

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None, n: int, where: str = "disturbances"
                  ) -> "DisturbanceModel":
        """Model from the nested ``disturbances`` section (None or {} -> none)."""
        d = {} if d is None else d
        if not isinstance(d, Mapping):
            raise ConfigError(f"parameter section '{where}' must be a mapping")
        check_known(d, CHANNELS, where, hint=f"(channels: {', '.join(CHANNELS)})")
        sig: dict[str, list] = {}
        for ch, spec in d.items():
            w = f"{where}.{ch}"
            if ch in _PER_VEHICLE:
                sig[ch] = [_build(spec, w, ch, i) for i in range(n)]
            else:
                sig[ch] = _build(spec, w, ch, 0)
        return cls(n, sig)

    @staticmethod
    def _sum(signals: list, t: np.ndarray) -> np.ndarray:
        out = np.zeros((t.size, 3))
        for s in signals:
            out += s(t)
        return out

    def tables(self, times: np.ndarray) -> tuple[np.ndarray, ...]:
        """Values at many times: (Dx0 (K,3), DR0 (K,3), Dxi (K,n,3),
        DRi (K,n,3), phi_x (K,3), phi_R (K,3)), contiguous float64.
        Channels without signals share one zero array: treat as read-only."""
        t = np.asarray(times, dtype=float).reshape(-1)
        z3, zn = np.zeros((t.size, 3)), np.zeros((t.size, self.n, 3))
        out = []
        for ch in CHANNELS:
            sigs = self._sig[ch]
            if ch in _PER_VEHICLE:
                if not any(sigs):
                    out.append(zn)
                    continue
                arr = np.zeros((t.size, self.n, 3))
                for i, si in enumerate(sigs):
                    if si:
                        arr[:, i, :] = self._sum(si, t)
                out.append(arr)
            else:
                out.append(self._sum(sigs, t) if sigs else z3)
        return tuple(out)

    def evaluate(self, t: float) -> Disturbances:
        """All disturbances at time t [s]."""
        Dx0, DR0, Dxi, DRi, px, pr = self.tables(np.array([float(t)]))
        return Disturbances(Dx0[0].copy(), DR0[0].copy(), Dxi[0].copy(), DRi[0].copy(),
                            px[0].copy(), pr[0].copy())
