#!/usr/bin/env python3
"""A/B of the CPU an added vehicle costs in the `processes` layout, between two checkouts.

    python bench/ab_team_growth.py BEFORE_TREE AFTER_TREE [--pairs P] [--seconds S]

Each tree must be set up (`make setup`). For each of P pairs, alternating
BEFORE then AFTER (the machine's speed drifts within minutes: only
alternation makes the two comparable), runs in that tree's environment
bench/bench_graph.py's measured graph run (SCHED_FIFO, recorder on, the
baseline) for Group B (n = 3) and team_n12 (n = 12), S simulated seconds each,
and prints one line per run:

    <tree label> pair <k>: cpu_n3 <ms> cpu_n12 <ms> step_n3 <ms> step_n12 <ms> growth <ms per vehicle>

then the medians per tree (`name: value unit`). growth = (cpu_n12 - cpu_n3) / 9,
as bench/bench_team.py's graph_cpu_growth_ms_per_vehicle_processes.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

RUN = """
import json, sys
sys.path.insert(0, "bench")
from bench_graph import graph_run
out = {}
for n, scen in ((3, "group_b"), (12, "team_n12")):
    r = graph_run("processes", measure=True, scenario=scen, sim_s=float(sys.argv[1]))
    out[n] = [r["cpu_ms_per_step"], r["step_ms"]]
print("RESULT " + json.dumps(out))
"""


def one(tree: Path, seconds: float) -> dict:
    cmd = f"source scripts/env.sh >/dev/null && python -c '{RUN}' {seconds}"
    out = subprocess.run(["bash", "-c", cmd], cwd=tree, capture_output=True, text=True, timeout=1800)
    for line in out.stdout.splitlines():
        if line.startswith("RESULT "):
            r = json.loads(line[7:])
            return {"cpu_n3": r["3"][0], "cpu_n12": r["12"][0], "step_n3": r["3"][1], "step_n12": r["12"][1]}
    raise RuntimeError(f"{tree}: no result ({out.stderr.strip()[-500:]})")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=5.0)
    a = ap.parse_args()
    trees = {"before": a.before.resolve(), "after": a.after.resolve()}
    for label, tree in trees.items():
        if not (tree / "scripts" / "env.sh").exists() or not (tree / "ros2_ws" / "install").exists():
            print(f"ab_team_growth: {tree} is not a set-up checkout (run make setup there)", file=sys.stderr)
            return 2
    runs: dict[str, list[dict]] = {k: [] for k in trees}
    for k in range(1, a.pairs + 1):
        for label, tree in trees.items():
            r = one(tree, a.seconds)
            r["growth"] = (r["cpu_n12"] - r["cpu_n3"]) / 9
            runs[label].append(r)
            print(f"{label} pair {k}: " + " ".join(f"{key} {v:.3f}" for key, v in r.items()), flush=True)
    for label, rs in runs.items():
        for key in ("cpu_n3", "cpu_n12", "growth"):
            print(f"{label}_{key}_median: {statistics.median(r[key] for r in rs):.3f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
