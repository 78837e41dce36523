"""Summary tables and figures of a set of runs, from their bags alone.

``build_report(bags, outdir)`` reads each bag (:mod:`.bagio`), computes
:func:`.metrics.run_metrics`, and writes ``summary.csv``, ``summary.md`` and
PNG figures: per group the tracking errors of both controllers side by side
(the paper's "Comparison results" / "Numerical comparison results"), the
SANM outputs m0_hat, phi_x (Group B) and J0_hat, phi_R (Group C) (the
paper's "Outputs of SANM module"), and, for every group in which a cable went
slack, each cable's tension and length d_i per controller (``<group>_cables.png``).
``make demo`` calls exactly this on the
bags it recorded, so ``report`` rebuilds the same numbers from the bags.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .bagio import load_run
from ..analysis.metrics import attitude_error_norms, run_metrics

COLUMNS = ["group", "controller", "completed", "rms_pos_err_m", "max_pos_err_m", "rms_att_err",
           "max_att_err", "rms_cable_dir_err", "min_tension_n", "slack", "slack_episodes", "slack_time_s",
           "max_impulse_ns", "final_m0_hat", "final_j0_hat", "sim_s", "wall_s", "steps", "bag"]


def _fmt(v) -> str:
    if isinstance(v, float):
        return "nan" if np.isnan(v) else f"{v:.4g}"
    if isinstance(v, list):
        return "(" + ", ".join(f"{x:.3g}" for x in v) + ")"
    return str(v)


def build_report(bags: list[Path], outdir: Path, skipped: list | None = None) -> list[dict]:
    """The report of ``bags`` in ``outdir``. With a ``skipped`` list, a bag that cannot
    be read is left out and (bag, reason) appended to it (the report of the others is
    written); without one, the first such bag raises BagError."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .bagio import BagError
    outdir.mkdir(parents=True, exist_ok=True)
    runs, rows = {}, []
    for bag in bags:
        try:
            run = load_run(bag)
        except BagError as exc:
            if skipped is None:
                raise
            skipped.append((bag, str(exc)))
            continue
        # what the nodes ran with (bagio.identity), never one node's say-so
        scen = run["scenario"] if run["scenario"] not in ("", "?") else Path(bag).name
        key = (scen, run["controller"])
        runs[key] = run
        m = run_metrics(run)
        rows.append({"group": key[0], "controller": key[1], **m, "bag": str(bag)})
    rows.sort(key=lambda r: (r["group"], r["controller"]))
    with open(outdir / "summary.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([_fmt(r[c]) for c in COLUMNS])
    groups = sorted({g for g, _ in runs})
    for g in groups:
        fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        for ctrl, style in (("baseline", "-"), ("sanm", "-")):
            r = runs.get((g, ctrl))
            if r is None:
                continue
            ax[0].plot(r["t"], np.linalg.norm(r["x0"] - r["x0d"], axis=1), style, label=ctrl)
            ax[1].plot(r["t"], attitude_error_norms(r["R0"], r["R0d"]), style, label=ctrl)
        ax[0].set_ylabel("||x0 - x0d|| [m]")
        ax[1].set_ylabel("||e_R0|| [-]")
        ax[1].set_xlabel("t [s]")
        ax[0].set_title(f"{g}: payload tracking errors, existing geometric method vs SANM")
        for a in ax:
            a.grid(True, alpha=0.3)
            a.legend()
        fig.tight_layout()
        fig.savefig(outdir / f"{g}_tracking.png", dpi=110)
        plt.close(fig)
    for g, keys, title in (("group_b", ("m0_hat", "phi_x"), ("m0_hat^[j] [kg]", "phi_x_hat^[j] [m/s^2]")),
                           ("group_c", ("j0_hat", "phi_r"), ("J0_hat^[j] [kg m^2]", "phi_R_hat^[j] [rad/s^2]"))):
        r = runs.get((g, "sanm"))
        if r is None:
            continue
        fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        for a, k, ttl in zip(ax, keys, title):
            for j in range(3):
                a.plot(r["t"], r[k][:, j], label=f"j = {j + 1}")
            a.set_ylabel(ttl)
            a.grid(True, alpha=0.3)
            a.legend()
        ax[1].set_xlabel("t [s]")
        ax[0].set_title(f"{g}: outputs of the SANM module")
        fig.tight_layout()
        fig.savefig(outdir / f"{g}_sanm_outputs.png", dpi=110)
        plt.close(fig)
    for g in groups:
        ctrls = [c for c in ("baseline", "sanm") if (g, c) in runs]
        if not any(np.any(runs[(g, c)]["slack"]) for c in ctrls):
            continue
        fig, ax = plt.subplots(2, len(ctrls), figsize=(6 * len(ctrls), 6), sharex=True, squeeze=False)
        for j, c in enumerate(ctrls):
            r = runs[(g, c)]
            for i in range(r["tension"].shape[1]):
                ax[0, j].plot(r["t"], r["tension"][:, i], label=f"cable {i + 1}")
                ax[1, j].plot(r["t"], r["length"][:, i], label=f"cable {i + 1}")
            eps = r["status"]["slack_episodes"] if r["status"] else "?"
            ax[0, j].set_title(f"{g} / {c}: {eps} slack episodes")
            ax[0, j].set_ylabel("tension T_i [N]")
            ax[1, j].set_ylabel("length d_i [m] (l_i when taut)")
            ax[1, j].set_xlabel("t [s]")
            for a in ax[:, j]:
                a.grid(True, alpha=0.3)
                a.legend()
        fig.tight_layout()
        fig.savefig(outdir / f"{g}_cables.png", dpi=110)
        plt.close(fig)
    md = ["| " + " | ".join(COLUMNS[:-1]) + " |", "|" + "---|" * (len(COLUMNS) - 1)]
    for r in rows:
        md.append("| " + " | ".join(_fmt(r[c]) for c in COLUMNS[:-1]) + " |")
    link = link_table(rows, runs)
    (outdir / "summary.md").write_text(
        "# sanm-transport: comparison of the existing geometric method (baseline) and SANM\n\n"
        "Numbers computed from the recorded bags by `sanm_bringup.bags.report` "
        "(position error ||x0 - x0d|| [m], attitude error ||e_R0|| [-], cable direction error "
        "||e_qi|| [-], minimum cable tension [N]; `slack` = some cable went slack; its episodes, the time "
        "the cables spent slack (summed over the cables) [s] and the largest impact impulse [N s]).\n\n"
        + "\n".join(md) + "\n" + link + "\nFigures: " + ", ".join(sorted(p.name for p in outdir.glob("*.png")))
        + "\n")

    return rows


def link_table(rows: list[dict], runs: dict) -> str:
    """The radio link's statistics of the runs that had one (their sanm_msgs/LinkStatus
    topics), as a Markdown section ("" when none had): per run and receiving end, the age
    of the samples acted on (median, 99th percentile, max [ms]) and the messages lost."""
    lines = []
    for r in rows:
        run = runs[(r["group"], r["controller"])]
        for topic, d in run.get("link", {}).items():
            a = 1e3 * d["age"].ravel()
            sent, lost = int(d["sent"].sum()), int(d["lost"].sum())
            lines.append(f"| {r['group']} | {r['controller']} | {topic} | {np.median(a):.3g} | "
                         f"{np.percentile(a, 99):.3g} | {a.max():.3g} | {lost} / {sent} "
                         f"({lost / max(sent, 1):.1%}) | {int(d['stale'].sum())} |")
    if not lines:
        return ""
    return ("\n## The radio link\n\nAge of the samples each receiving end acted on (now - sent) and the "
            "messages lost, from /link/uplink (the ground station's end: every vehicle's cable state and the "
            "payload's sample) and /quad<i>/link (each vehicle's end of the downlink).\n\n"
            "| group | controller | end | age median [ms] | age p99 [ms] | age max [ms] | lost / sent | stale |\n"
            "|---|---|---|---|---|---|---|---|\n" + "\n".join(lines) + "\n")
