"""The closed loop without ROS: plant + the ground-station chain, called in
the same order and with the same data the nodes exchange (lockstep: state k
-> wrench k -> cable setpoints k -> commands k -> plant step; the payload
controller sees the cable errors of step k-1). For analysis and tuning
(microseconds per step instead of a DDS round trip); the node graph must
reproduce its numbers (tests/integration compare them).

The radio link (``link`` section, sanm_common.link) sits where it is in the
centralized scheme: the *uplink* carries vehicle i's cable state (q_i, omega_i)
and the payload's (x0, v0, R0, Omega0) to the ground station (payload and cable
controllers), the *downlink* vehicle i's command u_i to its onboard attitude
controller, which acts on its own current R_i, Omega_i at full rate. On the
loop's step clock (delays in whole control periods, deterministic from
``link.seed``). The ground station evaluates the reference at the time its
payload sample describes. Before anything arrived the ground station holds the
initial state and each vehicle the command computed from it (the start's trim,
known before the run). An ideal link (the default) is the loop without one, bit
for bit.

The plant takes each vehicle's command as the plant node does (cable_sim.scheduler
.CommandHold): one that is not finite or passes ``sim.max_thrust`` / ``sim.max_moment``
is rejected (counted: ``rejected_commands``) and the vehicle's last valid command is
held, so a run whose controllers command absurd moments goes on in both as in the
graph (e.g. slack_recovery); the rotors apply the held commands through the actuator
delay ``plant.actuator_delay`` (cable_sim.scheduler.ActuatorDelay, off by default).

This module is the readable definition. :meth:`NumpyLoop.run` steps its periods in
compiled code instead (sanm_bringup.analysis.loop_kernel: the same kernels in the same
order, a block of periods a call, the trace in preallocated arrays;
tests/sanm_bringup/test_loop_kernel.py holds the two equal) whenever that path covers
the run, and hands single periods back to the code here where it does not (a slack
cable, a cable event, a run's ending). Runs with a radio link that is not ideal, the
ground station's prediction, an actuator delay, controller, plant, hold or limit classes
other than the shipped ones, a subclass that changes a period (e.g. linearize.StudyLoop),
a reference without a compiled twin or numba disabled run here throughout
(``NumpyLoop.fallback`` says why, logged once per reason). :meth:`NumpyLoop.step` and
:meth:`NumpyLoop.checked_step` are always this module's.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from cable_sim.limits import LimitMonitor, RunLimits
from cable_sim.plant import Plant, PlantDiverged
from cable_sim.run_config import initial_condition
from cable_sim.scheduler import ActuatorDelay, CommandHold
from sanm_common.errors import InputRejected
from sanm_common.link import LinkSpec
from sanm_common.reference import Reference
from sanm_common.sim import SimClock
from sanm_common.so3 import attitude_error
from sanm_payload_controller.attitude_control import AttitudeController
from sanm_payload_controller.delay_prediction import StatePredictor
from sanm_payload_controller.plugins import cable_controller, payload_controller


#: the kinds of :class:`Ending` (docs/equations.md §P7; a slack cable is not one: the plant models it)
ENDINGS = ("diverged", "non_finite", "rejected", "collision", "max_tension", "saturation")


@dataclass(frozen=True)
class Ending:
    """Why :meth:`NumpyLoop.run` stopped before its duration, at ``t`` [s] (the
    control step's time; for the plant's limits the end of the period they were
    passed in): ``diverged`` (||e_x|| passed the bound ``stop_err``), ``non_finite``
    (the plant's state, or the cable model could not go on), ``rejected`` (a
    controller refused its input, e.g. R0 no longer a rotation), or one of the run's
    limits (cable_sim.limits, parameters in ``plant``): ``collision`` (two vehicles
    closer than ``collision_distance``), ``max_tension`` (a tension above
    ``cable.max_tension``), ``saturation`` (a commanded thrust outside
    ``thrust_range`` for longer than ``saturation_time``)."""

    kind: str
    t: float
    detail: str = ""


@dataclass
class Trace:
    t: list = field(default_factory=list)
    e_x: list = field(default_factory=list)
    e_R: list = field(default_factory=list)
    e_q: list = field(default_factory=list)
    min_T: list = field(default_factory=list)
    m0_hat: list = field(default_factory=list)
    J0_hat: list = field(default_factory=list)
    taut: list = field(default_factory=list)        # (n,) bool per period: cable i taut
    length: list = field(default_factory=list)      # (n,) d_i [m]
    tension: list = field(default_factory=list)     # (n,) T_i [N]

    def arrays(self) -> dict:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


class NumpyLoop:
    def __init__(self, params: dict, engine: str = "auto"):
        if engine not in ENGINES:
            raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
        self.params, self.engine = params, engine
        self.path, self.fallback, self.python_periods = None, "", 0     # of the last run() (see run)
        self.clock = SimClock.from_params(params)     # the period's one definition
        self.dt = self.clock.dt
        state, f0, M0 = initial_condition(params)
        self.plant = Plant.from_config(params, state=state, control_period=self.dt)
        self.hold = CommandHold(f0, M0, float(params["sim"]["max_thrust"]), float(params["sim"]["max_moment"]))
        self.n = self.plant.params.n
        #: plant.actuator_delay on the step clock (None: off), after the plant's check as in the node
        self.actuator = ActuatorDelay.of(params["plant"].get("actuator_delay", 0.0), f0, M0, self.dt)
        self.limits = LimitMonitor(RunLimits.from_dict(params["plant"]), self.n, self.dt)
        self.ref = Reference.from_dict(params["reference"])
        # the stages the parameters choose: SANM / the baseline / a plug-in (controller.kind), the
        # built-in cable controller or a plug-in (controller.cable_kind): sanm_payload_controller.plugins
        self.pc = payload_controller(params)
        self.cc = cable_controller(params)
        self.ac = [AttitudeController(params, i) for i in range(self.n)]
        self.k = 0
        self.cable_errors = None
        self.trace = Trace()
        #: the trace's arrays of the periods compiled runs took, in order, before self.trace's
        #: rows (:meth:`trace_arrays` joins them; loop_kernel.CompiledRun)
        self.trace_done: list[dict] = []
        self.ending: Ending | None = None
        self.link_spec = LinkSpec.from_params(params, self.n)
        #: (uplink, downlink) sanm_common.link.Channel on the step clock, or None (ideal)
        self.up = self.down = None
        #: the ground station's delay compensation (ground_station.prediction: model), or None
        self.predictor = StatePredictor.from_params(params, self.dt)
        #: the uplink's samples kept per endpoint for an aligned view (0: the newest of each)
        self.up_keep = self.predictor.uplink_keep
        if not self.link_spec.is_ideal:
            self.up, self.down = self.link_spec.channels(self.dt, up0=self._uplink_samples(),
                                                         keep_up=self.up_keep)
        if not self.predictor.enabled:
            self.predictor = None
        self.delay_down = self.link_spec.nominal_downlink_periods(self.dt)

    def state_dict(self) -> dict:
        st = self.plant.state
        return {"x0": st.x0, "v0": st.v0, "R0": st.R0, "W0": st.W0, "q": st.q, "w": st.w,
                "R": st.R, "W": st.W}

    # ------------------------------------------------------------------ the link's two ends
    def _uplink_samples(self) -> list:
        """What leaves the vehicles and the motion capture now: (q_i, omega_i) per vehicle,
        then (x0, v0, R0, Omega0, t) of the payload (copies: the plant's arrays move on)."""
        st, t = self.plant.state, self.k * self.dt
        out = [(st.q[i].copy(), st.w[i].copy()) for i in range(self.n)]
        out.append((st.x0.copy(), st.v0.copy(), st.R0.copy(), st.W0.copy(), t))
        return out

    def ground_station_view(self):
        """(t, state) the ground-station controllers act on: the current state over an ideal
        uplink, else what the uplink delivered by step k (t: the payload sample's time)."""
        if self.up is None:
            return self.k * self.dt, self.state_dict()
        for i, m in enumerate(self._uplink_samples()):
            self.up.send(i, m, self.k)
        self.up.poll(self.k)
        x0, v0, R0, W0, t = self.up.latest(self.n)
        if self.up_keep:            # one instant's samples (GroundStationUplink, aligned)
            t_ref = self.up.held[self.n][0]
            cab = [self.up.sample_at(i, t_ref) for i in range(self.n)]
        else:
            cab = [self.up.latest(i) for i in range(self.n)]
        q = np.array([c[0] for c in cab])
        w = np.array([c[1] for c in cab])
        return t, {"x0": x0, "v0": v0, "R0": R0, "W0": W0, "q": q, "w": w}

    def vehicle_commands(self, u: np.ndarray) -> np.ndarray:
        """(n,3) u_i each attitude controller acts on: this period's over an ideal
        downlink, else what the downlink delivered (before the first: the first sent)."""
        if self.down is None:
            return u
        for i in range(self.n):
            self.down.send(i, u[i].copy(), self.k)
            if self.down.held[i] is None:               # the start's trim, known before the run
                self.down.held[i] = (-np.inf, u[i].copy())
        self.down.poll(self.k)
        return np.array([self.down.latest(i) for i in range(self.n)])

    def control(self):
        """The ground-station chain at the state the uplink delivered, then each vehicle's
        attitude controller on its own state with the command the downlink delivered, in the
        nodes' order: returns (t, payload output, cable output, f (n,) [N], M (n,3) [N m])."""
        t = self.k * self.dt
        t_gs, s = self.ground_station_view()
        pr = self.predictor
        if pr is not None:
            # the state when this command will act (now + the downlink's latency), from the
            # delayed sample and the commands sent since (docs/equations.md 6D)
            t_cmd = (self.k + self.delay_down) * self.dt
            s = pr.predict(s, t_gs, t_cmd, self.delay_down)
            t_gs = t_cmd
        ref = self.ref.evaluate(t_gs)
        po = self.pc.update(t_gs, self.dt, s, ref, self.cable_errors)
        co = self.cc.update(t_gs, self.dt, s, po["F_d"], po["M_d"], po["delta_xi"], payload=po)
        self.cable_errors = (co["e_q"], co["e_w"])
        if pr is not None:
            pr.record_command(self.k, co["u"])
        u = self.vehicle_commands(co["u"])
        st = self.plant.state
        if self.up is None:
            self.errors = (po["e_x"], po["e_R"])
        else:                       # the truth at t, not the ground station's delayed view
            ref_t = self.ref.evaluate(t)
            self.errors = (st.x0 - ref_t["x"], attitude_error(st.R0, ref_t["R"]))
        f = np.empty(self.n)
        M = np.empty((self.n, 3))
        for i, a in enumerate(self.ac):
            ao = a.update(t, self.dt, st.R[i], st.W[i], u[i])
            f[i], M[i] = ao["f"], ao["M"]
        return t, po, co, f, M

    def record(self, t: float, po: dict, co: dict) -> float:
        """Append this period to the trace (after the plant step); returns the
        minimum tension [N] over the period. e_x, e_R are the true errors of the state
        at t (``self.errors``, set by :meth:`control`); e_q the cable controller's."""
        tr = self.trace
        tr.t.append(t)
        e_x, e_R = self.errors
        tr.e_x.append(e_x)
        tr.e_R.append(e_R)
        tr.e_q.append(np.linalg.norm(co["e_q"], axis=1))
        tr.m0_hat.append(po["m0_hat"])
        tr.J0_hat.append(po["J0_hat"])
        out = self.outputs = self.plant.outputs()
        tmin = out["min_tension_step"]
        tr.min_T.append(tmin)
        tr.taut.append(out["taut"])
        tr.length.append(out["lengths"])
        tr.tension.append(out["tensions"])
        return tmin

    def step(self) -> None:
        t, po, co, f, M = self.control()
        hold = self.hold
        for i in range(self.n):            # the plant node's check (CommandHold), in its order
            hold.accept(i, {"vehicle_id": i + 1, "thrust": f[i], "moment": M[i], "step": self.k})
        self._integrate(t, po, co)

    def _integrate(self, t: float, po: dict, co: dict) -> None:
        """The rest of :meth:`step` once the hold has taken the period's commands: the
        rotors apply the held ones, the plant integrates the period, the trace records it."""
        f, M = self.hold.f.copy(), self.hold.M.copy()
        if self.actuator is not None:      # as cable_sim.scheduler.Scheduler.applied
            f, M = self.actuator.apply(f, M, self.k)
        self.plant.step(self.plant.t, f, M)
        self.applied_f = f
        self.record(t, po, co)
        self.k += 1

    def cable_summary(self) -> dict:
        """The run's cables so far: ``slack_episodes`` (taut -> slack switches),
        ``slack_time`` [s] (summed over the cables), ``max_impulse`` [N s]."""
        o = self.plant.outputs()
        return {"slack_episodes": int(o["slack_episodes"]), "slack_time": float(o["slack_time"]),
                "max_impulse": float(o["max_impulse"]), "rejected_commands": int(self.hold.rejected)}

    def checked_step(self, stop_err: float = 50.0) -> Ending | None:
        """One :meth:`step`; the :class:`Ending` when the run must stop there (see :meth:`run`),
        else None."""
        return self._checked(self.step, stop_err)

    def _checked(self, period, stop_err: float) -> Ending | None:
        """:meth:`checked_step` of ``period()`` (:meth:`step`, or its rest when the compiled
        path handed a period over: sanm_bringup.analysis.loop_kernel)."""
        t = self.k * self.dt
        try:
            period()
        except PlantDiverged as exc:
            return Ending("non_finite", t, str(exc))
        except InputRejected as exc:
            return Ending("rejected", t, str(exc))
        return self._ending_after(t, self.trace.e_x[-1], self.outputs, self.applied_f, stop_err)

    def _ending_after(self, t: float, e_x, outputs, f, stop_err: float) -> Ending | None:
        """The ending of the run after the period of time ``t`` [s] just integrated (e_x (3,)
        its error [m], ``outputs`` the plant's, ``f`` (n,) the thrusts applied [N]), or None."""
        e = float(np.linalg.norm(e_x))
        if not e <= stop_err:
            return Ending("diverged", t, f"||e_x|| = {e:.3g} m > {stop_err:g} m")
        hit = self.limits.check(outputs, f)       # (the period just integrated)
        if hit is not None:
            return Ending(hit.kind, self.plant.t, hit.detail)
        return None

    def run(self, duration: float, stop_err: float = 50.0) -> dict:
        """Run ``duration`` [s]; returns the trace's arrays. Stops early, with
        ``self.ending`` (:class:`Ending`) saying why and when, when ||e_x|| passes
        ``stop_err`` [m] or is not finite, the plant's state stops being finite, a
        controller rejects its input, or a limit of the run is passed (collision,
        max_tension, saturation: cable_sim.limits); ``self.ending`` is None when the run
        completed. A slack cable does not end it.

        The periods run compiled (sanm_bringup.analysis.loop_kernel, the same math and
        results to rounding) when that path covers the run, else by :meth:`checked_step`;
        ``self.path`` says which ("compiled" or "python"), ``self.fallback`` why not compiled
        ("" when compiled; logged once per reason), ``self.python_periods`` how many periods
        the Python loop took (the compiled path hands some over: loop_kernel). The engine ``python`` always takes the
        readable loop, ``compiled`` refuses (ValueError) a run the compiled path does not cover."""
        from . import loop_kernel
        self.ending = None
        self.python_periods = 0
        steps = self.clock.steps(duration)
        self.fallback = "NumpyLoop(engine='python')" if self.engine == "python" \
            else loop_kernel.fallback_reason(self)
        if not self.fallback:
            self.path = "compiled"
            run = loop_kernel.CompiledRun(self, steps, stop_err)
            self.ending = run.run()
            return self.trace_arrays()
        if self.engine == "compiled":
            raise ValueError(f"the compiled loop does not cover this run: {self.fallback}")
        self.path = "python"
        if self.engine == "auto":
            _log_fallback(self.fallback)
        for _ in range(steps):
            self.python_periods += 1
            self.ending = self.checked_step(stop_err)
            if self.ending is not None:
                break
        return self.trace_arrays()

    def trace_arrays(self) -> dict:
        """The trace's arrays of every period since the start (:class:`Trace`'s fields, one
        row a period), those of compiled runs (``trace_done``) included."""
        if not self.trace_done:
            return self.trace.arrays()
        chunks = self.trace_done + ([self.trace.arrays()] if self.trace.t else [])
        if len(chunks) == 1:
            return dict(chunks[0])
        return {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}


#: NumpyLoop(engine=...): ``auto`` the compiled path where it covers the run, ``python`` the
#: readable loop always, ``compiled`` the compiled path or a ValueError
ENGINES = ("auto", "python", "compiled")
_LOG = logging.getLogger(__name__)
_logged: set[str] = set()


def _log_fallback(reason: str) -> None:
    """One INFO line per reason and process: a run took the Python loop, and why."""
    if reason not in _logged:
        _logged.add(reason)
        _LOG.info("the ROS-free loop runs its Python path (%s is not covered by the compiled one)", reason)
