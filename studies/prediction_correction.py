#!/usr/bin/env python3
"""The ground station's model-error estimate against the radio link's delay (issue 23; docs/equations.md 6D).

    source scripts/env.sh && python studies/prediction_correction.py [--part all|table|more|why]
        [--duration 30] [--jobs 2] [--out docs/results/prediction_correction.txt]

Group B, both controllers, the ROS-free loop (sanm_bringup.analysis.numpy_loop) with
``scenario_params("group_b", {"sanm": {"enabled": sanm}, "ground_station": {"prediction":
p, "correction": c, "correction_gain": k}, "link": {"uplink": {"latency": up, "jitter": j,
"loss": q}, "downlink": {"latency": down, ...}}})`` (link seed 1), ``loop.run(duration,
stop_err=3.0)``. A cell is the RMS position error [m] of a completed run
(``trace_metrics(tr, loop.dt)["rms_pos_err_m"]``), else ``<kind>@<t>``: the loop's ending
and its time [s].

* ``table``: the table of docs/equations.md 6D: round trip L (L/2 each way) 0, 10, 20, 25,
  30, 40 ms and 20 ms with 2 ms jitter and 10 % loss each way; prediction off (``pred
  none``), on without correction (``corr none``), ``force`` at k_b 0.01, 0.03, 0.1, 0.3,
  ``wrench`` at 0.1.
* ``more``: the further cells 6D quotes: more gains at 15-25 ms, ``wrench`` at 0.01, jitter
  or loss alone, one side delayed, 12 ms one way + 10 ms the other, jitter and loss at
  0.02 / 0.05.
* ``why``: why the gain is small. (a) At 25 ms round trip, per gain, the ~2.5 Hz
  vertical/tension oscillation over the first 2 s (studies/_link_traces.py ``oscillation``:
  the mean cable tension minus the zero-delay run's, its half-cycle peak-to-peak swings,
  their frequency and the median ratio of a swing to the one a period before); (b) at
  k_b = 0.3 the estimate's size |F_b| and when it passes 1 kN; (c) F_b,z over completed
  30 s runs and its ratio to the vertical command sum_i u_i,z the vehicles acted on,
  against -(1 - M'/M) (M' = m0' + sum m_i', M = m0 + sum m_i: the vertical masses of the
  model and of the plant).
"""
from __future__ import annotations

import sys
import time

LINKS = ((0.0, 0.0, 0.0), (0.010, 0.0, 0.0), (0.020, 0.0, 0.0), (0.020, 0.002, 0.1), (0.025, 0.0, 0.0),
         (0.030, 0.0, 0.0), (0.040, 0.0, 0.0))
#: the table's columns: (heading, prediction, correction, gain)
COLUMNS = (("pred none", "none", "none", 0.01), ("corr none", "model", "none", 0.01),
           ("force 0.01", "model", "force", 0.01), ("force 0.03", "model", "force", 0.03),
           ("force 0.1", "model", "force", 0.1), ("force 0.3", "model", "force", 0.3),
           ("wrench 0.1", "model", "wrench", 0.1))


def _pool_map(fn, cells, jobs: int):
    """fn over cells in order (``jobs`` spawned processes, or in this one)."""
    if jobs > 1 and len(cells) > 1:
        import multiprocessing as mp
        with mp.get_context("spawn").Pool(jobs) as pool:
            yield from pool.imap(fn, cells)
    else:
        for c in cells:
            yield fn(c)


def link_label(L: float, j: float, p: float) -> str:
    s = "0" if L == 0 else f"{1e3 * L:g} ms"
    return s + (f", {1e3 * j:g} ms, {100 * p:g} %" if j or p else "")


def table_part(a) -> None:
    from _link_traces import Cell, run_plain
    cells = [Cell(sanm, pred, corr, k, L / 2, L / 2, j, p, a.duration)
             for L, j, p in LINKS for sanm in (False, True) for _h, pred, corr, k in COLUMNS]
    print(f"# table: {len(cells)} runs of {a.duration:g} s (`python studies/prediction_correction.py --part table`)")
    print("# cell: RMS ||x0 - x0d|| [m] of a completed run, else <ending>@<t [s]>; L: round trip (L/2 each way),")
    print("# jitter and loss on each way; pred none: ground_station.prediction none; corr none: prediction model,")
    print("# correction none; force/wrench k: correction force/wrench, correction_gain k\n")
    print("| L (round trip), jitter, loss | controller | " + " | ".join(h for h, *_ in COLUMNS) + " |")
    print("|---|---|" + "---|" * len(COLUMNS))
    row, t0 = [], time.time()
    for c, r in zip(cells, _pool_map(run_plain, cells, a.jobs)):
        row.append(r["cell"])
        if len(row) == len(COLUMNS):
            print(f"| {link_label(2 * c.up, c.jitter, c.loss)} | {'SANM' if c.sanm else 'baseline'} | "
                  + " | ".join(row) + " |", flush=True)
            row = []
    print(f"\n# ({time.time() - t0:.0f} s wall, {a.jobs} jobs)", file=sys.stderr)


def more_cells(duration: float) -> list[tuple[str, object]]:
    """(label, Cell) of the ``more`` part."""
    from _link_traces import Cell
    out = []

    def rt(label, sanm, L, corr="force", k=0.01, j=0.0, p=0.0, dur=duration, pred="model"):
        out.append((label, Cell(sanm, pred, corr, k, L / 2, L / 2, j, p, dur)))
    for sanm, gains in ((False, (0.003, 0.015, 0.02, 0.05)), (True, (0.003, 0.015, 0.02, 0.05))):
        for L in (0.020, 0.025):
            for k in gains:
                rt(f"round trip {1e3 * L:g} ms, force {k:g}", sanm, L, k=k)
    for sanm in (False, True):
        for corr in ("none", "force"):
            rt(f"round trip 15 ms, {'corr none' if corr == 'none' else 'force 0.01'}", sanm, 0.015, corr)
        for L in (0.020, 0.025):
            rt(f"round trip {1e3 * L:g} ms, wrench 0.01", sanm, L, "wrench")
        for k in (0.02, 0.05):
            rt(f"round trip 20 ms, 2 ms, 10 %, force {k:g}", sanm, 0.020, k=k, j=0.002, p=0.1)
        rt("round trip 20 ms, jitter 2 ms only, force 0.03", sanm, 0.020, k=0.03, j=0.002)
        rt("round trip 20 ms, loss 10 % only, force 0.03", sanm, 0.020, k=0.03, p=0.1)
        for corr in ("none", "force"):
            s = "corr none" if corr == "none" else "force 0.01"
            out.append((f"uplink only 40 ms, {s}", Cell(sanm, "model", corr, 0.01, 0.040, 0.0, duration=duration)))
            for d in (0.010, 0.015):
                out.append((f"downlink only {1e3 * d:g} ms, {s}", Cell(sanm, "model", corr, 0.01, 0.0, d,
                                                                         duration=duration)))
        for up, down in ((0.010, 0.012), (0.012, 0.010)):
            out.append((f"up {1e3 * up:g} / down {1e3 * down:g} ms, force 0.1, 10 s",
                        Cell(sanm, "model", "force", 0.1, up, down, duration=min(duration, 10.0))))
    return out


def more_part(a) -> None:
    from _link_traces import run_plain
    todo = more_cells(a.duration)
    print(f"# more: {len(todo)} runs (`python studies/prediction_correction.py --part more`), {a.duration:g} s each "
          "unless the label says; the same cells as the table")
    print(f"# {'controller':<9} {'cell':<52} result")
    t0 = time.time()
    for (label, c), r in zip(todo, _pool_map(run_plain, [c for _, c in todo], a.jobs)):
        print(f"  {c.controller:<9} {label:<52} {r['cell']}", flush=True)
    print(f"# ({time.time() - t0:.0f} s wall)", file=sys.stderr)


WHY_GAINS = (0.003, 0.01, 0.015, 0.02, 0.03)


def why_part(a) -> None:
    import numpy as np
    from _link_traces import Cell, describe, oscillation, run_traced, window
    from sanm_bringup.common.scenarios import scenario_params
    osc = [Cell(sanm, duration=2.0) for sanm in (False, True)] + \
          [Cell(sanm, "model", "force", k, 0.0125, 0.0125, duration=2.0) for sanm in (False, True) for k in WHY_GAINS]
    away = [Cell(sanm, "model", "force", 0.3, L / 2, L / 2, duration=a.duration)
            for sanm in (False, True) for L in (0.020, 0.025, 0.030)]
    slow = [Cell(sanm, "model", "force", 0.01, L / 2, L / 2, duration=a.duration)
            for sanm in (False, True) for L in (0.020, 0.025)]
    todo = osc + away + slow
    t0 = time.time()
    res = dict(zip(todo, _pool_map(run_traced, todo, a.jobs)))
    print("# why (`python studies/prediction_correction.py --part why`): instrumented runs (studies/_link_traces.py)")
    print("# (a) round trip 25 ms, 2 s runs, force k: the tension oscillation d(t) = mean_i T_i(t) minus the zero-delay")
    print("#     run's, over t < 2 s or to the first slack cable: its frequency, the median ratio of a half-cycle swing")
    print("#     to the one a period before (> 1: it grows), the swings (t [s]: peak-to-peak [N]), the first slack, the")
    print("#     largest tension of the run")
    for sanm in (False, True):
        ref = res[osc[0 if not sanm else 1]]
        for k in WHY_GAINS:
            c = Cell(sanm, "model", "force", k, 0.0125, 0.0125, duration=2.0)
            r = res[c]
            print(f"  {c.controller:<9} force {k:<6g} {r['end'] if r['end'] != 'completed' else 'to 2 s':<18} "
                  f"{describe(oscillation(r, ref))}", flush=True)
    print(f"# (b) force 0.3, {a.duration:g} s runs: the ending, max |F_b| [N] before it, the first t [s] with |F_b| > 1 kN,")
    print("#     |F_b| at 0.1 and 0.2 s [N]")
    for c in away:
        r = res[c]
        F = np.linalg.norm(r["Fb"], axis=1)
        over = np.nonzero(F > 1e3)[0]
        at = [F[np.searchsorted(r["t"], s)] if r["t"][-1] >= s else float("nan") for s in (0.1, 0.2)]
        first = f"> 1 kN at {r['t'][over[0]]:.3f}" if over.size else "never > 1 kN"
        print(f"  {c.controller:<9} round trip {1e3 * 2 * c.up:g} ms  {r['end']:<18} max {F.max():9.1f}  {first}"
              f"  |F_b|(0.1) {at[0]:.1f}  |F_b|(0.2) {at[1]:.1f}")
    p = scenario_params("group_b")
    M_model, M_plant = _vertical_masses(p)
    print(f"# (c) force 0.01, {a.duration:g} s runs, t in [1, end): F_b,z [N] (min, 5 %, median, 95 %, max) and the median of")
    print(f"#     F_b,z / sum_i u_i,z (the commands delivered); -(1 - M'/M) = -(1 - {M_model:g}/{M_plant:g}) = "
          f"{-(1 - M_model / M_plant):.3f}")
    for c in slow:
        r = res[c]
        m = window(r, 1.0, 1e9)
        if not m.any():
            print(f"  {c.controller:<9} round trip {1e3 * 2 * c.up:g} ms  {r['end']:<10} (no step after 1 s)")
            continue
        fz = r["Fb"][m, 2]
        ratio = fz / r["u"][m][:, :, 2].sum(axis=1)
        q = np.percentile(fz, [0, 5, 50, 95, 100])
        print(f"  {c.controller:<9} round trip {1e3 * 2 * c.up:g} ms  {r['end']:<10} F_b,z " +
              " ".join(f"{v:7.1f}" for v in q) + f"   ratio {np.median(ratio):+.3f}", flush=True)
    print(f"# ({time.time() - t0:.0f} s wall)", file=sys.stderr)


def _vertical_masses(p: dict) -> tuple[float, float]:
    """(M', M) [kg]: the model's m0' + sum m_i' and the plant's m0 + sum m_i."""
    from cable_sim.params import PlantParams
    from sanm_payload_controller.params import ControllerParams
    c = ControllerParams.from_dict(p["controller"])
    pl = PlantParams.from_dict(p["plant"])
    return float(c.m0_ref + sum(c.m_ref)), float(pl.m0 + sum(pl.m))


def parser():
    from _study import add_out, parser as study_parser
    ap = study_parser("prediction_correction", __doc__)
    ap.add_argument("--part", choices=("all", "table", "more", "why"), default="all")
    ap.add_argument("--duration", type=float, default=30.0, bounds=(0, 1e5), open_low=True,
                    help="[s] simulated per run (default 30; the why part's oscillation runs are 2 s)")
    ap.add_argument("--jobs", type=int, default=2, bounds=(1, 64), help="processes (default 2)")
    add_out(ap, "docs/results/prediction_correction.txt")
    return ap


def _main(a) -> int:
    from _study import tee
    t0 = time.time()
    with tee(a.out):
        print(f"# Group B, the ground station's model-error estimate against the link's delay; {a.duration:g} s per run, "
              f"link seed 1: `python studies/prediction_correction.py --part {a.part}`\n")
        for part, fn in (("table", table_part), ("more", more_part), ("why", why_part)):
            if a.part in ("all", part):
                fn(a)
                print()
    print(f"({time.time() - t0:.0f} s)", file=sys.stderr)
    return 0


def main(argv=None) -> int:
    from _study import run as run_study
    return run_study("prediction_correction", parser, _main, argv)


if __name__ == "__main__":
    sys.exit(main())
