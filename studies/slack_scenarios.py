#!/usr/bin/env python3
"""Which gusts slacken a cable for >= 0.2 s and leave both controllers able to recover?
(the search behind config/scenarios/slack_recovery.yaml, docs/scenarios.md)

    source scripts/env.sh && python studies/slack_scenarios.py [--duration 30] [--limits both|on|off]
        [--out docs/results/slack_scenarios.txt]

ROS-free loop (sanm_bringup.analysis.numpy_loop), both controllers, the demo's overlays. Per
candidate and controller: the ending (or completed), the longest time one cable stayed
slack [s], the slack episodes, the largest tension [N] and position error [m], and the
commands the plant rejected (beyond sim.max_moment: it holds the last valid one).
``--limits off`` switches off the run's limits (cable_sim.limits) to see whether a run
that ends at one would have recovered (it then ends only at ||e_x|| > 3 m); the default,
``both``, prints the table with the limits on, then with them off, and writes the two
to reports/studies/slack_scenarios.txt (docs/scenarios.md quotes
docs/results/slack_scenarios.txt: ``--out docs/results/slack_scenarios.txt``)."""
from __future__ import annotations

import copy
import sys

import numpy as np


def pulse(channel, vec, t0, dur):
    """A step of ``vec`` from t0 to t0 + dur on ``channel``."""
    return {channel: {"type": "sum", "components": [
        {"type": "step", "value": list(vec), "t_start": t0},
        {"type": "step", "value": [-v for v in vec], "t_start": t0 + dur}]}}


def half_sine(channel, vec, t0, dur):
    """A half sine of peak ``vec`` from t0 to t0 + dur on ``channel``."""
    f = [1.0 / (2.0 * dur)] * 3
    return {channel: {"type": "sum", "components": [
        {"type": "sinusoid", "amplitude": list(vec), "frequency_hz": f, "t_start": t0},
        {"type": "sinusoid", "amplitude": list(vec), "frequency_hz": f, "t_start": t0 + dur}]}}


HEAVY = {"m0": 5.0, "J0": [0.688, 0.594, 0.783]}
CANDIDATES = [
    ("slack_recovery (15 N up, 0.2 s)", "slack_recovery", {}),
    ("14 N up on the payload, 0.2 s", "group_a", {"disturbances": pulse("payload_force", (0, 0, 14), 5.0, 0.2)}),
    ("14 N up on the payload, 0.3 s", "group_a", {"disturbances": pulse("payload_force", (0, 0, 14), 5.0, 0.3)}),
    ("pitch moment half sine -4.6 N m, 0.6 s", "group_a",
     {"disturbances": half_sine("payload_moment", (0, -4.6, 0), 5.0, 0.6)}),
    ("roll moment half sine 6 N m, 0.4 s", "group_a",
     {"disturbances": half_sine("payload_moment", (6, 0, 0), 5.0, 0.4)}),
    ("reference drop 0.5 m in 0.4 s", "group_a",
     {"reference": {"type": "climbing_circle", "climbing_circle": {"climb": -0.5, "climb_start": 5.0,
                                                                    "climb_time": 0.4}}}),
    ("light payload 0.5 kg, reference drop 0.5 m in 0.4 s", "group_a",
     {"plant": {"m0": 0.5}, "reference": {"type": "climbing_circle", "climbing_circle": {
         "climb": -0.5, "climb_start": 5.0, "climb_time": 0.4}}}),
    ("5 kg payload, pitch half sine -27 N m, 0.6 s", "group_a",
     {"plant": HEAVY, "disturbances": half_sine("payload_moment", (0, -27, 0), 5.0, 0.6)}),
    ("5 kg payload, roll half sine 32 N m, 0.4 s", "group_a",
     {"plant": HEAVY, "disturbances": half_sine("payload_moment", (32, 0, 0), 5.0, 0.4)}),
    ("Group C, the printed moment x 3", "group_c", {"disturbances": {"payload_moment": {"type": "paper_group_c",
                                                                                       "scale": 3.0}}}),
    ("Group B force on a 1.5 kg payload", "group_b", {"plant": {"m0": 1.5}}),
]


def longest_slack(taut: np.ndarray, dt: float) -> float:
    best = 0
    for col in (~taut).T:
        run = 0
        for v in col:
            run = run + 1 if v else 0
            best = max(best, run)
    return best * dt


def parser():
    from _study import add_out, parser as study_parser
    ap = study_parser("slack_scenarios", __doc__)
    ap.add_argument("--duration", type=float, default=30.0, bounds=(0, 1e5), open_low=True,
                    help="[s] simulated per run (default 30)")
    ap.add_argument("--limits", choices=("both", "on", "off"), default="both",
                    help="the run's limits on, off, or one table each (default)")
    add_out(ap, "docs/results/slack_scenarios.txt")
    return ap


def main(argv=None) -> int:
    from _study import run as run_study
    return run_study("slack_scenarios", parser, _main, argv)


def _main(a) -> int:
    from _study import tee
    with tee(a.out):
        for i, no_limits in enumerate({"both": (False, True), "on": (False,), "off": (True,)}[a.limits]):
            if i:
                print()
            _table(a.duration, no_limits)
    return 0


def _table(duration: float, no_limits: bool) -> None:
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    from sanm_common.config import _deep_merge
    off = {"plant": {"saturation_time": 1e9, "collision_distance": 0.0, "cable": {"max_tension": 1e9}}}
    print(f"duration {duration} s, stop_err 3 m, limits {'off' if no_limits else 'on (defaults)'}\n")
    print("| candidate | controller | ending | longest slack [s] | slack episodes | max tension [N] | max ||e_x|| [m] "
          "| commands rejected |")
    print("|---|---|---|---|---|---|---|---|")
    for name, base, over in CANDIDATES:
        for sanm in (False, True):
            o = _deep_merge(copy.deepcopy(over), {"sanm": {"enabled": sanm}})
            if no_limits:
                o = _deep_merge(o, copy.deepcopy(off))
            loop = NumpyLoop(scenario_params(base, o))
            tr = loop.run(duration, stop_err=3.0)
            e = loop.ending
            end = "completed" if e is None else f"{e.kind} at {e.t:.2f} s"
            print(f"| {name} | {'sanm' if sanm else 'baseline'} | {end} | {longest_slack(tr['taut'], loop.dt):.3f} | "
                  f"{loop.cable_summary()['slack_episodes']} | {float(tr['tension'].max()):.1f} | "
                  f"{float(np.linalg.norm(tr['e_x'], axis=1).max()):.3f} | {loop.cable_summary()['rejected_commands']} |",
                  flush=True)


if __name__ == "__main__":
    sys.exit(main())
