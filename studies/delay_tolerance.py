#!/usr/bin/env python3
"""How many control periods of command delay the closed loop tolerates (ROS-free).

    source scripts/env.sh && python studies/delay_tolerance.py [--duration 30] [--groups group_a group_b]
        [--delays 0 1 2 3] [--out docs/results/delay_tolerance.txt]

The ground-station chain computes the commands of step k from the state of
step k (sanm_bringup.analysis.numpy_loop); here the plant applies the commands of
step k - d instead (d = 0: the lockstep timing; d = 1: one 2.5 ms period
late, what a real-time step that misses its period gives). Prints one line
per (group, controller, d): completed or the time it diverged, and the RMS
position error. Results are the controllers' own, independent of the graph
and of the machine; docs/performance.md and docs/link_study.md quote them
(docs/results/delay_tolerance.txt, written by default).
"""
from __future__ import annotations

import sys

import numpy as np


def run(group: str, sanm: bool, delay: int, duration: float) -> tuple[bool, float, float]:
    """(completed, time of divergence or duration [s], RMS ||e_x|| [m] while it ran)."""
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    loop = NumpyLoop(scenario_params(group, {"sanm": {"enabled": sanm}}))
    hist: list = []
    err = []
    for _ in range(int(round(duration / loop.dt))):
        t, po, _co, f, M = loop.control()
        hist.append((f, M))
        fd, Md = hist[max(0, len(hist) - 1 - delay)]
        try:
            loop.plant.step(loop.plant.t, fd, Md)
        except Exception:               # PlantDiverged / InputRejected: the loop blew up
            return False, t, float(np.sqrt(np.mean(np.square(err)))) if err else float("nan")
        loop.k += 1
        e = float(np.linalg.norm(po["e_x"]))
        err.append(e)
        if e > 50.0:
            return False, t, float(np.sqrt(np.mean(np.square(err))))
    return True, duration, float(np.sqrt(np.mean(np.square(err))))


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


def _main(a) -> int:
    from _study import tee
    with tee(a.out):
        _table(a)
    return 0


def _table(a) -> None:
    print(f"{'group':8s} {'controller':10s} {'delay':>5s}  result                 RMS |e_x| [m]")
    for g in a.groups:
        for sanm in (False, True):
            for d in a.delays:
                ok, t, rms = run(g, sanm, d, a.duration)
                res = f"completed {a.duration:.0f} s" if ok else f"diverged at t = {t:.2f} s"
                print(f"{g:8s} {'sanm' if sanm else 'baseline':10s} {d:5d}  {res:22s} {rms:.4f}", flush=True)


def main(argv=None) -> int:
    from _study import run as run_study
    return run_study("delay_tolerance", parser, _main, argv)


if __name__ == "__main__":
    sys.exit(main())
