"""External disturbances of the plant, named as in the paper (Sec. 2.1).

Channels (key in the ``disturbances`` section -> symbol, units, frame):

* ``payload_force``  -> Delta_x0  (3,)   [N, inertial ENU], on the payload CoM, paper Eq. (1)
* ``payload_moment`` -> Delta_R0  (3,)   [N m, payload body], paper Eq. (2)
* ``quad_force``     -> Delta_xi  (n,3)  [N, inertial], on quadrotor i's CoM, paper Eqs. (4)-(5)
                                          (its part along q_i in Eqs. (1)-(2))
* ``quad_moment``    -> Delta_Ri  (n,3)  [N m, quadrotor i body], paper Eq. (6)
* ``phi_x``          -> phi_x     (3,)   [m/s^2, inertial], paper Eq. (1)
* ``phi_r``          -> phi_R     (3,)   [rad/s^2, payload body], paper Eq. (2)

(Printed equation numbers: docs/equations.md, "Printed equation numbers".)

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
* ``dryden``     ``sigma`` (3) [m/s], ``length`` (3) [m], ``airspeed`` [m/s], ``gain`` (3)
  [channel units per m/s, e.g. N s/m], ``seed`` (int), optional ``n_sines`` (default
  :data:`DEFAULT_DRYDEN_SINES`): stationary turbulence, the Dryden spectra of
  MIL-HDBK-1797 (axis x: the longitudinal u form, y and z: the lateral/vertical v, w
  form, :func:`dryden_psd`) with intensities ``sigma`` and scale lengths ``length``
  at ``airspeed`` (Taylor's frozen turbulence), synthesised as a sum of sinusoids
  (:class:`_Dryden`), times ``gain`` (a linearised drag: the force of a gust). Smooth
  and deterministic for a seed, like ``noise``; vehicle i draws with ``seed + i``.
* ``paper_group_b`` (``payload_force`` only) the Group B force of Sec. 5
  (an unnumbered display):
  Delta_x0 = (15 sin(sin(0.02 t) t) + cos(0.5 t),
              15 sin(cos(0.04 t + pi) t) + 5 cos(0.5 t),
              -25 sin(1.5 t) + cos(0.5 t)) N
* ``paper_group_c`` (``payload_moment`` only) the Group C moment of Sec. 5
  (an unnumbered display):
  Delta_R0 = (10 sin(t - 5), 0, 0) N m for t >= 5 s, zero before.

Instead of ``type`` a channel may hold ``components``: a list of channel
mappings, or a mapping of named ones (ROS 2 parameter files cannot hold a
list of mappings), summed; ``type: sum`` with ``components`` says the same and
is what a scenario file layered on base_sim.yaml (whose channels say
``type: none``) writes. Any channel mapping may add ``scale`` [-]: its
signal(s) times that number (``{type: paper_group_b, scale: 2.0}`` is twice
the printed force; the robustness sweeps vary it). Quadrotor channels apply the same signal to
every vehicle, except ``noise``, which vehicle i draws with ``seed + i``.
Time ``t`` is simulation time [s]. Bad configurations raise ConfigError
naming the key.
"""
from __future__ import annotations

import functools
from typing import Any, Callable, Mapping, NamedTuple

import numpy as np

from sanm_common import records
from sanm_common.config import check_known, require
from sanm_common.errors import ConfigError

from ._jit import njit

DEFAULT_NOISE_SINES = 64   # enough sinusoids for a noise-like, near-Gaussian signal
DEFAULT_DRYDEN_SINES = 96  # bands of the Dryden synthesis (six decades: 16 a decade)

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


class Disturbances(NamedTuple):
    """Disturbance values at one time (see module docstring for frames/units).

    payload_force (3,) [N, inertial]; payload_moment (3,) [N m, payload
    body]; quad_force (n,3) [N, inertial]; quad_moment (n,3) [N m,
    quadrotor body]; phi_x (3,) [m/s^2, inertial]; phi_r (3,) [rad/s^2,
    payload body].

    The same NamedTuple with a leading axis of K rows in every array holds the
    values at K times (:meth:`DisturbanceModel.tables`); the plant's kernels take
    them as a *table* (:func:`as_table`: one record of :func:`table_dtype` per
    time, the fields named as here)."""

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


@functools.lru_cache(maxsize=None)
def table_dtype(n: int) -> np.dtype:
    """One instant's disturbances as a record: the fields of :class:`Disturbances`,
    (3,) each, the per-vehicle ones (n, 3) (units and frames as there)."""
    return np.dtype([(name, "f8", (n, 3) if name in _PER_VEHICLE else (3,)) for name in Disturbances._fields])


def as_table(d: Disturbances, n: int) -> np.ndarray:
    """A :class:`Disturbances` at K times (a leading row axis in every array) or at
    one instant, as a table: K (or 1) records of :func:`table_dtype`, what the
    plant's kernels take (cable_sim.dynamics.eval_kernel: ``table`` and ``row``)."""
    rows = 1 if np.ndim(d[0]) == 1 else len(d[0])
    tab = records.table(table_dtype(n), rows, empty=True)
    for name, values in zip(Disturbances._fields, d):
        tab[name] = values
    return tab


def row_of(tab: np.ndarray, k: int) -> Disturbances:
    """Row ``k`` of a table as a :class:`Disturbances` of views (read only)."""
    return Disturbances(*(tab[name][k] for name in Disturbances._fields))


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


def _sines_and_seed(spec: Mapping, where: str, default_sines: int) -> tuple[int, int]:
    """``n_sines`` (default ``default_sines``) and ``seed`` of a sum-of-sines type."""
    n_sines = spec.get("n_sines", default_sines)
    if isinstance(n_sines, bool) or not isinstance(n_sines, (int, np.integer)) or n_sines < 1:
        raise ConfigError(f"{where}.n_sines must be an integer >= 1, got {n_sines!r}")
    seed = _integer(spec, "seed", where)
    if seed < 0:
        raise ConfigError(f"{where}.seed must be an integer >= 0, got {seed}")
    return int(n_sines), seed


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


class _Scaled:
    """A signal times a constant ``scale`` (a channel's ``scale`` key: sweeps vary a
    printed disturbance's amplitude); keeps the block form of a noise signal."""

    def __init__(self, signal: Signal, scale: float):
        self.signal, self.scale = signal, scale
        if hasattr(signal, "block"):
            self.block = lambda t_base, offsets: self.scale * signal.block(t_base, offsets)

    def __call__(self, t: np.ndarray) -> np.ndarray:
        return self.scale * self.signal(t)


class _SumOfSines:
    """A smooth, seeded random signal: per axis a sum over k of amp_k sin(w_k t + phase_k)
    (``w``, ``phase``, ``amp``: (3, K) [rad/s], [rad], [units of the channel]). Called with
    times (K,) it evaluates exactly those times; :meth:`block` evaluates a uniform grid of
    control periods at once (the plant's :class:`Schedule`). The ``noise`` and ``dryden``
    types are two ways of choosing the sinusoids."""

    def __init__(self, w: np.ndarray, phase: np.ndarray, amp: np.ndarray) -> None:
        self.w, self.phase, self.amp = w, phase, amp
        # The plant asks for the same stage offsets t - t[0] every control period:
        # sin(w t0 + phase + w d) = sin(w t0 + phase) cos(w d) + cos(w t0 + phase) sin(w d),
        # with cos(w d), sin(w d) cached per offset set, costs 2 * 3 * n_sines sines per
        # call instead of len(t) * 3 * n_sines (same values to rounding).
        self._cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        self._block_cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}   # (:meth:`block`'s)

    def __call__(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        t0 = t[0]
        d = t - t0
        cs = _cos_sin(self._cache, d, lambda: d[:, None, None] * self.w[None])
        a = self.w * t0 + self.phase
        return (np.einsum("ak,tak->ta", self.amp * np.sin(a), cs[0])
                + np.einsum("ak,tak->ta", self.amp * np.cos(a), cs[1]))

    def block(self, t_base: np.ndarray, offsets: np.ndarray) -> np.ndarray:
        """Values (B*S, 3) at t_base[b] + offsets[s], row b*S + s, for an evenly
        spaced t_base (B,): the same angle addition as :meth:`__call__`, with
        sin/cos(w t_b + phase) advanced from b to b+1 by one rotation instead of
        new sines (re-anchored exactly every :data:`_ANCHOR` periods, so the
        rounding drift stays below ~1e-14 relative); the sums over the sinusoids
        are one matrix product per axis, with cos/sin(w offsets) kept per offset set."""
        t_base = np.ascontiguousarray(t_base, dtype=float)
        ps = np.empty((3, t_base.size, self.w.shape[1]))     # amp sin(w t_b + phase)
        pc = np.empty_like(ps)                               # amp cos(w t_b + phase)
        _noise_phasors(t_base, self.w, self.phase, self.amp, _ANCHOR, ps, pc)
        # (3, K, S) angles w offsets: the plant's offsets are the same every block
        cs = _cos_sin(self._block_cache, offsets, lambda: self.w[:, :, None] * offsets[None, None, :])
        out = np.matmul(ps, cs[0]) + np.matmul(pc, cs[1])   # (3, B, S)
        return np.ascontiguousarray(out.transpose(1, 2, 0)).reshape(-1, 3)


_ANCHOR = 64     # [control periods] exact sines at every 64th period of a noise block


def _cos_sin(cache: dict, d: np.ndarray, angles) -> tuple[np.ndarray, np.ndarray]:
    """(cos, sin) of ``angles()`` for the time offsets ``d``, from ``cache`` (keyed on d's
    bytes; a few sets kept)."""
    key = d.tobytes()
    cs = cache.get(key)
    if cs is None:
        if len(cache) > 8:
            cache.clear()
        wd = angles()
        cs = cache[key] = (np.cos(wd), np.sin(wd))
    return cs


@njit(cache=True)
def _noise_phasors(t_base, w, phase, amp, anchor, ps, pc):
    """ps[a, b, k] = amp sin(A), pc[a, b, k] = amp cos(A), A = w[a,k] t_base[b] + phase[a,k]
    (see :meth:`_Noise.block`; periods outer, sinusoids inner: contiguous writes)."""
    B = t_base.shape[0]
    K = w.shape[1]
    P = (t_base[B - 1] - t_base[0]) / (B - 1) if B > 1 else 0.0
    cr = np.cos(w * P)
    sr = np.sin(w * P)
    sa = np.empty((3, K))
    ca = np.empty((3, K))
    for b in range(B):
        exact = b % anchor == 0
        for a in range(3):
            for k in range(K):
                if exact:
                    A = w[a, k] * t_base[b] + phase[a, k]
                    s, c = np.sin(A), np.cos(A)
                else:
                    s = sa[a, k] * cr[a, k] + ca[a, k] * sr[a, k]
                    c = ca[a, k] * cr[a, k] - sa[a, k] * sr[a, k]
                sa[a, k] = s
                ca[a, k] = c
                ps[a, b, k] = amp[a, k] * s
                pc[a, b, k] = amp[a, k] * c


class _Noise(_SumOfSines):
    """Seeded band-limited noise (module docstring): n_sines sinusoids per axis, random
    frequencies uniform in (0, bandwidth], random phases, amplitudes std sqrt(2/n_sines)."""

    def __init__(self, std: np.ndarray, bandwidth: float, seed: int, n_sines: int) -> None:
        rng = np.random.default_rng(seed)
        freq = rng.uniform(0.0, bandwidth, size=(3, n_sines))       # [Hz]
        phase = rng.uniform(0.0, 2.0 * np.pi, size=(3, n_sines))    # [rad]
        amp = std[:, None] * np.sqrt(2.0 / n_sines) * np.ones((3, n_sines))
        super().__init__(2.0 * np.pi * freq, phase, amp)


def dryden_psd(omega: np.ndarray, sigma: float, length: float, airspeed: float, axis: int) -> np.ndarray:
    """One-sided Dryden power spectral density [(m/s)^2 / (rad/s)] of the gust velocity
    at temporal frequency omega [rad/s] (MIL-HDBK-1797, MIL-F-8785C form; Taylor's frozen
    turbulence, omega = Omega V): axis 0 (u, longitudinal)
        Phi_u = sigma^2 (2 L / (pi V)) / (1 + (L omega / V)^2),
    axes 1, 2 (v lateral, w vertical)
        Phi = sigma^2 (L / (pi V)) (1 + 3 (L omega / V)^2) / (1 + (L omega / V)^2)^2.
    Each integrates to sigma^2 over omega in [0, inf)."""
    x = length * np.asarray(omega, dtype=float) / airspeed
    if axis == 0:
        return sigma ** 2 * (2.0 * length / (np.pi * airspeed)) / (1.0 + x * x)
    return sigma ** 2 * (length / (np.pi * airspeed)) * (1.0 + 3.0 * x * x) / (1.0 + x * x) ** 2


class _Dryden(_SumOfSines):
    """Stationary Dryden turbulence as a force (module docstring, type ``dryden``): per
    axis the gust velocity is synthesised as a sum of n_sines sinusoids (Shinozuka's
    spectral representation): frequencies one per band of a logarithmic grid over
    [1e-2, 1e2] V / L (a seeded random point in each band), amplitude sqrt(2 Phi(w) dw)
    of the band, random phase; the channel's value is gain * gust [N] (a linearised drag,
    gain = rho C_D A V [N s/m]). The band holds 98 % of each axis's variance (the rest is
    slower than 100 L/V or faster than 100 V/L)."""

    LO, HI = 1e-2, 1e2        # [V/L] the synthesised band

    def __init__(self, sigma: np.ndarray, length: np.ndarray, airspeed: float, gain: np.ndarray,
                 seed: int, n_sines: int) -> None:
        rng = np.random.default_rng(seed)
        w = np.empty((3, n_sines))
        amp = np.empty((3, n_sines))
        for a in range(3):
            w0 = airspeed / length[a]
            edges = w0 * np.logspace(np.log10(self.LO), np.log10(self.HI), n_sines + 1)
            u = rng.uniform(size=n_sines)
            w[a] = np.exp(np.log(edges[:-1]) + u * (np.log(edges[1:]) - np.log(edges[:-1])))
            amp[a] = gain[a] * np.sqrt(2.0 * dryden_psd(w[a], sigma[a], length[a], airspeed, a)
                                       * np.diff(edges))
        phase = rng.uniform(0.0, 2.0 * np.pi, size=(3, n_sines))
        super().__init__(w, phase, amp)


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
    if "scale" in spec:      # [-] every signal of this mapping times the scale
        scale = _scalar(spec, "scale", where)
        sigs = _build({k: v for k, v in spec.items() if k != "scale"}, where, channel, vehicle)
        return sigs if scale == 1.0 else [_Scaled(sg, scale) for sg in sigs]
    if "components" in spec:
        if "type" in spec and spec["type"] != "sum":
            raise ConfigError(f"{where}: give either 'type' or 'components', not both "
                              "(or type: sum, which a scenario file needs to replace base_sim.yaml's type)")
        _check_keys(spec, {"components", "type"}, where)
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
        n_sines, seed = _sines_and_seed(spec, where, DEFAULT_NOISE_SINES)
        return [_Noise(std, bw, seed + vehicle, n_sines)]
    if kind == "dryden":
        _check_keys(spec, {"sigma", "length", "airspeed", "gain", "seed", "n_sines"}, where)
        sigma, length = _vec3(spec, "sigma", where), _vec3(spec, "length", where)
        gain = _vec3(spec, "gain", where)
        V = _scalar(spec, "airspeed", where)
        if np.any(sigma < 0.0) or np.any(length <= 0.0) or V <= 0.0:
            raise ConfigError(f"{where}: dryden needs sigma >= 0, length > 0 and airspeed > 0 "
                              f"(got sigma {sigma.tolist()}, length {length.tolist()}, airspeed {V})")
        n_sines, seed = _sines_and_seed(spec, where, DEFAULT_DRYDEN_SINES)
        return [_Dryden(sigma, length, V, gain, seed + vehicle, n_sines)]
    if kind == "paper_group_b":
        _check_keys(spec, set(), where)
        return [_group_b]
    if kind == "paper_group_c":
        _check_keys(spec, set(), where)
        return [_group_c]
    raise ConfigError(
        f"{where}.type: unknown disturbance type {kind!r} (expected one of "
        "none, constant, step, sinusoid, noise, dryden, paper_group_b, paper_group_c)")


class DisturbanceModel:
    """Time-varying disturbances of all channels, for n quadrotors."""

    def __init__(self, n: int, signals: Mapping[str, list]) -> None:
        self.n = int(n)
        # payload channels: list of Signals; quad channels: per-vehicle lists
        self._sig = {ch: signals.get(ch, [] if ch not in _PER_VEHICLE else [[]] * self.n)
                     for ch in CHANNELS}
        #: the channels with a signal (the others stay zero in a table)
        self._active = [(ch, s) for ch, s in self._sig.items() if (any(s) if ch in _PER_VEHICLE else s)]
        self.is_zero = not self._active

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

    def table(self, times: np.ndarray) -> np.ndarray:
        """Values at many times as a table (:func:`as_table`: one record per time,
        what the plant's kernels take); channels without signals stay zero."""
        t = np.asarray(times, dtype=float).reshape(-1)
        tab = records.table(table_dtype(self.n), t.size)
        for ch, sigs in self._active:
            if ch in _PER_VEHICLE:
                col = tab[ch]                          # (K, n, 3) view
                for i, si in enumerate(sigs):
                    if si:
                        col[:, i, :] = self._sum(si, t)
            else:
                tab[ch] = self._sum(sigs, t)
        return tab

    def tables(self, times: np.ndarray) -> Disturbances:
        """Values at many times: (Dx0 (K,3), DR0 (K,3), Dxi (K,n,3), DRi (K,n,3),
        phi_x (K,3), phi_R (K,3)) float64, views of one :meth:`table`."""
        tab = self.table(times)
        return Disturbances(*(tab[ch] for ch in CHANNELS))

    def block_table(self, t_base: np.ndarray, offsets: np.ndarray) -> np.ndarray:
        """:meth:`table` at the times t_base[b] + offsets[s] (row b*S + s) of
        B control periods at once; t_base (B,) evenly spaced [s], offsets (S,) [s].
        Signals with a block form (noise) use it; the others are evaluated at
        the same flattened times as :meth:`table` would be."""
        t_base = np.asarray(t_base, dtype=float).reshape(-1)
        offsets = np.asarray(offsets, dtype=float).reshape(-1)
        t = (t_base[:, None] + offsets[None, :]).reshape(-1)
        tab = records.table(table_dtype(self.n), t.size)
        for ch in CHANNELS:
            sigs = self._sig[ch]
            per = sigs if ch in _PER_VEHICLE else [sigs]
            col = tab[ch]
            for i, si in enumerate(per):
                for sg in si:
                    v = sg.block(t_base, offsets) if hasattr(sg, "block") else sg(t)
                    if ch in _PER_VEHICLE:
                        col[:, i, :] += v
                    else:
                        col += v
        return tab

    def evaluate(self, t: float) -> Disturbances:
        """All disturbances at time t [s]."""
        Dx0, DR0, Dxi, DRi, px, pr = self.tables(np.array([float(t)]))
        return Disturbances(Dx0[0].copy(), DR0[0].copy(), Dxi[0].copy(), DRi[0].copy(),
                            px[0].copy(), pr[0].copy())


class DisturbanceSchedule:
    """The disturbance tables of a plant's control grid, computed a block of
    control periods at a time (per-step Python was the plant's largest cost
    with Groups B-F's noise: ~240 us a period against ~10 us now).

    The grid is the plant's own: t_0 = ``t0``, t_{k+1} = t_k + ``nsub`` * ``h``
    (the same float additions as :meth:`cable_sim.plant.Plant.step`, so the
    times are the plant's to the bit); period k has ``nsub`` physics steps of
    ``len(nodes)`` stages at t_k + (j + c) h, as :func:`cable_sim.integrators.stage_times`.
    ``tables(k)`` gives rows k*R .. (k+1)*R - 1 of the cached table (R = nsub *
    stages, :func:`as_table`); ``now(k)`` the one-row table at t_k. Values equal :meth:`DisturbanceModel.tables`
    to rounding (1e-14 relative for noise, bit-identical for the others)."""

    def __init__(self, model: DisturbanceModel, t0: float, h: float, nsub: int,
                 nodes: np.ndarray, block: int = 100) -> None:
        self.model, self.h, self.nsub, self.block = model, float(h), int(nsub), int(block)
        self.t0 = float(t0)
        self.offsets = ((np.arange(self.nsub)[:, None] + np.asarray(nodes)[None, :]) * self.h).reshape(-1)
        self.rows = self.offsets.size
        self._first = -10 ** 12      # index of the first period of the cached block (none yet)
        self._table = np.empty(0)
        self._times = np.empty(0)
        self._t_next = self.t0       # accumulated grid time after the cached block
        self._k_next = 0

    def time(self, k: int) -> float:
        """t_k [s] of the grid (only for k inside the cached block or the next one)."""
        self._ensure(k)
        return float(self._times[k - self._first])

    def _ensure(self, k: int) -> None:
        if 0 <= k - self._first < self.block:
            return
        if k != self._k_next:        # restart the accumulation from t0 (a jump, rare)
            self._t_next, self._k_next = self.t0, 0
            step = self.nsub * self.h
            while self._k_next < k:
                self._t_next = self._t_next + step
                self._k_next += 1
        times = np.empty(self.block + 1)
        t, step = self._t_next, self.nsub * self.h
        for b in range(self.block + 1):
            times[b] = t
            t = t + step             # the plant's accumulation, float for float
        # one period more than the block: now(k) of the block's last period + 1
        self._table = self.model.block_table(times, self.offsets)
        self._times, self._first = times, k
        self._t_next, self._k_next = float(times[self.block]), k + self.block

    def tables(self, k: int, end: bool = False) -> np.ndarray:
        """The table (:func:`as_table`) of control period k's stage evaluations (a view);
        with ``end``, one row more: ``now(k + 1)``, the period's end."""
        self._ensure(k)
        a = (k - self._first) * self.rows
        return self._table[a:a + self.rows + int(end)]

    def block_of(self, k: int) -> tuple[np.ndarray, int]:
        """(the cached table holding period k, its first period ``first``): period j's rows
        start at (j - first) * rows, for first <= j < first + block, and the row after the
        last period's is the next period's start (what :meth:`tables` and :meth:`now` return
        views of)."""
        self._ensure(k)
        return self._table, self._first

    def now(self, k: int) -> np.ndarray:
        """The one-row table at t_k (stage 0 of period k); k may be one past the cached block."""
        if k - self._first == self.block:
            a = self.block * self.rows
            return self._table[a:a + 1]
        self._ensure(k)
        a = (k - self._first) * self.rows
        return self._table[a:a + 1]
