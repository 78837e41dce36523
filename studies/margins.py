#!/usr/bin/env python3
"""SANM's stability margins at the linearisation points of docs/closed_loop.md (issue 20).

    source scripts/env.sh && python studies/margins.py [--configs stable_v1 stable] [--delay]
                                                     [--out docs/results/margins.txt]

For each configuration (an overlay of config/overlays, a YAML file of overrides, or
``baseline``) and each operating point of sanm_bringup.analysis.margins (the computation; its
docstring has the definitions), printed per point:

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

import sys

from sanm_bringup.analysis.margins import MAX_D, PERIOD, POINTS, config, delay_tolerance, margin, params_at


def fs(s: complex) -> str:
    return f"{s.real:+.2f}{s.imag:+.2f}j"


def table(configs: list[str], with_delay: bool, points=POINTS, out=sys.stdout, lag: int = 0) -> list[dict]:
    rows = []
    print("| configuration | point | min zeta (mode; participation) | max Re s [1/s] (mode; participation)"
          + (" | delay [ms] |" if with_delay else " |"), file=out)
    print("|---|---|---|---|" + ("---|" if with_delay else ""), file=out)
    for name in configs:
        over = config(name)
        for pt in points:
            m = margin(params_at(pt, over, lag), pt[3])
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


def parser():
    from _study import parser as study_parser
    ap = study_parser("margins", __doc__)
    ap.add_argument("--configs", nargs="+", default=["baseline", "stable_v1", "stable"],
                    help="overlay names (SANM on) or 'baseline'")
    ap.add_argument("--delay", action="store_true", help="also the delay tolerance (slower)")
    ap.add_argument("--points", nargs="+", default=None, help="labels of POINTS to use")
    ap.add_argument("--out", default=None, help="also write the table to this file")
    ap.add_argument("--lag", type=int, default=0, bounds=(0, 1000),
                    help="[periods] linearise with this one-way downlink delay (the modes it moves)")
    return ap


def main(argv=None) -> int:
    from _study import run as run_study
    return run_study("margins", parser, lambda a: _main(a, argv), argv)


def _main(a, argv) -> int:
    pts = POINTS if a.points is None else [p for p in POINTS if p[0] in a.points]
    if a.out:
        with open(a.out, "w") as fh:
            fh.write(f"# python studies/margins.py {' '.join(argv or sys.argv[1:])}\n")
            table(a.configs, a.delay, pts, fh, a.lag)
        print(open(a.out).read())
    else:
        table(a.configs, a.delay, pts, lag=a.lag)
    return 0


if __name__ == "__main__":
    sys.exit(main())
