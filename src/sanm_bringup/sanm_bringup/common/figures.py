"""Figures for a paper: the style, the labels and the saving that the run report
(:mod:`sanm_bringup.bags.report`) and the sweep maps
(:mod:`sanm_bringup.sweeps.sweep_report`) share.

Every figure is written as PNG (300 dpi), PDF and SVG beside each other
(:data:`FORMATS`), the PDF and SVG without a creation date and the SVG with a
fixed hash salt, so the same figure gives the same files. Labels are mathtext
with units in brackets (:data:`LABEL`). The drawing functions take numbers and
return a :class:`matplotlib.figure.Figure`; only :func:`save` touches files.
"""
from __future__ import annotations

import logging
from contextlib import contextmanager
from pathlib import Path

#: the formats every figure is written in, beside each other
FORMATS = ("png", "pdf", "svg")
#: [dots per inch] of the PNG (PDF and SVG are vector; their embedded images, none here, would get it too)
DPI = 300

#: axis labels: mathtext symbol and unit of each quantity the figures show
LABEL = {
    "t": r"$t$ [s]",
    "e_x": r"$\|x_0 - x_{0,d}\|$ [m]",
    "e_R": r"$\|e_{R_0}\|$ [-]",
    "x": r"$x$ [m]",
    "y": r"$y$ [m]",
    "tension": r"tension $T_i$ [N]",
    "length": r"length $d_i$ [m] ($= l_i$ when taut)",
    "m0_hat": r"$\bar{m}_0^{[j]}$ [kg]",
    "j0_hat": r"$\bar{J}_0^{[j]}$ [kg m$^2$]",
    "phi_x": r"$\bar{\phi}_x^{[j]}$ [m/s$^2$]",
    "phi_r": r"$\bar{\phi}_R^{[j]}$ [rad/s$^2$]",
    "rms_pos_err_m": r"RMS $\|x_0 - x_{0,d}\|$ [m]",
    "rms_att_err": r"RMS $\|e_{R_0}\|$ [-]",
    "max_pos_err_m": r"max $\|x_0 - x_{0,d}\|$ [m]",
    "time_to_failure": r"time to failure [s]",
}

#: sweep axes (dotted parameter names) as labels with units; a ``scale: true`` axis
#: (and a disturbance's ``.scale``) multiplies the base scenario's value: [x base]
PARAMETER_LABEL = {
    "plant.m0": r"payload mass $m_0$ [kg]",
    "plant.J0": r"payload inertia $J_0$",
    "team.radius": r"attachment radius $r$ [m]",
    "team.cable_length": r"cable length $l_i$ [m]",
    "disturbances.payload_force.scale": r"payload force $\Delta_{x_0}$",
    "disturbances.payload_moment.scale": r"payload moment $\Delta_{R_0}$",
    "disturbances.quad_force.scale": r"vehicle force $\Delta_{x_i}$",
    "disturbances.quad_moment.scale": r"vehicle moment $\Delta_{R_i}$",
}


def parameter_label(name: str, scale: bool = False) -> str:
    """The axis label of a sweep's parameter ``name``: its symbol and unit, ``[x base]``
    for a scaled one (``scale: true``, or a disturbance channel's ``scale``), the
    dotted name itself for a parameter this table does not know."""
    text = PARAMETER_LABEL.get(name, name)
    if scale or name.endswith(".scale"):
        kind = "printed" if name.startswith("disturbances.") else "base"
        return (text.rsplit(" [", 1)[0] if "[" in text else text) + rf" [$\times$ {kind}]"
    return text


#: rcParams of every figure: paper-sized fonts, Computer Modern mathtext, TrueType in the PDF
RC = {
    "font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9, "legend.fontsize": 7,
    "xtick.labelsize": 8, "ytick.labelsize": 8, "figure.titlesize": 10,
    "mathtext.fontset": "cm", "pdf.fonttype": 42, "svg.hashsalt": "sanm-transport",
    "axes.grid": True, "grid.alpha": 0.3, "savefig.bbox": "tight",
}


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


@contextmanager
def style():
    """Draw figures in this block with :data:`RC`."""
    plt = pyplot()
    with plt.rc_context(RC):
        yield plt


def suptitle(fig, text: str, width: int = 64):
    """``fig``'s title, each line wrapped at ``width`` characters (a long scenario
    description would otherwise widen the saved figure to its length)."""
    import textwrap
    fig.suptitle("\n".join(textwrap.fill(line, width) for line in text.split("\n")))


def save(fig, outdir: Path, stem: str, close: bool = True) -> list[Path]:
    """Write ``fig`` as ``outdir/stem.{png,pdf,svg}`` (PNG at :data:`DPI`); the paths."""
    outdir.mkdir(parents=True, exist_ok=True)
    meta = {"png": {"Software": None}, "pdf": {"CreationDate": None, "Producer": None},
            "svg": {"Date": None}}
    paths = []
    # fontTools, subsetting matplotlib's Computer Modern fonts into the PDF, warns of their
    # 'created' date (0, 1970) once per font and figure: nothing a user can act on
    quiet = logging.getLogger("fontTools")
    level = quiet.level
    quiet.setLevel(logging.ERROR)
    try:
        with pyplot().rc_context(RC):
            for ext in FORMATS:
                p = outdir / f"{stem}.{ext}"
                fig.savefig(p, dpi=DPI, metadata=meta[ext])
                paths.append(p)
    finally:
        quiet.setLevel(level)
    if close:
        pyplot().close(fig)
    return paths


def figure_list(outdir: Path) -> list[str]:
    """The figure stems in ``outdir`` (those with all of :data:`FORMATS`), sorted."""
    stems = {p.stem for p in outdir.glob(f"*.{FORMATS[0]}")}
    return sorted(s for s in stems if all((outdir / f"{s}.{e}").is_file() for e in FORMATS))
