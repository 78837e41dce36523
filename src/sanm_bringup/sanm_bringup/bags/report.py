"""Summary tables and figures of a set of runs, from their bags alone.

``build_report(bags, outdir)`` reads each bag (:mod:`.bagio`), computes
:func:`.metrics.run_metrics`, and writes ``summary.csv``, ``summary.md`` and the
figures, each as PNG (300 dpi), PDF and SVG (:mod:`sanm_bringup.common.figures`),
one figure per question (:data:`QUESTIONS`), titled with the scenario's description:

* ``<group>_tracking``: the payload's position and attitude errors of every
  controller (the paper's "Comparison results" / "Numerical comparison results");
* ``<group>_path``: a top view of the payload's path of every controller against
  its reference;
* ``<group>_cables``: every cable's tension over time per controller and, in a
  group where a cable went slack, its length d_i (l_i when taut);
* ``group_b_sanm_outputs`` (m̄0, φ̄x) and ``group_c_sanm_outputs`` (J̄0, φ̄R): the
  SANM module's outputs (the paper's "Outputs of SANM module") beside the true
  values: the plant's m0 and J0 from the bag's parameters and the disturbance
  the plant applied (/disturbances) at the acceleration level
  (:func:`.metrics.true_values`).

The drawing functions (``*_figure``) take the runs and return the Figure; only
``build_report`` writes files. ``make demo`` calls exactly this on the bags it
recorded, so ``report`` rebuilds the same numbers from the bags.
"""
from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

from .bagio import load_run
from ..analysis.metrics import attitude_error_norms, run_metrics, true_values
from ..common import figures as F

COLUMNS = ["group", "controller", "completed", "rms_pos_err_m", "max_pos_err_m", "rms_att_err",
           "max_att_err", "rms_cable_dir_err", "min_tension_n", "slack", "slack_episodes", "slack_time_s",
           "max_impulse_ns", "final_m0_hat", "final_j0_hat", "sim_s", "wall_s", "steps", "bag"]

#: the question each figure answers, by the suffix of its name (``<group>_<suffix>``)
QUESTIONS = {
    "tracking": "How far from its reference is the payload (position and attitude), per controller?",
    "path": "Where does the payload go, seen from above, against its reference?",
    "cables": "What does each cable carry over the run (and, if one went slack, when)?",
    "sanm_outputs": "What do SANM's estimates converge to, against the true values?",
}
#: the SANM outputs figure of a group: (estimate keys, true-value keys) - the paper's pairs
SANM_OUTPUTS = {"group_b": ("m0_hat", "phi_x"), "group_c": ("j0_hat", "phi_r")}
#: how a controller is named in a legend
CONTROLLER_LABEL = {"baseline": "baseline (existing geometric method)", "sanm": "SANM"}


def _fmt(v) -> str:
    if isinstance(v, float):
        return "nan" if np.isnan(v) else f"{v:.4g}"
    if isinstance(v, list):
        return "(" + ", ".join(f"{x:.3g}" for x in v) + ")"
    return str(v)


def scenario_title(run: dict, fallback: str = "") -> str:
    """The figure title of a run's scenario: its name (``group_b`` -> ``Group B``) and
    the ``scenario.description`` the run ran with (the name alone when the bag has none)."""
    sc = (run.get("params") or {}).get("scenario", {}) or {}
    name = str(sc.get("name") or run.get("meta", {}).get("sanm.scenario") or fallback)
    m = re.fullmatch(r"group_([a-z])", name)
    pretty = f"Group {m.group(1).upper()}" if m else name
    desc = str(sc.get("description") or "").strip()
    return f"{pretty}: {desc}" if desc else pretty


def _order(ctrls) -> list[str]:
    """baseline, sanm, then any other controller, by name."""
    return sorted(ctrls, key=lambda c: ({"baseline": 0, "sanm": 1}.get(c, 2), c))


def _colour(ctrl: str, k: int) -> str:
    return {"baseline": "C0", "sanm": "C1"}.get(ctrl, f"C{2 + k}")


def tracking_figure(runs: dict, title: str):
    """``runs`` {controller: run}: ||x0 - x0d|| [m] and ||e_R0|| [-] against t."""
    plt = F.pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(6.5, 4.5), sharex=True)
    for k, c in enumerate(_order(runs)):
        r = runs[c]
        kw = {"color": _colour(c, k), "label": CONTROLLER_LABEL.get(c, c), "lw": 1.0}
        ax[0].plot(r["t"], np.linalg.norm(r["x0"] - r["x0d"], axis=1), **kw)
        ax[1].plot(r["t"], attitude_error_norms(r["R0"], r["R0d"]), **kw)
    ax[0].set_ylabel(F.LABEL["e_x"])
    ax[1].set_ylabel(F.LABEL["e_R"])
    ax[1].set_xlabel(F.LABEL["t"])
    ax[0].legend()
    F.suptitle(fig, title)
    return fig


def path_figure(runs: dict, title: str):
    """Top view (x, y) [m] of the payload's path of every controller and of the
    reference x0d (the first run's; every controller follows the same one)."""
    plt = F.pyplot()
    fig, ax = plt.subplots(figsize=(5.0, 4.8))
    order = _order(runs)
    for k, c in enumerate(order):
        x0 = runs[c]["x0"]
        ax.plot(x0[:, 0], x0[:, 1], color=_colour(c, k), lw=1.0, label=CONTROLLER_LABEL.get(c, c))
        ax.plot(x0[0, 0], x0[0, 1], "o", color=_colour(c, k), ms=4)
        ax.plot(x0[-1, 0], x0[-1, 1], "x", color=_colour(c, k), ms=5)
    ref = runs[order[0]]["x0d"]     # on top: the paths lap it
    ax.plot(ref[:, 0], ref[:, 1], "k-", lw=0.8, zorder=3, label=r"reference $x_{0,d}$")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(F.LABEL["x"])
    ax.set_ylabel(F.LABEL["y"])
    ax.legend(title="o start, x end", title_fontsize=7, loc="best")
    F.suptitle(fig, title)
    return fig


def cables_figure(runs: dict, title: str):
    """Each cable's tension T_i [N] against t, one column per controller (a shared
    scale), and when some cable went slack a second row with its length d_i [m]."""
    plt = F.pyplot()
    order = _order(runs)
    slack = any(np.any(runs[c]["slack"]) for c in order)
    rows = 2 if slack else 1
    fig, ax = plt.subplots(rows, len(order), figsize=(4.2 * len(order), 2.6 * rows + 0.6), sharex=True,
                           sharey="row", squeeze=False)
    for j, c in enumerate(order):
        r = runs[c]
        for i in range(r["tension"].shape[1]):
            ax[0, j].plot(r["t"], r["tension"][:, i], lw=0.8, label=f"cable {i + 1}")
            if slack:
                ax[1, j].plot(r["t"], r["length"][:, i], lw=0.8, label=f"cable {i + 1}")
        name = CONTROLLER_LABEL.get(c, c)
        if slack:
            eps = r["status"]["slack_episodes"] if r["status"] else "?"
            name += f": {eps} slack episodes"
        ax[0, j].set_title(name)
        ax[-1, j].set_xlabel(F.LABEL["t"])
    ax[0, 0].set_ylabel(F.LABEL["tension"])
    if slack:
        ax[1, 0].set_ylabel(F.LABEL["length"])
    ax[0, 0].legend()
    F.suptitle(fig, title)
    return fig


def sanm_outputs_figure(run: dict, keys: tuple[str, str], title: str):
    """SANM's estimates ``keys`` (two of m0_hat, j0_hat, phi_x, phi_r), per slice j,
    against t, each beside its true value (dashed, :func:`.metrics.true_values`): the
    plant's m0 or the diagonal of J0, and the applied disturbance Delta_x0/m0 + phi_x or
    J0^-1 Delta_R0 + phi_R; a true value the bag does not hold is left out."""
    plt = F.pyplot()
    truth = true_values(run)
    fig, ax = plt.subplots(2, 1, figsize=(6.5, 4.8), sharex=True)
    t = run["t"]
    for a, k in zip(ax, keys):
        for j in range(3):
            a.plot(t, run[k][:, j], color=f"C{j}", lw=1.0, label=f"$j = {j + 1}$")
        if k == "m0_hat" and np.isfinite(truth["m0"]):
            a.plot(t, np.full(len(t), truth["m0"]), "k--", lw=1.0, label=rf"true $m_0$ = {truth['m0']:g} kg")
        elif k == "j0_hat":
            for j in range(3):
                if np.isfinite(truth["J0_diag"][j]):
                    a.plot(t, np.full(len(t), truth["J0_diag"][j]), "--", color=f"C{j}", lw=1.0,
                           label=rf"true $J_0^{{[{j + 1}]}}$ = {truth['J0_diag'][j]:.3g} kg m$^2$")
        elif k in ("phi_x", "phi_r"):
            applied = (r"$\Delta_{x_0}/m_0 + \phi_x$" if k == "phi_x"
                       else r"$J_0^{-1}\Delta_{R_0} + \phi_R$")
            for j in range(3):
                if np.isfinite(truth[k][:, j]).any():
                    a.plot(t, truth[k][:, j], "--", color=f"C{j}", lw=0.8,
                           label=f"applied {applied}, $j = {j + 1}$")
        a.set_ylabel(F.LABEL[k])
        a.legend(ncol=2)
    ax[1].set_xlabel(F.LABEL["t"])
    F.suptitle(fig, f"{title}\nSANM outputs (solid) and true values (dashed)")
    return fig


def _draw_one(stem: str, draw, args, outdir: Path) -> str:
    with F.style():
        F.save(draw(*args), outdir, stem)
    return stem


def draw_figures(todo: list, outdir: Path, workers: int | None = None) -> None:
    """Draw and save each (stem, draw, args) of ``todo``: ``draw(*args)`` is a figure,
    saved as ``outdir/stem.{png,pdf,svg}`` (figures.save). ``workers`` > 1 (default: two,
    or one on a one-core machine) draws them in that many processes of a fresh forkserver
    (matplotlib is single-threaded; the files are byte for byte those of one process:
    tests/sanm_bringup/test_figures.py)."""
    import os
    workers = min(2, os.cpu_count() or 1) if workers is None else int(workers)
    if workers <= 1 or len(todo) <= 1:
        for stem, draw, args in todo:
            _draw_one(stem, draw, args, outdir)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    # forkserver: the workers do not inherit this process's threads (DDS's, in `demo`)
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("forkserver")) as pool:
        for f in [pool.submit(_draw_one, stem, draw, args, outdir) for stem, draw, args in todo]:
            f.result()


def build_report(bags: list[Path], outdir: Path, skipped: list | None = None,
                 workers: int | None = None) -> list[dict]:
    """The report of ``bags`` in ``outdir``. With a ``skipped`` list, a bag that cannot
    be read is left out and (bag, reason) appended to it (the report of the others is
    written); without one, the first such bag raises BagError. ``workers``: processes
    drawing the figures (:func:`draw_figures`)."""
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
    todo = []                               # (group, suffix, draw, args)
    for g in sorted({g for g, _ in runs}):
        mine = {c: r for (gg, c), r in runs.items() if gg == g}
        title = scenario_title(next(iter(mine.values())), g)
        todo += [(g, "tracking", tracking_figure, (mine, title)), (g, "path", path_figure, (mine, title)),
                 (g, "cables", cables_figure, (mine, title))]
        if g in SANM_OUTPUTS and "sanm" in mine:
            todo.append((g, "sanm_outputs", sanm_outputs_figure, (mine["sanm"], SANM_OUTPUTS[g], title)))
    draw_figures([(f"{g}_{suffix}", draw, args) for g, suffix, draw, args in todo], outdir, workers)
    drawn = [(f"{g}_{suffix}", QUESTIONS[suffix]) for g, suffix, _d, _a in todo]     # (stem, question)
    md = ["| " + " | ".join(COLUMNS[:-1]) + " |", "|" + "---|" * (len(COLUMNS) - 1)]
    for r in rows:
        md.append("| " + " | ".join(_fmt(r[c]) for c in COLUMNS[:-1]) + " |")
    link = link_table(rows, runs)
    figs = "".join(f"- [{s}.png]({s}.png) ([pdf]({s}.pdf), [svg]({s}.svg)): {q}\n" for s, q in drawn)
    (outdir / "summary.md").write_text(
        "# sanm-transport: comparison of the existing geometric method (baseline) and SANM\n\n"
        "Numbers computed from the recorded bags by `sanm_bringup.bags.report` "
        "(position error ||x0 - x0d|| [m], attitude error ||e_R0|| [-], cable direction error "
        "||e_qi|| [-], minimum cable tension [N]; `slack` = some cable went slack; its episodes, the time "
        "the cables spent slack (summed over the cables) [s] and the largest impact impulse [N s]).\n\n"
        + "\n".join(md) + "\n" + link
        + f"\n## Figures\n\nEach as PNG ({F.DPI} dpi), PDF and SVG, one question each:\n\n" + figs)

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
