#!/usr/bin/env python3
"""Where an added vehicle's CPU goes, node by node: graph and floor, n = 3 and n = 12.

    python bench/team_cpu_by_node.py [--layout processes|split] [--rounds R] [--seconds S]

For each of R rounds, alternating, runs bench/bench_graph.py's measured graph
run and floor run (SCHED_FIFO, recorder on, the baseline) of Group B (n = 3)
and team_n12 (n = 12) and takes each process's CPU per step (user + system,
all threads; bench_graph.CpuPerStep.ms_by_role: the attitude controllers, or
their stand-ins, summed). Prints one line per run, then per role the medians
and the growth per added vehicle, (n12 - n3) / 9, of the graph and of its
floor, one ``name: value unit`` line each. A role's graph growth minus its
floor growth is what that node's own Python adds per vehicle.
"""
from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

from bench_graph import floor_run, graph_run  # noqa: E402

TEAMS = ((3, "group_b"), (12, "team_n12"))


def role_of(name: str) -> str:
    """A graph role and its floor stand-in's under one name."""
    return name.removeprefix("floor:").replace("cable_sim_node", "plant")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layout", default="processes", choices=("processes", "split"))
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--seconds", type=float, default=5.0)
    a = ap.parse_args()
    runs: dict[tuple[str, int], list[dict]] = {}
    for k in range(1, a.rounds + 1):
        for n, scen in TEAMS:
            for kind, fn in (("graph", graph_run), ("floor", floor_run)):
                try:
                    r = fn(a.layout, measure=True, scenario=scen, sim_s=a.seconds)
                except RuntimeError as exc:     # (bench_graph's retries spent: said, and left out)
                    print(f"round {k} {kind} n{n}: failed ({str(exc).splitlines()[0][:200]})", flush=True)
                    continue
                by = {role_of(name): v for name, v in r["cpu_ms_by_role"].items()}
                runs.setdefault((kind, n), []).append(by)
                print(f"round {k} {kind} n{n}: total {sum(by.values()):.3f} ms step {r['step_ms']:.3f} ms "
                      + " ".join(f"{name} {v:.3f}" for name, v in sorted(by.items())), flush=True)
    roles = sorted({name for rs in runs.values() for by in rs for name in by})
    for kind in ("graph", "floor"):
        for name in roles + ["total"]:
            med = {}
            for n, _ in TEAMS:
                vals = [sum(by.values()) if name == "total" else by.get(name, 0.0)
                        for by in runs.get((kind, n), [])] or [float("nan")]
                med[n] = statistics.median(vals)
                print(f"{kind}_{name}_n{n}_{a.layout}: {med[n]:.3f} ms")
            print(f"{kind}_{name}_growth_per_vehicle_{a.layout}: {(med[12] - med[3]) / 9:.3f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
