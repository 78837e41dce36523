"""Closed-loop stability study (docs/closed_loop.md): every number of that document.

    source scripts/env.sh && python studies/closed_loop.py [--quick] [--only model,rbf,...] [--out FILE]

Prints markdown tables (a few minutes on one core; not run by the tests or by
`make bench`); docs/closed_loop.md quotes them. ``--quick`` skips the 60 s runs and the
shared-part variants; ``--out FILE`` also writes what is printed to FILE.

Configurations (all on top of base_sim + base_controller + the group's scenario file,
every part that differs between them set explicitly here, so the defaults in
config/base_controller.yaml do not change the numbers):

* P0 = the study's starting point: the paper's printed SANM rates
  (config/overlays/paper_printed.yaml) with the project defaults for what the paper
  does not print: kq = 100, kw = 20, cable feedforward filtered at 5 Hz, accel estimate
  'command' (attitude feedforward filtered 20 Hz, zeta 0.8, in every configuration);
* P1 = the stable shared parts (S_SHARED: config/base_controller.yaml's defaults since
  session 2, set in config/overlays/stable.yaml before) + the printed SANM rates;
* S  = S_SHARED + config/overlays/stable.yaml (the stable SANM rates).

The baseline (sanm.enabled = false) never reads the SANM rates: "baseline P0" and
"baseline S" differ only in the shared parts.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

from sanm_common.config import load_params_file
from sanm_bringup.common.scenarios import repo_root, scenario_params
from sanm_bringup.analysis.linearize import (StudyLoop, at_state, linearize, merge, operating_point,
                                    run_summary)

ROOT = repo_root()
PRINTED = load_params_file(ROOT / "config" / "overlays" / "paper_printed.yaml")
STABLE = load_params_file(ROOT / "config" / "overlays" / "stable.yaml")
P0_SHARED = {"controller": {"kq": 100.0, "kw": 20.0, "cable_feedforward": "filtered",
                            "cable_ff_hz": 5.0, "cable_ff_zeta": 1.0,
                            "accel_estimate": "command"}}
COMMON = {"controller": {"attitude_feedforward": "filtered", "attitude_ff_hz": 20.0,
                         "attitude_ff_zeta": 0.8}}
#: the stable shared parts (docs/closed_loop.md §4.1-4.4), explicit so that the study does not
#: depend on the base file's defaults (which equal them since session 2)
S_SHARED = {"controller": {"kq": 200.0, "kw": 40.0, "cable_feedforward": "none",
                           "accel_estimate": "command"}}
CONFIGS = {
    "P0": merge(COMMON, P0_SHARED, PRINTED),
    "P1": merge(COMMON, S_SHARED, PRINTED),
    "S": merge(COMMON, S_SHARED, STABLE),
}
HOVER = {"reference": {"type": "hover"}, "initial": {"mode": "hover"}}
#: operating points: label, scenario, extra overrides, time [s]
POINTS = [("hover", "group_a", HOVER, 0.5), ("A", "group_a", {}, 3.0),
          ("B", "group_b", {}, 3.0), ("C", "group_c", {}, 5.0 + math.pi / 2)]
GROUPS = ["group_a", "group_b", "group_c", "group_d", "group_e", "group_f"]


def params(group: str, *over: dict, sanm: bool) -> dict:
    return scenario_params(group, merge(*over, {"sanm": {"enabled": sanm}}))


def sanm_of(cfg: str) -> dict:
    return CONFIGS[cfg]["sanm"]


# ------------------------------------------------------------------ formatting
def fs(s: complex) -> str:
    return f"{s.real:+.2f}{s.imag:+.2f}j"


def zeta(s: complex) -> float:
    return -s.real / abs(s) if abs(s) > 0 else float("nan")


def mode_txt(m, k: int = 3) -> str:
    g = ", ".join(f"{a} {b:.2f}" for a, b in list(m.groups.items())[:k])
    return f"s = {fs(m.s)} ({g})"


def least_damped_osc(r):
    osc = [m for m in r.modes if abs(m.s.imag) > 0.5]
    return min(osc, key=lambda m: zeta(m.s)) if osc else None


def own_point(p: dict, t_op: float):
    """The loop of p at t_op on its own trajectory; if it diverges first, at half the
    divergence time. Returns (loop, t_used, t_div or None)."""
    L = StudyLoop(p)
    steps = int(round(t_op / L.dt))
    try:
        for _ in range(steps):
            L.advance(False)
        return L, t_op, None
    except Exception:
        t_div = L.k * L.dt
    t_half = max(L.dt, 0.5 * t_div)
    return operating_point(p, t_half), t_half, t_div


def lin_row(label: str, L, t_used, t_div, n_modes: int = 40) -> str:
    r = linearize(L, n_modes=n_modes)
    osc = least_damped_osc(r)
    when = f"{t_used:.2f}" + (f" (div. {t_div:.2f})" if t_div is not None else "")
    notes = ("; " + "; ".join(r.notes)) if r.notes else ""
    return (f"| {label} | {when} | {r.rho:.5f} | {r.rho_loop:.5f} | {r.max_re:+.3f} | {mode_txt(r.modes[0])} | "
            + (f"{fs(osc.s)}, zeta {zeta(osc.s):.3f}" if osc else "-")
            + f" | {r.n_slow} ({r.slow_max_re:+.1e}) | {r.residual:.1e}{notes} |")


LIN_HEAD = ("| configuration @ point | t_op [s] | rho | rho_loop | max Re s [1/s] | dominant mode "
            "(participation) | least-damped oscillatory mode | slow modes (max Re s) | "
            "residual ||Phi(z*) - z*|| |\n"
            "|---|---|---|---|---|---|---|---|---|")


# ------------------------------------------------------------------ sections
def section_reduced_model():
    print("\n## Reduced horizontal model s^4 + kw s^3 + kq s^2 + kq kd s + kq kp (kp 20, kd 10)\n")
    print("| kq | kw | roots |\n|---|---|---|")
    for kq, kw in ((100, 20), (200, 30), (300, 30), (400, 30)):
        rts = np.roots([1, kw, kq, kq * 10, kq * 20])
        rts = sorted(rts, key=lambda z: -z.real)
        print(f"| {kq} | {kw} | " + ", ".join(fs(z) for z in rts if z.imag >= 0) + " |")


def section_rbf_gains():
    from sanm_payload_controller.lyapunov import lyapunov_matrices, pb_coefficients
    base = scenario_params("group_a")
    c, s = base["controller"], base["sanm"]
    P = lyapunov_matrices(c["kp"], c["kd"], [s["Q1"], s["Q2"], s["Q3"]])
    p12, p22 = pb_coefficients(P)
    cen = np.array(s["rbf_x_centres"]).reshape(2, -1)
    print("\n## Linearised RBF slices at zero error: phi ~ gamma |h(0)|^2 * integral of the drive\n")
    print(f"P_j B coefficients: p12 = {np.round(p12, 6).tolist()}, p22 = {np.round(p22, 6).tolist()}\n")
    print("| slice | gamma printed | |h(0)|^2 | extra stiffness printed | gamma stable | extra stiffness stable | PD gain |\n|---|---|---|---|---|---|---|")
    for j in range(3):
        bx = s["rbf_x_widths"][j]
        h2 = float(np.sum(np.exp(-np.sum(cen ** 2, axis=0) / (2 * bx * bx)) ** 2))
        gp, gs = PRINTED["sanm"]["gamma_x"][j], STABLE["sanm"]["gamma_x"][j]
        print(f"| x{j+1} (on e_x) | {gp:g} | {h2:.3f} | {gp*h2*p22[j]:.1f} | {gs:g} | {gs*h2*p22[j]:.1f} | kp = {c['kp'][j]:g} |")
    cR = np.array(s["rbf_R_centres"]).reshape(2, -1)
    for j in range(3):
        b = s["rbf_R_widths"][j]
        h2 = float(np.sum(np.exp(-np.sum(cR ** 2, axis=0) / (2 * b * b)) ** 2))
        gp, gs = PRINTED["sanm"]["gamma_R"][j], STABLE["sanm"]["gamma_R"][j]
        print(f"| R{j+1} (on e_R) | {gp:g} | {h2:.3f} | {gp*h2:.1f} | {gs:g} | {gs*h2:.1f} | kR0 = {c['kR0']:g} |")


def section_shared(quick: bool):
    print("\n## Shared parts: baseline controller, linearised on its own trajectory\n")
    variants = [
        ("P0: ff filtered 5 Hz, kq 100, kw 20", merge(COMMON, P0_SHARED)),
        ("ff none, kq 100, kw 20", merge(COMMON, P0_SHARED, {"controller": {"cable_feedforward": "none"}})),
        ("S: ff none, kq {kq:g}, kw {kw:g}".format(**S_SHARED["controller"]), merge(COMMON, S_SHARED)),
    ]
    if not quick:
        variants += [
            ("S + ff filtered 5 Hz", merge(COMMON, S_SHARED, {"controller": {"cable_feedforward": "filtered", "cable_ff_hz": 5.0}})),
            ("S + ff filtered 2 Hz", merge(COMMON, S_SHARED, {"controller": {"cable_feedforward": "filtered", "cable_ff_hz": 2.0}})),
            ("S + accel filtered", merge(COMMON, S_SHARED, {"controller": {"accel_estimate": "filtered"}})),
            ("S + accel model", merge(COMMON, S_SHARED, {"controller": {"accel_estimate": "model"}})),
            ("S with kq 200, kw 30", merge(COMMON, S_SHARED, {"controller": {"kq": 200.0, "kw": 30.0}})),
            ("S with kq 300, kw 30", merge(COMMON, S_SHARED, {"controller": {"kq": 300.0, "kw": 30.0}})),
            ("S with kq 400, kw 30", merge(COMMON, S_SHARED, {"controller": {"kq": 400.0, "kw": 30.0}})),
        ]
    pts = POINTS + [("B 7.0 s", "group_b", {}, 7.0), ("B 7.5 s", "group_b", {}, 7.5),
                    ("B 8.0 s", "group_b", {}, 8.0)]
    print(LIN_HEAD)
    for name, ov in variants:
        for lab, g, ex, t in pts:
            p = params(g, ov, ex, sanm=False)
            L, tu, td = own_point(p, t)
            print(lin_row(f"{name} @ {lab}", L, tu, td), flush=True)


def section_tilt():
    print("\n## Cable tilt in Group B (baseline S, own trajectory)\n")
    print("| t [s] | cable tilt from vertical [deg] | tensions [N] | ||e_x|| [m] |\n|---|---|---|---|")
    L = StudyLoop(params("group_b", CONFIGS["S"], sanm=False))
    for t in (3.0, 6.0, 7.0, 7.5, 8.0, 9.0):
        while L.k * L.dt < t - 1e-9:
            L.advance(True)
        q = L.state_dict()["q"]
        tilt = np.degrees(np.arccos(np.clip(-q[:, 2], -1, 1)))
        T = L.plant.outputs()["tensions"]
        print(f"| {t:.1f} | {', '.join(f'{a:.1f}' for a in tilt)} | {', '.join(f'{a:.1f}' for a in T)} | "
              f"{np.linalg.norm(L.trace.e_x[-1]):.3f} |")


#: the shared parts docs/equations.md §6F/§7 proposes (kq 200, kw 25, ff filtered 2 Hz), for comparison
Q_SHARED = {"controller": {"kq": 200.0, "kw": 25.0, "cable_feedforward": "filtered",
                           "cable_ff_hz": 2.0, "cable_ff_zeta": 1.0, "accel_estimate": "command"}}


def section_candidate():
    q = merge(COMMON, Q_SHARED)
    print("\n## Candidate Q = kq 200, kw 25, ff filtered 2 Hz (docs/equations.md §6F.1, §7)\n")
    print(LIN_HEAD)
    pts = POINTS + [("B 7.0 s", "group_b", {}, 7.0), ("B 7.5 s", "group_b", {}, 7.5),
                    ("B 8.0 s", "group_b", {}, 8.0)]
    for lab, g, ex, t in pts:
        L, tu, td = own_point(params(g, q, ex, sanm=False), t)
        print(lin_row(f"baseline Q @ {lab}", L, tu, td), flush=True)
    for lab, g, ex, t in POINTS[:2]:
        L, tu, td = own_point(params(g, q, {"sanm": STABLE["sanm"]}, ex, sanm=True), t)
        print(lin_row(f"SANM Q + S rates @ {lab}", L, tu, td), flush=True)
    print()
    print(RUN_HEAD)
    for g in GROUPS:
        for ctl, ov, sanm in (("baseline Q", {}, False), ("SANM Q + S rates", {"sanm": STABLE["sanm"]}, True),
                              ("SANM Q + printed rates", {"sanm": PRINTED["sanm"]}, True)):
            r = run_summary(params(g, q, ov, sanm=sanm), 30.0, t_from=5.0)
            print(f"| {g[-1].upper()} | {ctl} | {fmt_run(r)} |", flush=True)


def section_sanm_rates():
    print("\n## SANM rates, linearised at the stable SANM loop's own trajectory point\n")
    print("(the other rate sets are evaluated at the same state: the rates do not change the"
          " loop's output at that instant, only how fast the estimates move)\n")
    sets = [("S (stable rates)", {}),
            ("printed rates (P1)", PRINTED["sanm"]),
            ("S, gamma_x1,2 printed", {"gamma_x": PRINTED["sanm"]["gamma_x"]}),
            ("S, gamma_R1,2 printed", {"gamma_R": PRINTED["sanm"]["gamma_R"][:2] + [STABLE["sanm"]["gamma_R"][2]]}),
            ("S, gamma_R3 printed", {"gamma_R": STABLE["sanm"]["gamma_R"][:2] + [PRINTED["sanm"]["gamma_R"][2]]}),
            ("S, eta_m printed", {"eta_m": PRINTED["sanm"]["eta_m"]})]
    print(LIN_HEAD)
    for lab, g, ex, t in POINTS:
        L0, tu, td = own_point(params(g, CONFIGS["S"], ex, sanm=True), t)
        for name, ov in sets:
            p = params(g, CONFIGS["S"], ex, {"sanm": ov}, sanm=True)
            print(lin_row(f"{name} @ {lab}", at_state(p, L0), tu, td), flush=True)


MARGIN = 1.4


def one_digit_floor(x: float) -> float:
    """The largest number with one significant digit that is <= x (0.419 -> 0.4)."""
    if x <= 0:
        return 0.0
    e = math.floor(math.log10(x))
    return math.floor(x / 10 ** e + 1e-9) * 10 ** e


def section_boundaries():
    print("\n## Stability boundaries of the SANM rates (factor on the printed value, the other rates"
          " at S), at the stable SANM loop's own trajectory points; criterion rho_loop < 1\n")
    gx, gR = PRINTED["sanm"]["gamma_x"], PRINTED["sanm"]["gamma_R"]
    sx, sR = STABLE["sanm"]["gamma_x"], STABLE["sanm"]["gamma_R"]
    cases = (("gamma_x1,2", lambda f: {"gamma_x": [gx[0] * f, gx[1] * f, sx[2]]}, sx[0] / gx[0]),
             ("gamma_R1,2", lambda f: {"gamma_R": [gR[0] * f, gR[1] * f, sR[2]]}, sR[0] / gR[0]),
             ("gamma_R3", lambda f: {"gamma_R": [sR[0], sR[1], gR[2] * f]}, sR[2] / gR[2]))
    bounds = {c[0]: [] for c in cases}
    print("| point | " + " | ".join(c[0] for c in cases) + " | gamma_x3 x1, x10 (rho_loop) | eta_m x1, x10 | eta_J x0.1, x1 |")
    print("|---" * (len(cases) + 4) + "|")
    for lab, g, ex, t in POINTS:
        L0, tu, td = own_point(params(g, CONFIGS["S"], ex, sanm=True), t)

        def rho(ov):
            p = params(g, CONFIGS["S"], ex, {"sanm": ov}, sanm=True)
            return linearize(at_state(p, L0), n_modes=1).rho_loop

        def bis(make, lo=0.0, hi=4.0, n=9):
            if rho(make(hi)) < 1.0:
                return hi, math.inf
            if rho(make(lo + 1e-3)) >= 1.0:
                return 0.0, 0.0
            for _ in range(n):
                m = 0.5 * (lo + hi)
                lo, hi = (m, hi) if rho(make(m)) < 1.0 else (lo, m)
            return lo, hi
        cells = []
        for name, make, _ in cases:
            lo, hi = bis(make)
            bounds[name].append(lo)
            cells.append(f">= {lo:g}" if hi == math.inf else f"{lo:.3f}..{hi:.3f}")
        extra = [", ".join(f"{rho(o):.5f}" for o in ov) for ov in (
            [{"gamma_x": [sx[0], sx[1], gx[2] * f]} for f in (1, 10)],
            [{"eta_m": [0.01 * f] * 3} for f in (1, 10)],
            [{"eta_J": [0.01 * f] * 3} for f in (0.1, 1)])]
        print(f"| {lab} ({tu:.2f} s) | " + " | ".join(cells) + " | " + " | ".join(extra) + " |", flush=True)
    print(f"\nRule: the largest one-significant-digit factor that is at least {MARGIN}x inside the"
          " smallest boundary over the points (capped at 1 = printed).\n")
    print("| parameter | smallest boundary | rule gives | stable.yaml has |\n|---|---|---|---|")
    for name, _, chosen in cases:
        b = min(bounds[name])
        rule = min(1.0, one_digit_floor(b / MARGIN))
        print(f"| {name} | {b:.3f} | {rule:g} | {chosen:g} |")


def fmt_run(r: dict) -> str:
    d = "-" if r["diverged_at"] is None else f"{r['diverged_at']:.2f}"
    sl = "-" if r["slack_t"] is None else f"{r['slack_t']:.2f}"
    return (f"{r['rms_ex']:.4f} | {r['max_ex']:.4f} | {r['rms_eR']:.4f} | {r['min_T']:.2f} | "
            f"{r['min_T_from']:.2f} | {r['min_mu_d_from']:.2f} | {sl} | "
            f"{', '.join(f'{v:.2f}' for v in r['m0_hat'])} | "
            f"{', '.join(f'{v:.3f}' for v in r['J0_hat'])} | {d}")


RUN_HEAD = ("| group | controller / config | RMS e_x [m] | max e_x [m] | RMS e_R [-] | min T [N] | "
            "min T t>=5 s [N] | min ||mu_d|| t>=5 s [N] | slack at [s] | m0_hat end [kg] | "
            "J0_hat end [kg m^2] | diverged at [s] |\n|---|---|---|---|---|---|---|---|---|---|---|---|")


def section_runs(duration: float = 30.0):
    print(f"\n## Groups A-F, {duration:g} s (run stops when ||e_x|| > 2 m or the plant blows up;"
          " RMS / max over the steps run)\n")
    print(RUN_HEAD)
    rows = [("baseline", "P0", False), ("SANM", "P0", True), ("baseline", "S", False),
            ("SANM", "P1", True), ("SANM", "S", True)]
    for g in GROUPS:
        for ctl, cfg, sanm in rows:
            r = run_summary(params(g, CONFIGS[cfg], sanm=sanm), duration, t_from=5.0)
            print(f"| {g[-1].upper()} | {ctl} {cfg} | {fmt_run(r)} |", flush=True)


def section_justify(quick: bool):
    print("\n## Runs behind single choices (everything else at S)\n")
    print(RUN_HEAD)
    jobs = [("group_a", "SANM S, gamma_x1,2 printed", {"sanm": {"gamma_x": PRINTED["sanm"]["gamma_x"]}}, True, 30),
            ("group_b", "SANM S, eta_m printed (x1)", {"sanm": {"eta_m": [0.01] * 3}}, True, 30),
            ("group_e", "SANM S, eta_m printed (x1)", {"sanm": {"eta_m": [0.01] * 3}}, True, 30),
            ("group_b", "baseline S, kq 300, kw 30", {"controller": {"kq": 300.0, "kw": 30.0}}, False, 30),
            ("group_b", "baseline S, kq 400, kw 30", {"controller": {"kq": 400.0, "kw": 30.0}}, False, 30),
            ("group_b", "baseline S, ff filtered 2 Hz", {"controller": {"cable_feedforward": "filtered", "cable_ff_hz": 2.0}}, False, 30),
            ("group_b", "baseline S, ff filtered 1 Hz", {"controller": {"cable_feedforward": "filtered", "cable_ff_hz": 1.0}}, False, 30),
            ("group_b", "SANM S, accel model", {"controller": {"accel_estimate": "model"}}, True, 30),
            ("group_c", "SANM S, accel model", {"controller": {"accel_estimate": "model"}}, True, 30)]
    if not quick:
        jobs += [("group_b", "SANM S, eta_m x3, 60 s", {"sanm": {"eta_m": [0.03] * 3}}, True, 60),
                 ("group_b", "SANM S (eta_m x10), 60 s", {}, True, 60)]
    for g, name, ov, sanm, dur in jobs:
        r = run_summary(params(g, CONFIGS["S"], ov, sanm=sanm), dur, t_from=5.0)
        print(f"| {g[-1].upper()} | {name} | {fmt_run(r)} |", flush=True)


def parser():
    from _study import parser as study_parser
    ap = study_parser("closed_loop", __doc__)
    ap.add_argument("--quick", action="store_true", help="skip the 60 s runs and the shared-part variants")
    ap.add_argument("--only", default="", help="comma list: model,rbf,shared,tilt,rates,bounds,runs,candidate,justify")
    ap.add_argument("--out", default="-", help="also write what is printed to this file (default '-': only print)")
    return ap


def main(argv=None) -> int:
    from _study import run as run_study
    return run_study("closed_loop", parser, _main, argv)


def _main(a) -> int:
    from _study import tee
    with tee(a.out):
        _study_all(a)
    return 0


def _study_all(a) -> None:
    only = set(a.only.split(",")) if a.only else None
    t0 = time.time()
    print("# closed-loop study (studies/closed_loop.py)\n")
    print("S =", STABLE)
    print("printed =", PRINTED)
    steps = [("model", section_reduced_model), ("rbf", section_rbf_gains),
             ("shared", lambda: section_shared(a.quick)), ("tilt", section_tilt),
             ("rates", section_sanm_rates),
             ("bounds", section_boundaries), ("runs", section_runs),
             ("candidate", section_candidate),
             ("justify", lambda: section_justify(a.quick))]
    for key, fn in steps:
        if only is None or key in only:
            fn()
    print(f"\n(total {time.time() - t0:.0f} s)")


if __name__ == "__main__":
    sys.exit(main())
