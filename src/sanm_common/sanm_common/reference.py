"""Payload reference trajectories with analytic derivatives.

``Reference.from_dict(section)`` takes the nested ``reference`` section of
a scenario::

    reference:
      type: paper_circle            # paper_circle | climbing_circle | figure_eight | smooth_box | hover
      paper_circle: {centre: [-4.0, 0.0], radius: 4.0, period: 10.0, height: 1.0}
      climbing_circle: {...}        # only the section named by ``type`` is read

(``params: {...}`` instead of the per-type section is accepted too.)
``evaluate(t)`` returns fresh arrays

    x (3,) [m], v (3,) [m/s], a (3,) [m/s^2], j (3,) [m/s^3], s (3,) [m/s^4]  (inertial ENU)
    R (3,3) R0d (body -> inertial), W (3,) Omega0d [rad/s], W_dot (3,) [rad/s^2]
    (both in the R0d body frame, Omega0d = (R0d^T R0d')^vee, Eq. (20) Omega0;
    printed equation numbers, docs/equations.md)

Trajectories
    paper_circle     paper Sec. 5, Groups A-C: x0d = (cx + r cos(w t + phase),
                     cy + r sin(w t + phase), height), w = 2 pi / period (Eq. (84));
                     R0d faces the direction of motion,
                     R0d = [x'/|x'|, e3 x x'/|e3 x x'|, e3] (Eq. (85))
                     = Rz(psi), psi = atan2(y', x'), so Omega0d = (0, 0, psi'),
                     Omega0d' = (0, 0, psi'') with psi' = (x'y'' - y'x'')/(x'^2 + y'^2)
                     and psi'' from its quotient rule (analytic, any planar path).
    climbing_circle  project (Groups D-F, fixed attitude Rz(yaw)): the circle above plus
                     z = z0 + climb * sigma((t - climb_start)/climb_time).
    figure_eight     project: x = cx + ax sin(w t), y = cy + ay sin(2 w t),
                     z = z0 + dz sin(w t + z_phase); fixed attitude Rz(yaw).
    smooth_box       project: a width x depth box traversed edge by edge, each edge a
                     C^4 smooth step of duration edge_time; consecutive edges overlap by
                     `overlap` seconds (0 = stop at every corner, > 0 = rounded corners,
                     < edge_time/2), lap period 4 (edge_time - overlap); starts at rest
                     at `corner`; z = z0 + climb * sigma((t - climb_start)/climb_time);
                     fixed attitude Rz(yaw).
    hover            project: constant position, fixed attitude (tests, trim).

sigma is the C^4 "smoothstep" 126 s^5 - 420 s^6 + 540 s^7 - 315 s^8 + 70 s^9 on
[0, 1] (0 before, 1 after): derivatives 1..4 vanish at both ends, so every
trajectory here has continuous position derivatives up to the 4th.

Compiled twin: :func:`reference_to` evaluates the same formulas in one numba call from
:meth:`Reference.kernel_constants` (a record, :data:`KERNEL_DTYPE`), operation for
operation as the classes here (the same libm calls, ``x ** k`` as ``pow``): the ROS-free
loop's compiled path (sanm_bringup.analysis.loop_kernel) calls it every period;
tests/sanm_common/test_reference.py holds it equal to :meth:`Reference.evaluate`.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from .config import Tracked, check_known
from .errors import ConfigError
from .jit import njit

_SIG = (0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0)


def smoothstep9(tau: float) -> tuple[float, float, float, float, float]:
    """sigma(tau) and its first four derivatives w.r.t. tau (clipped outside [0, 1])."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0, 0.0, 0.0
    out = []
    coef = list(_SIG)
    for _ in range(5):
        acc = 0.0
        for c in reversed(coef):
            acc = acc * tau + c
        out.append(acc)
        coef = [k * coef[k] for k in range(1, len(coef))]
    return tuple(out)  # type: ignore[return-value]


def _smooth_offset(t: float, start: float, duration: float, amount: float) -> np.ndarray:
    """amount * sigma((t - start)/duration) and its 4 time derivatives, (5,)."""
    s = smoothstep9((t - start) / duration)
    return np.array([amount * s[k] / duration ** k for k in range(5)])


def _rz(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class _Params:
    def __init__(self, d: Mapping, where: str) -> None:
        if not isinstance(d, Mapping):
            raise ConfigError(f"{where} must be a mapping of parameters, got {d!r}")
        self.d, self.where = Tracked(d), where

    def num(self, key: str, default: Any = ..., positive: bool = False,
            nonneg: bool = False) -> float:
        if key not in self.d:
            if default is ...:
                raise ConfigError(f"missing parameter {self.where}.{key}")
            return float(default)
        v = self.d[key]
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) \
                or not math.isfinite(float(v)):
            raise ConfigError(f"{self.where}.{key} must be a finite number, got {v!r}")
        v = float(v)
        if positive and v <= 0.0:
            raise ConfigError(f"{self.where}.{key} must be > 0, got {v}")
        if nonneg and v < 0.0:
            raise ConfigError(f"{self.where}.{key} must be >= 0, got {v}")
        return v

    def vec(self, key: str, size: int, default: Any = ...) -> np.ndarray:
        if key not in self.d:
            if default is ...:
                raise ConfigError(f"missing parameter {self.where}.{key}")
            return np.asarray(default, dtype=float)
        try:
            a = np.asarray(self.d[key], dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ConfigError(f"{self.where}.{key} must be numeric, got {self.d[key]!r}") from None
        if a.size != size or not np.all(np.isfinite(a)):
            raise ConfigError(f"{self.where}.{key} must be {size} finite values, got "
                              f"{self.d[key]!r}")
        return a


class Reference:
    """Base class: subclasses implement :meth:`_position` -> (5,3) and :meth:`_attitude`."""

    kind = "base"

    def evaluate(self, t: float) -> dict:
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"reference time must be finite, got {t}")
        P = self._position(t)
        R, W, Wd = self._attitude(t, P)
        return {"x": P[0].copy(), "v": P[1].copy(), "a": P[2].copy(), "j": P[3].copy(),
                "s": P[4].copy(), "R": R, "W": W, "W_dot": Wd}

    __call__ = evaluate

    # fixed-attitude default
    def _attitude(self, t: float, P: np.ndarray):
        return _rz(self.yaw), np.zeros(3), np.zeros(3)

    def _position(self, t: float) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def kernel_constants(self) -> np.ndarray | None:
        """The record :func:`reference_to` evaluates this trajectory from (:data:`KERNEL_DTYPE`),
        or None when it has no compiled twin (a subclass defined elsewhere)."""
        return None

    @staticmethod
    def from_dict(d: Mapping) -> "Reference":
        if not isinstance(d, Mapping):
            raise ConfigError("parameter section 'reference' must be a mapping")
        kind = d.get("type")
        if kind not in _TYPES:
            raise ConfigError(f"reference.type must be one of {sorted(_TYPES)}, got {kind!r}")
        check_known(d, {"type", "params", *_TYPES}, "reference")
        if "params" in d:
            sub, where = d["params"], "reference.params"
        else:
            sub, where = d.get(kind, {}), f"reference.{kind}"
        p = _Params(sub, where)
        ref = _TYPES[kind](p)
        p.d.check_all_read(where)     # a misspelt key of the chosen kind is an error
        return ref


class PaperCircle(Reference):
    """Sec. 5 circle (Eq. (84)), attitude facing the direction of motion (Eq. (85))."""

    kind = "paper_circle"

    def __init__(self, p: _Params) -> None:
        self._read_circle(p)
        self.height = p.num("height")

    def _read_circle(self, p: _Params) -> None:
        """The circle's own parameters (centre, radius, period, phase) and its rate w."""
        self.centre = p.vec("centre", 2)
        self.radius = p.num("radius", positive=True)
        self.period = p.num("period", positive=True)
        self.phase = p.num("phase", 0.0)
        self.w = 2.0 * math.pi / self.period

    def _circle(self, t: float) -> np.ndarray:
        r, w = self.radius, self.w
        th = w * t + self.phase
        c, s = math.cos(th), math.sin(th)
        P = np.zeros((5, 3))
        # d^k/dt^k (r cos th, r sin th) = r w^k (cos(th + k pi/2), sin(th + k pi/2))
        P[0, :2] = (r * c, r * s)
        P[1, :2] = (-r * w * s, r * w * c)
        P[2, :2] = (-r * w ** 2 * c, -r * w ** 2 * s)
        P[3, :2] = (r * w ** 3 * s, -r * w ** 3 * c)
        P[4, :2] = (r * w ** 4 * c, r * w ** 4 * s)
        P[0, :2] += self.centre
        return P

    def _position(self, t: float) -> np.ndarray:
        P = self._circle(t)
        P[0, 2] = self.height
        return P

    def _attitude(self, t: float, P: np.ndarray):
        vx, vy = P[1, 0], P[1, 1]
        ax, ay = P[2, 0], P[2, 1]
        jx, jy = P[3, 0], P[3, 1]
        D = vx * vx + vy * vy
        if D <= 0.0:  # pragma: no cover - the circle never stops
            raise ValueError("paper_circle: heading undefined at zero velocity")
        N = vx * ay - vy * ax
        Nd = vx * jy - vy * jx                 # (ax ay - ay ax) cancels
        Dd = 2.0 * (vx * ax + vy * ay)
        psi = math.atan2(vy, vx)
        psid = N / D
        psidd = (Nd * D - N * Dd) / (D * D)
        return _rz(psi), np.array([0.0, 0.0, psid]), np.array([0.0, 0.0, psidd])

    def _circle_fields(self) -> dict:
        return {"centre": self.centre, "radius": self.radius, "phase": self.phase, "w": self.w,
                "w_pow": _powers(self.w)}

    def kernel_constants(self) -> np.ndarray:
        return _kernel_record(PAPER_CIRCLE, height=self.height, **self._circle_fields())


class ClimbingCircle(PaperCircle):
    """Circle with a smooth climb; fixed attitude Rz(yaw)."""

    kind = "climbing_circle"

    def __init__(self, p: _Params) -> None:
        self._read_circle(p)
        self.z0 = p.num("z0")
        self.climb = p.num("climb")
        self.climb_start = p.num("climb_start", 0.0)
        self.climb_time = p.num("climb_time", positive=True)
        self.yaw = p.num("yaw", 0.0)

    def _position(self, t: float) -> np.ndarray:
        P = self._circle(t)
        P[:, 2] = _smooth_offset(t, self.climb_start, self.climb_time, self.climb)
        P[0, 2] += self.z0
        return P

    _attitude = Reference._attitude

    def kernel_constants(self) -> np.ndarray:
        return _kernel_record(CLIMBING_CIRCLE, z0=self.z0, yaw=self.yaw, **_climb_fields(self),
                              **self._circle_fields())


class FigureEight(Reference):
    """Lemniscate of Gerono with altitude change; fixed attitude Rz(yaw)."""

    kind = "figure_eight"

    def __init__(self, p: _Params) -> None:
        self.centre = p.vec("centre", 2)
        self.ax = p.num("ax", positive=True)
        self.ay = p.num("ay", positive=True)
        self.period = p.num("period", positive=True)
        self.z0 = p.num("z0")
        self.dz = p.num("dz")
        self.z_phase = p.num("z_phase", 0.0)
        self.yaw = p.num("yaw", 0.0)
        self.w = 2.0 * math.pi / self.period

    @staticmethod
    def _sin(A: float, k: float, ph: float, t: float) -> np.ndarray:
        """A sin(k t + ph) and its 4 derivatives."""
        return np.array([A * k ** n * math.sin(k * t + ph + n * math.pi / 2) for n in range(5)])

    def _position(self, t: float) -> np.ndarray:
        w = self.w
        P = np.empty((5, 3))
        P[:, 0] = self._sin(self.ax, w, 0.0, t)
        P[:, 1] = self._sin(self.ay, 2.0 * w, 0.0, t)
        P[:, 2] = self._sin(self.dz, w, self.z_phase, t)
        P[0] += (self.centre[0], self.centre[1], self.z0)
        return P

    def kernel_constants(self) -> np.ndarray:
        return _kernel_record(FIGURE_EIGHT, centre=self.centre, ax=self.ax, ay=self.ay, dz=self.dz,
                              z_phase=self.z_phase, z0=self.z0, yaw=self.yaw, w=self.w,
                              w_pow=_powers(self.w), w2_pow=_powers(2.0 * self.w))


class SmoothBox(Reference):
    """Box traversed with C^4 smooth steps, overlapping edges round the corners."""

    kind = "smooth_box"

    def __init__(self, p: _Params) -> None:
        self.corner = p.vec("corner", 2)
        self.width = p.num("width")
        self.depth = p.num("depth")
        self.edge_time = p.num("edge_time", positive=True)
        self.overlap = p.num("overlap", 0.0, nonneg=True)
        if self.overlap >= 0.5 * self.edge_time:
            raise ConfigError(f"{p.where}.overlap must be < edge_time/2 = "
                              f"{0.5 * self.edge_time}, got {self.overlap}")
        self.z0 = p.num("z0")
        self.climb = p.num("climb")
        self.climb_start = p.num("climb_start", 0.0)
        self.climb_time = p.num("climb_time", positive=True)
        self.yaw = p.num("yaw", 0.0)
        self.step = self.edge_time - self.overlap          # start-to-start of edges
        self.lap = 4.0 * self.step

    def _lap(self, t: float) -> np.ndarray:
        """One lap started at t = 0 (zero before, back to zero after 4 steps + overlap)."""
        T, S = self.edge_time, self.step
        P = np.zeros((5, 3))
        P[:, 0] = (_smooth_offset(t, 0.0, T, self.width)
                   - _smooth_offset(t, 2.0 * S, T, self.width))
        P[:, 1] = (_smooth_offset(t, S, T, self.depth)
                   - _smooth_offset(t, 3.0 * S, T, self.depth))
        return P

    def _position(self, t: float) -> np.ndarray:
        k = max(0, math.floor(t / self.lap))
        P = self._lap(t - k * self.lap)
        if k >= 1:                                          # tail of the previous lap
            P += self._lap(t - (k - 1) * self.lap)
        P[0, 0] += self.corner[0]
        P[0, 1] += self.corner[1]
        P[:, 2] = _smooth_offset(t, self.climb_start, self.climb_time, self.climb)
        P[0, 2] += self.z0
        return P

    def kernel_constants(self) -> np.ndarray:
        return _kernel_record(SMOOTH_BOX, corner=self.corner, width=self.width, depth=self.depth,
                              edge_time=self.edge_time, edge_pow=_powers(self.edge_time), step=self.step,
                              lap=self.lap, z0=self.z0, yaw=self.yaw, **_climb_fields(self))


class Hover(Reference):
    """Constant position, fixed attitude."""

    kind = "hover"

    def __init__(self, p: _Params) -> None:
        self.position = p.vec("position", 3)
        self.yaw = p.num("yaw", 0.0)

    def _position(self, t: float) -> np.ndarray:
        P = np.zeros((5, 3))
        P[0] = self.position
        return P

    def kernel_constants(self) -> np.ndarray:
        return _kernel_record(HOVER, position=self.position, yaw=self.yaw)


_TYPES = {c.kind: c for c in (PaperCircle, ClimbingCircle, FigureEight, SmoothBox, Hover)}

__all__ = ["Reference", "PaperCircle", "ClimbingCircle", "FigureEight", "SmoothBox", "Hover",
           "smoothstep9", "reference_to", "KERNEL_DTYPE"]


# ============================================================================ the compiled twin
#: the trajectory kinds of :data:`KERNEL_DTYPE`'s ``kind``
PAPER_CIRCLE, CLIMBING_CIRCLE, FIGURE_EIGHT, SMOOTH_BOX, HOVER = range(5)

#: what :func:`reference_to` reads (units as the classes' parameters: [m], [s], [rad],
#: [rad/s]); a kind reads its own fields, the others stay 0. ``*_pow`` (5,): the powers
#: x**0 .. x**4 of w [rad/s], 2 w (figure_eight's y), edge_time [s] as Python computes
#: them (``x ** k``); ``climb_pow`` those of climb_time; ``sig`` (5, 10) the
#: coefficients of sigma and its four derivatives (:func:`smoothstep9`), highest last.
KERNEL_DTYPE = np.dtype([
    ("kind", "i8"), ("centre", "f8", (2,)), ("radius", "f8"), ("phase", "f8"), ("w", "f8"),
    ("w_pow", "f8", (5,)), ("w2_pow", "f8", (5,)), ("height", "f8"), ("z0", "f8"), ("yaw", "f8"),
    ("climb", "f8"), ("climb_start", "f8"), ("climb_time", "f8"), ("climb_pow", "f8", (5,)),
    ("ax", "f8"), ("ay", "f8"), ("dz", "f8"), ("z_phase", "f8"),
    ("corner", "f8", (2,)), ("width", "f8"), ("depth", "f8"), ("edge_time", "f8"), ("edge_pow", "f8", (5,)),
    ("step", "f8"), ("lap", "f8"), ("position", "f8", (3,)), ("sig", "f8", (5, 10))])


def _sig_table() -> np.ndarray:
    """The coefficient lists smoothstep9 evaluates, derived the same way (zero padded)."""
    tab = np.zeros((5, 10))
    coef = list(_SIG)
    for d in range(5):
        tab[d, :len(coef)] = coef
        coef = [k * coef[k] for k in range(1, len(coef))]
    return tab


def _powers(x: float) -> np.ndarray:
    return np.array([x ** k for k in range(5)])


def _climb_fields(ref) -> dict:
    return {"climb": ref.climb, "climb_start": ref.climb_start, "climb_time": ref.climb_time,
            "climb_pow": _powers(ref.climb_time)}


def _kernel_record(kind: int, **fields) -> np.ndarray:
    from .records import record
    rec = record(KERNEL_DTYPE)
    rec["kind"] = kind
    rec["sig"] = _sig_table()
    for k, v in fields.items():
        rec[k] = v
    return rec


@njit
def _smoothstep_to(tau, sig, s):
    """smoothstep9: sigma(tau) and its four derivatives into s (5,)."""
    if tau <= 0.0:
        for d in range(5):
            s[d] = 0.0
        return
    if tau >= 1.0:
        s[0] = 1.0
        for d in range(1, 5):
            s[d] = 0.0
        return
    for d in range(5):
        acc = 0.0
        for j in range(9, -1, -1):
            acc = acc * tau + sig[d, j]
        s[d] = acc


@njit
def _smooth_offset_to(t, start, duration, amount, dpow, sig, s, out):
    """_smooth_offset: amount sigma((t - start)/duration) and its 4 time derivatives into
    out (5,) (``dpow`` the powers of duration, ``s`` (5,) scratch)."""
    _smoothstep_to((t - start) / duration, sig, s)
    for k in range(5):
        out[k] = amount * s[k] / dpow[k]


@njit
def _circle_to(t, c, P):
    """PaperCircle._circle into P (5,3) (columns 0, 1)."""
    r = c.radius
    w, w2, w3, w4 = c.w, c.w_pow[2], c.w_pow[3], c.w_pow[4]
    th = w * t + c.phase
    cs, sn = math.cos(th), math.sin(th)
    P[0, 0], P[0, 1] = r * cs, r * sn
    P[1, 0], P[1, 1] = -r * w * sn, r * w * cs
    P[2, 0], P[2, 1] = -r * w2 * cs, -r * w2 * sn
    P[3, 0], P[3, 1] = r * w3 * sn, -r * w3 * cs
    P[4, 0], P[4, 1] = r * w4 * cs, r * w4 * sn
    P[0, 0] += c.centre[0]
    P[0, 1] += c.centre[1]


@njit
def _sin_to(A, kpow, k, ph, t, P, col):
    """FigureEight._sin: A sin(k t + ph) and its 4 derivatives into P[:, col]."""
    for n in range(5):
        P[n, col] = A * kpow[n] * math.sin(k * t + ph + n * math.pi / 2)


@njit
def _lap_to(t, c, s, col, P):
    """SmoothBox._lap(t) added into P (columns 0, 1; ``col`` (5,), ``s`` (5,) scratch)."""
    T, S = c.edge_time, c.step
    a = np.empty(5)
    _smooth_offset_to(t, 0.0, T, c.width, c.edge_pow, c.sig, s, a)
    _smooth_offset_to(t, 2.0 * S, T, c.width, c.edge_pow, c.sig, s, col)
    for k in range(5):
        P[k, 0] += a[k] - col[k]
    _smooth_offset_to(t, S, T, c.depth, c.edge_pow, c.sig, s, a)
    _smooth_offset_to(t, 3.0 * S, T, c.depth, c.edge_pow, c.sig, s, col)
    for k in range(5):
        P[k, 1] += a[k] - col[k]


@njit
def _rz_to(psi, R):
    cs, sn = math.cos(psi), math.sin(psi)
    R[0, 0], R[0, 1], R[0, 2] = cs, -sn, 0.0
    R[1, 0], R[1, 1], R[1, 2] = sn, cs, 0.0
    R[2, 0], R[2, 1], R[2, 2] = 0.0, 0.0, 1.0


@njit
def _climb_to(t, c, s, col, P):
    """P[:, 2] = z0 + climb sigma((t - climb_start)/climb_time) and its derivatives."""
    _smooth_offset_to(t, c.climb_start, c.climb_time, c.climb, c.climb_pow, c.sig, s, col)
    for k in range(5):
        P[k, 2] = col[k]
    P[0, 2] += c.z0


@njit
def reference_to(t, constants, P, R, W, W_dot):
    """:meth:`Reference.evaluate` at t [s] compiled, from ``constants`` (the record of
    :meth:`Reference.kernel_constants`): P (5,3) x0d and its four time derivatives [m, m/s,
    m/s^2, m/s^3, m/s^4, inertial], R (3,3) R0d, W (3,) Omega0d [rad/s], W_dot (3,)
    Omega0d' [rad/s^2] (R0d body), written in place. Returns 0, or 1 when paper_circle's
    heading is undefined (zero velocity: evaluate raises ValueError; nothing valid written)."""
    c = constants[0]
    kind = c.kind
    for k in range(5):
        for j in range(3):
            P[k, j] = 0.0
    s = np.empty(5)
    col = np.empty(5)
    if kind == PAPER_CIRCLE or kind == CLIMBING_CIRCLE:
        _circle_to(t, c, P)
        if kind == PAPER_CIRCLE:
            P[0, 2] = c.height
        else:
            _climb_to(t, c, s, col, P)
    elif kind == FIGURE_EIGHT:
        _sin_to(c.ax, c.w_pow, c.w, 0.0, t, P, 0)
        _sin_to(c.ay, c.w2_pow, 2.0 * c.w, 0.0, t, P, 1)
        _sin_to(c.dz, c.w_pow, c.w, c.z_phase, t, P, 2)
        P[0, 0] += c.centre[0]
        P[0, 1] += c.centre[1]
        P[0, 2] += c.z0
    elif kind == SMOOTH_BOX:
        k = max(0, math.floor(t / c.lap))
        _lap_to(t - k * c.lap, c, s, col, P)
        if k >= 1:                                          # tail of the previous lap
            _lap_to(t - (k - 1) * c.lap, c, s, col, P)
        P[0, 0] += c.corner[0]
        P[0, 1] += c.corner[1]
        _climb_to(t, c, s, col, P)
    else:
        for j in range(3):
            P[0, j] = c.position[j]
    for j in range(3):
        W[j] = 0.0
        W_dot[j] = 0.0
    if kind != PAPER_CIRCLE:
        _rz_to(c.yaw, R)
        return 0
    # PaperCircle._attitude: R0d = Rz(psi), psi = atan2(y', x')
    vx, vy, ax, ay, jx, jy = P[1, 0], P[1, 1], P[2, 0], P[2, 1], P[3, 0], P[3, 1]
    D = vx * vx + vy * vy
    if D <= 0.0:
        return 1
    N = vx * ay - vy * ax
    Nd = vx * jy - vy * jx
    Dd = 2.0 * (vx * ax + vy * ay)
    _rz_to(math.atan2(vy, vx), R)
    W[2] = N / D
    W_dot[2] = (Nd * D - N * Dd) / (D * D)
    return 0
