#!/usr/bin/env python3
"""SANM's trade-off: advantage against margins, delay tolerance and long runs (issue 20).

    source scripts/env.sh && python studies/sanm_tuning.py CANDIDATES.yaml [--only NAME ...]
        [--parts margins,delay,groups,link,long] [--workers 2] [--out docs/results/sanm_tuning.md]

CANDIDATES.yaml maps a name to the ``sanm`` overrides of a configuration (on top of
config/base_controller.yaml; ``baseline`` needs no entry), or to ``{overlay: <name>}`` (the
overlay's sanm section), e.g. studies/sanm_candidates.yaml.
Per candidate, every figure from the project's own tools:

* margins: min zeta and max Re s over the seven linearisation points of
  studies/margins.py (docs/closed_loop.md §1) - the goal is zeta >= 0.1, Re s <= 0;
* delay: the smallest, over the points, largest one-way downlink delay [ms] at which the
  linearised loop has no mode with Re s > 0 (studies/margins.py's bisection);
* groups: RMS position error of the 30 s Groups A-F over the baseline's (ROS-free loop);
* link: Group B with a one-way delay of 10 ms on the downlink (the ROS-free loop):
  completed or the time it diverged, RMS ratio to the baseline's with the same delay;
* long: the 600 s long_group_b and long_turbulence runs (sanm_bringup.sweeps.long_runs): completed
  or the time of failure, RMS of the last 300 s over the baseline's, the range of the
  mass / inertia estimates after 60 s over their true values.
"""
from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import yaml

from sanm_bringup.analysis import margins as M

GROUPS = ("group_a", "group_b", "group_c", "group_d", "group_e", "group_f")
PARTS = ("margins", "delay", "groups", "link", "long")
LINK_MS = 10.0


def _over(sanm: dict | None) -> dict:
    if sanm is None:
        return {"sanm": {"enabled": False}}
    return {"sanm": {**sanm, "enabled": True}}


def _rms_run(scenario: str, over: dict, duration: float, extra: dict | None = None):
    from sanm_bringup.analysis.linearize import merge
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    L = NumpyLoop(scenario_params(scenario, merge(over, extra or {}), overlays=()))
    tr = L.run(duration, stop_err=3.0)
    ex = np.linalg.norm(tr["e_x"], axis=1) if len(tr["t"]) else np.array([np.nan])
    return float(np.sqrt(np.mean(ex ** 2))), (None if L.ending is None else (L.ending.kind, L.ending.t))


def part_margins(sanm):
    over = _over(sanm)
    ms = [M.margin(M.params_at(pt, over), pt[3]) for pt in M.POINTS]
    iz = int(np.argmin([m.min_zeta for m in ms]))
    ir = int(np.argmax([m.max_re for m in ms]))
    return {"min_zeta": ms[iz].min_zeta, "zeta_at": M.POINTS[iz][0], "zeta_parts": ms[iz].zeta_parts,
            "max_re": ms[ir].max_re, "re_at": M.POINTS[ir][0], "re_parts": ms[ir].re_parts,
            "zetas": [round(m.min_zeta, 3) for m in ms], "res": [round(m.max_re, 3) for m in ms]}


def part_delay(sanm):
    over = _over(sanm)
    d = [M.delay_tolerance(pt, over) for pt in M.POINTS]
    return {"delay_ms": [x * M.PERIOD * 1e3 for x in d], "min_delay_ms": min(d) * M.PERIOD * 1e3}


def part_groups(sanm):
    return {g: _rms_run(g, _over(sanm), 30.0) for g in GROUPS}


def part_link(sanm):
    return {"group_b": _rms_run("group_b", _over(sanm), 30.0,
                                {"link": {"downlink": {"latency": LINK_MS * 1e-3}}})}


def part_long(sanm, duration=600.0):
    from sanm_bringup.sweeps import long_runs as LR
    from sanm_bringup.analysis.linearize import merge
    from sanm_bringup.analysis.numpy_loop import NumpyLoop  # noqa: F401 (loaded in the worker)
    out = {}
    for scen in LR.SCENARIOS:
        out[scen] = LR.run_one(scen, "baseline" if sanm is None else "sanm", duration, 3.0,
                               overrides=merge(_over(sanm)), overlays=())
        out[scen].pop("traces_full", None)
    return out


def evaluate(name: str, sanm, parts: tuple) -> dict:
    res = {"name": name}
    for p in parts:
        res[p] = globals()[f"part_{p}"](sanm)
    return res


def fmt_end(e) -> str:
    return "completed" if e is None else f"{e[0]} {e[1]:.1f} s"


def table(results: list[dict], parts: tuple) -> str:
    base = next((r for r in results if r["name"] == "baseline"), None)
    lines = []
    if "margins" in parts or "delay" in parts:
        lines += ["| configuration | min zeta (point; mode) | max Re s [1/s] (point; mode) | delay tolerance [ms] (min over points; per point) |",
                  "|---|---|---|---|"]
        for r in results:
            m, d = r.get("margins"), r.get("delay")
            ms = f"{m['min_zeta']:.3f} ({m['zeta_at']}; {m['zeta_parts']})" if m else "-"
            rs = f"{m['max_re']:+.3f} ({m['re_at']}; {m['re_parts']})" if m else "-"
            ds = f"{d['min_delay_ms']:.1f} ({', '.join(f'{x:.1f}' for x in d['delay_ms'])})" if d else "-"
            lines.append(f"| {r['name']} | {ms} | {rs} | {ds} |")
        lines.append("")
    if "groups" in parts:
        lines += ["| configuration | " + " | ".join(g.replace("group_", "") for g in GROUPS) + " |",
                  "|---|" + "---|" * len(GROUPS)]
        for r in results:
            cells = []
            for g in GROUPS:
                rms, end = r["groups"][g]
                if end is not None:
                    cells.append(fmt_end(end))
                elif base is not None and r is not base:
                    b = base["groups"][g][0]
                    cells.append(f"{rms:.4f} ({rms / b:.2f})")
                else:
                    cells.append(f"{rms:.4f}")
            lines.append(f"| {r['name']} | " + " | ".join(cells) + " |")
        lines.append("")
    if "link" in parts:
        lines += [f"| configuration | Group B, {LINK_MS:g} ms one-way downlink delay: RMS e_x [m] (ratio) |", "|---|---|"]
        for r in results:
            rms, end = r["link"]["group_b"]
            ratio = ""
            if base is not None and r is not base and end is None and base["link"]["group_b"][1] is None:
                ratio = f" ({rms / base['link']['group_b'][0]:.2f})"
            lines.append(f"| {r['name']} | {fmt_end(end)}, {rms:.4f}{ratio} |")
        lines.append("")
    if "long" in parts:
        lines += ["| configuration | scenario | ends | RMS last 300 s [m] (ratio) | m0_bar/m0 after 60 s | J0_bar/J0 after 60 s |",
                  "|---|---|---|---|---|---|"]
        for r in results:
            for scen, x in r["long"].items():
                end = None if x["completed"] else (x["ending"], x["ending_t"])
                ratio = ""
                if base is not None and r is not base and x["completed"] and base["long"][scen]["completed"]:
                    ratio = f" ({x['rms_last300_m'] / base['long'][scen]['rms_last300_m']:.2f})"
                lines.append(f"| {r['name']} | {scen} | {fmt_end(end)} | {x['rms_last300_m']:.4f}{ratio} | "
                             f"{x.get('m_range', '-')} | {x.get('J_range', '-')} |")
        lines.append("")
    return "\n".join(lines)


def parser():
    from _study import parser as study_parser
    ap = study_parser("sanm_tuning", __doc__)
    ap.add_argument("candidates", help="YAML: name -> sanm overrides (e.g. studies/sanm_candidates.yaml)")
    ap.add_argument("--only", nargs="+", default=None)
    ap.add_argument("--parts", default=",".join(PARTS))
    ap.add_argument("--workers", type=int, default=2, bounds=(1, 256))
    ap.add_argument("--out", default=None, help="write the tables to this file (docs: docs/results/sanm_tuning.md)")
    return ap


def main(argv=None) -> int:
    from _study import run as run_study
    return run_study("sanm_tuning", parser, lambda a: _main(a, argv), argv)


def _main(a, argv) -> int:
    cands = yaml.safe_load(open(a.candidates))
    for k, v in cands.items():
        if isinstance(v, dict) and set(v) == {"overlay"}:
            cands[k] = M.config(v["overlay"])["sanm"]
    parts = tuple(p for p in a.parts.split(",") if p)
    bad = [p for p in parts if p not in PARTS]
    if bad:
        print(f"sanm_tuning: unknown part {bad[0]} (parts: {', '.join(PARTS)})", file=sys.stderr)
        return 2
    names = ["baseline"] + [n for n in cands if n != "baseline"]
    if a.only:
        names = [n for n in names if n in a.only or n == "baseline"]
    jobs = [(n, None if n == "baseline" else cands[n], parts) for n in names]
    with ProcessPoolExecutor(max_workers=a.workers) as ex:
        results = list(ex.map(evaluate, *zip(*jobs)))
    for r in results:
        for scen, x in r.get("long", {}).items():
            t, m, J = x["traces"]["t"], x["traces"]["m0_hat"], x["traces"]["J0_hat"]
            late = t >= 60.0
            if r["name"] != "baseline" and late.any():
                x["m_range"] = f"{m[late].min() / x['m0_true']:.2f} .. {m[late].max() / x['m0_true']:.2f}"
                Jt = np.asarray(x["J0_true"])
                x["J_range"] = f"{(J[late] / Jt).min():.2f} .. {(J[late] / Jt).max():.2f}"
    text = table(results, parts)
    print(text)
    if a.out:
        Path(a.out).write_text(f"<!-- python studies/sanm_tuning.py {' '.join(argv or sys.argv[1:])} -->\n\n"
                               + text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
