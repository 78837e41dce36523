#!/usr/bin/env python3
"""How many control periods of command delay the closed loop tolerates (ROS-free).

    source scripts/env.sh && python studies/delay_tolerance.py [--duration 30] [--groups group_a group_b]
        [--delays 0 1 2 3] [--out docs/results/delay_tolerance.txt]

The ground-station chain computes the commands of step k from the state of
step k (sanm_bringup.analysis.numpy_loop); here the rotors apply the commands of
step k - d instead (``plant.actuator_delay`` = d periods, the plant's ESC/motor
delay: d = 0 the lockstep timing; d = 1 one 2.5 ms period late, what a real-time
step that misses its period gives). The radio link between ground station and
vehicles is studies/link_study.py's. Prints one line per (group, controller, d):
completed or how and when the run ended (the plant's limits, or ||e_x|| > 50 m:
diverged), and the RMS position error. Results are the controllers' own, independent of the graph
and of the machine; docs/performance.md and docs/link_study.md quote them
(docs/results/delay_tolerance.txt: ``--out docs/results/delay_tolerance.txt``; by
default the study writes reports/studies/delay_tolerance.txt).
"""
from __future__ import annotations

import sys


def run(group: str, sanm: bool, delay: int, duration: float) -> tuple[str, float, float]:
    """(result: "completed" or the ending's kind, its time or the duration [s], RMS ||e_x||
    [m] while it ran): the ROS-free loop with ``plant.actuator_delay`` = ``delay`` periods."""
    from sanm_bringup.analysis.metrics import trace_metrics
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    p = scenario_params(group, {"sanm": {"enabled": sanm}})
    dt = 1.0 / float(p["sim"]["control_rate"])
    p["plant"]["actuator_delay"] = delay * dt
    loop = NumpyLoop(p)
    m = trace_metrics(loop.run(duration, stop_err=50.0), loop.dt)
    end = loop.ending
    return ("completed", duration, m["rms_pos_err_m"]) if end is None else (end.kind, end.t, m["rms_pos_err_m"])


def parser():
    from _study import add_out, parser as study_parser
    ap = study_parser("delay_tolerance", __doc__)
    ap.add_argument("--duration", type=float, default=30.0, bounds=(0, 1e5), open_low=True,
                    help="[s] simulated per run (default 30)")
    ap.add_argument("--groups", nargs="+", default=["group_a", "group_b"])
    ap.add_argument("--delays", nargs="+", type=int, default=[0, 1, 2, 3], bounds=(0, 10000),
                    help="[control periods] the command delays d to try")
    add_out(ap, "docs/results/delay_tolerance.txt")
    return ap


def _table(a) -> None:
    print(f"{'group':8s} {'controller':10s} {'delay':>5s}  result                     RMS |e_x| [m]")
    for g in a.groups:
        for sanm in (False, True):
            for d in a.delays:
                kind, t, rms = run(g, sanm, d, a.duration)
                res = f"completed {a.duration:.0f} s" if kind == "completed" else f"{kind} at t = {t:.2f} s"
                print(f"{g:8s} {'sanm' if sanm else 'baseline':10s} {d:5d}  {res:26s} {rms:.4f}", flush=True)


def main(argv=None) -> int:
    from _study import run_table
    return run_table("delay_tolerance", parser, _table, argv)


if __name__ == "__main__":
    sys.exit(main())
