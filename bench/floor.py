"""The graph's transport floor: a bare-bytes copy of its lockstep pattern.

Every node of the graph has a stand-in here with the node's name and
namespace, the same subscriptions (raw, same QoS) and the same publications
(same types and topics, the same payload sizes: the bytes of
:mod:`sanm_common.prototypes`' shapes, as the real nodes send), joined by step
the way the node joins them and driven by the project's drive loop
(:mod:`sanm_common.ros_spin`). The callbacks only read the step of what
arrived and forward bytes: no decoding, no math, no bag. What a lockstep step
costs here is what rclpy + Fast DDS + the executor cost for this pattern in
this process layout; ``bench/bench_graph.py`` sets the real graph's step
against it (``graph_floor_ms_<layout>``).

    python bench/floor.py <parts...> --ros-args --params-file ...

Parts as for :mod:`sanm_bringup.orchestration.container`. The plant's stand-in starts when
the graph is connected (``sim.min_state_subscribers`` and, with
``sim.wait_for_vehicles``, every /quad<i>/odom), runs ``sim.duration`` and
prints ``floor step wall median <x> ms`` (after the first fifth), publishes a
DONE /run_status like the plant, and ends after ``sim.linger``.
"""
from __future__ import annotations


import struct
import sys
from pathlib import Path
import time

import numpy as np
from rclpy.node import Node

from sanm_common import prototypes as proto
from sanm_common import topics
from sanm_common.cdr import Layout
from sanm_common.lockstep import StepJoin
from sanm_common.ros_params import data_qos, node_params
from sanm_common.sim import SimClock
from sanm_common.wire import type_name

from sanm_bringup.orchestration.container import expand

_STAMP = struct.Struct("<iI")
_STEP = struct.Struct("<Q")


class _Out:
    """One publication: fixed bytes of the real shape; step and stamp written per step."""

    def __init__(self, node, cls, topic, qos, prototype, every: int = 1):
        lay = Layout.of(type_name(cls), prototype)
        self.buf = lay.new_buffer()
        self.pub = node.create_publisher(cls, topic, qos)
        paths = {lf.path for lf in lay.leaves}
        self.step_at = lay.leaf("step").offset if "step" in paths else None
        self.stamp_at = (lay.leaf("header.stamp.sec").offset if "header.stamp.sec" in paths
                         else lay.leaf("clock.sec").offset if "clock.sec" in paths else None)
        self.every = every

    def send(self, k: int, dt: float) -> None:
        if not self.every or k % self.every:
            return
        if self.step_at is not None:
            _STEP.pack_into(self.buf, self.step_at, k)
        if self.stamp_at is not None:
            ns = int(round(k * dt * 1e9))
            _STAMP.pack_into(self.buf, self.stamp_at, ns // 1_000_000_000, ns % 1_000_000_000)
        self.pub.publish(bytes(self.buf))


def _step_reader(cls, prototype, dt: float):
    """raw -> step: the ``step`` field, or the stamp / dt for types without one (Odometry)."""
    lay = Layout.of(type_name(cls), prototype)
    paths = {lf.path for lf in lay.leaves}
    if "step" in paths:
        at = lay.leaf("step").offset
        return lambda raw: _STEP.unpack_from(raw, at)[0]
    at = lay.leaf("header.stamp.sec").offset
    return lambda raw: int(round((lambda s: s[0] + s[1] * 1e-9)(_STAMP.unpack_from(raw, at)) / dt))


class FloorNode(Node):
    """Stand-in of one node (module docstring). ``inputs``: [(cls, topic, prototype, shift)]
    - a message of step s counts for step s + shift; ``outputs``: [_Out] sent for step
    k + ``out_shift`` once every input of step k arrived, joined by the real nodes'
    :class:`sanm_common.lockstep.StepJoin`: with ``answer_repeats`` an input of the step
    last answered (the plant's resend while the graph discovers itself: the first answer
    may have gone out before its subscriber was matched) sends its outputs again; older
    steps are dropped."""

    def __init__(self, name: str, params: dict, inputs, make_outputs, out_shift: int = 0,
                 answer_repeats: bool = True, **kwargs):
        super().__init__(name, automatically_declare_parameters_from_overrides=True,
                         allow_undeclared_parameters=True, **kwargs)
        self.p = params or node_params(self)
        sim = self.p["sim"]
        self.dt = SimClock.from_params(self.p).dt
        self.qos = data_qos(int(sim["qos_depth"]))
        self.outputs = make_outputs(self)
        keys = range(len(inputs))
        if answer_repeats:      # the answer (the step to send) is cached and sent again on a repeat
            self.join = StepJoin(keys, lambda step, _in: step + out_shift, self.fire)
        else:                   # sent once: nothing cached to answer a repeat with
            self.join = StepJoin(keys, lambda step, _in: self.fire(step + out_shift), None)
        for j, (cls, topic, prototype, shift) in enumerate(inputs):
            read = _step_reader(cls, prototype, self.dt)
            # inputs VOLATILE as the real nodes' are (data_qos: the writers and the recorder durable)
            self.create_subscription(cls, topic, lambda raw, r=read, s=shift, j=j: self._on(j, r(raw) + s),
                                     data_qos(int(sim["qos_depth"]), durable=False), raw=True)

    def _on(self, j: int, step: int) -> None:
        self.join.offer(j, step, None)

    def fire(self, k: int) -> None:
        for o in self.outputs:
            o.send(k, self.dt)


class FloorPlant(FloorNode):
    """The plant's stand-in: waits for the graph, then sends step k+1 once all n commands of k arrived."""

    def __init__(self, params: dict, **kwargs):
        from rosgraph_msgs.msg import Clock
        from nav_msgs.msg import Odometry
        from visualization_msgs.msg import MarkerArray
        from sanm_msgs.msg import Disturbances, QuadrotorCommand, RunStatus, SystemState

        n = int(params["plant"]["n"])
        sim = params["sim"]
        dec = topics.Decimations.from_sim(sim)

        def outputs(node):
            q = node.qos
            from cable_sim.markers import PATH_POINTS
            from cable_sim.markers import prototype as markers_prototype
            from cable_sim.tf_frames import prototype as tf_prototype
            from tf2_msgs.msg import TFMessage
            # the shape depends on n (and the reference path's length) only
            markers = markers_prototype(np.zeros((n, 3)), np.zeros((PATH_POINTS, 3)))
            # the plant node's order: the controllers' inputs, then what only the recorder takes
            outs = [_Out(node, SystemState, topics.SYSTEM_STATE, q, proto.system_state(n))]
            outs += [_Out(node, Odometry, topics.quad_odom(i + 1), q, proto.odometry(f"quad{i + 1}"))
                     for i in range(n)]
            outs += [_Out(node, Disturbances, topics.DISTURBANCES, q, proto.disturbances(n)),
                     _Out(node, Clock, topics.CLOCK, q, proto.clock(), dec.clock),
                     _Out(node, Odometry, topics.PAYLOAD_ODOM, q, proto.odometry("payload"),
                          dec.odometry),
                     _Out(node, TFMessage, topics.TF, q, tf_prototype(n), dec.odometry),
                     _Out(node, MarkerArray, topics.MARKERS, q, markers, dec.marker),
                     _Out(node, RunStatus, topics.RUN_STATUS, q, _status_prototype(), int(sim["status_decimation"]))]
            node.o_state, node.o_odoms = outs[0], outs[1:1 + n]
            node.o_status = outs[-1]
            return outs
        inputs = [(QuadrotorCommand, topics.quad_command(i + 1), proto.command(i + 1), 0) for i in range(n)]
        # (a repeated command does not step the plant again)
        super().__init__("cable_sim", params, inputs, outputs, out_shift=1, answer_repeats=False, **kwargs)
        self.RunStatus = RunStatus
        # the plant's own start-up, resend and timeout rules (cable_sim.scheduler), on a timer
        # of the plant's period; the commands are only counted (FloorNode joins them)
        from cable_sim.run_config import PlantRunConfig
        from cable_sim import scheduler as sch
        self.sch = sch
        cfg = PlantRunConfig.from_params(params)
        self.sched = sch.Scheduler(cfg, np.zeros(n), np.zeros((n, 3)), time.monotonic())
        self.create_timer(cfg.resend_period / 4.0, self._watch)

    def _ready(self) -> bool:
        cfg = self.sched.cfg
        return self.o_state.pub.get_subscription_count() >= cfg.min_state_subscribers and (
            not cfg.wait_for_vehicles or all(o.pub.get_subscription_count() >= 1 for o in self.o_odoms))

    def _watch(self) -> None:
        s, sch, now = self.sched, self.sch, time.monotonic()
        if s.done:
            return
        act = s.tick(now) if s.started else s.start_up(now, self._ready())
        if act == sch.PUBLISH:        # step 0, or a resend of step k (the stand-ins answer it again)
            self._send(s.k)
        elif act == sch.STALLED:
            self._end(f"floor stalled: no step after {s.k} for {s.cfg.lockstep_timeout:g} s")
        elif act == sch.INCOMPLETE:
            subs = {o.pub.topic_name: o.pub.get_subscription_count() for o in [self.o_state, *self.o_odoms]}
            self._end(f"floor did not start: subscribers after {s.cfg.startup_timeout:g} s: {subs}")

    def _send(self, k: int) -> None:
        super().fire(k)
        self.sched.t_sent = time.monotonic()

    def _end(self, msg: str, state: int | None = None) -> None:
        """The run's end: completed with its final ``state`` published, or (None) failed."""
        (self.get_logger().error if state is None else self.get_logger().info)(msg)
        print(msg, flush=True)
        self.sched.finish(state is None, msg, time.monotonic())
        if state is not None:
            self.o_status.pub.publish(self.RunStatus(step=self.sched.k, state=state, message=msg))

    def fire(self, k: int) -> None:
        """All commands of step k - 1 arrived: step k."""
        s = self.sched
        if s.done:
            return
        last = s.stepped(time.monotonic(), time.perf_counter())
        self._send(k)
        if last:
            w = s.step_walls.values()
            d = np.diff(w[len(w) // 5:])
            self._end(f"floor step wall median {1e3 * np.median(d):.4f} ms, p99 {1e3 * np.percentile(d, 99):.4f} ms",
                      self.RunStatus.STATE_DONE)

    def finished(self) -> bool:
        return self.sched.finished(time.monotonic())


def _status_prototype():
    from sanm_msgs.msg import RunStatus
    return RunStatus(state=RunStatus.STATE_RUNNING, scenario="group_a", controller="baseline",
                     message="")


def make_floor(kind: str, vid: int | None, params: dict, **kwargs):
    """The stand-in of one node kind (``container`` part names)."""
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from sanm_msgs.msg import (CableSetpoints, PayloadWrenchCommand, QuadrotorCommand, RunStatus,
                               SanmDiagnostics, SystemState, VehicleSetpoint)
    n = int(params["plant"]["n"])
    sim = params["sim"]
    dec = topics.Decimations.from_sim(sim)
    if kind == "plant":
        return FloorPlant(params, **kwargs)
    if kind == "payload_controller":
        from sanm_payload_controller.params import as_params
        sp = as_params(params).sanm

        def outs(node):
            return [_Out(node, PayloadWrenchCommand, topics.WRENCH_COMMAND, node.qos,
                         proto.wrench_command(n, bool(sp.enabled))),
                    _Out(node, SanmDiagnostics, topics.DIAGNOSTICS, node.qos, proto.diagnostics(sp.l, sp.r_x, sp.r_R),
                         dec.diagnostics),
                    _Out(node, WrenchStamped, topics.PAYLOAD_WRENCH, node.qos, proto.payload_wrench(),
                         dec.wrench)]
        node = FloorNode("payload_controller", params,
                         [(SystemState, topics.SYSTEM_STATE, proto.system_state(n), 0),
                          (CableSetpoints, topics.CABLE_SETPOINTS, proto.cable_setpoints(n), 1)], outs, **kwargs)
        node.join.offer(1, 0, None)   # step 0 has no previous cable errors (input 1: /cable_setpoints)
        return node
    if kind == "cable_controller":
        def outs(node):
            return ([_Out(node, VehicleSetpoint, topics.quad_cable_setpoint(i + 1), node.qos,
                          proto.vehicle_setpoint(i + 1))
                     for i in range(n)]
                    + [_Out(node, CableSetpoints, topics.CABLE_SETPOINTS, node.qos, proto.cable_setpoints(n))])
        return FloorNode("cable_controller", params,
                         [(SystemState, topics.SYSTEM_STATE, proto.system_state(n), 0),
                          (PayloadWrenchCommand, topics.WRENCH_COMMAND, proto.wrench_command(n, True), 0)],
                         outs, **kwargs)
    if kind == "attitude_controller":
        def outs(node):
            return [_Out(node, QuadrotorCommand, topics.COMMAND, node.qos, proto.command(vid))]
        return FloorNode("attitude_controller", params,
                         [(Odometry, topics.ODOM, proto.odometry(f"quad{vid}"), 0),
                          (VehicleSetpoint, topics.CABLE_SETPOINT, proto.vehicle_setpoint(vid), 0)],
                         outs, namespace=topics.vehicle_ns(vid), **kwargs)
    # recorder: every topic, raw, plus its own /run_status subscription (as the recorder has)
    node = FloorNode("recorder", params, [], lambda node: [], **kwargs)
    from rosbags.typesys import Stores  # noqa: F401  (the recorder imports rosbags too)
    for topic, type_name in topics.graph_topic_types(n).items():
        node.create_subscription(topics.msg_class(type_name), topic, lambda raw: None, data_qos(10000), raw=True)
    node.create_subscription(RunStatus, topics.RUN_STATUS, lambda m: None, 100)
    return node


def commands(layout: str, n: int, common: list[str], plant_args: list[str], recorder: bool):
    """The floor's processes in ``layout``: [(name, command, has_plant)], each the
    stand-in of the matching process of :func:`sanm_bringup.orchestration.layouts.processes`."""
    from sanm_bringup.orchestration.layouts import processes
    out = []
    for p in processes(layout, n, common, plant_args, [] if recorder else None):
        if p.executable == "container":
            parts = list(p.args)
        elif p.executable == "cable_sim_node":
            parts = ["plant"]
        elif p.executable == "attitude_controller":
            parts = [f"attitude_controller:{p.name.rsplit('_', 1)[1]}"]
        else:
            parts = [p.executable]
        out.append((p.name, [sys.executable, str(Path(__file__).resolve()), *parts, "--ros-args", *p.ros_args],
                    p.has_plant))
    return out


class FloorFailed(RuntimeError):
    """A floor run that did not complete (it did not start, or timed out)."""


def run_floor(scenario: str, layout: str, logdir, duration: float, recorder: bool = True,
              extra: dict | None = None, timeout: float = 600.0, rt_priority: int | None = None,
              progress=None, start_timeout: float | None = None) -> dict:
    """Run the floor of ``scenario`` in ``layout`` for ``duration`` s of steps; returns
    {"step_ms": median, "p99_ms": ...}. ``progress(step)`` is called every 0.1 s
    while the stand-in plant runs, with the last step its /run_status reported
    (benchmarks sample the processes' CPU with it, as with run_scenario's ``progress``).
    Raises :class:`FloorFailed` when it did not complete (``start_timeout`` [s wall]: the
    stand-in plant's startup_timeout)."""
    import re
    from sanm_bringup.orchestration.graph import ProcessGraph
    from sanm_bringup.orchestration.layouts import DEFAULT_RT_PRIORITY, rt_env
    from sanm_bringup.orchestration.run import Monitor, scenario_args

    extra = {**(extra or {}), "sim.duration": duration}
    if start_timeout is not None:
        extra["sim.startup_timeout"] = start_timeout       # (the stand-in plant's, as the plant's)
    common, plant, n = scenario_args(scenario, "baseline", recorder, extra)
    prio = DEFAULT_RT_PRIORITY if rt_priority is None else rt_priority   # as run_scenario's
    with ProcessGraph(logdir, env=rt_env(prio)) as g:       # as run_scenario starts the graph
        mon = Monitor(g.domain)
        try:
            procs = {name: (g.popen(cmd, name), has) for name, cmd, has in commands(layout, n, common, plant, recorder)}
            plant_p = next(mp for mp, has in procs.values() if has)
            t0 = time.monotonic()
            while plant_p.poll() is None and time.monotonic() - t0 < timeout:
                time.sleep(0.1)
                st = mon.last
                if progress is not None and st is not None and st.state == st.STATE_RUNNING:
                    progress(int(st.step))
            pat = re.compile(r"floor step wall median ([0-9.]+) ms, p99 ([0-9.]+) ms")
            for _ in range(20):          # the log may trail the process's exit by a moment
                text = plant_p.output()
                if pat.search(text):
                    break
                time.sleep(0.1)
        finally:
            mon.close()
    m = pat.search(text)
    if not m:
        raise FloorFailed(f"floor run failed ({layout}): {text[-800:]}")
    return {"step_ms": float(m.group(1)), "p99_ms": float(m.group(2))}


def main(argv=None) -> int:
    import rclpy
    from rclpy.utilities import remove_ros_args

    from sanm_common.ros_spin import init, run_nodes

    argv = list(sys.argv if argv is None else argv)
    parts = remove_ros_args(argv)[1:]
    try:
        init(args=argv)
    except Exception as exc:      # rcl's RCLError: a --params-file missing or not YAML
        from sanm_common.ros_spin import init_error
        print(f"{Path(argv[0]).stem if argv else 'container'}: {init_error(exc)}", file=sys.stderr)
        return 2
    probe = Node("sanm_floor_probe", automatically_declare_parameters_from_overrides=True,
                 allow_undeclared_parameters=True, start_parameter_services=False)
    params = node_params(probe)
    probe.destroy_node()
    nodes = expand(parts, int(params["plant"]["n"]))
    if not rclpy.ok():
        return 2
    return run_nodes([lambda k=k, v=v: make_floor(k, v, params) for k, v in nodes], "floor")


if __name__ == "__main__":
    sys.exit(main())
