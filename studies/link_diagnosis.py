#!/usr/bin/env python3
"""Why the ground station's delay compensation fails where it does (issue 23; docs/link_study.md).

    source scripts/env.sh && python studies/link_diagnosis.py [--duration 30]
        [--out docs/results/link_diagnosis.txt]

Two questions, each answered with the ROS-free loop (sanm_bringup.analysis.numpy_loop)
and the shipped prediction (``ground_station.prediction: model``):

1. Is a *varying* delay's failure the nominal model's error? Loss on the payload's
   motion-capture sample only (10 %, no latency: the ground station predicts one period
   whenever a sample is lost) against loss on the vehicles' samples only, in Group B
   (payload 5 kg against the nominal 1 kg) and Group A (the nominal payload).
2. Is the pure delay's limit the model's error? A 20 ms and a 40 ms round trip (half each
   way), and 20 ms with 2 ms jitter and 10 % loss, in Group A, where the payload is the
   nominal one, prediction off and on.

Prints one line per run: completed, or how and when it ended, and the RMS position error.
"""
from __future__ import annotations

import sys


def run(group: str, sanm: bool, prediction: str, link: dict, duration: float) -> str:
    from sanm_bringup.analysis.metrics import trace_metrics
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    p = scenario_params(group, {"sanm": {"enabled": sanm}, "link": link,
                                "ground_station": {"prediction": prediction}})
    loop = NumpyLoop(p)
    rms = trace_metrics(loop.run(duration, stop_err=float(p["plant"]["max_position_error"])), loop.dt)["rms_pos_err_m"]
    e = loop.ending
    return f"{'completed' if e is None else f'{e.kind} at t = {e.t:.2f} s':<28} {rms:.4f}"


def parser():
    from _study import add_out, parser as study_parser
    ap = study_parser("link_diagnosis", __doc__)
    ap.add_argument("--duration", type=float, default=30.0, bounds=(0, 1e5), open_low=True,
                    help="[s] simulated per run (default 30)")
    add_out(ap, "docs/results/link_diagnosis.txt")
    return ap


def _main(a) -> int:
    from _study import tee
    with tee(a.out):
        print(f"# {a.duration:g} s per run: `python studies/link_diagnosis.py`")
        print("# 1. loss on one part of the uplink only, no latency, baseline, prediction model")
        for group in ("group_b", "group_a"):
            for name, loss in (("payload sample 10 %", [0, 0, 0, 0.1]), ("vehicles' samples 10 %", [0.1, 0.1, 0.1, 0])):
                print(f"{group:8s} {name:<24} {run(group, False, 'model', {'uplink': {'loss': loss}}, a.duration)}",
                      flush=True)
        print("# 2. Group A (the nominal payload): round trip L (half each way), jitter j and loss p each way")
        for sanm in (False, True):
            for pred in ("none", "model"):
                for L, j, p in ((0.02, 0.0, 0.0), (0.04, 0.0, 0.0), (0.02, 0.002, 0.1)):
                    link = {d: {"latency": L / 2, "jitter": j, "loss": p} for d in ("uplink", "downlink")}
                    print(f"group_a  {'sanm' if sanm else 'baseline':<9} {pred:<6} L {1e3 * L:4.0f} ms j {1e3 * j:3.1f} ms "
                          f"p {p:.1f}  {run('group_a', sanm, pred, link, a.duration)}", flush=True)
    return 0


def main(argv=None) -> int:
    from _study import run as run_study
    return run_study("link_diagnosis", parser, _main, argv)


if __name__ == "__main__":
    sys.exit(main())
