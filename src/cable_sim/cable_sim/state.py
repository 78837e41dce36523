"""Plant state container and its flat-vector layout.

Configuration (Lee 2018 Sec. II, written in ENU like the paper):

* ``x0`` (3,)     payload centre of mass [m, inertial ENU]
* ``v0`` (3,)     payload velocity [m/s, inertial]
* ``R0`` (3,3)    payload attitude, body -> inertial [-]
* ``W0`` (3,)     payload angular velocity Omega_0 [rad/s, payload body]
* ``q``  (n,3)    unit vectors quadrotor i -> attachment point C_i [-, inertial]
* ``w``  (n,3)    cable angular velocities omega_i, q_dot_i = omega_i x q_i,
                  omega_i . q_i = 0 [rad/s, inertial]
* ``R``  (n,3,3)  quadrotor attitudes, body -> inertial [-]
* ``W``  (n,3)    quadrotor angular velocities Omega_i [rad/s, quadrotor body]
* ``taut`` (n,)   cable i taut (True) or slack (False) [-]
* ``d``  (n,)     distance |C_i - x_i| from quadrotor i to C_i [m]; = l_i when taut
* ``d_dot`` (n,)  its rate [m/s]; 0 when taut

(``taut``, ``d``, ``d_dot`` default to every cable taut.) A slack cable's
``q_i`` is the unit vector from quadrotor i to C_i and ``omega_i`` the rate
of that direction (``q_i_dot = omega_i x q_i``, ``omega_i . q_i = 0``):
``q_i = (C_i - x_i)/d_i``, ``omega_i = q_i x (v_Ci - v_i)/d_i``.

Derived: quadrotor positions ``x_i = x0 + R0 rho_i - d_i q_i`` [m, inertial]
and velocities ``v_i = v0 + R0 (Omega_0 x rho_i) - d_dot_i q_i - d_i (omega_i x q_i)``
(taut: ``d_i = l_i``, ``d_dot_i = 0``).

Flat layout (float64, length ``18 + 18 n``; rotation matrices row-major)::

    [ x0 (3) | v0 (3) | R0 (9) | W0 (3) | q (3n) | w (3n) | R (9n) | W (3n) ]
      0        3        6        15       18       18+3n    18+6n    18+15n

The plant integrates the *hybrid* vector (length ``18 + 24 n``): the flat
layout, then every vehicle's own translational state, which is its state
while its cable is slack (Cartesian, so free flight is integrated exactly)::

    [ flat (18+18n) | x_i (3n) | v_i (3n) ]      (+ the taut flags, kept apart)
                      18+18n     18+21n

The offsets are defined here once (:data:`PER_VEHICLE`, :func:`vehicle_offsets`, a
numba function the kernels of :mod:`cable_sim.dynamics` and :mod:`cable_sim.integrators`
call; the payload part's :data:`OX0` ... :data:`PAYLOAD_SIZE` in
:mod:`sanm_common.taut_cables`, whose kernels read it, re-exported here); :func:`offsets`
gives them as slices.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sanm_common.errors import InputRejected
from sanm_common.so3 import project_so3
# offsets of x0, v0, R0 (row-major), Omega0 in the flat state, and the payload part's size:
# the kernels of sanm_common.taut_cables read R0, Omega0 there (the ground station's
# predictor's flat state has the same payload part)
from sanm_common.taut_cables import OR0, OV0, OW0, OX0, PAYLOAD_SIZE

from ._jit import njit
from .params import PlantParams


#: the per-vehicle blocks after the payload part, in order: (name, floats per vehicle);
#: q .. W the flat state, xs, vs the hybrid vector's slack-flight states
PER_VEHICLE = (("q", 3), ("w", 3), ("R", 9), ("W", 3), ("xs", 3), ("vs", 3))
_FLAT_PER_VEHICLE = 18        # q .. W
_HYBRID_PER_VEHICLE = 24      # q .. vs
assert _FLAT_PER_VEHICLE == sum(k for _, k in PER_VEHICLE[:4])
assert _HYBRID_PER_VEHICLE == sum(k for _, k in PER_VEHICLE)


@njit(cache=True)
def vehicle_offsets(n):
    """(oq, ow, oR, oW, oX, oV): where each per-vehicle block (:data:`PER_VEHICLE`) starts
    for ``n`` vehicles (vehicle i's q_i at oq + 3 i, R_i at oR + 9 i, ...)."""
    oq = PAYLOAD_SIZE
    ow = oq + 3 * n
    oR = ow + 3 * n
    oW = oR + 9 * n
    oX = oW + 3 * n
    oV = oX + 3 * n
    return oq, ow, oR, oW, oX, oV


def state_size(n: int) -> int:
    """Length of the flat state vector for n quadrotors."""
    return PAYLOAD_SIZE + _FLAT_PER_VEHICLE * n


def hybrid_size(n: int) -> int:
    """Length of the hybrid vector the plant integrates (see module docstring)."""
    return PAYLOAD_SIZE + _HYBRID_PER_VEHICLE * n


def offsets(n: int) -> dict[str, slice]:
    """Slices of each field in the flat state vector (see module docstring)."""
    out = {"x0": slice(OX0, OV0), "v0": slice(OV0, OR0), "R0": slice(OR0, OW0), "W0": slice(OW0, PAYLOAD_SIZE)}
    a = PAYLOAD_SIZE
    for name, k in PER_VEHICLE:
        out[name] = slice(a, a + k * n)
        a += k * n
    return out


_SHAPES = {"x0": (3,), "v0": (3,), "R0": (3, 3), "W0": (3,)}
_SHAPES_N = {"q": (3,), "w": (3,), "R": (3, 3), "W": (3,)}


@dataclass(eq=False)
class PlantState:
    """Full plant state (see module docstring for symbols, units, frames)."""

    x0: np.ndarray
    v0: np.ndarray
    R0: np.ndarray
    W0: np.ndarray
    q: np.ndarray
    w: np.ndarray
    R: np.ndarray
    W: np.ndarray
    taut: np.ndarray | None = None
    d: np.ndarray | None = None
    d_dot: np.ndarray | None = None

    def __post_init__(self) -> None:
        for k in ("x0", "v0", "R0", "W0", "q", "w", "R", "W"):
            setattr(self, k, np.array(getattr(self, k), dtype=np.float64))
        n = self.q.shape[0] if self.q.ndim == 2 else 0
        self.taut = np.ones(n, dtype=bool) if self.taut is None else np.array(self.taut, dtype=bool)
        for k in ("d", "d_dot"):
            v = getattr(self, k)
            setattr(self, k, None if v is None else np.array(v, dtype=np.float64))

    @property
    def all_taut(self) -> bool:
        return bool(np.all(self.taut))

    def lengths(self, params: PlantParams) -> np.ndarray:
        """d_i [m]: l_i for a taut cable, the distance to C_i for a slack one."""
        if self.d is None:
            return np.array(params.l)
        return np.where(self.taut, params.l, self.d)

    def length_rates(self) -> np.ndarray:
        """d_dot_i [m/s] (0 for a taut cable)."""
        if self.d_dot is None:
            return np.zeros(self.n)
        return np.where(self.taut, 0.0, self.d_dot)

    @property
    def n(self) -> int:
        return int(self.q.shape[0])

    def validate(self, n: int | None = None) -> "PlantState":
        """Check shapes and finiteness; raise InputRejected naming the field."""
        n = self.q.shape[0] if n is None else n
        for k, shp in _SHAPES.items():
            if getattr(self, k).shape != shp:
                raise InputRejected(f"state.{k} must have shape {shp}, got {getattr(self, k).shape}")
        for k, shp in _SHAPES_N.items():
            if getattr(self, k).shape != (n,) + shp:
                raise InputRejected(
                    f"state.{k} must have shape {(n,) + shp}, got {getattr(self, k).shape}")
        for k in ("x0", "v0", "R0", "W0", "q", "w", "R", "W"):
            if not np.all(np.isfinite(getattr(self, k))):
                raise InputRejected(f"state.{k} must be finite")
        if np.any(np.linalg.norm(self.q, axis=1) <= np.finfo(float).tiny):
            raise InputRejected("state.q must be non-zero (a direction per cable)")
        if self.taut.shape != (n,):
            raise InputRejected(f"state.taut must have shape ({n},), got {self.taut.shape}")
        for k in ("d", "d_dot"):
            v = getattr(self, k)
            if v is None:
                continue
            if v.shape != (n,):
                raise InputRejected(f"state.{k} must have shape ({n},), got {v.shape}")
            if not np.all(np.isfinite(v)):
                raise InputRejected(f"state.{k} must be finite")
        if not self.all_taut and self.d is None:
            raise InputRejected("state.d is needed for a slack cable (its distance to C_i)")
        if self.d is not None and np.any(~self.taut & (self.d <= 0.0)):
            raise InputRejected("state.d must be > 0 for a slack cable")
        return self

    def copy(self) -> "PlantState":
        return PlantState(self.x0, self.v0, self.R0, self.W0, self.q, self.w, self.R, self.W,
                          self.taut, self.d, self.d_dot)

    # -- flat vector -----------------------------------------------------
    def pack(self) -> np.ndarray:
        """Flat float64 vector in the documented layout."""
        return np.concatenate([self.x0, self.v0, self.R0.reshape(-1), self.W0,
                               self.q.reshape(-1), self.w.reshape(-1),
                               self.R.reshape(-1), self.W.reshape(-1)])

    @classmethod
    def unpack(cls, y: np.ndarray, n: int) -> "PlantState":
        """Inverse of :meth:`pack` (copies)."""
        y = np.asarray(y, dtype=np.float64)
        if y.shape != (state_size(n),):
            raise InputRejected(f"state vector must have shape ({state_size(n)},), got {y.shape}")
        s = offsets(n)
        return cls(y[s["x0"]], y[s["v0"]], y[s["R0"]].reshape(3, 3), y[s["W0"]],
                   y[s["q"]].reshape(n, 3), y[s["w"]].reshape(n, 3),
                   y[s["R"]].reshape(n, 3, 3), y[s["W"]].reshape(n, 3))

    # -- derived quantities ------------------------------------------------
    def attachment_points(self, params: PlantParams) -> np.ndarray:
        """C_i = x0 + R0 rho_i, (n,3) [m, inertial]."""
        return self.x0 + params.rho @ self.R0.T

    def attachment_velocities(self, params: PlantParams) -> np.ndarray:
        """v_Ci = v0 + R0 (Omega_0 x rho_i), (n,3) [m/s, inertial]."""
        return self.v0 + np.cross(self.W0, params.rho) @ self.R0.T

    def quad_positions(self, params: PlantParams) -> np.ndarray:
        """x_i = x0 + R0 rho_i - d_i q_i, (n,3) [m, inertial]."""
        return self.attachment_points(params) - self.lengths(params)[:, None] * self.q

    def quad_velocities(self, params: PlantParams) -> np.ndarray:
        """v_i = v0 + R0 (Omega_0 x rho_i) - d_dot_i q_i - d_i (omega_i x q_i), (n,3) [m/s, inertial]."""
        return (self.attachment_velocities(params) - self.length_rates()[:, None] * self.q
                - self.lengths(params)[:, None] * np.cross(self.w, self.q))

    def hybrid(self, params: PlantParams) -> np.ndarray:
        """The hybrid vector (module docstring): the flat state, then x_i, v_i of every
        vehicle (its own state where the cable is slack, the taut kinematics elsewhere)."""
        return np.concatenate([self.pack(), self.quad_positions(params).reshape(-1),
                               self.quad_velocities(params).reshape(-1)])

    @classmethod
    def from_hybrid(cls, z: np.ndarray, taut: np.ndarray, params: PlantParams) -> "PlantState":
        """Inverse of :meth:`hybrid` for the modes ``taut`` (n,): a slack cable's q_i,
        omega_i, d_i, d_dot_i from its vehicle's x_i, v_i and C_i (module docstring)."""
        n = params.n
        st = cls.unpack(np.asarray(z)[:state_size(n)], n)
        taut = np.asarray(taut, dtype=bool).copy()
        st.taut = taut
        if taut.all():
            return st
        s = offsets(n)
        x = np.asarray(z)[s["xs"]].reshape(n, 3)
        v = np.asarray(z)[s["vs"]].reshape(n, 3)
        h = st.attachment_points(params) - x
        d = np.linalg.norm(h, axis=1)
        q = h / d[:, None]
        vr = st.attachment_velocities(params) - v
        sl = ~taut
        st.q[sl] = q[sl]
        st.w[sl] = (np.cross(q, vr) / d[:, None])[sl]
        st.d = np.where(taut, params.l, d)
        st.d_dot = np.where(taut, 0.0, np.sum(q * vr, axis=1))
        return st

    def reproject(self) -> "PlantState":
        """Project in place onto the configuration manifold: R0, R_i onto SO(3)
        (polar factor), q_i onto S^2, and remove the part of omega_i along q_i
        (it does not move the cable). Returns self."""
        self.R0 = project_so3(self.R0)
        self.R = project_so3(self.R)
        self.q = self.q / np.linalg.norm(self.q, axis=1, keepdims=True)
        self.w = self.w - np.sum(self.w * self.q, axis=1, keepdims=True) * self.q
        return self
