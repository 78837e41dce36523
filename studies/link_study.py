#!/usr/bin/env python3
"""Both controllers against the radio link between the ground station and the vehicles (Group B).

    source scripts/env.sh && python studies/link_study.py [--duration 30] [--group group_b]
        [--latency-ms 0 5 10 15 20 30 40 50] [--jobs 2] [--part all|latency|loss] [--seed 1]

The closed loop without ROS (sanm_bringup.analysis.numpy_loop: the node graph's math and
order, and the graph's link: sanm_common.link, whose receiving ends are in the controller
nodes) with the link at its place: the *uplink* carries each vehicle's cable state and the
payload's motion-capture sample to the ground station, the *downlink* each vehicle's cable
command u_i; the attitude loops act on their own state at full rate. Delays are whole
control periods (2.5 ms at 400 Hz), deterministic from ``link.seed``.

Two parts, both controllers, the ground station's delay compensation off and on
(``ground_station.prediction``: none | model, docs/equations.md 6D):

* ``latency``: the total loop delay L (uplink + downlink) in 0..50 ms on three sides:
  ``round trip`` (L/2 each way), ``uplink`` alone, ``downlink`` alone; no jitter, no loss.
* ``loss``: a round trip of 0, 20 and 40 ms with jitter 0 or 2 ms each way (uniform, mean
  2 ms) and loss 0, 10 %, 20 % or ``bursty`` (Gilbert-Elliott: P(good->bad) 0.02,
  P(bad->good) 0.25, every message of a burst lost: 7.4 % on average in bursts of 4).

* ``graph``: three cells again through the node graph in real time (``sim.mode:
  realtime``, ``split``: the vehicles' and the ground station's processes, the link on
  the wall clock at its receiving ends in the nodes), against the ROS-free loop's run of the same cell: same ending, RMS
  within 10 % (``--graph-layout``; docs/results/link_study_graph.txt).

A run ends early as the graph's would (the plant's limits, a controller's reject, or the
payload farther than plant.max_position_error from its reference). Writes
reports/studies/link_study.txt (one line per run) and reports/studies/link_study.png (RMS
position error against L per side; a cross where a run ended early, at the time axis
on the right); the docs quote docs/results/link_study.txt and docs/figures/link_study.png:
``--out docs/results/link_study.txt --figure docs/figures/link_study.png``.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SIDES = ("round trip", "uplink", "downlink")
LOSSES = ("0", "0.1", "0.2", "bursty")
BURSTY = {"model": "gilbert_elliott", "p_gb": 0.02, "p_bg": 0.25, "loss_good": 0.0, "loss_bad": 1.0}


def link_of(side: str, L: float, jitter: float = 0.0, loss: str = "0", seed: int = 1) -> dict:
    """The ``link`` section of one cell: total loop delay ``L`` [s] on ``side``, ``jitter``
    [s] and ``loss`` on each side that has the delay (both for a round trip)."""
    each = {"round trip": (L / 2, L / 2), "uplink": (L, 0.0), "downlink": (0.0, L)}[side]
    out = {"seed": seed}
    for direction, lat in zip(("uplink", "downlink"), each):
        if side != "round trip" and lat == 0.0 and side != direction:
            continue
        d = {"latency": lat, "jitter": jitter}
        d.update(BURSTY if loss == "bursty" else {"loss": float(loss)})
        out[direction] = d
    return out


def run(cell: tuple) -> dict:
    """One cell (group, sanm, prediction, side, L [s], jitter [s], loss, duration, seed)."""
    group, sanm, prediction, side, L, jitter, loss, duration, seed = cell
    from sanm_bringup.analysis.metrics import trace_metrics
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    params = scenario_params(group, {"sanm": {"enabled": sanm}, "ground_station": {"prediction": prediction},
                                     "link": link_of(side, L, jitter, loss, seed)})
    t0 = time.time()
    loop = NumpyLoop(params)
    m = trace_metrics(loop.run(duration, stop_err=float(params["plant"]["max_position_error"])), loop.dt)
    end = loop.ending
    lost = 0.0
    if loop.up is not None:
        sent = loop.up.sent.sum() + loop.down.sent.sum()
        lost = float(loop.up.lost.sum() + loop.down.lost.sum()) / max(1, sent)
    return {"ended_at": None if end is None else end.t, "why": "" if end is None else end.kind,
            "rms": m["rms_pos_err_m"], "max": m["max_pos_err_m"], "lost": lost, "wall": time.time() - t0}


#: the graph part's cells: (sanm, prediction, side, L [s], jitter [s], loss)
GRAPH_CELLS = ((False, "none", "round trip", 0.005, 0.0, "0.1"),
               (True, "none", "downlink", 0.005, 0.0, "0.1"),
               (False, "model", "uplink", 0.020, 0.0, "0"))


def graph_run(cell: tuple, layout: str, rt_priority: int = 0) -> dict:
    """One cell through the node graph in real time (sanm_bringup.orchestration.run): its
    ending and RMS from its bag, as the ROS-free cell's."""
    import tempfile
    from sanm_bringup.analysis.metrics import run_metrics
    from sanm_bringup.bags.bagio import load_run
    from sanm_bringup.orchestration.run import run_scenario
    group, sanm, prediction, side, L, jitter, loss, duration, seed = cell
    extra = {"sim.mode": "realtime", "sim.duration": duration, "ground_station.prediction": prediction}
    for k, v in link_of(side, L, jitter, loss, seed).items():
        for kk, vv in (v.items() if isinstance(v, dict) else [(None, v)]):
            extra[f"link.{k}" + (f".{kk}" if kk else "")] = vv
    tmp = Path(tempfile.mkdtemp(prefix="link_study_graph_"))
    t0 = time.time()
    res = run_scenario(group, "sanm" if sanm else "baseline", tmp / "bag", tmp / "logs", layout=layout,
                       extra=extra, timeout=600.0 + 3 * duration, rt_priority=rt_priority)
    m = run_metrics(load_run(tmp / "bag"))
    kind = None
    if not res.ok:
        import re
        hit = re.search(r"step \d+: (\w+) at t = ([0-9.]+) s", res.message)
        kind = (hit.group(1), float(hit.group(2))) if hit else ("failed", m["sim_s"])
    return {"ended_at": None if kind is None else kind[1], "why": "" if kind is None else kind[0],
            "rms": m["rms_pos_err_m"], "max": m["max_pos_err_m"], "lost": float("nan"), "wall": time.time() - t0,
            "message": res.message}


def graph_part(a) -> int:
    """The graph part: each GRAPH_CELLS cell in the ROS-free loop and through the graph."""
    lines = [f"# {a.group}, {a.duration:g} s per run, link seed {a.seed}: `python studies/link_study.py --part "
             f"graph --graph-layout {a.graph_layout} --graph-rt-priority {a.graph_rt_priority}`: the node graph in "
             f"real time against the ROS-free loop",
             f"# {'controller':<9} {'pred':<6} {'side':<10} {'L':>5} {'jitter':>6} {'loss':>6}  "
             f"{'loop rms':>9} {'graph rms':>9} {'ratio':>6}  loop result / graph result"]
    for sanm, pred, side, L, jitter, loss in GRAPH_CELLS:
        cell = (a.group, sanm, pred, side, L, jitter, loss, a.duration, a.seed)
        lo, gr = run(cell), graph_run(cell, a.graph_layout, a.graph_rt_priority)

        def res(r):
            return "completed" if r["ended_at"] is None else f"{r['why']} at {r['ended_at']:.2f} s"
        same = (lo["ended_at"] is None) == (gr["ended_at"] is None) and lo["why"] == gr["why"]
        ratio = gr["rms"] / lo["rms"] if lo["rms"] > 0 else float("nan")
        verdict = "agree" if same and abs(ratio - 1.0) <= 0.10 else "DIFFER"
        lines.append(f"  {'sanm' if sanm else 'baseline':<9} {pred:<6} {side:<10} {1e3 * L:>5.1f} "
                     f"{1e3 * jitter:>6.1f} {loss:>6}  {lo['rms']:>9.4f} {gr['rms']:>9.4f} {ratio:>6.3f}  "
                     f"{res(lo)} / {res(gr)}: {verdict}")
        print(lines[-1], flush=True)
    out = a.out.with_name("link_study_graph.txt") if a.out.name == "link_study.txt" else a.out
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print(out)
    return 0


def cells(a) -> list[tuple]:
    out = []
    for sanm in (False, True):
        for pred in ("none", "model"):
            if a.part in ("all", "latency"):
                for side in SIDES:
                    for L in a.latency_ms:
                        if L == 0 and side != "round trip":
                            continue          # the same run as the round trip's
                        out.append((a.group, sanm, pred, side, L / 1e3, 0.0, "0", a.duration, a.seed))
            if a.part in ("all", "loss"):
                for L in (0.0, 20.0, 40.0):
                    for jitter in (0.0, 2.0):
                        for loss in LOSSES:
                            if jitter == 0.0 and loss == "0" and a.part == "all":
                                continue      # in the latency part already
                            out.append((a.group, sanm, pred, "round trip", L / 1e3, jitter / 1e3, loss,
                                        a.duration, a.seed))
    return out


def line(cell: tuple, r: dict, duration: float) -> str:
    _g, sanm, pred, side, L, jitter, loss, _d, _s = cell
    res = f"completed {duration:g} s" if r["ended_at"] is None else f"{r['why']} at t = {r['ended_at']:.2f} s"
    return (f"  {'sanm' if sanm else 'baseline':<9} {pred:<6} {side:<10} {1e3 * L:>5.1f} {1e3 * jitter:>6.1f} "
            f"{loss:>6} {r['lost']:>6.3f} {r['rms']:>9.4f}  {res}")


def figure(rows: dict, latencies: list, duration: float, path: Path) -> None:
    """Per side the RMS position error against the total loop delay, one line per controller
    and prediction; a run that ended early is a cross at the height of its RMS so far."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), sharey=True)
    styles = {("baseline", "none"): ("C0", "--"), ("baseline", "model"): ("C0", "-"),
              ("sanm", "none"): ("C1", "--"), ("sanm", "model"): ("C1", "-")}
    for ax, side in zip(axes, SIDES):
        for (ctrl, pred), (c, ls) in styles.items():
            xs, ys, xx, yx = [], [], [], []
            for L in latencies:
                r = rows.get((ctrl, pred, "round trip" if L == 0 else side, L / 1e3, 0.0, "0"))
                if r is None:
                    continue
                (xs if r["ended_at"] is None else xx).append(L)
                (ys if r["ended_at"] is None else yx).append(r["rms"])
            ax.plot(xs, ys, ls, color=c, marker="o", label=f"{ctrl}, prediction {pred}")
            ax.plot(xx, yx, "x", color=c, markersize=9)
        ax.set_title(f"{side}" + (" (half each way)" if side == "round trip" else " only"))
        ax.set_xlabel("total loop delay [ms]")
        ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel(f"RMS ||x0 - x0d|| [m] ({duration:g} s; x: ended early)")
    axes[0].legend(fontsize=8)
    fig.suptitle("Group B, the radio link between ground station and vehicles (studies/link_study.py)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def parser():
    from _study import parser as study_parser
    ap = study_parser("link_study", __doc__)
    ap.add_argument("--duration", type=float, default=30.0, bounds=(0, 1e5), open_low=True,
                    help="[s] simulated per run (default 30)")
    ap.add_argument("--group", default="group_b")
    ap.add_argument("--latency-ms", nargs="+", type=float, default=[0, 5, 10, 15, 20, 30, 40, 50],
                    bounds=(0, 1e4), help="[ms] total loop delays (multiples of 5 ms: half a round trip "
                                          "is whole 2.5 ms periods)")
    ap.add_argument("--part", choices=("all", "latency", "loss", "graph"), default="all")
    ap.add_argument("--graph-layout", choices=("processes", "split", "composed"), default="split",
                    help="the graph part's process layout (default split: the link's two sides; in "
                         "processes, 7 processes on 2 cores stall the chain for up to 150 ms here)")
    ap.add_argument("--graph-rt-priority", type=int, default=0, bounds=(0, 99),
                    help="SCHED_FIFO priority of the graph part's processes (0: the default scheduler)")
    ap.add_argument("--jobs", type=int, default=2, bounds=(1, 64), help="processes (default 2)")
    ap.add_argument("--seed", type=int, default=1, bounds=(0, 2**32 - 1))
    from _study import add_figure, add_out
    add_out(ap, "docs/results/link_study.txt", type=Path)
    add_figure(ap, "docs/figures/link_study.png", type=Path)
    return ap


def main(argv=None) -> int:
    from _study import run as run_study
    return run_study("link_study", parser, _main, argv)


def _main(a) -> int:
    for L in a.latency_ms:
        if abs(L / 5.0 - round(L / 5.0)) > 1e-9:
            print(f"link_study: --latency-ms {L:g}: must be a multiple of 5 ms (half of it each way is "
                  "whole 2.5 ms periods)", file=sys.stderr)
            return 2
    if a.part == "graph":
        return graph_part(a)
    todo = cells(a)
    head = (f"# {a.group}, {a.duration:g} s per run, link seed {a.seed}: `python studies/link_study.py"
            f" --part {a.part}` ({len(todo)} runs)\n"
            f"# L: total loop delay [ms]; jitter [ms] and loss on each delayed side; lost: the fraction of all "
            f"messages lost\n"
            f"# {'controller':<9} {'pred':<6} {'side':<10} {'L':>5} {'jitter':>6} {'loss':>6} {'lost':>6} "
            f"{'rms e_x m':>9}  result")
    lines, rows = [head], {}
    t0 = time.time()
    if a.jobs > 1:
        import multiprocessing as mp
        with mp.get_context("spawn").Pool(a.jobs) as pool:
            results = pool.imap(run, todo)
            for cell, r in zip(todo, results):
                rows[("sanm" if cell[1] else "baseline", *cell[2:7])] = r
                lines.append(line(cell, r, a.duration))
                print(lines[-1], flush=True)
    else:
        for cell in todo:
            r = run(cell)
            rows[("sanm" if cell[1] else "baseline", *cell[2:7])] = r
            lines.append(line(cell, r, a.duration))
            print(lines[-1], flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text("\n".join(lines) + "\n")
    if a.part in ("all", "latency"):
        figure(rows, a.latency_ms, a.duration, a.figure)
    print(f"{a.out}\n{a.figure}\n({time.time() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
