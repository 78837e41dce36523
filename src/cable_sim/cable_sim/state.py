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

Derived: quadrotor positions ``x_i = x0 + R0 rho_i - l_i q_i`` [m, inertial]
and velocities ``v_i = v0 + R0 (Omega_0 x rho_i) - l_i (omega_i x q_i)``.

Flat layout (float64, length ``18 + 18 n``; rotation matrices row-major)::

    [ x0 (3) | v0 (3) | R0 (9) | W0 (3) | q (3n) | w (3n) | R (9n) | W (3n) ]
      0        3        6        15       18       18+3n    18+6n    18+15n

The numba kernels in :mod:`cable_sim.dynamics` index this layout directly.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sanm_common.errors import InputRejected
from sanm_common.so3 import project_so3

from .params import PlantParams


def state_size(n: int) -> int:
    """Length of the flat state vector for n quadrotors."""
    return 18 + 18 * n


def offsets(n: int) -> dict[str, slice]:
    """Slices of each field in the flat state vector (see module docstring)."""
    return {
        "x0": slice(0, 3), "v0": slice(3, 6), "R0": slice(6, 15), "W0": slice(15, 18),
        "q": slice(18, 18 + 3 * n), "w": slice(18 + 3 * n, 18 + 6 * n),
        "R": slice(18 + 6 * n, 18 + 15 * n), "W": slice(18 + 15 * n, 18 + 18 * n),
    }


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

    def __post_init__(self) -> None:
        for k in ("x0", "v0", "R0", "W0", "q", "w", "R", "W"):
            setattr(self, k, np.array(getattr(self, k), dtype=np.float64))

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
        return self

    def copy(self) -> "PlantState":
        return PlantState(self.x0, self.v0, self.R0, self.W0, self.q, self.w, self.R, self.W)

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

    def quad_positions(self, params: PlantParams) -> np.ndarray:
        """x_i = x0 + R0 rho_i - l_i q_i, (n,3) [m, inertial]."""
        return self.attachment_points(params) - params.l[:, None] * self.q

    def quad_velocities(self, params: PlantParams) -> np.ndarray:
        """v_i = v0 + R0 (Omega_0 x rho_i) - l_i (omega_i x q_i), (n,3) [m/s, inertial]."""
        vC = self.v0 + np.cross(self.W0, params.rho) @ self.R0.T
        return vC - params.l[:, None] * np.cross(self.w, self.q)

    def reproject(self) -> "PlantState":
        """Project in place onto the configuration manifold: R0, R_i onto SO(3)
        (polar factor), q_i onto S^2, and remove the part of omega_i along q_i
        (it does not move the cable). Returns self."""
        self.R0 = project_so3(self.R0)
        self.R = project_so3(self.R)
        self.q = self.q / np.linalg.norm(self.q, axis=1, keepdims=True)
        self.w = self.w - np.sum(self.w * self.q, axis=1, keepdims=True) * self.q
        return self
