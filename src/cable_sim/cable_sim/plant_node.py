"""cable_sim node: the plant (payload + n cables + n quadrotors) on ROS 2.

Publishes every control period: ``/clock`` (it is the graph's clock),
``/system_state`` (sanm_msgs/SystemState), ``/disturbances`` (ground truth),
``/run_status``; ``/quad<i>/odom`` (nav_msgs/Odometry, each vehicle's own
state feed, every step: the attitude controllers use it) and ``/payload/odom``
(every ``sim.odometry_decimation`` steps, for standard tools) and ``/sanm/markers``
(visualization_msgs/MarkerArray of payload, cables and quadrotors every
``sim.marker_decimation`` steps, for Foxglove / RViz; cable_sim/markers.py).
Subscribes ``/quad<i>/command`` (sanm_msgs/QuadrotorCommand), i = 1..n.

Modes (``sim.mode``):
* ``lockstep`` (default): publish the state of step k, wait for a command
  stamped k from every quadrotor, integrate one control period, repeat.
  Deterministic, independent of machine speed. While the graph is still
  discovering itself the state of step k is resent every
  ``sim.resend_period`` s (the controllers answer repeats idempotently).
  A vehicle silent for ``sim.lockstep_timeout`` s stops the run with one
  line naming the silent vehicles and the step.
* ``realtime``: paced by the wall clock; zero-order hold on each vehicle's
  latest command, with optional injected per-vehicle latency
  ``sim.realtime.latency`` [s] and loss probability ``sim.realtime.loss``.

Commands with NaN/inf, or whose vehicle_id does not match their topic, are
rejected (logged) and the vehicle's last valid command is held.

The per-step messages go over the raw CDR path of :mod:`sanm_common.wire`:
each is one message object built at start-up and refilled every step.
"""
from __future__ import annotations

import sys
import time
from collections import deque

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import MarkerArray

from sanm_common import conversions as cv
from sanm_common import liveliness
from sanm_common import prototypes as proto
from sanm_common import topics
from sanm_common.errors import InputRejected
from sanm_common.ros_params import data_qos, node_params
from sanm_common.ros_spin import run
from sanm_common.so3 import rotate_t_to, rots_to_quats
from sanm_common.wire import Outgoing, subscribe
from sanm_msgs.msg import Disturbances as DisturbancesMsg
from sanm_msgs.msg import QuadrotorCommand, RunStatus, SystemState

from .markers import MarkerWriter
from .markers import prototype as markers_prototype
from .plant import Plant, PlantDiverged
from .run_config import PlantRunConfig, initial_condition
from .state import offsets

FRAME = proto.WORLD


class PlantNode(Node):
    def __init__(self, **kwargs):
        super().__init__("cable_sim", automatically_declare_parameters_from_overrides=True,
                         allow_undeclared_parameters=True, **kwargs)
        # the plant *is* the clock: it never follows /clock itself
        self.set_parameters([Parameter("use_sim_time", value=False)])
        params = node_params(self)
        self.cfg = PlantRunConfig.from_params(params)
        state0, f0, M0 = initial_condition(params)
        self.plant = Plant.from_config(params, state=state0, t=0.0, control_period=self.cfg.period)
        n = self.n = self.plant.params.n
        # JIT-compile (or load from cache) the kernels now, not inside the first lockstep step
        self.plant.step(0.0, f0, M0)
        self.plant.reset(state0, 0.0)
        self.plant.hold(f0, M0)
        self.scenario = str(params.get("scenario", {}).get("name", "unnamed"))
        self.controller = "sanm" if params.get("sanm", {}).get("enabled", False) else "baseline"
        qos = data_qos(self.cfg.qos_depth)
        self._make_publishers(qos)
        for i in range(n):
            subscribe(self, QuadrotorCommand, topics.quad_command(i + 1),
                      lambda m, i=i: self._on_command(i, m), qos,
                      floats={"thrust": "thrust", "moment": "moment"},
                      scalars={"step": "step", "vehicle_id": "vehicle_id"})
        f0, M0 = self.plant.outputs()["command"]
        self.held_f, self.held_M = f0.copy(), M0.copy()   # last valid command per vehicle
        self.k = 0
        self.n_steps = int(round(self.cfg.duration / self.cfg.period))
        self.got: dict[int, dict] = {}
        self.rejected = 0
        self.done = False
        self.t_done = None
        self.failed = False
        self.message = ""
        self.t_wall0 = None
        self.t_progress = time.monotonic()
        self.t_sent = 0.0
        self.started = False
        self.armed = False                       # realtime: every vehicle answered step 0
        self._ready_at: float | None = None     # [s wall] when the graph was first complete
        self.step_walls: list[float] = []       # [s wall] perf_counter at each new step published
        self.rng = np.random.default_rng(self.cfg.rt_seed)
        self.delayed: deque = deque()
        # realtime: step of each vehicle's held command, and per step the age of the oldest
        # held command [steps] (reported at the end: how far the ground station lags)
        self.cmd_step = np.full(n, -1, dtype=np.int64)
        self.cmd_age: list[int] = []
        # the run's owner watches every other node: one that goes silent ends the run
        if self.cfg.liveliness_lease > 0:
            self._beacon = liveliness.beacon(self, self.cfg.liveliness_lease)
            self._watch = liveliness.watch(self, liveliness.run_nodes(n), self.cfg.liveliness_lease,
                                           self._on_node_lost,
                                           grace=lambda: liveliness.RUN_GRACE if self.started
                                           else liveliness.START_GRACE)
        if self.cfg.mode == "lockstep":
            self.create_timer(self.cfg.resend_period / 4.0, self._lockstep_watchdog)
        else:
            self.create_timer(self.cfg.period, self._realtime_tick)
        self.get_logger().info(f"scenario '{self.scenario}' ({self.controller}), n = {n}, "
                               f"{self.cfg.mode} at {1.0 / self.cfg.period:.0f} Hz, {self.n_steps} steps")

    def _make_publishers(self, qos) -> None:
        """Every per-step message as one fixed-shape buffer (:class:`sanm_common.wire.Outgoing`)
        with the accessors that fill it, made once."""
        n = self.n
        hdr = {"sec": "header.stamp.sec", "nsec": "header.stamp.nanosec"}
        self.o_clock = Outgoing(self, Clock, topics.CLOCK, qos, proto.clock())
        self.w_clock = self.o_clock.scalars("clock.sec", "clock.nanosec")
        st = Outgoing(self, SystemState, topics.SYSTEM_STATE, qos, proto.system_state(n))
        self.o_state = st
        # the order of the float vector assembled in _publish_step
        self.w_state = st.floats(x0="payload_pose.position", quat0="payload_pose.orientation",
                                 v0="payload_twist.linear", W0="payload_twist.angular",
                                 q="cables[*].q", w="cables[*].omega", T="cables[*].tension",
                                 xq="quadrotors[*].position", vq="quadrotors[*].velocity",
                                 quat="quadrotors[*].orientation", W="quadrotors[*].angular_velocity",
                                 min_tension="min_tension")
        self.w_state_s = st.scalars(hdr["sec"], hdr["nsec"], "step", "slack")
        self.o_dist = Outgoing(self, DisturbancesMsg, topics.DISTURBANCES, qos, proto.disturbances(n))
        self.w_dist = self.o_dist.floats(payload_force="payload_force", payload_moment="payload_moment",
                                         quad_force="quad_force[*]", quad_moment="quad_moment[*]",
                                         phi_x="phi_x", phi_r="phi_r")
        self.w_dist_s = self.o_dist.scalars(hdr["sec"], hdr["nsec"], "step")
        self.pub_status = self.create_publisher(RunStatus, topics.RUN_STATUS, qos)

        def odom(topic, child):
            return Outgoing(self, Odometry, topic, qos, proto.odometry(child))
        odom_fields = {"pose": "pose.pose", "lin": "twist.twist.linear", "ang": "twist.twist.angular"}
        self.o_odom0 = odom(topics.PAYLOAD_ODOM, "payload")
        self.o_odom = [odom(topics.quad_odom(i + 1), f"quad{i + 1}") for i in range(n)]
        self.w_odom = self.o_odom0.floats(**odom_fields)
        self.w_odom_s = self.o_odom0.scalars(hdr["sec"], hdr["nsec"])
        self.w_odoms = [o.floats(**odom_fields) for o in self.o_odom]
        self.w_odoms_s = [o.scalars(hdr["sec"], hdr["nsec"]) for o in self.o_odom]
        self.o_markers = Outgoing(self, MarkerArray, topics.MARKERS, qos, markers_prototype(self.plant.params.rho))
        self.w_markers = MarkerWriter(self.o_markers, self.plant.params.rho)
        # every float of the per-step messages is gathered from one source vector
        # src = [y | T | xq | vq | quaternions of R0, R_1..n | body velocities of payload, 1..n | T_min]
        S = 18 + 18 * n                                  # the flat state (cable_sim.state)
        off = offsets(n)
        ix = {"y": np.arange(S)}
        pos = S
        for name, size in (("T", n), ("xq", 3 * n), ("vq", 3 * n), ("quat", 4 * (n + 1)),
                           ("vb", 3 * (n + 1)), ("tmin", 1)):
            ix[name] = np.arange(pos, pos + size)
            pos += size
        yr = lambda key: np.arange(S)[off[key]]          # noqa: E731
        quat = ix["quat"].reshape(n + 1, 4)
        vb = ix["vb"].reshape(n + 1, 3)
        xq, vq = ix["xq"].reshape(n, 3), ix["vq"].reshape(n, 3)
        W = yr("W").reshape(n, 3)
        self._ix_state = np.concatenate((yr("x0"), quat[0], yr("v0"), yr("W0"), yr("q"), yr("w"), ix["T"],
                                         ix["xq"], ix["vq"], quat[1:].ravel(), yr("W"), ix["tmin"]))
        self._ix_odom0 = np.concatenate((yr("x0"), quat[0], vb[0], yr("W0")))
        self._ix_odom = [np.concatenate((xq[i], quat[1 + i], vb[1 + i], W[i])) for i in range(n)]
        self._oR = off["R"]
        self._quats = np.empty((n + 1, 4))
        self._vb = np.empty((n + 1, 3))
        self._rots = np.empty((n + 1, 3, 3))
        self._vel = np.empty((n + 1, 3))

    # -- publishing --------------------------------------------------------
    def _publish_step(self) -> None:
        """Publish the state of step k (and the decimated views)."""
        pl, n, k, cfg = self.plant, self.n, self.k, self.cfg
        out = pl.outputs_view()
        y = pl.state_view
        rots, vel = self._rots, self._vel
        rots[0] = y[6:15].reshape(3, 3)
        rots[1:] = y[self._oR].reshape(n, 3, 3)
        vel[0] = y[3:6]
        vel[1:] = out["quad_velocities"]
        rots_to_quats(rots, self._quats)
        rotate_t_to(rots, vel, self._vb)          # twist of nav_msgs/Odometry: child (body) frame
        src = np.concatenate((y, out["tensions"], out["quad_positions"].ravel(), vel[1:].ravel(),
                              self._quats.ravel(), self._vb.ravel(), (out["min_tension_step"],)))
        ns = int(round(pl.t * 1e9))
        sec, nsec = ns // 1_000_000_000, ns % 1_000_000_000
        st = self.o_state
        self.w_state.write_flat(st.buf, src[self._ix_state])
        self.w_state_s.write(st.buf, sec, nsec, k, bool(out["slack"]))
        st.publish()
        # the controllers' inputs first, then what only the recorder takes
        for o, w, ws, ix in zip(self.o_odom, self.w_odoms, self.w_odoms_s, self._ix_odom):
            w.write_flat(o.buf, src[ix])
            ws.write(o.buf, sec, nsec)
            o.publish()
        Dx0, DR0, Dxi, DRi, phx, phr = out["disturbances"]
        dm = self.o_dist
        self.w_dist.write_flat(dm.buf, np.concatenate((Dx0, DR0, Dxi.ravel(), DRi.ravel(), phx, phr)))
        self.w_dist_s.write(dm.buf, sec, nsec, k)
        dm.publish()
        if cfg.clock_decimation and k % cfg.clock_decimation == 0:
            self.w_clock.write(self.o_clock.buf, sec, nsec)
            self.o_clock.publish()
        if cfg.odometry_decimation and k % cfg.odometry_decimation == 0:
            o = self.o_odom0
            self.w_odom.write_flat(o.buf, src[self._ix_odom0])
            self.w_odom_s.write(o.buf, sec, nsec)
            o.publish()
        if cfg.marker_decimation and k % cfg.marker_decimation == 0:
            self.w_markers.fill(sec, nsec, y[0:3], self._quats[0], rots[0], out["quad_positions"], self._quats[1:])
            self.o_markers.publish()
        if k % cfg.status_decimation == 0:
            self._publish_status(RunStatus.STATE_RUNNING, out)
        self.t_sent = time.monotonic()

    def _publish_status(self, state: int, out: dict | None = None) -> None:
        out = out or self.plant.outputs()
        rtf = 0.0
        if self.t_wall0 is not None and time.monotonic() > self.t_wall0:
            rtf = self.plant.t / (time.monotonic() - self.t_wall0)
        m = RunStatus(step=self.k, state=state, scenario=self.scenario, controller=self.controller,
                      sim_time=self.plant.t, duration=self.cfg.duration, real_time_factor=rtf,
                      min_tension=float(out["min_tension_run"]), slack_seen=bool(out["slack_ever"]),
                      rejected_commands=self.rejected, message=self.message)
        m.header.stamp = cv.stamp(self.plant.t)
        self.pub_status.publish(m)

    # -- commands ----------------------------------------------------------
    def _validate(self, i: int, m: dict) -> bool:
        """A command dict (``thrust``, ``moment``, ``step``, ``vehicle_id``) fit to hold."""
        if m["vehicle_id"] != i + 1:
            why = f"vehicle_id {m['vehicle_id']} on {topics.quad_command(i + 1)}"
        elif not (np.isfinite(m["thrust"]) and np.isfinite(m["moment"]).all()):
            why = "non-finite thrust/moment"
        elif abs(float(m["thrust"])) > self.cfg.max_thrust:
            why = f"thrust {float(m['thrust']):.4g} N beyond sim.max_thrust {self.cfg.max_thrust:g} N"
        elif float(np.abs(m["moment"]).max()) > self.cfg.max_moment:
            why = (f"moment {np.round(m['moment'], 4).tolist()} N m beyond sim.max_moment "
                   f"{self.cfg.max_moment:g} N m")
        else:
            return True
        self.rejected += 1
        self.get_logger().warning(f"rejected command for quad{i + 1} at step {m['step']}: {why}; "
                                  "holding its last valid command")
        return False

    def _accept(self, i: int, m: dict) -> None:
        if self._validate(i, m):
            self.held_f[i] = m["thrust"]
            self.held_M[i] = m["moment"]
            self.cmd_step[i] = max(self.cmd_step[i], int(m["step"]))

    def _on_command(self, i: int, m: dict) -> None:
        if self.done:
            return
        if self.cfg.mode == "realtime":
            if self.rng.random() < self.cfg.rt_loss[i]:
                return
            self.delayed.append((time.monotonic() + self.cfg.rt_latency[i], i, m))
            return
        if m["step"] != self.k or i in self.got:
            return        # a repeat of an answered step, or a stale one
        self.got[i] = m
        if len(self.got) == self.n:
            for j, cmd in self.got.items():
                self._accept(j, cmd)
            self.got.clear()
            self._advance()

    # -- stepping ----------------------------------------------------------
    def _advance(self) -> None:
        try:
            self.plant.step(self.plant.t, self.held_f, self.held_M)
        except (InputRejected, PlantDiverged) as exc:
            self._finish(failed=True, message=f"step {self.k}: {exc}" + self._age_summary())
            return
        self.k += 1
        self.t_progress = time.monotonic()
        self.step_walls.append(time.perf_counter())
        if self.k >= self.n_steps:
            self._publish_step()
            self._finish(failed=False, message=f"completed {self.k} steps ({self.plant.t:.3f} s)"
                         + self._age_summary() + self._step_summary()
                         + f"; invariants: max ||q_i|-1| {self.plant.max_q_error:.1e}, "
                           f"max |R^T R - I| {self.plant.max_R_error:.1e}")
            return
        self._publish_step()

    def _age_summary(self) -> str:
        """Realtime mode: how old the held commands were (0 = the current step's)."""
        if self.cfg.mode != "realtime":
            return ""
        if not self.cmd_age:
            return "; no command from every vehicle arrived"
        a = np.asarray(self.cmd_age)
        return (f"; held command age median {np.median(a):.0f}, p99 {np.percentile(a, 99):.0f}, "
                f"max {a.max()} steps "
                f"({np.mean(a <= 1):.0%} of steps within 1)")

    def _step_summary(self) -> str:
        """Lockstep: wall time of a step after the first fifth (start-up) [ms], median and
        p99, and the real-time factor over those steps (simulated / wall time)."""
        w = np.asarray(self.step_walls)
        if self.cfg.mode != "lockstep" or w.size < 20:
            return ""
        d = np.diff(w[w.size // 5:])
        rtf = self.cfg.period * d.size / max(1e-9, float(w[-1] - w[w.size // 5]))
        return (f"; step wall median {1e3 * np.median(d):.3f} ms, p99 {1e3 * np.percentile(d, 99):.3f} ms, "
                f"real-time factor {rtf:.2f}")

    def _begin(self) -> None:
        self.started = True
        self.t_wall0 = time.monotonic()
        self.t_progress = self.t_wall0
        self._publish_step()

    def _ready_to_start(self) -> bool:
        """Every expected consumer is there: ``sim.min_state_subscribers`` on
        /system_state and, with ``sim.wait_for_vehicles``, one on each /quad<i>/odom."""
        if self.o_state.get_subscription_count() < self.cfg.min_state_subscribers:
            return False
        return not self.cfg.wait_for_vehicles or all(p.get_subscription_count() >= 1 for p in self.o_odom)

    def _settled(self, now: float) -> bool:
        """``sim.start_delay`` s [wall] have passed since the graph was first complete
        (both modes: late DDS matches settle before step 0 is published)."""
        if self._ready_at is None:
            self._ready_at = now
        return now - self._ready_at >= self.cfg.start_delay

    def _lockstep_watchdog(self) -> None:
        if self.done:
            return
        now = time.monotonic()
        if not self.started:
            if self._ready_to_start():
                if self._settled(now):
                    self._begin()
            elif now - self.t_progress > self.cfg.startup_timeout:
                missing = [f"/quad{i + 1}/odom" for i, p in enumerate(self.o_odom)
                           if self.cfg.wait_for_vehicles and p.get_subscription_count() < 1]
                self._finish(True, f"graph incomplete after {self.cfg.startup_timeout} s: "
                                   f"{self.o_state.get_subscription_count()} of "
                                   f"{self.cfg.min_state_subscribers} subscribers of /system_state"
                                   + (f"; nobody on {', '.join(missing)}" if missing else ""))
            return
        if now - self.t_progress > self.cfg.lockstep_timeout:
            silent = [f"quad{i + 1}" for i in range(self.n) if i not in self.got]
            self._finish(True, f"lockstep timeout at step {self.k} (t = {self.plant.t:.4f} s): "
                               f"no command from {', '.join(silent)} within {self.cfg.lockstep_timeout} s")
        elif now - self.t_sent > self.cfg.resend_period:
            self._publish_step()      # lost during discovery? the graph answers repeats

    def _realtime_tick(self) -> None:
        if self.done:
            return
        if not self.started:
            if self._ready_to_start() and self._settled(time.monotonic()):
                self._begin()
            return
        now = time.monotonic()
        while self.delayed and self.delayed[0][0] <= now:
            _, i, m = self.delayed.popleft()
            self._accept(i, m)
        if not self.armed:
            # real time starts once every vehicle answered step 0 (through the link's
            # latency): the loop closes from its first step, as in lockstep, instead
            # of running open-loop while the chain's first messages are under way
            if np.all(self.cmd_step >= 0):
                self.armed = True
            elif now - self.t_progress > self.cfg.rt_arm_timeout:
                silent = [f"quad{i + 1}" for i in range(self.n) if self.cmd_step[i] < 0]
                self.get_logger().warning(f"realtime start: no command for step 0 from {', '.join(silent)} "
                                          f"within sim.realtime.arm_timeout = {self.cfg.rt_arm_timeout} s; "
                                          "starting with their initial hold")
                self.armed = True
            elif now - self.t_sent > self.cfg.resend_period:
                self._publish_step()
            if not self.armed:
                return
            self.t_wall0 = self.t_progress = now
        if np.all(self.cmd_step >= 0):
            self.cmd_age.append(int(self.k - self.cmd_step.min()))
        self._advance()

    def _on_node_lost(self, name: str) -> None:
        if not self.done:
            where = f"at step {self.k} (t = {self.plant.t:.4f} s)" if self.started else "during start-up"
            self._finish(True, f"{name} went silent {where}: its process ended or hangs")

    def _finish(self, failed: bool, message: str) -> None:
        self.done, self.failed, self.message = True, failed, message
        if failed:
            self.get_logger().error(message)
        else:
            self.get_logger().info(message)
        self._publish_status(RunStatus.STATE_FAILED if failed else RunStatus.STATE_DONE)

    # -- end of the process (sanm_common.ros_spin) ---------------------------
    def finished(self) -> bool:
        """Done, and ``sim.linger`` s passed so the final status reached the recorder."""
        if not self.done:
            return False
        if self.t_done is None:
            self.t_done = time.monotonic()
        return time.monotonic() - self.t_done >= self.cfg.linger

    def close(self) -> int:
        """Exit code: 0 when the run completed."""
        return 1 if self.failed or not self.done else 0


def main(args=None) -> int:
    return run(PlantNode, "cable_sim")


if __name__ == "__main__":
    sys.exit(main())
