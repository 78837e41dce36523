#!/usr/bin/env python3
"""Is there any upward gust on Group A's payload that slackens the cables and that both
controllers recover from? (issue 24 item 5: the evidence behind "not with unchanged
controllers", docs/scenarios.md)

    source scripts/env.sh && python studies/slack_gust_grid.py \
        [--forces 10.5,11,11.5,12,13] [--durations 0.1,0.2,0.3,0.5] [--moment-limit 0 5 20]
        [--tension-floor off|project|both --tension-min 2.5 --tension-max 40]

ROS-free loop (sanm_bringup.analysis.numpy_loop), both controllers, the demo's overlays,
limits on. A step of F [N] up on the payload at t = 5 s for D [s] (Group A: a 1 kg
payload, weight 9.81 N: a gust below that slackens nothing). Per cell and controller: the
ending within --duration s (or completed), the longest time one cable stayed slack [s],
the commands the plant rejected. ``--moment-limit M`` [N m] > 0 runs the grid again with
every commanded moment clipped to +-M per axis before the plant takes it (a vehicle's
rotors give a bounded moment; the plant's sim.max_moment, 500 N m, rejects instead):
does saturation instead of rejection let them recover? Writes
reports/studies/slack_gust_grid.txt (the docs quote docs/results/slack_gust_grid.txt:
``--out docs/results/slack_gust_grid.txt``)."""
from __future__ import annotations

import argparse
import sys

import numpy as np


def floats(text: str) -> list[float]:
    try:
        out = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma-separated list of numbers: {text!r}") from None
    if not out or not all(np.isfinite(out)) or min(out) <= 0:
        raise argparse.ArgumentTypeError(f"the values must be positive and finite: {text!r}")
    return out


def parser():
    from _study import add_out, parser as study_parser
    ap = study_parser("slack_gust_grid", __doc__)
    ap.add_argument("--forces", type=floats, default=floats("10.5,11,11.5,12,13"), help="[N] upward gusts")
    ap.add_argument("--durations", type=floats, default=floats("0.1,0.2,0.3,0.5"), help="[s] their lengths")
    ap.add_argument("--moment-limit", type=float, nargs="*", default=[0.0, 5.0, 20.0], bounds=(0, 1e4),
                    help="[N m] 0: the plant as shipped; > 0: moments clipped to +-M (default 0 5 20)")
    ap.add_argument("--tension-floor", choices=("off", "project", "both"), default="off",
                    help="controller.tension_floor: off (the paper) | project (docs/equations.md §5.1) | "
                         "both (project's grids, then off's: docs/results/slack_gust_grid.txt)")
    ap.add_argument("--tension-min", type=float, default=2.5, bounds=(1e-6, 1e4), help="[N] controller.tension_min")
    ap.add_argument("--tension-max", type=float, default=40.0, bounds=(1e-6, 1e6), help="[N] controller.tension_max")
    ap.add_argument("--duration", type=float, default=12.0, bounds=(5.5, 1e4), help="[s] simulated per run")
    add_out(ap, "docs/results/slack_gust_grid.txt")
    return ap


def main(argv=None) -> int:
    from _study import run as run_study
    return run_study("slack_gust_grid", parser, _main, argv)


def _main(a) -> int:
    from _study import tee
    with tee(a.out):
        for i, mode in enumerate(("project", "off") if a.tension_floor == "both" else (a.tension_floor,)):
            ctrl = {"tension_floor": mode, "tension_min": a.tension_min, "tension_max": a.tension_max}
            floor = "off (the paper)" if mode == "off" else f"project, T in [{a.tension_min:g}, {a.tension_max:g}] N"
            if i:
                print("\nThe same grid with controller.tension_floor off (the paper; the off path is bit for bit "
                      "the code before the option existed):\n")
            print(f"Group A, upward gust on the payload at t = 5 s; {a.duration:g} s per run, stop_err 3 m, "
                  f"limits on; controller.tension_floor {floor}")
            for mmax in a.moment_limit:
                _grid(a.forces, a.durations, mmax, a.duration, ctrl)
    return 0


def _grid(forces, durations, mmax: float, duration: float, ctrl: dict) -> None:
    import cable_sim.scheduler as sch
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    from slack_scenarios import longest_slack, pulse
    accept = sch.CommandHold.accept
    if mmax > 0:
        def clipped(self, i, m, _accept=accept):
            return _accept(self, i, dict(m, moment=np.clip(np.asarray(m["moment"], float), -mmax, mmax)))
        sch.CommandHold.accept = clipped
    try:
        print(f"\nmoments {'as commanded (sim.max_moment rejects)' if mmax <= 0 else f'clipped to +-{mmax:g} N m'}\n")
        print("| gust [N] | length [s] | baseline: ending, longest slack [s], rejected | sanm: ending, longest slack [s], "
              "rejected |")
        print("|---|---|---|---|")
        for F in forces:
            for D in durations:
                cells = []
                for sanm in (False, True):
                    loop = NumpyLoop(scenario_params("group_a", {
                        "disturbances": pulse("payload_force", (0, 0, F), 5.0, D), "sanm": {"enabled": sanm},
                        "controller": dict(ctrl)}))
                    tr = loop.run(duration, stop_err=3.0)
                    e = loop.ending
                    end = "completed" if e is None else f"{e.kind} at {e.t:.2f} s"
                    cells.append(f"{end}, {longest_slack(tr['taut'], loop.dt):.3f}, "
                                 f"{loop.cable_summary()['rejected_commands']}")
                print(f"| {F:g} | {D:g} | {cells[0]} | {cells[1]} |", flush=True)
    finally:
        sch.CommandHold.accept = accept


if __name__ == "__main__":
    sys.exit(main())
