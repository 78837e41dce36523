#!/usr/bin/env python3
"""SANM against the baseline as the team grows: Group B with n = 3, 6, 12.

    source scripts/env.sh && python studies/team_study.py [--duration S] [--out docs/results/team_rms.txt]

Runs the ROS-free closed loop (sanm_bringup.analysis.numpy_loop, which the tests hold
equal to the node graph, tests/integration/test_graph_matches_numpy_loop.py,
n = 6 included) for group_b (n = 3) and team_n6 / team_n12
(config/scenarios, sanm_bringup.team_scenarios), each controller, and
writes one table (reports/studies/team_rms.txt; the docs quote
docs/results/team_rms.txt: ``--out docs/results/team_rms.txt``): RMS and max payload position error [m], RMS attitude error
||e_R0|| [-] (paper Eqs. (16), (18), as the demo report's), the smallest
cable tension [N], and the wall time per control step [ms]. A run whose
position error passes 50 m, or whose state or input breaks, stops there and is
marked (NumpyLoop.run's ending).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEAMS = (("group_b", 3), ("team_n6", 6), ("team_n12", 12))


def parser():
    from _study import parser as study_parser
    ap = study_parser("team_study", __doc__)
    ap.add_argument("--duration", type=float, default=None, bounds=(0, 1e5), open_low=True,
                    help="[s] simulated (default: the scenario's)")
    from _study import add_out
    add_out(ap, "docs/results/team_rms.txt", type=Path)
    return ap


def main(argv=None) -> int:
    from _study import run as run_study
    return run_study("team_study", parser, _main, argv)


def _main(a) -> int:
    from sanm_bringup.analysis.metrics import trace_metrics
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params

    lines = ["# SANM vs baseline as the team grows (Group B family): `python studies/team_study.py`",
             f"# {'scenario':<10} {'n':>3} {'controller':<9} {'sim s':>6} {'rms e_x m':>10} {'max e_x m':>10} "
             f"{'rms e_R':>9} {'min T N':>8} {'ms/step':>8}  note"]
    for name, n in TEAMS:
        for sanm in (False, True):
            p = scenario_params(name, {"sanm": {"enabled": sanm}})
            duration = a.duration or float(p["sim"]["duration"])
            loop = NumpyLoop(p)
            assert loop.n == n, (name, loop.n)
            loop.control()                       # compile / load the kernels outside the timing
            loop = NumpyLoop(p)
            t0 = time.perf_counter()
            tr = loop.run(duration)
            wall = time.perf_counter() - t0
            m = trace_metrics(tr, loop.dt)
            steps = len(tr["t"])
            note = "" if loop.ending is None else f"{loop.ending.kind} at t = {loop.ending.t:.2f} s"
            lines.append(f"  {name:<10} {n:>3} {'sanm' if sanm else 'baseline':<9} {m['sim_s']:>6.1f} "
                         f"{m['rms_pos_err_m']:>10.4f} {m['max_pos_err_m']:>10.4f} {m['rms_att_err']:>9.4f} "
                         f"{m['min_tension_n']:>8.2f} {wall / steps * 1e3:>8.3f}  {note}")
            print(lines[-1], flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text("\n".join(lines) + "\n")
    print(a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
