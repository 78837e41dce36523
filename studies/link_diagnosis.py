#!/usr/bin/env python3
"""Why the ground station's delay compensation fails where it does (issue 23; docs/link_study.md).

    source scripts/env.sh && python studies/link_diagnosis.py [--part all|loss|group_a|tilt|start|prediction|components]
        [--duration 30] [--trace-duration 10] [--jobs 2] [--out docs/results/link_diagnosis.txt]

Each question is answered with the ROS-free loop (sanm_bringup.analysis.numpy_loop) and the
shipped prediction (``ground_station.prediction: model``, correction ``force`` 0.01 unless
said):

1. ``loss``: is a *varying* delay's failure the nominal model's error? Loss on the payload's
   motion-capture sample only (10 %, no latency: the ground station predicts one period
   whenever a sample is lost) against loss on the vehicles' samples only, in Group B
   (payload 5 kg against the nominal 1 kg) and Group A (the nominal payload).
2. ``group_a``: is the pure delay's limit the model's error? A 20 ms and a 40 ms round trip
   (half each way), and 20 ms with 2 ms jitter and 10 % loss, in Group A, where the payload
   is the nominal one, prediction off and on.
3. ``tilt``: does the vehicles' thrust follow the command the nominal model assumes it
   equals? Group B, the tilt error |f_i R_i e3 - u_i| [N] (f_i the thrust applied over the
   period, R_i e3 the vehicle's thrust axis at the control step, u_i the command its
   attitude controller acted on: what the downlink delivered) and the angle between R_i e3
   and u_i [deg], over time windows, per round trip / one-sided delay and setting.
4. ``start``: the start. The first command (from the initial sample, the nominal model) and
   what it does to the tensions, against the plant's trim; then the ~2.5 Hz tension
   oscillation it starts, per round trip (studies/_link_traces.py ``oscillation``).
5. ``prediction``: how good the prediction is in the closed loop: the predicted state at
   t_target = (k + d_down) dt against the plant's then, and the delivered (stale) sample
   against the same, 20 ms round trip, per correction.
6. ``components``: which predicted quantity ends the varying-delay runs, and two remedies
   tried: the shipped prediction applied to some of the state only (the rest stale, as
   delivered), ``ground_station.align: true`` (one instant's samples), and a thrust-lag
   model (the commands the predictor integrates with low-passed, time constant 20 ms: each
   vehicle's thrust vector assumed to follow its command with a first-order lag), and rates
   blended across periods (v0, W0, w = adv + beta (predicted - adv), adv the previous
   period's blended state advanced one period by the nominal model: a jump of the
   prediction when the sample's age changes spread over ~1/beta periods), and, as an oracle,
   the predictor's model given the plant's true payload mass and inertia; Group B, loss and
   jitter on both directions and on each alone.

Parts 1-2 and 6 print one line per run (completed, or how and when it ended, and the RMS position
error; ``--duration``); parts 3-5 instrumented runs of ``--trace-duration`` (studies/
_link_traces.py: what each trace holds), their definitions in their headers.
"""
from __future__ import annotations

import sys
import time

import numpy as np


def run(group: str, sanm: bool, prediction: str, link: dict, duration: float) -> str:
    from sanm_bringup.analysis.metrics import trace_metrics
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    p = scenario_params(group, {"sanm": {"enabled": sanm}, "link": link,
                                "ground_station": {"prediction": prediction}})
    loop = NumpyLoop(p)
    rms = trace_metrics(loop.run(duration, stop_err=float(p["plant"]["max_position_error"])), loop.dt)["rms_pos_err_m"]
    e = loop.ending
    return f"{'completed' if e is None else f'{e.kind} at t = {e.t:.2f} s':<28} {rms:.4f}"


def loss_part(a) -> None:
    print("# 1. loss on one part of the uplink only, no latency, baseline, prediction model")
    for group in ("group_b", "group_a"):
        for name, loss in (("payload sample 10 %", [0, 0, 0, 0.1]), ("vehicles' samples 10 %", [0.1, 0.1, 0.1, 0])):
            print(f"{group:8s} {name:<24} {run(group, False, 'model', {'uplink': {'loss': loss}}, a.duration)}",
                  flush=True)


def group_a_part(a) -> None:
    print("# 2. Group A (the nominal payload): round trip L (half each way), jitter j and loss p each way")
    for sanm in (False, True):
        for pred in ("none", "model"):
            for L, j, p in ((0.02, 0.0, 0.0), (0.04, 0.0, 0.0), (0.02, 0.002, 0.1)):
                link = {d: {"latency": L / 2, "jitter": j, "loss": p} for d in ("uplink", "downlink")}
                print(f"group_a  {'sanm' if sanm else 'baseline':<9} {pred:<6} L {1e3 * L:4.0f} ms j {1e3 * j:3.1f} ms "
                      f"p {p:.1f}  {run('group_a', sanm, pred, link, a.duration)}", flush=True)


#: part 6's settings: name -> (the predicted keys kept, align, thrust-lag time constant [s],
#: beta: the rates (v0, W0, w) blended as rate = adv + beta (predicted - adv), adv the previous
#: period's blended state advanced one period with the nominal model; 1 = the prediction as is,
#: oracle: the predictor's model given the plant's true m0, J0 - an oracle, not a remedy)
COMPONENT_SETTINGS = {
    "shipped": (("x0", "v0", "R0", "W0", "q", "w"), False, 0.0, 1.0, False),
    "no v0": (("x0", "R0", "W0", "q", "w"), False, 0.0, 1.0, False),
    "x0 R0 q only": (("x0", "R0", "q"), False, 0.0, 1.0, False),
    "x0 v0 only": (("x0", "v0"), False, 0.0, 1.0, False),
    "align": (("x0", "v0", "R0", "W0", "q", "w"), True, 0.0, 1.0, False),
    "lag 20 ms": (("x0", "v0", "R0", "W0", "q", "w"), False, 0.02, 1.0, False),
    "rates b 0.3": (("x0", "v0", "R0", "W0", "q", "w"), False, 0.0, 0.3, False),
    "rates b 0.1": (("x0", "v0", "R0", "W0", "q", "w"), False, 0.0, 0.1, False),
    "true m0 J0": (("x0", "v0", "R0", "W0", "q", "w"), False, 0.0, 1.0, True),
}


def component_run(sanm: bool, link: dict, setting: str, duration: float) -> str:
    """One Group B run with the prediction changed as ``COMPONENT_SETTINGS[setting]`` says
    (instrumented: the loop's predictor wrapped, nothing in the package changed)."""
    from sanm_bringup.analysis.metrics import trace_metrics
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    from sanm_payload_controller.delay_prediction import _views, predict_kernel
    keys, align, tau, beta, oracle = COMPONENT_SETTINGS[setting]
    p = scenario_params("group_b", {"sanm": {"enabled": sanm}, "link": link,
                                    "ground_station": {"prediction": "model", "align": align}})
    loop = NumpyLoop(p)
    pr = loop.predictor
    if oracle:
        pr._constants["m0"] = float(p["plant"]["m0"])
        pr._constants["J0"] = np.asarray(p["plant"]["J0"], dtype=float)
    predict, record = pr.predict, pr.record_command

    prev = {"out": None, "t": None}

    def partial(s, t_sample, t_target, delay_down=0):
        out = dict(predict(s, t_sample, t_target, delay_down))
        if beta < 1.0 and prev["out"] is not None and t_target > prev["t"]:
            h, rows = pr.schedule(prev["t"], t_target, delay_down)
            y = pr._packed(prev["out"]).copy()
            if h.size and not predict_kernel(y, h, rows, pr._U, pr._constants, pr._work):
                adv = _views(y, loop.n)
                for k in ("v0", "W0", "w"):
                    out[k] = adv[k] + beta * (out[k] - adv[k])
        prev["out"], prev["t"] = out, t_target
        return {k: (out[k] if k in keys else s[k]) for k in out}

    lag = {"T": None, "a": 1.0 - np.exp(-loop.dt / tau) if tau > 0 else 1.0}

    def lagged(step, u):
        u = np.asarray(u, dtype=float)
        lag["T"] = u.copy() if lag["T"] is None else lag["T"] + lag["a"] * (u - lag["T"])
        record(step, lag["T"])

    pr.predict, pr.record_command = partial, lagged
    rms = trace_metrics(loop.run(duration, stop_err=float(p["plant"]["max_position_error"])), loop.dt)["rms_pos_err_m"]
    e = loop.ending
    return f"{rms:.4f}" if e is None else f"{e.kind}@{e.t:.2f}"


def components_part(a) -> None:
    print("# 6. Group B, prediction model (correction force 0.01) changed per column (COMPONENT_SETTINGS); round trip L "
          "(half each way), jitter j and loss p on the link's directions dir (both, or the uplink / downlink alone); "
          "RMS [m] of a completed run, else how@when [s]")
    print(f"# {'L ms':>4} {'j ms':>4} {'p':>4} {'dir':<5} {'controller':<9} " + " ".join(f"{k:>15}" for k in COMPONENT_SETTINGS))
    for L, j, p, where in ((0.0, 0.0, 0.1, "both"), (0.0, 0.0, 0.1, "up"), (0.0, 0.0, 0.1, "down"),
                           (0.0, 0.002, 0.0, "both"), (0.02, 0.0, 0.0, "both"), (0.02, 0.002, 0.1, "both")):
        dirs = ("uplink", "downlink") if where == "both" else (where + "link",)
        link = {"seed": 1, **{d: {"latency": L / 2, "jitter": j, "loss": p} for d in dirs}}
        for sanm in (False, True):
            cells = [component_run(sanm, link, k, a.duration) for k in COMPONENT_SETTINGS]
            print(f"  {1e3 * L:>4.0f} {1e3 * j:>4.1f} {p:>4.1f} {where:<5} {'sanm' if sanm else 'baseline':<9} "
                  + " ".join(f"{c:>15}" for c in cells), flush=True)


def _traced(cells: list, jobs: int) -> dict:
    from _link_traces import run_traced
    if jobs > 1 and len(cells) > 1:
        import multiprocessing as mp
        with mp.get_context("spawn").Pool(jobs) as pool:
            return dict(zip(cells, pool.map(run_traced, cells)))
    return {c: run_traced(c) for c in cells}


#: the tilt part's windows [s] (the last one to the run's end)
TILT_WINDOWS = ((0.0, 0.5), (0.5, 1.0), (1.0, 1.5), (1.5, 2.0), (2.0, 4.0), (4.0, 1e9))
SETTINGS = (("none", "none", 0.01), ("model", "none", 0.01), ("model", "force", 0.01))


def tilt_part(a) -> None:
    from _link_traces import Cell, command_step, rms, tilt_angle, tilt_error, window
    links = ((0.005, 0.005), (0.010, 0.010), (0.0, 0.010), (0.020, 0.0))
    cells = []
    for sanm in (False, True):
        cells.append(Cell(sanm, "none", "none", 0.01, duration=a.trace_duration))
        cells += [Cell(sanm, pred, corr, k, up, down, duration=a.trace_duration)
                  for pred, corr, k in SETTINGS for up, down in links]
    res = _traced(cells, a.jobs)
    wins = " ".join(f"{lo:g}-{hi:g}" if hi < 1e8 else f"{lo:g}-end" for lo, hi in TILT_WINDOWS)
    print(f"# 3. Group B, {a.trace_duration:g} s runs: the tilt error e_i(t) = |f_i R_i e3 - u_i| [N] (f_i: thrust applied "
          "over the period, R_i e3: the vehicle's thrust axis at the control step,")
    print("#    u_i: the command its attitude controller acted on, what the downlink delivered) and the angle between "
          "R_i e3 and u_i [deg];")
    print("#    RMS over t in [0.5, 4) s and the three vehicles; mean over the vehicles and each window [s] "
          f"({wins}); du: median |u_i(k) - u_i(k-1)| [N] over [0.5, 4) s;")
    print("#    decay: -slope [1/s] of the least-squares line through log(mean_i e_i(t)) over t in [1, 4) s "
          "(runs that reach 4 s)")
    print("#    (zero delay: the three settings are the same run; '-': the run ended before the window)")
    for what, fn, unit in (("e", tilt_error, "N"), ("angle", tilt_angle, "deg")):
        print(f"# {what} [{unit}]: {'controller':<9} {'setting':<10} {'link':<22} {'ending':<18} {'RMS 0.5-4':>9}  "
              f"{'mean per window':<40}" + ("    du   decay" if what == "e" else ""))
        for c in cells:
            r = res[c]
            v = fn(r)
            m = window(r, 0.5, 4.0)
            per = " ".join(f"{v[window(r, lo, hi)].mean():6.2f}" if window(r, lo, hi).any() else f"{'-':>6}"
                           for lo, hi in TILT_WINDOWS)
            setting = "any" if c.up == c.down == 0 else c.setting
            du = ""
            if what == "e":
                d = command_step(r)
                mm = m[1:]
                du = f"  {np.median(d[mm]):6.3f}" if mm.any() else f"  {'-':>6}"
                w = window(r, 1.0, 4.0)
                if w.sum() > 10 and r["t"][-1] >= 3.9:
                    rate = -np.polyfit(r["t"][w], np.log(np.maximum(v[w].mean(axis=1), 1e-12)), 1)[0]
                    du += f"  {rate:6.2f}"
                else:
                    du += f"  {'-':>6}"
            print(f"  {what:<6} {c.controller:<9} {setting:<10} {c.link:<22} {r['end']:<18} "
                  f"{rms(v[m]) if m.any() else float('nan'):9.2f}  {per}{du}", flush=True)


START_LINKS = (0.010, 0.020, 0.025, 0.030, 0.040)


def start_part(a) -> None:
    from _link_traces import Cell, describe, oscillation
    from cable_sim.params import PlantParams
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    dur = min(a.trace_duration, 2.5)
    cells = [Cell(sanm, duration=dur) for sanm in (False, True)]
    for sanm in (False, True):
        cells += [Cell(sanm, "model", "force", 0.01, L / 2, L / 2, duration=dur) for L in START_LINKS]
        cells.append(Cell(sanm, "model", "none", 0.01, 0.020, 0.020, duration=dur))
    res = _traced(cells, a.jobs)
    # the plant's trim: the thrusts of the initial condition, and the tensions they give over one period
    p = cells[0].params()
    trim = NumpyLoop(p)
    f0 = trim.hold.f.copy()
    trim.plant.step(trim.plant.t, trim.hold.f.copy(), trim.hold.M.copy())
    T_trim = trim.plant.outputs()["tensions"]
    pl = PlantParams.from_dict(p["plant"])
    share = pl.m0 * pl.g / pl.n
    print(f"# 4. Group B, the start ({dur:g} s runs). (a) The first command: |u_i(0)| [N] (what every vehicle holds "
          "until the downlink delivers, d_down periods),")
    print("#    |mu_id(0)| [N] the tension it plans (the nominal model), the tensions T_i at the end of the first "
          "period and at t = 50 ms, the lowest mean tension")
    print("#    over t < 0.25 s and when; means over the three vehicles. The plant's trim (initial condition): thrust "
          f"f0 = {f0.mean():.2f} N, tension over one period with it held {T_trim.mean():.2f} N;")
    print(f"#    the payload's weight per cable m0 g / n = {share:.2f} N")
    for c in cells:
        r = res[c]
        if c.correction == "none" and c.up:
            continue
        s = r["T"].mean(axis=1)
        i50 = int(np.searchsorted(r["t"], 0.05 - 1e-9))
        early = r["t"] < 0.25
        j = int(np.argmin(s[early]))
        print(f"  {c.controller:<9} {c.link:<22} d_down {r['d_down']:>2}  |u(0)| {np.linalg.norm(r['u'][0], axis=1).mean():6.2f}"
              f"  |mu_d(0)| {r['mu_norm'][0].mean():5.2f}  T(dt) {s[0]:5.2f}  T(50 ms) {s[i50]:5.2f}"
              f"  min {s[early][j]:5.2f} at {r['t'][early][j]:.3f} s", flush=True)
    print("# (b) the tension oscillation d(t) = mean_i T_i(t) minus the zero-delay run's, over t < 2 s or to the first "
          "slack cable (studies/_link_traces.py oscillation): its frequency,")
    print("#    the median ratio of a half-cycle swing to the one a period before (> 1: it grows), the swings (t [s]: "
          "peak-to-peak [N]), the first slack, the run's largest tension")
    for c in cells:
        if c.up == c.down == 0:
            continue
        ref = res[Cell(c.sanm, duration=dur)]
        r = res[c]
        print(f"  {c.controller:<9} {c.setting:<10} L {1e3 * 2 * c.up:3g} ms  "
              f"{r['end'] if r['end'] != 'completed' else f'to {dur:g} s':<18} {describe(oscillation(r, ref))}",
              flush=True)
    print("# (c) the tensions per 0.1 s window over t < 1.5 s (or the run's end): min-max over the steps and the three "
          "cables [N]")
    for c in cells:
        if 2 * c.up < 0.025:
            continue
        r = res[c]
        spans = []
        for i in range(15):
            m = (r["t"] >= 0.1 * i) & (r["t"] < 0.1 * (i + 1))
            if m.any():
                spans.append(f"{r['T'][m].min():.0f}-{r['T'][m].max():.0f}")
        print(f"  {c.controller:<9} {c.setting:<10} L {1e3 * 2 * c.up:3g} ms  {r['end']:<18} {' '.join(spans)}", flush=True)


def prediction_part(a) -> None:
    from _link_traces import Cell, rms
    cells = [Cell(sanm, "model", corr, k, 0.010, 0.010, duration=a.trace_duration)
             for sanm in (False, True) for corr, k in (("none", 0.01), ("force", 0.01), ("force", 0.03), ("force", 0.1))]
    res = _traced(cells, a.jobs)
    print(f"# 5. Group B, round trip 20 ms, {a.trace_duration:g} s runs: the state the ground station predicted for "
          "t_target = (k + d_down) dt against the plant's at t_target,")
    print("#    and the delivered sample it predicted from (stale) against the same; RMS over the steps with t in the "
          "window [s] (and the three cables for w)")
    print(f"# {'controller':<9} {'setting':<10} {'ending':<12} {'window':<8} {'x0 pred / stale [mm]':>22} "
          f"{'v0 pred / stale [m/s]':>23} {'w_i pred / stale [rad/s]':>25}")
    for c in cells:
        r = res[c]
        d, K = r["d_down"], len(r["t"])
        n = (r["true"].shape[1] - 2) // 2
        w = slice(2, 2 + n)
        for lo, hi in ((0.2, 5.0), (5.0, a.trace_duration)):
            k = np.nonzero((r["t"] >= lo) & (r["t"] < hi))[0]
            k = k[k + d < K]
            if hi <= lo or not k.size:
                continue
            truth = r["true"][k + d]

            def err(x, rows):
                return rms(np.linalg.norm(x[k][:, rows] - truth[:, rows], axis=2))
            print(f"  {c.controller:<9} {c.setting:<10} {r['end']:<12} {f'{lo:g}-{hi:g}':<8} "
                  f"{1e3 * err(r['pred'], [0]):10.2f} / {1e3 * err(r['stale'], [0]):7.2f}   "
                  f"{err(r['pred'], [1]):10.4f} / {err(r['stale'], [1]):7.4f}   "
                  f"{err(r['pred'], w):12.4f} / {err(r['stale'], w):7.4f}", flush=True)


PARTS = (("loss", loss_part), ("group_a", group_a_part), ("tilt", tilt_part), ("start", start_part),
         ("prediction", prediction_part), ("components", components_part))


def parser():
    from _study import add_out, parser as study_parser
    ap = study_parser("link_diagnosis", __doc__)
    ap.add_argument("--part", choices=("all",) + tuple(p for p, _ in PARTS), default="all")
    ap.add_argument("--duration", type=float, default=30.0, bounds=(0, 1e5), open_low=True,
                    help="[s] simulated per run of parts 1-2 (default 30)")
    ap.add_argument("--trace-duration", type=float, default=10.0, bounds=(4.0, 1e5),
                    help="[s] simulated per instrumented run of parts 3-5 (default 10; the start part's are at most 2.5 s)")
    ap.add_argument("--jobs", type=int, default=2, bounds=(1, 64), help="processes for parts 3-5 (default 2)")
    add_out(ap, "docs/results/link_diagnosis.txt")
    return ap


def _main(a) -> int:
    from _study import tee
    t0 = time.time()
    with tee(a.out):
        print(f"# {a.duration:g} s per run (parts 1-2), {a.trace_duration:g} s per instrumented run (parts 3-5): "
              f"`python studies/link_diagnosis.py" + (f" --part {a.part}" if a.part != "all" else "") + "`")
        for name, fn in PARTS:
            if a.part in ("all", name):
                fn(a)
    print(f"({time.time() - t0:.0f} s)", file=sys.stderr)
    return 0


def main(argv=None) -> int:
    from _study import run as run_study
    return run_study("link_diagnosis", parser, _main, argv)


if __name__ == "__main__":
    sys.exit(main())
