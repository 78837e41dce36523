#!/usr/bin/env python3
"""How long each controller keeps the payload on its reference (ROS-free loop).

    source scripts/env.sh && python studies/long_run.py [--duration 600] [--groups group_a group_b]
        [--out docs/results/long_run.txt]

Runs sanm_bringup.analysis.numpy_loop (which the node graph reproduces) for each group
and controller until --duration or the state diverges / the position error
passes 50 m; one line each: completed or the time it ended, and the largest
|e_x| before. The paper's runs are 30 s long; docs/closed_loop.md and
docs/reliability.md quote this (docs/results/long_run.txt: ``--out
docs/results/long_run.txt``; by default reports/studies/long_run.txt).
"""
from __future__ import annotations

import sys

import numpy as np


def parser():
    from _study import add_out, parser as study_parser
    ap = study_parser("long_run", __doc__)
    ap.add_argument("--duration", type=float, default=600.0, bounds=(0, 1e5), open_low=True,
                    help="[s] simulated per run (default 600)")
    ap.add_argument("--groups", nargs="+", default=["group_a", "group_b"])
    add_out(ap, "docs/results/long_run.txt")
    return ap


def _table(a) -> None:
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    for g in a.groups:
        for sanm in (False, True):
            loop = NumpyLoop(scenario_params(g, {"sanm": {"enabled": sanm}}))
            worst, ended = 0.0, None
            for _ in range(int(round(a.duration / loop.dt))):
                try:
                    loop.step()
                except Exception as exc:            # PlantDiverged: the state went non-finite
                    ended = f"diverged at t = {loop.k * loop.dt:.2f} s ({type(exc).__name__})"
                    break
                e = float(np.linalg.norm(loop.trace.e_x[-1]))
                worst = max(worst, e)
                if e > 50.0:
                    ended = f"|e_x| > 50 m at t = {loop.k * loop.dt:.2f} s"
                    break
                if len(loop.trace.t) > 1000:       # keep memory flat over long runs
                    for v in loop.trace.__dict__.values():
                        del v[:-10]
            print(f"{g:8s} {'sanm' if sanm else 'baseline':9s} {ended or f'completed {a.duration:.0f} s':40s} "
                  f"max |e_x| {worst:.4f} m", flush=True)


def main(argv=None) -> int:
    from _study import run_table
    return run_table("long_run", parser, _table, argv)


if __name__ == "__main__":
    sys.exit(main())
