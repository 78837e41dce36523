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
from sanm_common.errors import InputRejected
from sanm_common.ros_params import data_qos, node_params
from sanm_common.ros_spin import run
from sanm_common.wire import RawPublisher, subscribe
from sanm_msgs.msg import Disturbances as DisturbancesMsg
from geometry_msgs.msg import Vector3
from sanm_msgs.msg import QuadrotorCommand, RunStatus, SystemState

from .markers import body_markers
from .plant import Plant, PlantDiverged
from .run_config import PlantRunConfig, initial_condition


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
        self.n = self.plant.params.n
        # JIT-compile (or load from cache) the kernels now, not inside the first lockstep step
        self.plant.step(0.0, f0, M0)
        self.plant.reset(state0, 0.0)
        self.plant.hold(f0, M0)
        self.scenario = str(params.get("scenario", {}).get("name", "unnamed"))
        self.controller = "sanm" if params.get("sanm", {}).get("enabled", False) else "baseline"
        qos = data_qos(self.cfg.qos_depth)
        self.pub_clock = RawPublisher(self, Clock, "/clock", qos)
        self.pub_state = RawPublisher(self, SystemState, "/system_state", qos)
        self.pub_dist = RawPublisher(self, DisturbancesMsg, "/disturbances", qos)
        self.pub_status = self.create_publisher(RunStatus, "/run_status", qos)
        self.pub_odom0 = RawPublisher(self, Odometry, "/payload/odom", qos)
        self.pub_odom = [RawPublisher(self, Odometry, f"/quad{i + 1}/odom", qos) for i in range(self.n)]
        self.pub_markers = self.create_publisher(MarkerArray, "/sanm/markers", qos)
        # the per-step messages: built once, refilled every step
        self.m_clock = self.pub_clock.codec.new()
        self.m_state = self.pub_state.codec.new(cv.state_prototype(self.n))
        self.m_dist = self.pub_dist.codec.new(DisturbancesMsg(quad_force=[Vector3() for _ in range(self.n)],
                                                              quad_moment=[Vector3() for _ in range(self.n)]))
        self.m_odom0 = self.pub_odom0.codec.new(Odometry(child_frame_id="payload"))
        self.m_odom = [self.pub_odom[i].codec.new(Odometry(child_frame_id=f"quad{i + 1}")) for i in range(self.n)]
        for i in range(self.n):
            subscribe(self, QuadrotorCommand, f"/quad{i + 1}/command", lambda m, i=i: self._on_command(i, m), qos)
        f0, M0 = self.plant.outputs()["command"]
        self.held_f, self.held_M = f0.copy(), M0.copy()   # last valid command per vehicle
        self.k = 0
        self.n_steps = int(round(self.cfg.duration / self.cfg.period))
        self.got: dict[int, QuadrotorCommand] = {}
        self.rejected = 0
        self.done = False
        self.t_done = None
        self.failed = False
        self.message = ""
        self.t_wall0 = None
        self.t_progress = time.monotonic()
        self.t_sent = 0.0
        self.started = False
        self._ready_at: float | None = None     # [s wall] when the graph was first complete
        self.rng = np.random.default_rng(self.cfg.rt_seed)
        self.delayed: deque = deque()
        # realtime: step of each vehicle's held command, and per step the age of the oldest
        # held command [steps] (reported at the end: how far the ground station lags)
        self.cmd_step = np.full(self.n, -1, dtype=np.int64)
        self.cmd_age: list[int] = []
        if self.cfg.mode == "lockstep":
            self.create_timer(self.cfg.resend_period / 4.0, self._lockstep_watchdog)
        else:
            self.create_timer(self.cfg.period, self._realtime_tick)
        self.get_logger().info(f"scenario '{self.scenario}' ({self.controller}), n = {self.n}, "
                               f"{self.cfg.mode} at {1.0 / self.cfg.period:.0f} Hz, {self.n_steps} steps")

    # -- publishing --------------------------------------------------------
    def _publish_step(self) -> None:
        out = self.plant.outputs()
        st = self.plant.state
        t = self.plant.t
        s = {"t": t, "step": self.k, "x0": st.x0, "v0": st.v0, "R0": st.R0, "W0": st.W0,
             "q": st.q, "w": st.w, "T": out["tensions"], "xq": out["quad_positions"],
             "vq": out["quad_velocities"], "R": st.R, "W": st.W}
        cv.set_stamp(self.m_clock.clock, t)
        self.pub_clock.publish(self.m_clock)
        msg = cv.fill_state(self.m_state, s)
        msg.min_tension = float(out["min_tension_step"])
        msg.slack = bool(out["slack"])
        self.pub_state.publish(msg)
        d = out["disturbances"]
        dm = self.m_dist
        dm.header, dm.step = msg.header, self.k
        cv.set_vec(dm.payload_force, d.payload_force)
        cv.set_vec(dm.payload_moment, d.payload_moment)
        cv.set_vecs(dm.quad_force, d.quad_force)
        cv.set_vecs(dm.quad_moment, d.quad_moment)
        cv.set_vec(dm.phi_x, d.phi_x)
        cv.set_vec(dm.phi_r, d.phi_r)
        self.pub_dist.publish(dm)
        self._publish_odometry(msg, st, payload=bool(
            self.cfg.odometry_decimation and self.k % self.cfg.odometry_decimation == 0))
        if self.cfg.marker_decimation and self.k % self.cfg.marker_decimation == 0:
            self.pub_markers.publish(body_markers(msg.header, st.x0, st.R0, self.plant.params.rho,
                                                  out["quad_positions"], st.R))
        if self.k % self.cfg.status_decimation == 0:
            self._publish_status(RunStatus.STATE_RUNNING, out)
        self.t_sent = time.monotonic()

    def _publish_odometry(self, msg, st, payload: bool) -> None:
        """nav_msgs/Odometry: pose in the world frame, twist in the child (body) frame."""
        if payload:
            o = self.m_odom0
            o.header = msg.header
            o.pose.pose = msg.payload_pose
            cv.set_vec(o.twist.twist.linear, st.R0.T @ st.v0)
            o.twist.twist.angular = msg.payload_twist.angular
            self.pub_odom0.publish(o)
        for i, qs in enumerate(msg.quadrotors):
            o = self.m_odom[i]
            o.header = msg.header
            o.pose.pose.position = qs.position
            o.pose.pose.orientation = qs.orientation
            cv.set_vec(o.twist.twist.linear, st.R[i].T @ cv.arr(qs.velocity))
            o.twist.twist.angular = qs.angular_velocity
            self.pub_odom[i].publish(o)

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
    def _validate(self, i: int, m: QuadrotorCommand) -> bool:
        vals = [m.thrust, m.moment.x, m.moment.y, m.moment.z]
        if m.vehicle_id != i + 1:
            why = f"vehicle_id {m.vehicle_id} on /quad{i + 1}/command"
        elif not np.all(np.isfinite(vals)):
            why = "non-finite thrust/moment"
        else:
            return True
        self.rejected += 1
        self.get_logger().warning(f"rejected command for quad{i + 1} at step {m.step}: {why}; "
                                  "holding its last valid command")
        return False

    def _accept(self, i: int, m: QuadrotorCommand) -> None:
        if self._validate(i, m):
            self.held_f[i] = m.thrust
            self.held_M[i] = cv.arr(m.moment)
            self.cmd_step[i] = max(self.cmd_step[i], int(m.step))

    def _on_command(self, i: int, m: QuadrotorCommand) -> None:
        if self.done:
            return
        if self.cfg.mode == "realtime":
            if self.rng.random() < self.cfg.rt_loss[i]:
                return
            self.delayed.append((time.monotonic() + self.cfg.rt_latency[i], i, m))
            return
        if m.step != self.k or i in self.got:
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
        if self.k >= self.n_steps:
            self._publish_step()
            self._finish(failed=False, message=f"completed {self.k} steps ({self.plant.t:.3f} s)"
                         + self._age_summary())
            return
        self._publish_step()

    def _age_summary(self) -> str:
        """Realtime mode: how old the held commands were (0 = the current step's)."""
        if self.cfg.mode != "realtime":
            return ""
        if not self.cmd_age:
            return "; no command from every vehicle arrived"
        a = np.asarray(self.cmd_age)
        return (f"; held command age median {np.median(a):.0f}, max {a.max()} steps "
                f"({np.mean(a <= 1):.0%} of steps within 1)")

    def _begin(self) -> None:
        self.started = True
        self.t_wall0 = time.monotonic()
        self.t_progress = self.t_wall0
        self._publish_step()

    def _ready_to_start(self) -> bool:
        """Every expected consumer is there: ``sim.min_state_subscribers`` on
        /system_state and, with ``sim.wait_for_vehicles``, one on each /quad<i>/odom."""
        if self.pub_state.get_subscription_count() < self.cfg.min_state_subscribers:
            return False
        return not self.cfg.wait_for_vehicles or all(p.get_subscription_count() >= 1 for p in self.pub_odom)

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
                missing = [f"/quad{i + 1}/odom" for i, p in enumerate(self.pub_odom)
                           if self.cfg.wait_for_vehicles and p.get_subscription_count() < 1]
                self._finish(True, f"graph incomplete after {self.cfg.startup_timeout} s: "
                                   f"{self.pub_state.get_subscription_count()} of "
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
        if np.all(self.cmd_step >= 0):
            self.cmd_age.append(int(self.k - self.cmd_step.min()))
        self._advance()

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
