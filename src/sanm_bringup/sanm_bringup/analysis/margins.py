"""Stability margins of the closed loop at its linearisation points (docs/closed_loop.md §1, §10).

For a configuration (its overrides on top of config/base_*.yaml and a scenario) and an
operating point (hover, Groups A, B, C and Group B at 7.0 / 7.5 / 8.0 s, where the cables
tilt most), the loop is run from its start on its own trajectory to the point and
linearised (:mod:`sanm_bringup.analysis.linearize`: the one-period map of plant + every
controller state):

* :func:`margin` -> min zeta: the smallest damping ratio -Re s / |s| over *every*
  oscillatory mode (|Im s| > 0) that is not slow (|s| >= 0.01 1/s); max Re s: the
  largest real part over every mode that is not slow, the adaptive estimates'
  frozen-time modes included (docs/closed_loop.md §4.7); each with its main
  participations;
* :func:`delay_tolerance` -> the largest one-way ground-station -> vehicle delay, in
  whole control periods, at which the linearised loop has no mode with a positive real
  part (a pure lag of the commands u_i on the downlink, sanm_common.link; an uplink
  delay gives the same loop), by bisection over 0..MAX_D periods (assumes one boundary).

studies/margins.py prints the table; tests/sanm_bringup/test_margins.py holds the
shipped configuration to issue 20's goals (zeta >= 0.1, Re s <= 0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from sanm_common.config import load_params_file

from .jacobian import participation
from .linearize import StudyLoop, linearize, merge, operating_point
from ..common.scenarios import repo_root, scenario_params

HOVER = {"reference": {"type": "hover"}, "initial": {"mode": "hover"}}
#: label, scenario, overrides, t_op [s] (docs/closed_loop.md §1)
POINTS = [("hover", "group_a", HOVER, 0.5), ("A", "group_a", {}, 3.0), ("B", "group_b", {}, 3.0),
          ("C", "group_c", {}, 5.0 + math.pi / 2), ("B 7.0", "group_b", {}, 7.0),
          ("B 7.5", "group_b", {}, 7.5), ("B 8.0", "group_b", {}, 8.0)]
S_SLOW = 0.01          # [1/s] modes slower than this are "slow" (docs/closed_loop.md §1)
MAX_D = 8              # [periods] the largest delay searched (20 ms)
PERIOD = 0.0025        # [s] the control period of every shipped scenario


def config(name: str) -> dict:
    """Overrides of a configuration: ``baseline`` (SANM off, the shipped overlay's
    irrelevant rates) or an overlay file name (SANM on)."""
    if name == "baseline":
        return {"sanm": {"enabled": False}}
    from pathlib import Path
    path = Path(name) if name.endswith((".yaml", ".yml")) else repo_root() / "config" / "overlays" / f"{name}.yaml"
    return merge(load_params_file(path), {"sanm": {"enabled": True}})


def params_at(point: tuple, over: dict, delay: int = 0) -> dict:
    _label, scen, extra, _t = point
    link = {"link": {"downlink": {"latency": delay * PERIOD}}} if delay else {}
    # overlays=(): the configuration's overrides are the whole SANM side
    return scenario_params(scen, merge(extra, over, link), overlays=())


def own_point(p: dict, t_op: float) -> tuple[StudyLoop, float | None]:
    """The loop at t_op on its own trajectory, or (at half its divergence time, t_div)."""
    L = StudyLoop(p)
    try:
        for _ in range(int(round(t_op / L.dt))):
            L.advance(False)
        return L, None
    except Exception:
        t_div = L.k * L.dt
    return operating_point(p, max(L.dt, 0.5 * t_div)), t_div


@dataclass
class Margin:
    min_zeta: float
    zeta_mode: complex
    zeta_parts: str
    max_re: float
    re_mode: complex
    re_parts: str
    t_div: float | None


def _parts(v, wl, r) -> str:
    g, _top = participation(v, wl, [r.groups[j] for j in r.active], [r.names[j] for j in r.active])
    return ", ".join(f"{k} {p:.2f}" for k, p in list(g.items())[:3])


def margin(p: dict, t_op: float) -> Margin:
    L, t_div = own_point(p, t_op)
    r = linearize(L, n_modes=1)
    A = r.J[np.ix_(r.active, r.active)]
    w, Wl, V = scipy.linalg.eig(A, left=True, right=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.log(w.astype(complex)) / r.dt
    ok = np.isfinite(s) & (np.abs(s) >= S_SLOW)
    osc = ok & (np.abs(s.imag) > 1e-9)
    zeta = np.where(osc, -s.real / np.where(osc, np.abs(s), 1.0), np.inf)
    iz = int(np.argmin(zeta))
    ire = int(np.argmax(np.where(ok, s.real, -np.inf)))
    return Margin(float(zeta[iz]), complex(s[iz]), _parts(V[:, iz], Wl[:, iz], r),
                  float(s[ire].real), complex(s[ire]), _parts(V[:, ire], Wl[:, ire], r), t_div)


def stable_with_delay(point: tuple, over: dict, d: int) -> bool:
    m = margin(params_at(point, over, d), point[3])
    return m.max_re <= 0.0 and m.t_div is None


def delay_tolerance(point: tuple, over: dict) -> int:
    """The largest d in 0..MAX_D periods with a stable linearised loop (bisection)."""
    if not stable_with_delay(point, over, 0):
        return -1
    lo, hi = 0, MAX_D + 1          # lo stable; hi unstable (or beyond the search)
    if stable_with_delay(point, over, MAX_D):
        return MAX_D
    hi = MAX_D
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if stable_with_delay(point, over, mid):
            lo = mid
        else:
            hi = mid
    return lo


