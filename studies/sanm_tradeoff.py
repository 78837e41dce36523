#!/usr/bin/env python3
"""SANM's advantage against its margins: the trade-off curve of issue 20 (docs/closed_loop.md §10).

    source scripts/env.sh && python studies/sanm_tradeoff.py [--workers 2]
        [--out docs/results/sanm_tradeoff.md] [--figure docs/figures/sanm_tradeoff.png]

A one-parameter family of SANM configurations, from the shipped one (config/overlays/
stable.yaml, s = 0) to the rates before issue 20 (stable_v1, s = 1): the horizontal RBF
rate gamma_x1,2 and the roll/pitch rate gamma_R1,2 moved together geometrically
(the other parameters of stable.yaml kept, its remedy included). Per member, from the
project's own tools:

* min zeta over the seven linearisation points (sanm_bringup.analysis.margins);
* the RMS position error of Group B (30 s, ROS-free loop) over the baseline's;
* the tolerated one-way downlink delay in the ROS-free loop: the largest of
  0, 2.5, ..., 20 ms at which Group B completes 30 s (sanm_common.link), and the
  baseline's for reference.
"""
from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from sanm_common.config import load_params_file
from sanm_bringup.analysis import margins as M
from sanm_bringup.analysis.linearize import merge
from sanm_bringup.common.scenarios import repo_root

#: [-] positions along the family: 0 = the shipped stable.yaml's rates, 1 = stable_v1's
STEPS = (0.0, 0.25, 0.5, 0.75, 1.0)
DELAYS_MS = tuple(2.5 * k for k in range(9))


def members(stable: dict, v1: dict) -> list[tuple[str, dict]]:
    """The family: gamma_x1,2 and gamma_R1,2 geometrically from stable.yaml's (s = 0) to
    stable_v1.yaml's (s = 1), everything else as stable.yaml (its remedy included)."""
    s0, s1 = stable["sanm"], v1["sanm"]
    out = []
    for t in STEPS:
        gx = s0["gamma_x"][0] * (s1["gamma_x"][0] / s0["gamma_x"][0]) ** t
        gr = s0["gamma_R"][0] * (s1["gamma_R"][0] / s0["gamma_R"][0]) ** t
        sanm = merge(s0, {"gamma_x": [gx, gx, s0["gamma_x"][2]], "gamma_R": [gr, gr, s0["gamma_R"][2]]})
        out.append((f"s = {t:g}: gamma_x1,2 {gx:.0f}, gamma_R1,2 {gr:.3g}", {"sanm": {**sanm, "enabled": True}}))
    return out


def _group_b(over: dict, delay_ms: float):
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    extra = {"link": {"downlink": {"latency": delay_ms * 1e-3}}} if delay_ms else {}
    L = NumpyLoop(scenario_params("group_b", merge(over, extra), overlays=()))
    tr = L.run(30.0, stop_err=3.0)
    ex = np.linalg.norm(tr["e_x"], axis=1)
    return L.ending is None, float(np.sqrt(np.mean(ex ** 2)))


def evaluate(label: str, over: dict, with_margins: bool) -> dict:
    res = {"label": label}
    if with_margins:
        res["min_zeta"] = min(M.margin(M.params_at(pt, over), pt[3]).min_zeta for pt in M.POINTS)
    ok, res["rms_b"] = _group_b(over, 0.0)
    tol = None
    for d in DELAYS_MS:
        done, _ = _group_b(over, d)
        if not done:
            break
        tol = d
    res["delay_ms"] = tol
    return res


def parser():
    from _study import parser as study_parser
    ap = study_parser("sanm_tradeoff", __doc__)
    ap.add_argument("--workers", type=int, default=2, bounds=(1, 256))
    from _study import add_figure, add_out
    add_out(ap, "docs/results/sanm_tradeoff.md")
    add_figure(ap, "docs/figures/sanm_tradeoff.png")
    return ap


def main(argv=None) -> int:
    from _study import run as run_study
    return run_study("sanm_tradeoff", parser, lambda a: _main(a, argv), argv)


def _main(a, argv) -> int:
    stable = load_params_file(repo_root() / "config" / "overlays" / "stable.yaml")
    v1 = load_params_file(repo_root() / "config" / "overlays" / "stable_v1.yaml")
    jobs = [("baseline", {"sanm": {"enabled": False}}, False)] + [(lab, ov, True) for lab, ov in members(stable, v1)]
    with ProcessPoolExecutor(max_workers=a.workers) as ex:
        res = list(ex.map(evaluate, *zip(*jobs)))
    base = res[0]
    lines = ["| configuration | min zeta (7 points) | Group B RMS e_x [m] (ratio to baseline) | "
             "tolerated one-way delay, Group B [ms] |", "|---|---|---|---|"]
    for r in res:
        z = f"{r['min_zeta']:.3f}" if "min_zeta" in r else "-"
        ratio = f" ({r['rms_b'] / base['rms_b']:.2f})" if r is not base else ""
        d = "none" if r["delay_ms"] is None else f"{r['delay_ms']:g}" + (" (all tried)" if r["delay_ms"] == DELAYS_MS[-1] else "")
        lines.append(f"| {r['label']} | {z} | {r['rms_b']:.4f}{ratio} | {d} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out != "-":
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(f"<!-- python studies/sanm_tradeoff.py {' '.join(argv or sys.argv[1:])} -->\n\n" + text)
    if a.figure != "-":
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        sanm = res[1:]
        ratio = np.array([r["rms_b"] / base["rms_b"] for r in sanm])
        zeta = np.array([r["min_zeta"] for r in sanm])
        delay = np.array([np.nan if r["delay_ms"] is None else r["delay_ms"] for r in sanm])
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for axx, x in ((ax[0], zeta), (ax[1], delay)):
            axx.plot(x, ratio, "o-")
            for t, xi, yi in zip(STEPS, x, ratio):
                axx.annotate(f"s={t:g}", (xi, yi), fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax[0].axvline(0.1, color="k", ls="--", lw=0.8)
        ax[0].set_xlabel(r"smallest damping ratio $\zeta$ over the 7 points [-]")
        ax[0].set_ylabel("Group B RMS position error, SANM / baseline [-]")
        ax[1].axvline(10.0, color="k", ls="--", lw=0.8)
        ax[1].axvline(base["delay_ms"] or 0.0, color="tab:red", ls=":", lw=1.0, label="baseline's tolerance")
        ax[1].set_xlabel("tolerated one-way downlink delay, Group B [ms]")
        ax[1].legend(fontsize=8)
        for axx in ax:
            axx.grid(alpha=0.3)
        fig.suptitle("SANM: advantage against margins (s = 0: shipped stable.yaml, s = 1: stable_v1's rates)")
        fig.tight_layout()
        Path(a.figure).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(a.figure, dpi=150)
    return 0


if __name__ == "__main__":
    sys.exit(main())
