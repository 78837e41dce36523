"""Long runs (issue 20): 600 s of stationary disturbances, SANM against the baseline.

    python -m sanm_bringup.long_runs [--scenarios long_turbulence long_group_b]
                                     [--controllers baseline sanm sanm:stable_v1]
                                     [--duration 600] [--out reports/long_runs] [--workers 2]
    (or ros2 run sanm_bringup long_runs ...)

Each (scenario, controller) is one run of the ROS-free closed loop
(sanm_bringup.analysis.numpy_loop, held equal to the node graph by the integration tests),
ended early, and marked, when the payload's position error passes ``--stop-err``
(3 m, as the sweeps), the state goes non-finite or a controller rejects its input.
A controller is ``baseline``, ``sanm`` (the default overlays, config/overlays/stable.yaml)
or ``sanm:<overlay>[+<overlay>...]`` (e.g. ``sanm:stable_v1``: the SANM configuration
before issue 20).

Written to ``--out``: ``summary.md`` and ``summary.csv`` (per run: completed or the
time of failure, RMS position error over the run and over its last 300 s, the ratio
to the baseline's, the range of every mass and inertia slice after ``--settle`` s
against the true value, and the time from which all three slices stay within
[0.5, 2] x the truth), ``<scenario>.png`` / ``.pdf`` (position error, m0_bar and
J0_bar over time with the true values), and ``traces.npz`` (the 10 Hz series; not with
``--no-traces``).
"""
from __future__ import annotations

import csv
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np


SCENARIOS = ("long_turbulence", "long_group_b")
CONTROLLERS = ("baseline", "sanm")
BAND = (0.5, 2.0)          # [x true] the band the estimates should stay in (issue 20)
SAMPLE = 0.1               # [s] the traces' sample period


def controller_overrides(controller: str) -> tuple[dict, tuple]:
    """(overrides, overlays) of a controller name (sanm_bringup.common.scenarios.controller_config)."""
    from ..common.scenarios import controller_config
    return controller_config(controller)


def run_one(scenario: str, controller: str, duration: float, stop_err: float,
            overrides: dict | None = None, overlays: tuple | None = None) -> dict:
    """One long run; its summary and 10 Hz traces. ``overrides`` / ``overlays``: instead of
    the controller name's (studies that try other configurations; ``controller`` labels it)."""
    from ..analysis.numpy_loop import NumpyLoop
    from ..common.scenarios import scenario_params
    over, ovl = controller_overrides(controller) if overrides is None else (overrides, overlays or ())
    overlays = ovl
    params = scenario_params(scenario, over, overlays)
    loop = NumpyLoop(params)
    every = max(1, int(round(SAMPLE / loop.dt)))
    steps = int(round(duration / loop.dt))
    t0 = time.perf_counter()
    ex2 = np.zeros(steps)                      # ||e_x||^2 per step (full rate: the RMS)
    samples = {"t": [], "e_x": [], "e_R": [], "m0_hat": [], "J0_hat": [], "min_T": []}
    loop.trace.__init__()                      # keep only the last step in the trace lists

    def keep(k: int):
        tr = loop.trace
        e = np.asarray(tr.e_x[-1])
        ex2[k] = float(e @ e)
        if k % every == 0:
            samples["t"].append(tr.t[-1])
            samples["e_x"].append(float(np.sqrt(ex2[k])))
            samples["e_R"].append(float(np.linalg.norm(tr.e_R[-1])))
            samples["m0_hat"].append(np.array(tr.m0_hat[-1]))
            samples["J0_hat"].append(np.array(tr.J0_hat[-1]))
            samples["min_T"].append(float(tr.min_T[-1]))
        for lst in tr.__dict__.values():      # bounded memory over 240k steps
            lst.clear()

    k = 0
    ending = None
    while k < steps:
        ending = loop.checked_step(stop_err)
        if ending is not None:
            break
        keep(k)
        k += 1
    ran = k
    t = np.asarray(samples["t"])
    out = {"scenario": scenario, "controller": controller, "completed": ending is None,
           "ending": "" if ending is None else ending.kind,
           "ending_t": float("nan") if ending is None else float(ending.t),
           "sim_s": ran * loop.dt, "wall_s": time.perf_counter() - t0,
           "m0_true": float(params["plant"]["m0"]),
           "J0_true": [float(v) for v in np.asarray(params["plant"]["J0"], float).reshape(-1)[:3]]}
    x2 = ex2[:ran]
    out["rms_pos_err_m"] = float(np.sqrt(np.mean(x2))) if ran else float("nan")
    last = x2[max(0, ran - int(round(300.0 / loop.dt))):]
    out["rms_last300_m"] = float(np.sqrt(np.mean(last))) if last.size else float("nan")
    out["traces"] = {"t": t, "e_x": np.asarray(samples["e_x"]), "e_R": np.asarray(samples["e_R"]),
                     "m0_hat": np.asarray(samples["m0_hat"]).reshape(-1, 3),
                     "J0_hat": np.asarray(samples["J0_hat"]).reshape(-1, 3),
                     "min_T": np.asarray(samples["min_T"])}
    return out


def band_entry(t: np.ndarray, est: np.ndarray, truth) -> float:
    """The first time from which every slice stays within BAND x its true value to the end
    of the run (nan if it never does)."""
    if t.size == 0:
        return float("nan")
    truth = np.broadcast_to(np.asarray(truth, float), est.shape[1:])
    inside = np.all((est >= BAND[0] * truth) & (est <= BAND[1] * truth), axis=1)
    if not inside[-1]:
        return float("nan")
    bad = np.flatnonzero(~inside)
    return float(t[0]) if bad.size == 0 else float(t[min(bad[-1] + 1, t.size - 1)])


def summarise(res: list[dict], settle: float) -> list[dict]:
    rows = []
    base = {(r["scenario"]): r for r in res if r["controller"] == "baseline"}
    for r in res:
        tr = r["traces"]
        late = tr["t"] >= settle
        row = {k: r[k] for k in ("scenario", "controller", "completed", "ending", "ending_t",
                                 "rms_pos_err_m", "rms_last300_m", "sim_s", "wall_s")}
        b = base.get(r["scenario"])
        row["ratio_last300"] = (r["rms_last300_m"] / b["rms_last300_m"]) if b and b["completed"] and \
            r["completed"] else float("nan")
        for key, truth in (("m0_hat", r["m0_true"]), ("J0_hat", r["J0_true"])):
            est = tr[key]
            if r["controller"] == "baseline" or not late.any():
                row[f"{key}_min"] = row[f"{key}_max"] = ""
                row[f"{key}_in_band_from"] = float("nan")
                continue
            lo, hi = est[late].min(axis=0), est[late].max(axis=0)
            tru = np.broadcast_to(np.asarray(truth, float), lo.shape)
            row[f"{key}_min"] = "/".join(f"{v / t:.2f}" for v, t in zip(lo, tru))
            row[f"{key}_max"] = "/".join(f"{v / t:.2f}" for v, t in zip(hi, tru))
            # (a run that failed has no "to the end")
            row[f"{key}_in_band_from"] = band_entry(tr["t"], est, truth) if r["completed"] else float("nan")
        rows.append(row)
    return rows


def write(res: list[dict], rows: list[dict], out: Path, settle: float, traces: bool = True) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out.mkdir(parents=True, exist_ok=True)
    cols = list(rows[0])
    with open(out / "summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)

    def f(v):
        if isinstance(v, float):
            return "-" if np.isnan(v) else f"{v:.4g}"
        return str(v)
    heads = ["scenario", "controller", "ends", "RMS e_x [m]", "RMS e_x last 300 s [m]", "ratio to baseline (last 300 s)",
             f"m0_bar / m0 after {settle:g} s (min..max per slice)", "m0_bar in [0.5, 2] m0 from [s]",
             f"J0_bar / J0 after {settle:g} s (min..max per slice)", "J0_bar in [0.5, 2] J0 from [s]"]
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for r in rows:
        ends = f"completed {r['sim_s']:.0f} s" if r["completed"] else f"{r['ending']} at {r['ending_t']:.1f} s"
        mm = f"{r['m0_hat_min']} .. {r['m0_hat_max']}" if r["m0_hat_min"] else "-"
        jj = f"{r['J0_hat_min']} .. {r['J0_hat_max']}" if r["J0_hat_min"] else "-"
        lines.append("| " + " | ".join([r["scenario"], r["controller"], ends, f(r["rms_pos_err_m"]),
                                        f(r["rms_last300_m"]), f(r["ratio_last300"]), mm,
                                        f(r["m0_hat_in_band_from"]), jj, f(r["J0_hat_in_band_from"])]) + " |")
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    if traces:
        arrays = {}
        for r in res:
            for k, v in r["traces"].items():
                arrays[f"{r['scenario']}/{r['controller']}/{k}"] = v
        np.savez_compressed(out / "traces.npz", **arrays)
    for scen in dict.fromkeys(r["scenario"] for r in res):
        rs = [r for r in res if r["scenario"] == scen]
        fig, ax = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
        for r in rs:
            tr = r["traces"]
            ax[0].plot(tr["t"], tr["e_x"], lw=0.7, label=r["controller"])
            if r["controller"] != "baseline":
                for j, ls in enumerate(("-", "--", ":")):
                    ax[1].plot(tr["t"], tr["m0_hat"][:, j], ls, lw=0.8, label=f"{r['controller']} slice {j + 1}")
                    ax[2].plot(tr["t"], tr["J0_hat"][:, j], ls, lw=0.8, label=f"{r['controller']} slice {j + 1}")
        ax[1].axhline(rs[0]["m0_true"], color="k", lw=1.2, label="true $m_0$")
        for j, v in enumerate(rs[0]["J0_true"]):
            ax[2].axhline(v, color="k", lw=1.0, ls=("-", "--", ":")[j], label=f"true $J_{{0,{j + 1}}}$")
        ax[0].set_ylabel(r"$\|x_0 - x_{0,d}\|$ [m]")
        ax[1].set_ylabel(r"$\bar m_0$ [kg]")
        ax[2].set_ylabel(r"$\bar J_0$ [kg m$^2$]")
        ax[2].set_xlabel("t [s]")
        for a in ax:
            a.grid(alpha=0.3)
            a.legend(fontsize=6, ncol=3)
        ax[0].set_title(scen)
        fig.tight_layout()
        for ext in ("png", "pdf"):
            fig.savefig(out / f"{scen}.{ext}", dpi=150)
        plt.close(fig)


def parser():
    from ..common.cli import ArgumentParser
    ap = ArgumentParser(prog="long_runs", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    ap.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    ap.add_argument("--duration", type=float, default=600.0, bounds=(0, 1e5), open_low=True,
                    help="[s] simulated per run (default 600)")
    ap.add_argument("--stop-err", type=float, default=3.0, bounds=(0, 1e5), open_low=True,
                    help="[m] position error that ends a run")
    ap.add_argument("--settle", type=float, default=60.0, bounds=(0, 1e5), open_low=True,
                    help="[s] estimate ranges are taken after this")
    ap.add_argument("--out", default="reports/long_runs")
    ap.add_argument("--workers", type=int, default=2, bounds=(1, 256))
    ap.add_argument("--no-traces", action="store_true", help="do not write traces.npz (~1 MB for 6 runs)")
    return ap


def main(argv=None) -> int:
    from ..common.cli import tool_main
    return tool_main("long_runs", parser, _main, argv)


def _main(a) -> int:
    from ..common.scenarios import scenario_files
    for s in a.scenarios:
        scenario_files(s)
    for c in a.controllers:
        controller_overrides(c)[1] and scenario_files(a.scenarios[0], controller_overrides(c)[1])
    jobs = [(s, c) for s in a.scenarios for c in a.controllers]
    print(f"long_runs: {len(jobs)} runs of {a.duration:g} s on {a.workers} workers", flush=True)
    res = []
    try:
        with ProcessPoolExecutor(max_workers=a.workers) as ex:
            futs = {ex.submit(run_one, s, c, a.duration, a.stop_err): (s, c) for s, c in jobs}
            for fu in futs:
                r = fu.result()
                res.append(r)
                end = "completed" if r["completed"] else f"{r['ending']} at {r['ending_t']:.1f} s"
                print(f"  {r['scenario']:16s} {r['controller']:18s} {end:24s} RMS {r['rms_pos_err_m']:.4f} m "
                      f"(last 300 s {r['rms_last300_m']:.4f}) wall {r['wall_s']:.0f} s", flush=True)
    except KeyboardInterrupt:
        print("long_runs: interrupted", file=sys.stderr)
        return 130
    rows = summarise(res, a.settle)
    out = Path(a.out)
    write(res, rows, out, a.settle, traces=not a.no_traces)
    print((out / "summary.md").read_text())
    print(f"long_runs: wrote {out}/summary.md, summary.csv{'' if a.no_traces else ', traces.npz'} and a figure per scenario")
    return 0


if __name__ == "__main__":
    sys.exit(main())
