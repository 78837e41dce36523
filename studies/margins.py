#!/usr/bin/env python3
"""SANM's stability margins at the linearisation points of docs/closed_loop.md (issue 20).

    source scripts/env.sh && python studies/margins.py [--configs stable_v1 stable] [--delay]
                                                     [--out docs/results/margins.txt]

For each configuration (an overlay of config/overlays, or ``baseline``) and each
operating point (hover, Groups A, B, C and Group B at 7.0 / 7.5 / 8.0 s, where the
cables tilt most; docs/closed_loop.md §1), the loop is run from its start on its own
trajectory to the point and linearised (sanm_bringup.linearize: the one-period map of
plant + every controller state). Printed per point:

* min zeta: the smallest damping ratio -Re s / |s| over *every* oscillatory mode
  (|Im s| > 0) that is not slow (|s| >= 0.01 1/s), with its main participations;
* max Re s: the largest real part over every mode that is not slow, the adaptive
  estimates' frozen-time modes included (docs/closed_loop.md §4.7);
* delay [ms] (``--delay``): the largest one-way ground-station -> vehicle delay, in
  whole control periods (2.5 ms), at which the linearised loop has no mode with a
  positive real part (a pure lag of the commands u_i on the downlink, sanm_common.link;
  an uplink delay gives the same loop, docs/closed_loop.md §9). Searched over 0..MAX_D
  periods by bisection, assuming one boundary.

The goal of issue 20: min zeta >= 0.1 and max Re s <= 0 at every point, and a delay
of at least 10 ms (4 periods).
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from sanm_common.config import load_params_file
from sanm_bringup.jacobian import participation
from sanm_bringup.linearize import StudyLoop, linearize, merge, operating_point
from sanm_bringup.scenarios import repo_root, scenario_params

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


def fs(s: complex) -> str:
    return f"{s.real:+.2f}{s.imag:+.2f}j"


def table(configs: list[str], with_delay: bool, points=POINTS, out=sys.stdout) -> list[dict]:
    rows = []
    print("| configuration | point | min zeta (mode; participation) | max Re s [1/s] (mode; participation)"
          + (" | delay [ms] |" if with_delay else " |"), file=out)
    print("|---|---|---|---|" + ("---|" if with_delay else ""), file=out)
    for name in configs:
        over = config(name)
        for pt in points:
            m = margin(params_at(pt, over), pt[3])
            d = delay_tolerance(pt, over) if with_delay else None
            div = f" (div. {m.t_div:.2f} s)" if m.t_div is not None else ""
            line = (f"| {name} | {pt[0]}{div} | {m.min_zeta:.3f} ({fs(m.zeta_mode)}; {m.zeta_parts}) | "
                    f"{m.max_re:+.3f} ({fs(m.re_mode)}; {m.re_parts}) |")
            if with_delay:
                line += (f" {d * PERIOD * 1e3:.1f} |" if d < MAX_D else f" >= {MAX_D * PERIOD * 1e3:.1f} |") \
                    if d >= 0 else " unstable at 0 |"
            print(line, file=out, flush=True)
            rows.append({"config": name, "point": pt[0], "min_zeta": m.min_zeta, "max_re": m.max_re,
                         "delay_periods": d, "t_div": m.t_div})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--configs", nargs="+", default=["baseline", "stable_v1", "stable"],
                    help="overlay names (SANM on) or 'baseline'")
    ap.add_argument("--delay", action="store_true", help="also the delay tolerance (slower)")
    ap.add_argument("--points", nargs="+", default=None, help="labels of POINTS to use")
    ap.add_argument("--out", default=None, help="also write the table to this file")
    a = ap.parse_args(argv)
    pts = POINTS if a.points is None else [p for p in POINTS if p[0] in a.points]
    if a.out:
        with open(a.out, "w") as fh:
            fh.write(f"# python studies/margins.py {' '.join(argv or sys.argv[1:])}\n")
            table(a.configs, a.delay, pts, fh)
        print(open(a.out).read())
    else:
        table(a.configs, a.delay, pts)
    return 0


if __name__ == "__main__":
    sys.exit(main())
