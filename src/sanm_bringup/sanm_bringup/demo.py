"""The main job (``make demo``): the paper's comparison groups A-F, each with
the existing geometric method (baseline, ``sanm.enabled: false``) and SANM,
every run a multi-process node graph recorded to a bag under ``bags/``,
then the report in ``reports/latest/`` built from those bags alone.

    python -m sanm_bringup.demo [--groups group_a group_b ...] [--controllers sanm baseline]
"""
from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

from sanm_common.errors import ConfigError

from .bagio import BagError
from .run import run_scenario
from .scenarios import GROUPS, available


def _fmt_s(s: float) -> str:
    return f"{int(s // 60)}m{int(s % 60):02d}s"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="sanm-demo", description=__doc__.split("\n\n")[0])
    ap.add_argument("--groups", nargs="+", default=list(GROUPS))
    ap.add_argument("--controllers", nargs="+", choices=("baseline", "sanm"), default=["baseline", "sanm"])
    ap.add_argument("--bags", type=Path, default=Path("bags/demo"))
    ap.add_argument("--out", type=Path, default=Path("reports/latest"))
    a = ap.parse_args(argv)
    unknown = [g for g in a.groups if g not in available()]
    if unknown:
        print(f"sanm-demo: unknown scenario(s) {', '.join(unknown)} (available: {', '.join(available())})",
              file=sys.stderr)
        return 2
    runs = [(g, c) for g in a.groups for c in a.controllers]
    if a.bags.exists():
        shutil.rmtree(a.bags)       # the demo's own bags: a fresh set every time
    a.bags.mkdir(parents=True)
    t0 = time.monotonic()
    results = []
    for i, (g, c) in enumerate(runs, 1):
        def progress(st, wall, i=i, g=g, c=c):
            done = (i - 1) + (st.sim_time / st.duration if st.duration else 0.0)
            elapsed = time.monotonic() - t0
            eta = elapsed / done * (len(runs) - done) if done > 0 else float("nan")
            print(f"\r[run {i}/{len(runs)}] {g:8s} {c:8s} sim {st.sim_time:5.1f}/{st.duration:.0f} s "
                  f"RTF {st.real_time_factor:4.2f}x  elapsed {_fmt_s(elapsed)}  ETA "
                  f"{_fmt_s(eta) if eta == eta else '?'}   ", end="", flush=True)
        try:
            res = run_scenario(g, c, a.bags / f"{g}_{c}", a.bags / "logs" / f"{g}_{c}", progress=progress)
        except ConfigError as exc:
            print(f"\nsanm-demo: {exc}", file=sys.stderr)
            return 2
        results.append(res)
        print(f"\r[run {i}/{len(runs)}] {g:8s} {c:8s} {'done' if res.ok else 'FAILED'}: {res.message} "
              f"(wall {res.wall_s:.1f} s)" + " " * 10)
    from .report import build_report
    try:
        rows = build_report([r.bag for r in results], a.out)
    except BagError as exc:
        print(f"sanm-demo: {exc}", file=sys.stderr)
        return 1
    wall = time.monotonic() - t0
    (a.out / "demo_wall_time.txt").write_text(f"demo_wall_s: {wall:.1f} s for {len(runs)} runs\n")
    print(f"\n{len(runs)} runs in {_fmt_s(wall)} (wall {wall:.1f} s); "
          f"{sum(r.ok for r in results)} completed")
    print(f"report: {a.out / 'summary.md'} (+ summary.csv, {len(list(a.out.glob('*.png')))} figures); "
          f"bags: {a.bags}/")
    for r in rows:
        print(f"  {r['group']:8s} {r['controller']:8s} RMS pos err {r['rms_pos_err_m']:.4f} m  "
              f"RMS att err {r['rms_att_err']:.4f}  {'completed' if r['completed'] else 'NOT completed'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
