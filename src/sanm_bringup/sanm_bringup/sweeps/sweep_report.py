"""Maps of a sweep, from its Parquet file alone (``sweep report FILE.parquet [--out DIR]``).

Grid sweeps, per pair of axes (the other axes at each of their values in
turn would multiply the figures; sweeps shipped here have two axes, a third
is averaged over and said so): heatmaps of each controller's RMS position
and attitude error, of the ratios :func:`ratio_pairs` names (every controller against
the baseline, or the first controller when the baseline was not swept; a third
controller, e.g. a plug-in, against SANM too), and each controller's
boundary: the cells whose run ended early (diverged, non-finite, rejected, or a
limit of the run: collision, max tension, thrust saturation; numpy_loop.ENDINGS)
are marked with the kind and the time; summary.md gives each ratio's median over the
points both completed. A grid sweep of one axis (e.g.
config/sweeps/time_to_failure.yaml): each controller's time to failure (the
time its run ended early, or the run's length if it completed) against the axis,
a figure and a table. Random (Monte Carlo) sweeps:
the distribution of each ratio over the draws both completed, and the
share of draws each controller completed. The figures (PNG at 300 dpi, PDF and SVG,
:mod:`sanm_bringup.common.figures`; the controllers' maps of a metric on one colour
scale, the ratios' centred at 1) and ``summary.md`` go to DIR (default: the Parquet
file's folder).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from sanm_common.errors import ConfigError

from . import sweep_def as sd
from ..common import figures as F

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


def axis_label(ax: sd.Axis) -> str:
    """A sweep axis as an axis label: symbol and unit (figures.parameter_label)."""
    return F.parameter_label(ax.name, ax.scale)


def shared_norm(grids, log: bool = True):
    """One colour scale for every controller's map of a metric: LogNorm (Normalize
    when ``log`` is false or a value is <= 0) over the finite values of all ``grids``;
    None when there is none."""
    import matplotlib.colors as mcolors
    finite = np.concatenate([np.asarray(g)[np.isfinite(g)] for g in grids]) if grids else np.array([])
    if not finite.size:
        return None
    lo, hi = float(finite.min()), float(finite.max())
    if log and lo > 0 and hi > lo:
        return mcolors.LogNorm(lo, hi)
    return mcolors.Normalize(lo, hi if hi > lo else lo + 1)


def ratio_norm(ratio):
    """The ratio map's diverging scale, centred at 1 (TwoSlopeNorm, vcenter 1) and
    symmetric in the factor: from 1/r to r, r the largest of max(ratio) and 1/min(ratio)
    (at least 1.05), so 0.5 and 2 are equally strong colours."""
    import matplotlib.colors as mcolors
    v = np.asarray(ratio)[np.isfinite(ratio)]
    v = v[v > 0]
    r = max(1.05, float(v.max()) if v.size else 1.0, float(1.0 / v.min()) if v.size else 1.0)
    return mcolors.TwoSlopeNorm(vcenter=1.0, vmin=1.0 / r, vmax=r)


def _heat(ax, grid, ends, ax_x, ax_y, title, norm, cmap="viridis"):
    import matplotlib
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap=cmap, norm=norm)
    cm = matplotlib.colormaps[cmap]
    for i in range(grid.shape[0]):
        for j in range(grid.shape[1]):
            if ends[i][j]:
                ax.text(j, i, ends[i][j], ha="center", va="center", fontsize=6, color="crimson")
            elif np.isfinite(grid[i, j]):
                rgb = cm(norm(grid[i, j]) if norm is not None else 0.5)[:3]
                dark = 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2] < 0.5
                ax.text(j, i, f"{grid[i, j]:.3g}", ha="center", va="center", fontsize=6,
                        color="w" if dark else "k")
    ax.set_xticks(range(len(ax_x.args)), [f"{v:g}" for v in ax_x.args])
    ax.set_yticks(range(len(ax_y.args)), [f"{v:g}" for v in ax_y.args])
    ax.set_xlabel(axis_label(ax_x))
    ax.set_ylabel(axis_label(ax_y))
    ax.set_title(title)
    ax.grid(False)
    return im


def reference_of(ctrls) -> str:
    """The controller the ratio maps compare every other with: ``baseline`` when it was
    swept (the existing method: SANM and any plug-in each against it), else the first."""
    ctrls = list(ctrls)
    return "baseline" if "baseline" in ctrls else ctrls[0]


def ratio_pairs(ctrls) -> list[tuple[str, str]]:
    """The (numerator, denominator) pairs a sweep's ratios compare: every controller against
    the reference (:func:`reference_of`), then, when SANM was swept and is not the reference,
    every third controller (a plug-in, a SANM variant) against SANM too. Baseline, SANM and a
    plug-in: SANM / baseline, plug-in / baseline, plug-in / SANM."""
    ctrls = list(ctrls)
    if len(ctrls) < 2:
        return []
    ref = reference_of(ctrls)
    pairs = [(c, ref) for c in ctrls if c != ref]
    if "sanm" in ctrls and ref != "sanm":
        pairs += [(c, "sanm") for c in ctrls if c not in (ref, "sanm")]
    return pairs


#: a metric in a sentence of summary.md
_IN_WORDS = {"rms_pos_err_m": "the RMS position error", "rms_att_err": "the RMS attitude error"}


def ratio_lines(rows, pairs, metric: str = "rms_pos_err_m", where: str = "points") -> list[str]:
    """One summary line per pair (:func:`ratio_pairs`): the ratio of ``metric`` over the points
    both controllers completed (median, 10-90 %, the share where the numerator is lower)."""
    by: dict = {}
    for r in rows:
        by.setdefault(r["point"], {})[r["controller"]] = r
    what = _IN_WORDS.get(metric, metric)
    lines = []
    for num, den in pairs:
        both = [d for d in by.values() if num in d and den in d and d[num]["completed"] and d[den]["completed"]]
        r = np.array([d[num][metric] / d[den][metric] for d in both])
        if r.size:
            lines.append(f"Ratio {num} / {den} of {what} over the {r.size} {where} both completed: median "
                         f"{np.median(r):.3f}, 10-90 % {np.percentile(r, 10):.3f}-{np.percentile(r, 90):.3f}; "
                         f"{num} better in {np.mean(r < 1):.0%}.")
        else:
            lines.append(f"Ratio {num} / {den} of {what}: no {where} both completed.")
    return lines


def map_figure(grids: dict, ax_x: sd.Axis, ax_y: sd.Axis, metric: str, title: str):
    """The maps of ``metric`` over the grid (``grids`` {controller: (values[y, x],
    endings[y][x])}): one pane per controller on one shared colour scale with one
    colour bar, then the ratio of each pair of :func:`ratio_pairs` (two controllers: the
    second / the first; baseline, SANM and a plug-in: SANM / baseline, plug-in / baseline,
    plug-in / SANM, in a second row) on one diverging scale centred at 1, its colour bar
    labelled. Panes are titled by the controllers' short names (a plug-in by its class:
    sanm_common.run_params.short_label)."""
    from sanm_common.run_params import short_label
    plt = F.pyplot()
    ctrls = list(grids)
    pairs = ratio_pairs(ctrls)
    rows2 = len(pairs) > 1
    ncols = max(len(ctrls), len(pairs)) if rows2 else len(ctrls) + len(pairs)
    fig, panes = plt.subplots(1 + rows2, ncols, figsize=(3.6 * ncols + 1.0, 3.4 * (1 + rows2)), squeeze=False,
                              layout="constrained")
    top = list(panes[0][:len(ctrls)])
    low = list(panes[1][:len(pairs)]) if rows2 else list(panes[0][len(ctrls):])
    for ax in [a for row in panes for a in row if a not in top and a not in low]:
        ax.set_visible(False)
    norm = shared_norm([g for g, _ in grids.values()])
    label = F.LABEL.get(metric, metric)
    im = None
    for ax, c in zip(top, ctrls):
        g, e = grids[c]
        im = _heat(ax, g, e, ax_x, ax_y, short_label(c), norm)
    if im is not None:
        fig.colorbar(im, ax=top, label=label)
    if pairs:
        with np.errstate(invalid="ignore", divide="ignore"):
            ratios = [grids[num][0] / grids[den][0] for num, den in pairs]
        rnorm = ratio_norm(np.concatenate([r.ravel() for r in ratios]))
        for ax, (num, den), ratio in zip(low, pairs, ratios):
            en, ed = grids[num][1], grids[den][1]
            ends = [[en[i][j] or ed[i][j] for j in range(len(ax_x.args))] for i in range(len(ax_y.args))]
            im = _heat(ax, ratio, ends, ax_x, ax_y, f"{short_label(num)} / {short_label(den)}", rnorm,
                       cmap="RdBu_r")
        what = label.split(" [")[0]
        num, den = (short_label(c) for c in pairs[0])
        rlabel = (f"ratio {num} / {den} of {what} [-]\n(< 1: {num} lower)" if len(pairs) == 1 else
                  f"ratio of {what} [-]\n(< 1: the first named lower)")
        fig.colorbar(im, ax=low, label=rlabel)
    F.suptitle(fig, title)
    return fig


def time_to_failure(row: dict, duration: float) -> float:
    """[s] when a run ended early, or ``duration`` if it completed."""
    return float(duration) if row["completed"] else float(row["ending_t"])


def _time_to_failure(rows, sw: sd.Sweep, ctrls, out: Path) -> list[str]:
    """The one-axis sweep's figure (time to failure against the axis, per controller) and
    its table (markdown lines)."""
    ax = sw.axes[0]
    xs = list(ax.args)
    cell = {(r["controller"], r[ax.name]): r for r in rows}
    name = ax.name + (" (x base)" if ax.scale else "")
    fig = time_to_failure_figure(rows, sw, ctrls)
    lines = [f"Time to failure [s] (the run's length, {sw.duration:g} s, if it completed; "
             "otherwise the ending's kind):", "",
             f"| {name} | " + " | ".join(ctrls) + " |", "|---|" + "---|" * len(ctrls)]
    for x in xs:
        txt = []
        for c in ctrls:
            r = cell.get((c, x))
            txt.append("" if r is None else "completed" if r["completed"] else
                       f"{r['ending_t']:.1f} ({_SHORT.get(r['ending'], r['ending'])})")
        lines.append(f"| {x:g} | " + " | ".join(txt) + " |")
    F.save(fig, out, "time_to_failure")
    return lines + ["", "![time to failure](time_to_failure.png) (also [pdf](time_to_failure.pdf), "
                    "[svg](time_to_failure.svg))", ""]


def time_to_failure_figure(rows, sw: sd.Sweep, ctrls):
    """Time to failure [s] of every controller against the one axis (the run's length,
    dashed, where it completed)."""
    from sanm_common.run_params import short_label
    plt = F.pyplot()
    ax = sw.axes[0]
    cell = {(r["controller"], r[ax.name]): r for r in rows}
    fig, a = plt.subplots(figsize=(5.0, 3.4))
    for c in ctrls:
        got = [(x, cell[(c, x)]) for x in ax.args if (c, x) in cell]
        a.plot([x for x, _ in got], [time_to_failure(r, sw.duration) for _, r in got], "o-", label=short_label(c))
    a.axhline(sw.duration, color="0.6", lw=0.8, ls="--", label=f"completed ({sw.duration:g} s)")
    a.set_xlabel(axis_label(ax))
    a.set_ylabel(F.LABEL["time_to_failure"])
    a.set_ylim(0, sw.duration * 1.05)
    a.legend()
    F.suptitle(fig, sw.description or sw.name)
    return fig


def monte_carlo_figure(ratios: dict, surv: dict, draws: int, title: str):
    """The Monte Carlo sweep's figure: the distribution of each ratio of the RMS position
    error over the draws both controllers completed (``ratios`` {(numerator, denominator):
    array}, :func:`ratio_pairs`; one histogram each, a line at 1), and the share of draws
    each controller completed (``surv`` {controller: fraction})."""
    from sanm_common.run_params import short_label
    plt = F.pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(7.5, 3.2), layout="constrained")
    names = {pair: f"{short_label(pair[0])} / {short_label(pair[1])}" for pair in ratios}
    for pair, r in ratios.items():
        if np.size(r):
            a1.hist(r, bins=20, alpha=0.6 if len(ratios) > 1 else 1.0, label=names[pair])
    if len(ratios) > 1:
        a1.legend()
    a1.axvline(1.0, color="k", lw=0.8, ls="--")
    what = names[next(iter(ratios))] if len(ratios) == 1 else "ratio"
    a1.set_xlabel(rf"{'ratio ' if len(ratios) == 1 else ''}{what} of RMS $\|x_0 - x_{{0,d}}\|$ [-]")
    a1.set_ylabel("draws both completed [-]")
    a2.bar([short_label(c) for c in surv], [100 * v for v in surv.values()])
    a2.set_ylabel("draws completed [%]")
    a2.set_ylim(0, 100)
    F.suptitle(fig, f"{title} ({draws} draws)")
    return fig


def report(path: Path, out: Path | None = None) -> Path:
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
    lines += ["", f"Every figure is written as PNG ({F.DPI} dpi), PDF and SVG.", ""]
    with F.style():
        lines += _figures(rows, sw, ctrls, out)
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    return out / "summary.md"


def _figures(rows, sw: sd.Sweep, ctrls, out: Path) -> list[str]:
    lines: list[str] = []
    if not sw.random and len(sw.axes) == 1:
        lines += _time_to_failure(rows, sw, ctrls, out)
    if not sw.random:
        if len(ctrls) > 1 and "rms_pos_err_m" in sw.metrics:
            lines += ratio_lines(rows, ratio_pairs(ctrls)) + [""]
        axes = sw.axes
        pairs = [(axes[a], axes[b]) for a in range(len(axes)) for b in range(a + 1, len(axes))]
        for ax_x, ax_y in pairs:
            others = [a.name for a in axes if a not in (ax_x, ax_y)]
            tag = f"{ax_x.name}__{ax_y.name}".replace(".", "_")
            for metric in [m for m in ("rms_pos_err_m", "rms_att_err") if m in sw.metrics]:
                grids = {c: _grid(rows, sw, ax_x, ax_y, c, metric) for c in ctrls}
                note = f" (averaged over {', '.join(others)})" if others else ""
                fig = map_figure(grids, ax_x, ax_y, metric,
                                 f"{sw.description or sw.name}{note}\nred: ended early (kind, time)")
                stem = f"{tag}__{metric}"
                F.save(fig, out, stem)
                lines.append(f"![{metric}]({stem}.png) (also [pdf]({stem}.pdf), [svg]({stem}.svg))")
        lines.append("")
    elif len(ctrls) > 1:
        by = {}
        for r in rows:
            by.setdefault(r["point"], {})[r["controller"]] = r
        ratios = {}
        for num, den in ratio_pairs(ctrls):
            both = [d for d in by.values() if num in d and den in d and d[num]["completed"] and d[den]["completed"]]
            ratios[(num, den)] = np.array([d[num]["rms_pos_err_m"] / d[den]["rms_pos_err_m"] for d in both])
        surv = {c: np.mean([d[c]["completed"] for d in by.values() if c in d]) for c in ctrls}
        F.save(monte_carlo_figure(ratios, surv, len(by), sw.description or sw.name), out, "monte_carlo")
        lines += ratio_lines(rows, list(ratios), where="draws")
        lines.append("Draws completed: " + ", ".join(f"{c} {100 * v:.0f} %" for c, v in surv.items()) + ".")
        lines += ["", "![monte carlo](monte_carlo.png) (also [pdf](monte_carlo.pdf), [svg](monte_carlo.svg))", ""]
    return lines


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
