#!/usr/bin/env python3
"""How often the graph's floor fails to start: run it again and again, keep the failed runs' logs.

    python scripts/floor_startups.py [--runs N] [--scenario team_n12] [--layout processes] [--logs DIR]

Runs `run_floor` of bench/floor.py (SCHED_FIFO as the benchmarks, 3 s of
steps) N times and prints one line per run, `ok <step ms>` or `FAILED <the
stand-in plant's last line>`, stopping at the first failure; its process
logs stay in DIR/<run> (docs/performance.md §8, session 7: the start-up
stall). Environment variables (FASTDDS_BUILTIN_TRANSPORTS,
FASTDDS_DEFAULT_PROFILES_FILE, ...) reach the node processes unchanged.
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

from bench_graph import RT_PRIORITY  # noqa: E402  (the benchmarks' priority)


def main() -> int:
    from floor import FloorFailed, run_floor
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--scenario", default="team_n12")
    ap.add_argument("--layout", default="processes", choices=("processes", "split", "composed"))
    ap.add_argument("--logs", type=Path, default=Path(tempfile.gettempdir()) / "floor-startups")
    a = ap.parse_args()
    for k in range(a.runs):
        d = a.logs / str(k)
        shutil.rmtree(d, ignore_errors=True)
        try:
            r = run_floor(a.scenario, a.layout, d, 3.0, rt_priority=RT_PRIORITY, start_timeout=60.0)
        except FloorFailed as exc:
            print(f"run {k}: FAILED {str(exc).splitlines()[-1][:200]} (logs: {d})", flush=True)
            return 1
        print(f"run {k}: ok {r['step_ms']:.3f} ms", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
