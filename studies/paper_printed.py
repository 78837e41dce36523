#!/usr/bin/env python3
"""The paper's printed SANM rates on top of the shipped configuration
(overlays stable + paper_printed: the printed rates, no remedy), Groups A-C,
ROS-free loop: when and how each run ends.

    source scripts/env.sh && python studies/paper_printed.py [--out docs/results/paper_printed.txt]

One line per group, quoted in docs/results.md (docs/results/paper_printed.txt:
``--out docs/results/paper_printed.txt``; by default reports/studies/paper_printed.txt).
"""
from __future__ import annotations

import sys

STOP_ERR = 3.0   # [m] a run counts as diverged past this position error (as the sweeps)
GROUPS = ["group_a", "group_b", "group_c"]


def parser():
    from _study import add_out, parser as study_parser
    ap = study_parser("paper_printed", __doc__)
    ap.add_argument("--duration", type=float, default=30.0, bounds=(0, 1e5), open_low=True,
                    help="[s] simulated per run (default 30)")
    add_out(ap, "docs/results/paper_printed.txt")
    return ap


def _main(a) -> int:
    from _study import tee
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    with tee(a.out):
        for g in GROUPS:
            p = scenario_params(g, {"sanm": {"enabled": True}}, overlays=("stable", "paper_printed"))
            loop = NumpyLoop(p)
            loop.run(a.duration, stop_err=STOP_ERR)
            end = loop.ending
            rej = loop.cable_summary()["rejected_commands"]
            print(f"{g}: " + (f"completed {a.duration:g} s" if end is None
                              else f"{end.kind} at t = {end.t:.3f} s ({end.detail})")
                  + f"; commands the plant rejected: {rej}", flush=True)
    return 0


def main(argv=None) -> int:
    from _study import run as run_study
    return run_study("paper_printed", parser, _main, argv)


if __name__ == "__main__":
    sys.exit(main())
