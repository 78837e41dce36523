"""Maps of a sweep, from its Parquet file alone (``sweep report FILE.parquet [--out DIR]``).

Grid sweeps, per pair of axes (the other axes at each of their values in
turn would multiply the figures; sweeps shipped here have two axes, a third
is averaged over and said so): heatmaps of each controller's RMS position
and attitude error, of their ratio (SANM / baseline), and each controller's
boundary: the cells whose run ended early (diverged, non-finite, rejected, or a
limit of the run: collision, max tension, thrust saturation; numpy_loop.ENDINGS)
are marked with the kind and the time. A grid sweep of one axis (e.g.
config/sweeps/time_to_failure.yaml): each controller's time to failure (the
time its run ended early, or the run's length if it completed) against the axis,
a figure and a table. Random (Monte Carlo) sweeps:
the distribution of the ratio over the draws both methods completed, and the
share of draws each method completed. PNGs and ``summary.md`` go to DIR
(default: the Parquet file's folder).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from sanm_common.errors import ConfigError

from . import sweep_def as sd

_SHORT = {"diverged": "div", "non_finite": "nan", "rejected": "rej", "collision": "col",
          "max_tension": "T max", "saturation": "sat",
          "slack": "slack"}     # (files of the two-sided plant's sweeps)


def load(path: Path) -> tuple[sd.Sweep, list[dict]]:
    import pyarrow.parquet as pq
    try:
        t = pq.read_table(path)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: not a sweep's Parquet file ({exc})") from None
    meta = t.schema.metadata or {}
    if b"sanm.sweep" not in meta:
        raise ConfigError(f"{path}: no sweep definition in its metadata (not written by `sweep`)")
    text = meta[b"sanm.sweep"].decode()
    import yaml
    return sd.parse(yaml.safe_load(text), text, where=str(path)), t.to_pylist()


def _grid(rows, sw: sd.Sweep, ax_x: sd.Axis, ax_y: sd.Axis, ctrl: str, metric: str):
    """(values[y, x] averaged over any other axes, endings[y][x] text or '')."""
    xs, ys = list(ax_x.args), list(ax_y.args)
    acc = np.zeros((len(ys), len(xs)))
    cnt = np.zeros_like(acc)
    ends = [["" for _ in xs] for _ in ys]
    for r in rows:
        if r["controller"] != ctrl:
            continue
        j, i = xs.index(r[ax_x.name]), ys.index(r[ax_y.name])
        if r["completed"]:
            acc[i, j] += r[metric]
            cnt[i, j] += 1
        else:
            ends[i][j] = f"{_SHORT.get(r['ending'], r['ending'])}\n{r['ending_t']:.1f} s"
    with np.errstate(invalid="ignore"):
        return np.where(cnt > 0, acc / np.maximum(cnt, 1), np.nan), ends


def _heat(ax, grid, ends, ax_x, ax_y, title, log=True, cmap="viridis"):
    import matplotlib.colors as mcolors
    finite = grid[np.isfinite(grid)]
    norm = None
    if finite.size:
        lo, hi = float(finite.min()), float(finite.max())
        norm = mcolors.LogNorm(lo, hi) if log and lo > 0 and hi > lo else mcolors.Normalize(lo, hi if hi > lo else lo + 1)
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap=cmap, norm=norm)
    for i in range(grid.shape[0]):
        for j in range(grid.shape[1]):
            if ends[i][j]:
                ax.text(j, i, ends[i][j], ha="center", va="center", fontsize=7, color="crimson")
            elif np.isfinite(grid[i, j]):
                ax.text(j, i, f"{grid[i, j]:.3g}", ha="center", va="center", fontsize=7, color="w")
    ax.set_xticks(range(len(ax_x.args)), [f"{v:g}" for v in ax_x.args])
    ax.set_yticks(range(len(ax_y.args)), [f"{v:g}" for v in ax_y.args])
    ax.set_xlabel(ax_x.name + (" (x base)" if ax_x.scale else ""))
    ax.set_ylabel(ax_y.name + (" (x base)" if ax_y.scale else ""))
    ax.set_title(title, fontsize=9)
    return im


def time_to_failure(row: dict, duration: float) -> float:
    """[s] when a run ended early, or ``duration`` if it completed."""
    return float(duration) if row["completed"] else float(row["ending_t"])


def _time_to_failure(rows, sw: sd.Sweep, ctrls, out: Path, plt) -> list[str]:
    """The one-axis sweep's figure (time to failure against the axis, per controller) and
    its table (markdown lines)."""
    ax = sw.axes[0]
    xs = list(ax.args)
    cell = {(r["controller"], r[ax.name]): r for r in rows}
    name = ax.name + (" (x base)" if ax.scale else "")
    lines = [f"Time to failure [s] (the run's length, {sw.duration:g} s, if it completed; "
             "otherwise the ending's kind):", "",
             f"| {name} | " + " | ".join(ctrls) + " |", "|---|" + "---|" * len(ctrls)]
    fig, a = plt.subplots(figsize=(6, 4))
    for c in ctrls:
        got = [(x, cell[(c, x)]) for x in xs if (c, x) in cell]
        a.plot([x for x, _ in got], [time_to_failure(r, sw.duration) for _, r in got], "o-", label=c)
    for x in xs:
        txt = []
        for c in ctrls:
            r = cell.get((c, x))
            txt.append("" if r is None else "completed" if r["completed"] else
                       f"{r['ending_t']:.1f} ({_SHORT.get(r['ending'], r['ending'])})")
        lines.append(f"| {x:g} | " + " | ".join(txt) + " |")
    a.axhline(sw.duration, color="0.6", lw=0.8, ls="--")
    a.set_xlabel(name)
    a.set_ylabel("time to failure [s]")
    a.set_ylim(0, sw.duration * 1.05)
    a.legend(fontsize=8)
    a.set_title(f"{sw.name}: time to failure (dashed: completed)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "time_to_failure.png", dpi=100)
    plt.close(fig)
    return lines + ["", "![time to failure](time_to_failure.png)", ""]


def report(path: Path, out: Path | None = None) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    sw, rows = load(path)
    out = out or path.parent
    out.mkdir(parents=True, exist_ok=True)
    lines = [f"# Sweep `{sw.name}`", "", sw.description, "",
             f"Base scenario `{sw.base}`, {sw.duration:g} s per run, stop at ||e_x|| > {sw.stop_err:g} m; "
             f"{len(rows)} runs from `{path.name}` (definition hash {sw.digest}).", ""]
    ctrls = [c for c in sw.controllers if any(r["controller"] == c for r in rows)]
    for c in ctrls:
        mine = [r for r in rows if r["controller"] == c]
        done = sum(r["completed"] for r in mine)
        kinds = {}
        for r in mine:
            if not r["completed"]:
                kinds[r["ending"]] = kinds.get(r["ending"], 0) + 1
        ended = ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())) or "none"
        lines.append(f"- {c}: {done} of {len(mine)} runs completed (ended early: {ended})")
    lines.append("")
    if not sw.random and len(sw.axes) == 1:
        lines += _time_to_failure(rows, sw, ctrls, out, plt)
    if not sw.random:
        axes = sw.axes
        pairs = [(axes[a], axes[b]) for a in range(len(axes)) for b in range(a + 1, len(axes))]
        for ax_x, ax_y in pairs:
            others = [a.name for a in axes if a not in (ax_x, ax_y)]
            tag = f"{ax_x.name}__{ax_y.name}".replace(".", "_")
            for metric in [m for m in ("rms_pos_err_m", "rms_att_err") if m in sw.metrics]:
                fig, panes = plt.subplots(1, len(ctrls) + (len(ctrls) == 2), figsize=(5 * (len(ctrls) + 1), 4))
                panes = np.atleast_1d(panes)
                grids = {}
                for k, c in enumerate(ctrls):
                    g, e = _grid(rows, sw, ax_x, ax_y, c, metric)
                    grids[c] = (g, e)
                    im = _heat(panes[k], g, e, ax_x, ax_y, f"{c}: {metric}")
                    fig.colorbar(im, ax=panes[k])
                if len(ctrls) == 2:
                    (gb, eb), (gs, es) = grids[ctrls[0]], grids[ctrls[1]]
                    with np.errstate(invalid="ignore", divide="ignore"):
                        ratio = gs / gb
                    ends = [[es[i][j] or eb[i][j] for j in range(len(ax_x.args))] for i in range(len(ax_y.args))]
                    im = _heat(panes[2], ratio, ends, ax_x, ax_y, f"{ctrls[1]} / {ctrls[0]}: {metric}", log=False,
                               cmap="RdBu_r")
                    fig.colorbar(im, ax=panes[2])
                note = f" (averaged over {', '.join(others)})" if others else ""
                fig.suptitle(f"{sw.name}: {metric}{note}; red: ended early (kind, time)", fontsize=10)
                fig.tight_layout()
                png = out / f"{tag}__{metric}.png"
                fig.savefig(png, dpi=100)
                plt.close(fig)
                lines.append(f"![{metric}]({png.name})")
        lines.append("")
    elif "baseline" in ctrls and "sanm" in ctrls:
        by = {}
        for r in rows:
            by.setdefault(r["point"], {})[r["controller"]] = r
        both = [d for d in by.values() if "baseline" in d and "sanm" in d and d["baseline"]["completed"]
                and d["sanm"]["completed"]]
        ratios = np.array([d["sanm"]["rms_pos_err_m"] / d["baseline"]["rms_pos_err_m"] for d in both])
        surv = {c: np.mean([d[c]["completed"] for d in by.values() if c in d]) for c in ctrls}
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
        if ratios.size:
            a1.hist(ratios, bins=20)
        a1.set_xlabel("RMS position error, sanm / baseline (draws both completed)")
        a1.set_ylabel("draws")
        a2.bar(list(surv), [100 * v for v in surv.values()])
        a2.set_ylabel("draws completed [%]")
        fig.suptitle(f"{sw.name}: {len(by)} draws")
        fig.tight_layout()
        fig.savefig(out / "monte_carlo.png", dpi=100)
        plt.close(fig)
        if ratios.size:
            lines.append(f"Ratio sanm / baseline of the RMS position error over the {ratios.size} draws both "
                         f"completed: median {np.median(ratios):.3f}, 10-90 % {np.percentile(ratios, 10):.3f}-"
                         f"{np.percentile(ratios, 90):.3f}; sanm better in {np.mean(ratios < 1):.0%}.")
        lines.append("Draws completed: " + ", ".join(f"{c} {100 * v:.0f} %" for c, v in surv.items()) + ".")
        lines += ["", "![monte carlo](monte_carlo.png)", ""]
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    return out / "summary.md"


def parser():
    from ..common.cli import ArgumentParser
    ap = ArgumentParser(prog="sweep report", description=__doc__.splitlines()[0])
    ap.add_argument("parquet", type=Path)
    ap.add_argument("--out", type=Path, default=None, help="directory (default: the Parquet file's)")
    return ap


def main(argv=None) -> int:
    from ..common.cli import tool_main
    return tool_main("sweep report", parser, _main, argv)


def _main(a) -> int:
    if not a.parquet.is_file():
        raise ConfigError(f"{a.parquet}: no such file")
    print(report(a.parquet, a.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
