"""Linear analysis of a discrete-time map, independent of what the map is.

For a one-period map z_{k+1} = Phi(z_k) of any sampled system (the closed loop
of :mod:`sanm_bringup.analysis.linearize` is one):

* :func:`jacobian` - central finite differences dPhi/dz;
* :func:`disconnected` - coordinates nothing reads and nothing drives
  (J row and column a unit vector), removed before the eigen-decomposition;
* :func:`modes_of` - eigenvalues z of J mapped to continuous time s = ln(z)/dt,
  split into *slow* modes (|s| < s_slow) and the others, the spectral radius of
  the latter, and the dominant modes with participation factors by coordinate
  group (:func:`participation`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import scipy.linalg

#: central-difference step in every coordinate (units of the chart)
FD_STEP = 1e-6
#: |s| [1/s] below which a mode is "slow": a time constant > 100 s
S_SLOW = 0.01


def jacobian(fun: Callable[[np.ndarray], np.ndarray], x: np.ndarray, h: float | np.ndarray = FD_STEP
             ) -> np.ndarray:
    """Central-difference Jacobian dfun/dx at x: column j = (f(x + h_j e_j) - f(x - h_j e_j)) / 2 h_j.

    fun : R^n -> R^m;  x : (n,);  h : scalar or (n,) steps (> 0). Exact for affine fun
    up to round-off."""
    x = np.asarray(x, dtype=float)
    hh = np.broadcast_to(np.asarray(h, dtype=float), x.shape)
    cols = []
    for j in range(x.size):
        e = np.zeros_like(x)
        e[j] = hh[j]
        cols.append((np.asarray(fun(x + e), float) - np.asarray(fun(x - e), float)) / (2 * hh[j]))
    return np.column_stack(cols)


def disconnected(J: np.ndarray, tol: float = 1e-9) -> tuple[np.ndarray, list[int]]:
    """(active indices, inactive indices): coordinate j is inactive when J_jj = 1 and
    the rest of its row and column vanish (to ``tol``)."""
    active, inactive = [], []
    for j in range(J.shape[0]):
        col = J[:, j].copy()
        row = J[j, :].copy()
        col[j] = row[j] = 0.0
        if abs(J[j, j] - 1.0) < tol and np.max(np.abs(col)) < tol and np.max(np.abs(row)) < tol:
            inactive.append(j)
        else:
            active.append(j)
    return np.array(active, dtype=int), inactive


@dataclass
class Mode:
    z: complex            # eigenvalue of the one-period map
    s: complex            # ln(z)/dt [1/s]
    groups: dict          # participation factor per group (sums to 1), largest first
    top: list             # [(coordinate name, participation)] of the 5 largest


def participation(v: np.ndarray, wl: np.ndarray, groups: Sequence, names: Sequence
                  ) -> tuple[dict, list]:
    """Participation factors p_j = |wl_j v_j| / sum |wl v| of a mode (right eigenvector v,
    left eigenvector wl): dimensionless and independent of the units (diagonal scaling)
    of the coordinates, unlike |v_j|^2. Returns (per group, largest first; the 5 largest
    coordinates)."""
    p = np.abs(np.conj(wl) * v)
    p = p / p.sum()
    g: dict = {}
    for pj, gj in zip(p, groups):
        g[gj] = g.get(gj, 0.0) + float(pj)
    g = dict(sorted(g.items(), key=lambda kv: -kv[1]))
    idx = np.argsort(-p)[:5]
    return g, [(names[j], float(p[j])) for j in idx]


@dataclass
class Modes:
    eig: np.ndarray        # eigenvalues z of A
    n_slow: int            # how many have |s| < s_slow
    slow_max_re: float     # their largest Re s [1/s] (nan if none)
    rho: float             # spectral radius of the others ("fast")
    max_re: float          # ln(rho)/dt [1/s]
    modes: list            # dominant fast modes (Mode), |z| descending, one per conjugate pair
    rho_without: float     # rho of the fast modes whose participation in ``exclude`` < 1/2


def modes_of(A: np.ndarray, dt: float, names: Sequence, groups: Sequence, s_slow: float = S_SLOW,
             n_modes: int = 6, exclude: Sequence = ()) -> Modes:
    """Eigen-analysis of the one-period map's Jacobian ``A`` (sample period ``dt`` [s];
    a name and a group per coordinate). ``exclude``: groups whose modes
    ``rho_without`` leaves out (participation > 1/2)."""
    w, Wl, V = scipy.linalg.eig(A, left=True, right=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        s_all = np.log(w.astype(complex)) / dt
    slow = np.abs(s_all) < s_slow
    rho = float(np.max(np.abs(w[~slow]))) if np.any(~slow) else 0.0
    slow_max_re = float(np.max(s_all[slow].real)) if np.any(slow) else float("nan")
    excl = np.array([g in exclude for g in groups])
    rho_without = 0.0
    for j in range(w.size):
        if slow[j]:
            continue
        pj = np.abs(np.conj(Wl[:, j]) * V[:, j])
        share = float(pj[excl].sum() / pj.sum()) if excl.any() else 0.0
        if share < 0.5:
            rho_without = max(rho_without, float(abs(w[j])))
    modes = []
    for j in np.argsort(-np.abs(w)):
        if slow[j] or w[j].imag < -1e-12:          # one of each conjugate pair
            continue
        g, top = participation(V[:, j], Wl[:, j], groups, names)
        modes.append(Mode(complex(w[j]), complex(np.log(complex(w[j])) / dt), g, top))
        if len(modes) >= n_modes:
            break
    max_re = math.log(rho) / dt if rho > 0 else -math.inf
    return Modes(w, int(slow.sum()), slow_max_re, rho, max_re, modes, rho_without)
