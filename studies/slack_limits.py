#!/usr/bin/env python3
"""What the shipped scenarios do to the cables and the vehicles with the hybrid plant
(the data behind the defaults of the run's limits, docs/equations.md §P7):

    source scripts/env.sh && python studies/slack_limits.py [--groups group_a ...] [--duration 30]
        [--out docs/results/slack_limits.txt]

ROS-free loop (sanm_bringup.analysis.numpy_loop), both controllers, the demo's overlays. Per
run: completed or the ending, slack episodes, slack time [s], largest impulse [N s],
largest tension [N], commanded thrust range [N], longest time with the thrust of one
vehicle below 0 N [s], smallest distance between two vehicles [m]. Writes
reports/studies/slack_limits.txt by default (docs/equations.md quotes
docs/results/slack_limits.txt: ``--out docs/results/slack_limits.txt``)."""
from __future__ import annotations

import sys
import time

import numpy as np


def one(group: str, sanm: bool, duration: float) -> dict:
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    loop = NumpyLoop(scenario_params(group, {"sanm": {"enabled": sanm}}))
    n = loop.n
    Tmax, fmin, fmax, dmin = 0.0, np.inf, -np.inf, np.inf
    below, longest = np.zeros(n), 0.0
    iu = np.triu_indices(n, 1)
    ending = "completed"
    t0 = time.perf_counter()
    for _ in range(int(round(duration / loop.dt))):
        t = loop.k * loop.dt
        try:
            t, po, co, f, M = loop.control()
            loop.plant.step(loop.plant.t, f, M)
        except Exception as exc:                  # the study reports it and goes on
            ending = f"{type(exc).__name__} at {t:.2f} s: {str(exc)[:60]}"
            break
        loop.record(t, po, co)
        loop.k += 1
        o = loop.plant.outputs()
        Tmax = max(Tmax, float(o["tensions"].max()))
        fmin, fmax = min(fmin, float(f.min())), max(fmax, float(f.max()))
        below = np.where(f < 0.0, below + loop.dt, 0.0)
        longest = max(longest, float(below.max()))
        x = o["quad_positions"]
        dist = np.linalg.norm(x[:, None] - x[None], axis=2)[iu]
        dmin = min(dmin, float(dist.min()))
        if not np.linalg.norm(loop.trace.e_x[-1]) <= 50.0:
            ending = f"diverged at {t:.2f} s"
            break
    o = loop.plant.outputs()
    return {"run": f"{group}/{'sanm' if sanm else 'baseline'}", "ending": ending,
            "episodes": o["slack_episodes"], "slack_s": o["slack_time"], "max_impulse": o["max_impulse"],
            "T_max": Tmax, "f_min": fmin, "f_max": fmax, "f_neg_s": longest, "d_min": dmin,
            "wall_s": time.perf_counter() - t0}


def parser():
    from _study import add_out, parser as study_parser
    from sanm_bringup.common.scenarios import GROUPS
    ap = study_parser("slack_limits", __doc__)
    ap.add_argument("--groups", nargs="+", default=list(GROUPS))
    ap.add_argument("--duration", type=float, default=30.0, bounds=(0, 1e5), open_low=True,
                    help="[s] simulated per run (default 30)")
    add_out(ap, "docs/results/slack_limits.txt")
    return ap


def main(argv=None) -> int:
    from _study import run_table
    return run_table("slack_limits", parser, _table, argv)


def _table(a) -> None:
    print("| run | ending | slack episodes | slack time [s] | max impulse [N s] | max tension [N] | "
          "thrust [N] | longest f < 0 [s] | min vehicle distance [m] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for g in a.groups:
        for sanm in (False, True):
            r = one(g, sanm, a.duration)
            print(f"| {r['run']} | {r['ending']} | {r['episodes']} | {r['slack_s']:.3f} | {r['max_impulse']:.3g} | "
                  f"{r['T_max']:.1f} | {r['f_min']:.1f} .. {r['f_max']:.1f} | {r['f_neg_s']:.3f} | {r['d_min']:.2f} |",
                  flush=True)


if __name__ == "__main__":
    sys.exit(main())
