"""The main job (``make demo``): the paper's comparison groups A-F and
``slack_recovery`` (a gust that slackens the cables), each with
the existing geometric method (baseline, ``controller.kind: baseline``) and SANM,
every run a multi-process node graph recorded to a bag under ``bags/``,
then the report in ``reports/latest/`` built from those bags alone.

    python -m sanm_bringup.demo [--groups group_a group_b ...] [--controllers sanm baseline]
"""
from __future__ import annotations

import shutil
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from sanm_common.errors import ConfigError

from . import live_process
from ..bags.bagio import BagError
from .layouts import DEFAULT_RT_PRIORITY, LAYOUTS, rt_available
from .run import DEFAULT_LAYOUT, install_stop_handlers, run_scenario, stopped_by
from ..common.scenarios import DEFAULT_OVERLAYS, DEMO_SCENARIOS, available


def _fmt_s(s: float) -> str:
    return f"{int(s // 60)}m{int(s % 60):02d}s"


def parser():
    from ..common.cli import ArgumentParser
    from .run import DURATION_BOUNDS
    ap = ArgumentParser(prog="sanm-demo", description=__doc__.split("\n\n")[0])
    ap.add_argument("--groups", nargs="+", default=list(DEMO_SCENARIOS))
    ap.add_argument("--controllers", nargs="+", choices=("baseline", "sanm"), default=["baseline", "sanm"])
    ap.add_argument("--bags", type=Path, default=Path("bags/demo"))
    ap.add_argument("--out", type=Path, default=Path("reports/latest"))
    ap.add_argument("--jobs", type=int, default=2, bounds=(1, 64),
                    help="runs at once, each its own graph on its own ROS domain (default 2: a lockstep "
                         "graph is a chain of hops and leaves a core idle)")
    ap.add_argument("--overlay", nargs="*", default=list(DEFAULT_OVERLAYS),
                    help="config/overlays/<name>.yaml layered last (default: stable)")
    ap.add_argument("--duration", type=float, default=None, bounds=DURATION_BOUNDS, open_low=True,
                    help="[s] override every scenario's sim.duration (a quick look; default: the scenario's)")
    ap.add_argument("--layout", choices=LAYOUTS, default=DEFAULT_LAYOUT,
                    help=f"process layout of every run (default {DEFAULT_LAYOUT}, the fastest here; "
                         "see sanm_bringup.orchestration.layouts)")
    ap.add_argument("--rt-priority", type=int, default=DEFAULT_RT_PRIORITY, metavar="P", bounds=(0, 99),
                    help=f"SCHED_FIFO priority of every run's processes (default {DEFAULT_RT_PRIORITY}; 0 = off)")
    ap.add_argument("--no-compress", action="store_true",
                    help="write the bags' chunks uncompressed (default: zstd chunk compression)")
    live_process.add_arguments(ap)
    return ap


def main(argv=None) -> int:
    from ..common.cli import tool_main
    return tool_main("sanm-demo", parser, _main, argv)


def _main(a) -> int:
    if a.live and a.jobs != 1:
        print("sanm-demo: --live: the runs go one at a time (one live view on one port)", flush=True)
        a.jobs = 1
    unknown = [g for g in a.groups if g not in available()]
    if unknown:
        print(f"sanm-demo: unknown scenario(s) {', '.join(unknown)} (available: {', '.join(available())})",
              file=sys.stderr)
        return 2
    from .run import check_length
    for g in a.groups:
        try:
            check_length(g, {} if a.duration is None else {"sim.duration": a.duration}, a.overlay)
        except ConfigError as exc:
            print(f"sanm-demo: {g}: {exc}", file=sys.stderr)
            return 2
    install_stop_handlers()         # SIGINT/SIGTERM: every run in flight stops its graph, no new one starts
    runs = [(g, c) for g in a.groups for c in a.controllers]
    if a.bags.exists():
        shutil.rmtree(a.bags)       # the demo's own bags: a fresh set every time
    a.bags.mkdir(parents=True)
    t0 = time.monotonic()
    from ..common.cli import Progress
    shown = Progress()
    extra = {} if a.duration is None else {"sim.duration": a.duration}
    if a.no_compress:
        extra["recorder.compress"] = False
    lock = threading.Lock()
    live: dict[tuple[str, str], object] = {}
    results: dict[tuple[str, str], object] = {}

    def show() -> None:
        with lock:
            done = len(results) + sum(st.sim_time / st.duration for st in live.values() if st and st.duration)
            elapsed = time.monotonic() - t0
            # clamp: a finished last run counts fully in `done` before its result is in
            eta = max(0.0, elapsed / done * (len(runs) - done)) if done > 0 else float("nan")
            parts = [f"{g}/{c} {st.sim_time:4.1f}s RTF {st.real_time_factor:.2f}x" if st else f"{g}/{c} starting"
                     for (g, c), st in live.items()]
            shown.update(f"[{len(results)}/{len(runs)} done] " + " | ".join(parts)
                         + f" | elapsed {_fmt_s(elapsed)} ETA {_fmt_s(eta) if eta == eta else '?'}")

    def one(run) -> None:
        g, c = run
        if stopped_by() is not None:
            return
        with lock:
            live[run] = None

        def progress(st, _wall):
            with lock:
                live[run] = st
            show()
        view = None
        try:
            if a.live:      # each run its own live view on the one port, started before the run's nodes
                view = live_process.LiveProcess(a.bags / "logs" / f"{g}_{c}", a.live_host, a.live_port)
                view.wait_ready()
            res = run_scenario(g, c, a.bags / f"{g}_{c}", a.bags / "logs" / f"{g}_{c}", progress=progress,
                               extra=extra or None,
                               overlays=a.overlay, layout=a.layout, rt_priority=a.rt_priority,
                               domain=view.domain if view else None)
        finally:
            if view is not None:
                view.close()
            with lock:
                live.pop(run, None)
        with lock:
            results[run] = res
            shown.line(f"[{len(results)}/{len(runs)}] {g:8s} {c:8s} {'done' if res.ok else 'FAILED'}: "
                       f"{res.message} (wall {res.wall_s:.1f} s)")

    try:
        with ThreadPoolExecutor(max_workers=a.jobs) as pool:
            for f in [pool.submit(one, r) for r in runs]:
                f.result()
    except ConfigError as exc:
        shown.end()
        print(f"sanm-demo: {exc}", file=sys.stderr)
        return 2
    shown.end()
    if stopped_by() is not None:
        import signal
        print(f"sanm-demo: stopped by signal {signal.Signals(stopped_by()).name}; "
              f"{sum(r.ok for r in results.values())} of {len(runs)} runs completed, no report written",
              file=sys.stderr)
        return 128 + stopped_by()
    from ..bags.report import build_report
    try:
        # a run refused at start-up kept no bag (its line above says why): report the others
        rows = build_report([results[r].bag for r in runs if results[r].bag is not None], a.out)
    except BagError as exc:
        print(f"sanm-demo: {exc}", file=sys.stderr)
        return 1
    wall = time.monotonic() - t0
    sched = f"SCHED_FIFO {a.rt_priority}" if rt_available(a.rt_priority) else "default scheduler"
    (a.out / "demo_wall_time.txt").write_text(
        f"demo_wall_s: {wall:.1f} s for {len(runs)} runs, {a.jobs} at once, layout {a.layout}, {sched}\n")
    print(f"{len(runs)} runs in {_fmt_s(wall)} (wall {wall:.1f} s, {a.jobs} at once, layout {a.layout}, {sched}); "
          f"{sum(results[r].ok for r in runs)} completed")
    print(f"report: {a.out / 'summary.md'} (+ summary.csv, {len(list(a.out.glob('*.png')))} figures); "
          f"bags: {a.bags}/")
    for r in rows:
        print(f"  {r['group']:8s} {r['controller']:8s} RMS pos err {r['rms_pos_err_m']:.4f} m  "
              f"RMS att err {r['rms_att_err']:.4f}  {'completed' if r['completed'] else 'NOT completed'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
