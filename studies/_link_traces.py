"""What the link studies share: one Group B cell of the ROS-free loop over the radio link
(sanm_bringup.analysis.numpy_loop with ``link`` and ``ground_station``), run plainly for its
ending and RMS or *instrumented* for the traces the loop's own Trace does not hold, and the
measures taken from those traces (studies/link_diagnosis.py, studies/prediction_correction.py).

A cell: ``Cell(sanm, prediction, correction, gain, up, down, jitter, loss, duration)``, the
latencies ``up``/``down`` [s] one way, jitter [s] and loss [-] on each delayed side (the
link study's round trip L puts L/2 on each), ``link.seed`` 1 (the default).

The instrumented run records, per control step k (t = k dt, before the plant step):

* ``u`` (K,n,3) [N, I]: the command each vehicle's attitude controller acted on (what the
  downlink delivered), ``u_sent`` (K,n,3): what the ground station computed at k;
* ``f`` (K,n) [N]: the thrust the plant applied over the period, ``b3`` (K,n,3): the
  vehicle's thrust axis R_i e3 at t; so the thrust vector is f_i R_i e3;
* ``T`` (K,n) [N]: the cable tensions at the end of the period (the loop's trace);
* ``mu_norm`` (K,n) [N]: ||mu_id||, the tension the cable controller planned at k;
* ``Fb`` (K,3) [N, I]: the ground station's model-error force estimate after step k;
* with prediction: ``pred`` and ``stale`` (K, 2 + 2n, 3): (x0, v0, w_1..w_n, q_1..q_n) of the
  state the ground station predicted for t_target = (k + d_down) dt and of the sample it was
  predicted from; ``true`` (K, 2 + 2n, 3) the plant's at t (so the truth at t_target is
  ``true[k + d_down]``).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Cell:
    sanm: bool
    prediction: str = "model"
    correction: str = "force"
    gain: float = 0.01
    up: float = 0.0
    down: float = 0.0
    jitter: float = 0.0
    loss: float = 0.0
    duration: float = 30.0
    group: str = "group_b"

    def params(self) -> dict:
        from sanm_bringup.common.scenarios import scenario_params
        d = {"jitter": self.jitter, "loss": self.loss}
        return scenario_params(self.group, {
            "sanm": {"enabled": self.sanm},
            "ground_station": {"prediction": self.prediction, "correction": self.correction,
                               "correction_gain": self.gain},
            "link": {"uplink": dict(d, latency=self.up), "downlink": dict(d, latency=self.down)}})

    @property
    def controller(self) -> str:
        return "sanm" if self.sanm else "baseline"

    @property
    def setting(self) -> str:
        """``pred none`` / ``corr none`` / ``force 0.01`` ..."""
        if self.prediction == "none":
            return "pred none"
        return "corr none" if self.correction == "none" else f"{self.correction} {self.gain:g}"

    @property
    def link(self) -> str:
        """``up 10 / down 10 ms`` [, ``jitter 2 ms, loss 10 %``]."""
        s = f"up {1e3 * self.up:g} / down {1e3 * self.down:g} ms"
        if self.jitter or self.loss:
            s += f", jitter {1e3 * self.jitter:g} ms, loss {100 * self.loss:g} %"
        return s


def ending(loop) -> str:
    """``completed`` or ``<kind>@<t>`` (the loop's Ending, t [s] to 2 decimals)."""
    e = loop.ending
    return "completed" if e is None else f"{e.kind}@{e.t:.2f}"


def result(loop, tr) -> str:
    """A table cell: the RMS position error [m] of a completed run, else ``<kind>@<t>``."""
    from sanm_bringup.analysis.metrics import trace_metrics
    return f"{trace_metrics(tr, loop.dt)['rms_pos_err_m']:.4f}" if loop.ending is None else ending(loop)


def run_plain(cell: Cell) -> dict:
    """The cell as the tables measure it: ``loop.run(duration, stop_err=3.0)``; returns
    ``cell`` (the table's text), ``rms`` [m] (so far, also for an early end), ``end``, ``wall`` [s]."""
    from sanm_bringup.analysis.metrics import trace_metrics
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    t0 = time.time()
    loop = NumpyLoop(cell.params())
    tr = loop.run(cell.duration, stop_err=3.0)
    return {"cell": result(loop, tr), "rms": trace_metrics(tr, loop.dt)["rms_pos_err_m"],
            "end": ending(loop), "wall": time.time() - t0}


def _pack(x0, v0, w, q) -> np.ndarray:
    return np.concatenate([np.asarray(x0, float)[None], np.asarray(v0, float)[None],
                           np.asarray(w, float), np.asarray(q, float)])


def run_traced(cell: Cell) -> dict:
    """The cell instrumented (module docstring); also ``end``, ``rms`` [m],
    ``wall`` [s], ``d_down`` [periods], ``dt`` [s]. The loop's arithmetic is untouched (the
    hooks copy what passes), so its ending and RMS are the plain run's."""
    from sanm_bringup.analysis.metrics import trace_metrics
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    t0 = time.time()
    loop = NumpyLoop(cell.params())
    cap: dict = {}
    deliver, plan = loop.vehicle_commands, loop.cc.update

    def vehicle_commands(u):
        cap["u_sent"] = np.array(u, copy=True)
        out = deliver(u)
        cap["u"] = np.array(out, copy=True)
        return out

    def cable_update(*args, **kw):
        co = plan(*args, **kw)
        cap["mu_norm"] = np.linalg.norm(co["mu_d"], axis=1)
        return co

    loop.vehicle_commands, loop.cc.update = vehicle_commands, cable_update
    pr = loop.predictor
    if pr is not None:
        predict = pr.predict

        def predicted(state, t_sample, t_target, delay_down=0):
            out = predict(state, t_sample, t_target, delay_down)
            cap["stale"] = _pack(state["x0"], state["v0"], state["w"], state["q"])
            cap["pred"] = _pack(out["x0"], out["v0"], out["w"], out["q"])
            return out
        pr.predict = predicted
    rec = {k: [] for k in ("t", "u", "u_sent", "f", "b3", "T", "mu_norm", "Fb", "pred", "stale", "true")}
    steps = loop.clock.steps(cell.duration)
    for _ in range(steps):
        st = loop.plant.state
        t, b3, true = loop.k * loop.dt, st.R[:, :, 2].copy(), _pack(st.x0, st.v0, st.w, st.q)
        n_before = len(loop.trace.t)
        loop.ending = loop.checked_step(3.0)
        if len(loop.trace.t) > n_before:        # the step was taken (and traced)
            rec["t"].append(t)
            rec["b3"].append(b3)
            rec["true"].append(true)
            rec["u"].append(cap["u"])
            rec["u_sent"].append(cap["u_sent"])
            rec["mu_norm"].append(cap["mu_norm"])
            rec["f"].append(np.array(loop.applied_f, copy=True))
            rec["T"].append(np.array(loop.trace.tension[-1], copy=True))
            rec["Fb"].append(pr.bias[:3] if pr is not None else np.zeros(3))
            if pr is not None:
                rec["pred"].append(cap["pred"])
                rec["stale"].append(cap["stale"])
        if loop.ending is not None:
            break
    out = {k: np.asarray(v) for k, v in rec.items()}
    out.update(end=ending(loop), dt=loop.dt, d_down=loop.delay_down,
               rms=trace_metrics(loop.trace.arrays(), loop.dt)["rms_pos_err_m"], wall=time.time() - t0)
    return out


# ---------------------------------------------------------------------- measures
def window(r: dict, a: float, b: float) -> np.ndarray:
    """The steps with a <= t < b (bool mask)."""
    return (r["t"] >= a) & (r["t"] < b)


def tilt_error(r: dict) -> np.ndarray:
    """(K,n) |f_i R_i e3 - u_i| [N]: the thrust vector against the command delivered."""
    return np.linalg.norm(r["f"][:, :, None] * r["b3"] - r["u"], axis=2)


def tilt_angle(r: dict) -> np.ndarray:
    """(K,n) the angle between R_i e3 and u_i [deg]."""
    un = r["u"] / np.linalg.norm(r["u"], axis=2, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.sum(un * r["b3"], axis=2), -1.0, 1.0)))


def command_step(r: dict) -> np.ndarray:
    """(K-1,n) |u_i(k) - u_i(k-1)| [N] of the delivered commands."""
    return np.linalg.norm(np.diff(r["u"], axis=0), axis=2)


def rms(x) -> float:
    x = np.asarray(x, float)
    return float(np.sqrt(np.mean(x ** 2))) if x.size else float("nan")


def half_cycles(t: np.ndarray, d: np.ndarray, hysteresis: float = 0.25, smooth: int = 4):
    """The half-cycles of an oscillating signal d(t): [(t_n, d_n)], the extremum of each
    stretch between sign changes of d (a sign counts once |d| passed ``hysteresis``; d first
    smoothed by a centred moving average of ``smooth`` steps). The last stretch counts
    only if d changed sign after it."""
    if len(d) == 0:
        return []
    if smooth > 1 and len(d) > smooth:
        d = np.convolve(d, np.ones(smooth) / smooth, mode="same")
    out, sign, best = [], 0, None
    for ti, di in zip(t, d):
        s = 1 if di > hysteresis else (-1 if di < -hysteresis else 0)
        if s and s != sign:
            if best is not None:
                out.append(best)
            sign, best = s, (ti, di)
        elif s == sign and sign and abs(di) > abs(best[1]):
            best = (ti, di)
    return out


def oscillation(r: dict, ref: dict, t_max: float = 2.0) -> dict:
    """The tension oscillation of run ``r`` against the zero-delay run ``ref`` of the same
    controller: d(t) = mean_i T_i(t) - (the same of ``ref``) [N] over t < t_max, the run's
    end, or the first slack cable of ``r`` (some T_i = 0: the taut model of the mode no
    longer holds), whichever is first. Returns ``swings`` [(t [s], peak-to-peak [N])]:
    |d_n - d_(n-1)| of successive half-cycle extrema (at the later one's time); ``hz``:
    1 / (2 x the median spacing of the extrema) (NaN: fewer than 3 extrema); ``per_period``:
    the median of swing_(n+2) / swing_n (a period apart; NaN: fewer than 3 swings);
    ``slack``: the first t [s] with a slack cable (None); ``T_max``: the largest tension of
    the run [N]."""
    k = min(len(r["t"]), len(ref["t"]))
    t = r["t"][:k]
    slack = np.nonzero(r["T"].min(axis=1) <= 0.0)[0]
    t_slack = float(r["t"][slack[0]]) if slack.size else None
    m = (t < t_max) & (t < (t_slack if t_slack is not None else np.inf))
    d = r["T"][:k][m].mean(axis=1) - ref["T"][:k][m].mean(axis=1)
    hc = half_cycles(t[m], d)
    swings = [(hc[i][0], abs(hc[i][1] - hc[i - 1][1])) for i in range(1, len(hc))]
    ts = np.array([h[0] for h in hc])
    hz = 1.0 / (2.0 * float(np.median(np.diff(ts)))) if len(ts) > 2 else float("nan")
    s = np.array([w for _, w in swings])
    per = float(np.median(s[2:] / s[:-2])) if len(s) > 2 else float("nan")
    return {"swings": swings, "hz": hz, "per_period": per, "slack": t_slack, "T_max": float(r["T"].max())}


def describe(o: dict) -> str:
    """One line of :func:`oscillation`'s result."""
    sw = " ".join(f"{t:.2f}:{w:.1f}" for t, w in o["swings"]) or "(none above 0.25 N)"
    slack = f"; slack at {o['slack']:.3f} s" if o["slack"] is not None else ""
    return f"{o['hz']:4.2f} Hz  x{o['per_period']:4.2f} per period  {sw}{slack}; max T {o['T_max']:.0f} N"
