#!/usr/bin/env python3
"""Both controllers against latency and loss on the ground-station -> vehicle link (Group B).

    source scripts/env.sh && python studies/link_study.py [--duration 30] [--group group_b]
        [--latency-ms 0 2.5 5 10 20 50] [--loss 0 0.05 0.1 0.2] [--seed 1]

The closed loop without ROS (sanm_bringup.analysis.numpy_loop: the node graph's math
and order) with the plant's own link model between the chain and the
vehicles (cable_sim.scheduler.Link, as the plant applies in real-time mode,
``sim.realtime.latency`` / ``loss``): the commands computed from the state of
step k are sent at t_k; each vehicle's command is lost with probability
``loss`` (seeded draws, ``--seed``) or delivered ``latency`` later; the plant
integrates period k with each vehicle's latest delivered command (a vehicle
without one keeps its previous; before the first, the initial hover
command). Latencies are whole control periods (2.5 ms at 400 Hz), so the
link's clock is the step index. What this leaves out: the graph's own
compute and transport time (below one period in real time here, docs/results.md
"Speed") and a delay on the vehicles -> ground-station direction.

A run that passes 50 m of position error, or whose state stops being finite,
is diverged at that time. Writes docs/results/link_study.txt (one line per
run) and docs/figures/link_study.png (per controller a latency x loss grid
of the RMS position error, or the time of divergence).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BOUND = 50.0     # [m] position error at which a run counts as diverged


def run(group: str, sanm: bool, delay: int, loss: float, duration: float, seed: int) -> dict:
    from cable_sim.run_config import initial_condition
    from sanm_bringup.analysis.metrics import trace_metrics
    from sanm_bringup.analysis.numpy_loop import CommandLink, NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    params = scenario_params(group, {"sanm": {"enabled": sanm}})
    _state0, f0, M0 = initial_condition(params)       # the plant node's initial hold
    link = CommandLink(int(params["plant"]["n"]), delay, loss, seed, f0, M0)
    loop = NumpyLoop(params, link=link)
    m = trace_metrics(loop.run(duration, stop_err=BOUND), loop.dt)
    end = loop.ending
    return {"diverged_at": None if end is None else end.t, "rms": m["rms_pos_err_m"], "max": m["max_pos_err_m"],
            "why": "" if end is None else f"{end.kind}: {end.detail}"[:80], "lost": link.lost / max(link.sent, 1)}


def figure(rows, latencies, losses, path: Path) -> None:
    """Per controller a latency x loss grid: the RMS position error of the runs that
    completed (colour and text), the time of divergence of those that did not (grey)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    done = [r["rms"] for r in rows.values() if r["diverged_at"] is None]
    vmin, vmax = (min(done), max(done)) if done else (0.0, 1.0)
    for ax, ctrl in zip(axes, ("baseline", "sanm")):
        grid = np.full((len(losses), len(latencies)), np.nan)
        for j, L in enumerate(latencies):
            for i, p in enumerate(losses):
                r = rows[ctrl, L, p]
                dark = False
                if r["diverged_at"] is None:
                    grid[i, j] = r["rms"]
                    txt = f"{r['rms']:.3f} m"
                    dark = r["rms"] < (vmin + vmax) / 2
                else:
                    ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, color="0.8"))
                    txt = f"div.\n{r['diverged_at']:.1f} s"
                ax.text(j, i, txt, ha="center", va="center", fontsize=8, color="w" if dark else "k")
        im = ax.imshow(grid, origin="lower", cmap="viridis", vmin=vmin, vmax=vmax, aspect="auto")
        ax.set_xticks(range(len(latencies)), [f"{L:g}" for L in latencies])
        ax.set_yticks(range(len(losses)), [f"{p:.0%}" for p in losses])
        ax.set_xlabel("command latency [ms]")
        ax.set_ylabel("command loss")
        ax.set_title(ctrl)
    fig.colorbar(im, ax=axes, label="RMS ||x0 - x0d|| [m]")
    fig.suptitle("Group B, ground station -> vehicle link: RMS position error, or grey: diverged at t "
                 "(studies/link_study.py)", y=1.02)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")


def parser():
    from _study import parser as study_parser
    ap = study_parser("link_study", __doc__)
    ap.add_argument("--duration", type=float, default=30.0, bounds=(0, 1e5), open_low=True,
                    help="[s] simulated per run (default 30)")
    ap.add_argument("--group", default="group_b")
    ap.add_argument("--latency-ms", nargs="+", type=float, default=[0, 2.5, 5, 10, 20, 50], bounds=(0, 1e5),
                    help="[ms] one-way latencies, multiples of the 2.5 ms period")
    ap.add_argument("--loss", nargs="+", type=float, default=[0, 0.05, 0.1, 0.2], bounds=(0, 1),
                    help="loss probabilities in [0, 1)")
    ap.add_argument("--seed", type=int, default=1, bounds=(0, 2**32 - 1))
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "link_study.txt")
    ap.add_argument("--figure", type=Path, default=ROOT / "docs" / "figures" / "link_study.png")
    return ap


def main(argv=None) -> int:
    from _study import run as run_study
    return run_study("link_study", parser, _main, argv)


def _main(a) -> int:
    period_ms = 2.5
    for L in a.latency_ms:
        if L < 0 or abs(L / period_ms - round(L / period_ms)) > 1e-9:
            print(f"link_study: --latency-ms {L}: must be a non-negative multiple of the {period_ms} ms period",
                  file=sys.stderr)
            return 2
    if any(not 0 <= p < 1 for p in a.loss):
        print("link_study: --loss values must be probabilities in [0, 1)", file=sys.stderr)
        return 2
    head = (f"# {a.group}, {a.duration:.0f} s per run, seed {a.seed}: `python studies/link_study.py`\n"
            f"# {'controller':<9} {'latency ms':>10} {'loss':>5} {'lost':>6} {'rms e_x m':>10} {'max e_x m':>10}  result")
    lines, rows = [head], {}
    t0 = time.time()
    for sanm in (False, True):
        ctrl = "sanm" if sanm else "baseline"
        for L in a.latency_ms:
            for p in a.loss:
                r = run(a.group, sanm, int(round(L / period_ms)), p, a.duration, a.seed)
                rows[ctrl, L, p] = r
                res = (f"completed {a.duration:g} s" if r["diverged_at"] is None
                       else f"diverged at t = {r['diverged_at']:.2f} s ({r['why']})")
                mx = f"{r['max']:>10.4f}" if r["diverged_at"] is None else f"{'-':>10}"
                lines.append(f"  {ctrl:<9} {L:>10.1f} {p:>5.2f} {r['lost']:>6.3f} {r['rms']:>10.4f} {mx}  {res}")
                print(lines[-1], flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text("\n".join(lines) + "\n")
    figure(rows, a.latency_ms, a.loss, a.figure)
    print(f"{a.out}\n{a.figure}\n({time.time() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
