"""cable_sim node: the plant (payload + n cables + n quadrotors) on ROS 2.

Publishes ``/clock`` (it is the graph's clock), ``/system_state``,
``/disturbances`` (ground truth), ``/run_status``, ``/quad<i>/odom`` and,
decimated, ``/payload/odom`` and ``/sanm/markers`` (cable_sim/step_messages.py);
subscribes ``/quad<i>/command`` (sanm_msgs/QuadrotorCommand), i = 1..n.
When to step and with which commands (lockstep or realtime, latency and loss,
validation and hold, statistics) is :mod:`cable_sim.scheduler`, ROS-free.

A lockstep step whose cables are all taut is one compiled call on the commands' bytes
(:func:`cable_sim.node_kernel.node_step`: the hold, the period, the messages' buffers,
the limits); the readable path (the scheduler's hold, Plant.step, the fill, the check)
takes the rest - a cable event or a slack cable, a command on another vehicle's topic,
real time, an actuator delay, numba off, or :data:`WIRE` False - and every line
(tests/cable_sim/test_plant_node_wire.py holds the two byte for byte).

One run, one configuration (:mod:`sanm_common.run_params`): before step 0 the plant
waits for the parameters (/sanm/node_params) of every member it knows of - each whose
beacon it saw, each /system_state subscriber of the run, each vehicle it waits for -
and compares them; when keys that must agree differ, it refuses the run: FAILED on
/run_status with one line naming the keys and the nodes, so every node ends, and the
bag says why. A member whose parameters come after the start and differ ends the run
the same way.
"""
from __future__ import annotations

import sys
import time

import numpy as np
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter

from sanm_common import liveliness, members, run_params, topics
from sanm_common.errors import InputRejected
from sanm_common.jit import COMPILED
from sanm_common.ros_params import data_qos, node_params
from sanm_common.ready import Ready
from sanm_common.ros_spin import run
from sanm_common.wire import subscribe
from sanm_msgs.msg import QuadrotorCommand, RunStatus

from . import node_kernel as nk
from . import scheduler as sch
from .limits import LimitMonitor, RunLimits, reference_of
from .plant import Plant, PlantDiverged
from .run_config import PlantRunConfig, initial_condition
from .state import OV0, OX0
from .node_kernel import node_step
from .step_messages import StepMessages

#: the plant node steps in one compiled call (cable_sim.node_kernel.node_step) where it can;
#: False: the readable path always (tests and bench/bench_nodes.py compare the two)
WIRE = True
COMMAND_FLOATS = {"thrust": "thrust", "moment": "moment"}
COMMAND_SCALARS = {"step": "step", "vehicle_id": "vehicle_id"}


def _scratch(x):
    """A copy of what a kernel may write in ``x`` (tuples of arrays, nested), of the same
    numba types: writable arrays copied, read-only ones (never written) as they are."""
    if isinstance(x, tuple):
        return tuple(_scratch(v) for v in x)
    if isinstance(x, np.ndarray) and x.flags.writeable:
        return x.copy()
    return x


def _command(view: tuple) -> dict:
    """A command's (view, index, (step, vehicle_id)) as the readable path's dict."""
    values, at, (step, vid) = view
    return {"thrust": float(values[at[0]]), "moment": values[at[1:4]].copy(), "step": step, "vehicle_id": vid}



class PlantNode(Node):
    def __init__(self, **kwargs):
        super().__init__("cable_sim", automatically_declare_parameters_from_overrides=True,
                         allow_undeclared_parameters=True, **kwargs)
        # the plant *is* the clock: it never follows /clock itself
        self.set_parameters([Parameter("use_sim_time", value=False)])
        params = self.params = node_params(self)
        run_params.controller_choice(params)     # a bad controller choice: refused before anything is built
        cfg = self.cfg = PlantRunConfig.from_params(params)
        state0, f0, M0 = initial_condition(params)
        self.plant = Plant.from_config(params, state=state0, t=0.0, control_period=cfg.period)
        n = self.n = self.plant.params.n
        # the run's limits (collision, max tension, thrust saturation: cable_sim.limits)
        self.limits = LimitMonitor(RunLimits.from_dict(params["plant"]), n, cfg.period, reference_of(params))
        # JIT-compile (or load from cache) the kernels now, not inside the first lockstep step
        self.plant.step(0.0, f0, M0)
        self.plant.reset(state0, 0.0)
        self.plant.hold(f0, M0)
        # the writers durable (a late recorder gets their history: data_qos), the readers not
        msgs = self.msgs = StepMessages(self, self.plant, cfg, data_qos(cfg.qos_depth), params)
        qos = data_qos(cfg.qos_depth, durable=False)
        # the logger is looked up per line: tests capture it after construction
        self.sched = sch.Scheduler(cfg, *self.plant.outputs()["command"], time.monotonic(),
                                   warn=lambda line: self.get_logger().warning(line))
        # a lockstep step in one compiled call (cable_sim.node_kernel), or the readable path
        self.wire = self._wire_arguments()
        for i in range(n):
            on = (lambda v, i=i: self._on_command_wire(i, v)) if self.wire else (lambda m, i=i: self._on_command(i, m))
            subscribe(self, QuadrotorCommand, topics.quad_command(i + 1), on, qos,
                      floats=COMMAND_FLOATS, scalars=COMMAND_SCALARS, view=self.wire is not None)
        # the run's owner watches every other node: one that goes silent ends the run
        self.beacon = None
        self.seen: set[str] = set()           # the members whose beacon was seen (the start-up wait names the rest)
        self.members: dict = {}               # name -> (start, token) of the member of that name
        if cfg.liveliness_lease > 0:
            self.beacon = liveliness.beacon(self, cfg.liveliness_lease)
            msgs.token = self.beacon.token
            self._watch = liveliness.watch(self, liveliness.run_nodes(n), cfg.liveliness_lease,
                                           self._on_node_gone,
                                           grace=lambda: liveliness.RUN_GRACE if self.sched.started
                                           else liveliness.START_GRACE,
                                           on_second=lambda _name, line: self.get_logger().warning(line),
                                           seen=self.seen, members=self.members)
        # every member's parameters (sanm_common.run_params): compared before step 0, and
        # as they come after it
        self.node_params_pub, self.config = run_params.announce(self, params)
        self.configs = run_params.Collector(self, self._on_config)
        self.compared: set[str] = set()       # the members whose parameters were compared
        self.create_timer(cfg.resend_period / 4.0 if self.sched.lockstep else cfg.period, self._on_timer)
        self.ready = Ready(self, params, self.beacon, vehicle=f"1-{n}" if n > 1 else "1")     # its one line once it joined
        told = f" (told {self.config.controller})" if self.config.controller else ""
        self.get_logger().info(f"scenario '{msgs.scenario}'{told}, n = {n}, "
                               f"{cfg.mode} at {1.0 / cfg.period:.0f} Hz, {self.sched.n_steps} steps")

    # the scheduler's state, as the tests and sanm_bringup read it (the rest: self.sched)
    k = property(lambda self: self.sched.k)
    done = property(lambda self: self.sched.done)
    failed = property(lambda self: self.sched.failed)
    message = property(lambda self: self.sched.message)

    def _publish_step(self) -> dict:
        out = self.msgs.publish(self.sched.k)
        self._status_and_sent(out)
        return out

    def _status_and_sent(self, out: dict | None = None) -> None:
        s = self.sched
        if s.k % self.cfg.status_decimation == 0:
            self._publish_status(RunStatus.STATE_RUNNING, out)
        s.t_sent = time.monotonic()

    def _publish_status(self, state: int, out: dict | None = None) -> None:
        s = self.sched
        self.msgs.status(s.k, state, s.real_time_factor(time.monotonic(), self.plant.t),
                        s.hold.rejected, s.message, out)

    def _on_command(self, i: int, m: dict) -> None:
        s = self.sched
        if not s.lockstep:
            s.send(i, m, time.monotonic())
        elif s.offer(i, m):       # the last command of step k: integrate it
            self._advance()

    # -- the compiled step (cable_sim.node_kernel) ------------------------------------
    def _wire_arguments(self) -> dict | None:
        """node_step's fixed arguments, or None: the readable path (the module flag
        :data:`WIRE`, numba off, real time, an actuator delay, or a compiled part off)."""
        s, msgs = self.sched, self.msgs
        fill, limits = msgs.wire_arguments(), self.limits.kernel_args()
        if not (WIRE and COMPILED and s.lockstep and s.actuator is None and fill is not None
                and limits is not None):
            return None
        n, h, pl = self.n, s.hold, self.plant
        hold = (h.f, h.M, h.step, np.zeros(n), np.zeros((n, 3)), np.zeros(n, np.int64))    # HoldArrays' fields
        w = {"hold": hold, "at": np.zeros((n, 4), np.int64), "index": [None] * n, "io": np.zeros(1, np.int64),
             "period": (pl.params.physics_dt, pl.substeps, np.array(pl.params.thrust_range, dtype=float)),
             "fill": fill, "taut": np.ones(n, bool)}
        self._warm_up_wire(w)
        return w

    def _warm_up_wire(self, w: dict) -> None:
        """node_step compiled (or loaded) now, not at the run's first step: on copies of
        every array it writes, of the types a step gives it (nothing of the node changes)."""
        pl = self.plant
        p = pl.period_arrays()
        if p is None:
            return
        deep = _scratch
        (ints, R_ix, d, imp), scatter = w["fill"]
        tab, dist = pl.next_period_table()
        view = np.frombuffer(bytes(64), np.float64)                 # read only, as a command's bytes' view
        node_step((tuple(view for _ in range(self.n)), np.zeros((self.n, 4), np.int64), 0, 1.0, 1.0),
                  deep(w["hold"]), (deep(tuple(p)), tab, *w["period"]), (ints.copy(), R_ix, d, imp, dist, *deep(scatter)),
                  deep(self.limits.kernel_args()), np.zeros(1, np.int64))

    def _on_command_wire(self, i: int, view: tuple) -> None:
        """Vehicle ``i``'s command as (float64 view, its fields' elements, (step, vehicle_id))."""
        if self.sched.take(i, view[2][0], view):
            self._advance_wire()

    def _advance_wire(self) -> None:
        s, pl, w = self.sched, self.plant, self.wire
        got = s.got
        cmds = [got[i] for i in range(self.n)]
        got.clear()
        p = pl.period_arrays()
        if p is None or any(c[2][1] != i + 1 for i, c in enumerate(cmds)):
            # a cable slack, or a command on another vehicle's topic: the readable step
            for i, c in enumerate(cmds):
                s.hold.accept(i, _command(c))
            self._advance()
            return
        at, index = w["at"], w["index"]
        for i, c in enumerate(cmds):
            if c[1] is not index[i]:           # (a layout read before: the same index object)
                index[i] = c[1]
                at[i] = c[1]
        h, nsub, rng = w["period"]
        tab, dist = pl.next_period_table()
        ns = int(round((pl.t + nsub * h) * 1e9))     # the period's end, as Plant.step computes it
        (ints, R_ix, d, imp), scatter = w["fill"]
        ints[0], ints[1] = ns // 1_000_000_000, ns % 1_000_000_000
        hold, io = w["hold"], w["io"]
        code = node_step((tuple(c[0] for c in cmds), at, s.k, s.hold.max_thrust, s.hold.max_moment), hold,
                         (tuple(p), tab, h, nsub, rng), (ints, R_ix, d, imp, dist, *scatter), self.limits.kernel_args(), io)
        if io[0]:
            self._rejected(cmds, hold[5], int(io[0]))
        if code in (nk.EVENT, nk.NON_FINITE):
            self._advance()                    # the hold took the commands: Plant.step takes the period
            return
        pl.end_periods(p)
        last = s.stepped(time.monotonic(), time.perf_counter())
        if code == nk.NO_FIT:
            out = self._publish_step()
            hit = self.limits.check(out, s.hold.f, pl.t, pl.state_view[OX0:OV0])
        else:
            self.msgs.send(s.k, int(ints[0]), int(ints[1]), pl.state_view, self.msgs.source, p.xq, w["taut"])
            self._status_and_sent()
            hit = None if code == nk.DONE else self.limits.readable_check(pl.outputs_view(), s.hold.f, pl.t,
                                                                          pl.state_view[OX0:OV0])
        self._after_step(hit, last)

    def _rejected(self, cmds: list, flags, count: int) -> None:
        """The lines of the commands node_step rejected (the readable hold's, from the same values)."""
        hold = self.sched.hold
        hold.rejected += count
        for i, c in enumerate(cmds):
            if flags[i]:
                m = _command(c)
                hold.warn(hold.rejected_line(i, m, hold.reason(i, m) or "rejected"))

    def _advance(self) -> None:
        s, pl = self.sched, self.plant
        try:
            f, M = s.applied(time.monotonic())
            pl.step(pl.t, f, M)
        except (InputRejected, PlantDiverged) as exc:
            self._finish(True, f"step {s.k}: {exc}" + s.end_clause(False))
            return
        last = s.stepped(time.monotonic(), time.perf_counter())
        # x0 [m, world] from the flat state itself (Plant.state would build a whole copy)
        self._after_step(self.limits.check(self._publish_step(), f, pl.t, pl.state_view[OX0:OV0]), last)

    def _after_step(self, hit, last: bool) -> None:
        """A limit passed, or the run's last step: the run ends."""
        s, pl = self.sched, self.plant
        if hit is not None:
            self._finish(True, f"step {s.k}: {hit.kind} at t = {pl.t:.4f} s: {hit.detail}" + s.end_clause(False))
            return
        if last:
            self._finish(False, f"completed {s.k} steps ({pl.t:.3f} s)" + s.end_clause(True)
                         + f"; invariants: max ||q_i|-1| {pl.max_q_error:.1e}, "
                           f"max |R^T R - I| {pl.max_R_error:.1e}")

    def _on_timer(self) -> None:
        s = self.sched
        now = time.monotonic()
        if s.done:
            if s.repeat_final(now):
                self._publish_status(RunStatus.STATE_FAILED if s.failed else RunStatus.STATE_DONE)
            return
        if s.started:
            act = s.tick(now)
        else:
            # (a plant whose role another holds never starts: its beacon finds it out first)
            ready = self.msgs.ready() and (self.beacon is None or self.beacon.admitted())
            ready = ready and self._parameters_agree()
            if s.done:
                return        # refused
            act = s.start_up(now, ready)
        if act == sch.PUBLISH:
            self._publish_step()      # step 0, or a resend: lost during discovery? the graph answers repeats
        elif act == sch.STEP:
            self._advance()
        elif act == sch.STALLED:
            self._finish(True, s.timeout_message(self.plant.t))
        elif act == sch.INCOMPLETE:
            self._finish(True, self._incomplete())

    def _takers(self, topic: str) -> list[str]:
        return sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                       for i in self.get_subscriptions_info_by_topic(topic)})

    # -- one run, one configuration (sanm_common.run_params) -----------------
    def _expected(self) -> set[str]:
        """The members whose parameters the start waits for: each whose beacon was seen,
        each member among the /system_state subscribers, each vehicle waited for."""
        known = set(liveliness.run_nodes(self.n))
        out = {m for m in self.seen if m in known}
        out |= {m for m in self._takers(topics.SYSTEM_STATE) if m in known}
        if self.cfg.wait_for_vehicles:
            out |= {f"/quad{i}/attitude_controller" for i in range(1, self.n + 1)}
        return out

    def _run_configs(self) -> dict:
        tokens = {name: m[1] for name, m in self.members.items()}
        return {**self.configs.configs(tokens), self.config.node: self.config}

    def _missing_configs(self) -> list[str]:
        have = self._run_configs()
        return sorted((m for m in self._expected() if m not in have), key=run_params.node_order)

    def _parameters_agree(self) -> bool:
        """Before step 0, the graph otherwise complete: True once every expected member's
        parameters are in and agree; False while some are missing; on a disagreement the run
        is refused (finished FAILED with the line) and False."""
        if self._missing_configs():
            return False
        configs = self._run_configs()
        diffs = run_params.differences(configs)
        if diffs:
            self._finish(True, "refused to start the run: " + run_params.refusal(diffs))
            return False
        if set(configs) != self.compared:
            self.compared = set(configs)
            controller, scenario = run_params.summary(configs)
            if controller:
                self.msgs.controller = controller
            self.get_logger().info(f"the parameters of {len(configs)} node{'s' if len(configs) != 1 else ''} agree "
                                   f"(scenario '{scenario}', "
                                   f"controller {controller or 'unknown'}"
                                   + (f", as {run_params.RUNNER} runs it" if run_params.RUNNER in configs else "")
                                   + ")")
        return True

    def _on_config(self, cfg) -> None:
        """A member's parameters after step 0 (before it the timer compares them): they
        must agree with the others', or the run ends FAILED."""
        s = self.sched
        if not s.started or s.done or run_params.role_of(cfg.node) is None:
            return
        configs = self._run_configs()
        if cfg.node not in configs or configs[cfg.node] is not cfg:
            return                 # not the member of that name (a second graph's)
        diffs = run_params.differences(configs)
        if diffs:
            self._finish(True, f"step {s.k}: the parameters of {cfg.node}, come after the start: "
                               + run_params.refusal(diffs) + s.end_clause(False))
        else:
            self.compared.add(cfg.node)

    def _incomplete(self) -> str:
        """Who is missing, by role and vehicle, for the start-up timeout line."""
        cfg, msgs = self.cfg, self.msgs
        takers = self._takers
        subs = takers(topics.SYSTEM_STATE)
        # (the recorder takes every odometry too: a vehicle counts when its own controller does)
        no_odom = [i for i in range(1, self.n + 1) if cfg.wait_for_vehicles
                   and f"/quad{i}/attitude_controller" not in takers(topics.quad_odom(i))]
        never = [m for m in liveliness.run_nodes(self.n, recorder=cfg.min_state_subscribers >= 3) if m not in self.seen]
        line = members.graph_incomplete(cfg.startup_timeout, msgs.o_state.get_subscription_count(), subs,
                                        cfg.min_state_subscribers, no_odom, never, liveliness.peers(self))
        quiet = [m for m in self._missing_configs() if m not in never]
        if quiet and not no_odom and msgs.ready():
            line += (f"; no parameters ({topics.NODE_PARAMS}) from {members.roles(quiet)} "
                     "(a node of an earlier revision, or its messages lost)")
        return line

    def _on_node_gone(self, name: str, verb: str, detail: str) -> None:
        if not self.sched.done:
            self._finish(True, self.sched.gone_message(name, self.plant.t, verb, detail))

    def _finish(self, failed: bool, message: str) -> None:
        self.sched.finish(failed, message, time.monotonic())
        (self.get_logger().error if failed else self.get_logger().info)(message)
        self._publish_status(RunStatus.STATE_FAILED if failed else RunStatus.STATE_DONE)

    # -- end of the process (sanm_common.ros_spin) ---------------------------
    def leave(self, why: str) -> None:
        """The process leaves before the run's end (a signal, its launcher gone): the run
        ends FAILED with that reason, said on /run_status (a plant whose role was taken
        says nothing: it never was the run's)."""
        if self.sched.done or (self.beacon is not None and self.beacon.displaced):
            return
        self._finish(True, self.sched.stopped_message(f"{self.get_name()} {why}", self.plant.t))
        try:
            self.msgs.pub_status.wait_for_all_acked(Duration(seconds=liveliness.ACK_WAIT))
        except Exception:
            pass

    def finished(self) -> bool:
        """Done, and ``sim.linger`` s passed so the final status reached the recorder."""
        return self.sched.finished(time.monotonic())

    def close(self) -> int:
        """Exit code: 0 when the run completed."""
        return self.sched.exit_code()


def main(args=None) -> int:
    return run(PlantNode, "cable_sim")


if __name__ == "__main__":
    sys.exit(main())
