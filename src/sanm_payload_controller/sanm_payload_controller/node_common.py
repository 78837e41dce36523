"""What the three ground-station nodes share (ROS side only).

A :class:`LockstepControllerNode` declares every parameter of the scenario
files, joins its inputs by control step (:class:`sanm_common.lockstep.StepJoin`),
takes the time step from the message stamps (simulation time), calls its
math object, and on :class:`InputRejected` logs one line and holds its last
valid output (status HOLD) instead of publishing NaN. The radio link (``link``
section, sanm_common.link) has its receiving ends here: a ground-station node acts on
the state its uplink end delivered (:class:`sanm_common.link.GroundStationUplink`), an
attitude controller on the command its downlink end delivered. ``run_node`` is the
``main()`` of each executable: a bad parameter set is one line on stderr and
exit code 2; Ctrl-C and external shutdown end it cleanly.
"""
from __future__ import annotations

import time
from typing import Callable

from rclpy.node import Node

from sanm_common import run_params
from sanm_common.config import require, section
from sanm_common.errors import InputRejected
from sanm_common.link import GroundStationUplink, LinkSpec
from sanm_common.lockstep import StepJoin
from sanm_common.ros_params import data_qos, node_params
from sanm_common.ready import Ready
from sanm_common.ros_spin import run
from sanm_common.sim import SimClock
from sanm_common.run_end import RunEnd
from sanm_common.wire import seconds, stamp_of

from . import _inputs as _in

QUAT_TOL = 1e-6    # [-] | |q| - 1 | accepted in a quaternion input (a double round trip is ~1e-16)


class LockstepControllerNode(Node):
    """Base of the payload, cable and attitude controller nodes."""

    #: this node runs the controller the parameters choose (controller.kind: built-in or a
    #: plug-in, sanm_payload_controller.plugins): its /sanm/node_params says which (its label,
    #: with controller.cable_kind), and that is the run's (sanm_common.run_params)
    RUNS_CONTROLLER = False

    def __init__(self, name: str, inputs: list[str], **kwargs):
        super().__init__(name, automatically_declare_parameters_from_overrides=True,
                         allow_undeclared_parameters=True, **kwargs)
        self.params = node_params(self)
        sim = section(self.params, "sim")
        # the period's one definition (sanm_common.sim); compute() gets dt from the stamps
        # (see _complete), this only for the first step and a stamp's step number
        self.clock = SimClock.from_params(self.params)
        self.nominal_dt = self.clock.dt
        depth = int(require(sim, "qos_depth", "sim"))
        self.qos = data_qos(depth)     # the writers: a recorder that matched late gets their history
        # lockstep: one step in flight, every input is used. realtime: the plant does not
        # wait, so inputs are taken latest-first (depth 1) instead of queueing a backlog
        # that would make every command older than the last
        self.realtime = str(sim.get("mode", "lockstep")) == "realtime"
        self.max_thrust = float(sim.get("max_thrust", float("inf")))
        self.in_qos = data_qos(1 if self.realtime else depth, durable=False)
        self.join = StepJoin(inputs, self._complete, self._publish_all)
        # the run's end (the plant's final status, or its silence) ends this node too
        self.run_end = RunEnd(self, sim)
        # one line once this node has joined the graph (sanm_common.ready)
        self.ready = Ready(self, self.params, self.run_end.beacon,
                           vehicle=self.params.get("vehicle_id") if name == "attitude_controller" else None)
        # the parameters this node runs with, once and latched (the plant compares them, the
        # recorder keeps them): before the controllers are built and JIT-compiled
        self.node_params_pub, self.node_config = run_params.announce(self, self.params, self.RUNS_CONTROLLER)
        self.t_prev: float | None = None
        self.held = None          # last valid output
        self.rejects = 0
        #: the link (sanm_common.link); its ends' clock: the step in lockstep, the wall in real time
        self.link = LinkSpec.from_params(self.params, int(require(section(self.params, "plant"), "n", "plant")))
        self.link_period = None if self.realtime else self.nominal_dt
        #: [s] real time: an end takes what is due by this node's nearest tick (link.ReceivingEnd)
        self.link_slack = 0.5 * self.nominal_dt if self.realtime else 0.0
        #: a ground-station node's uplink end (None: an ideal uplink, or a vehicle's node)
        self.uplink: GroundStationUplink | None = None
        #: a ground-station node's delay compensation (ground_station.prediction: model), or None
        self.predictor = None
        self.delay_down = self.link.nominal_downlink_periods(self.nominal_dt)
        #: this node's receiving end as a sanm_msgs/LinkStatus topic (with a link), or None
        self.link_report: LinkReport | None = None

    def ground_station(self, make_controller):
        """Make this a ground-station node (:meth:`ground_station_uplink`) and return its
        controller, ``make_controller(params)`` (a class, or sanm_payload_controller.plugins'
        choice of built-in or plug-in: a plug-in that cannot be loaded is a ConfigError, the
        node's one line and exit 2), JIT-compiled before the graph starts stepping."""
        self.ground_station_uplink()
        ctrl = make_controller(self.params)
        ctrl.warm_up()
        return ctrl

    def ground_station_uplink(self) -> None:
        """Make this node a ground-station one: it acts on what the uplink delivered (with
        any link configured; an ideal direction delivers every sample as it is sent)."""
        from .delay_prediction import StatePredictor
        pr = StatePredictor.from_params(self.params, self.nominal_dt)
        self.predictor = pr if pr.enabled else None
        if not self.link.is_ideal:
            self.uplink = GroundStationUplink(self.link, self.link.uplink.latency.size - 1, self.link_period,
                                              self.link_slack, keep=pr.uplink_keep)

    def predict(self, s: dict, t_sample: float, t_now: float) -> tuple[dict, float]:
        """(state, t) the controllers act on: with delay compensation the state predicted
        for when this step's command will act (t_now + the downlink's nominal latency),
        from the delivered sample of t_sample and the commands sent since (as the
        ROS-free loop, sanm_bringup.analysis.numpy_loop); else ``s``, ``t_sample``."""
        if self.predictor is None:
            return s, t_sample
        t_cmd = t_now + self.delay_down * self.nominal_dt
        return self.predictor.predict(s, t_sample, t_cmd, self.delay_down), t_cmd

    def link_now(self, step: int) -> float:
        """The link ends' clock now: step ``step`` in lockstep, [s wall] in real time."""
        return time.monotonic() if self.realtime else step

    def finished(self) -> bool:
        """The run this node served has ended (sanm_common.ros_spin ends the process)."""
        return self.run_end.finished()

    def close(self) -> int:
        """Exit code: 0 when the run completed, 1 when it failed (or did not end)."""
        return self.run_end.exit_code() if self.run_end.ended else 0

    @staticmethod
    def unit_quaternion(q, field: str) -> None:
        """A quaternion input must be unit to QUAT_TOL: one that is not is a corrupt
        input, not an attitude (normalising it would hide that)."""
        exc = _in.not_unit_quaternion(q, field, QUAT_TOL)
        if exc is not None:
            raise exc

    def step_of(self, msg) -> int:
        """Control step of an input's stamp (for inputs without a step field)."""
        return self.step_at(msg["sec"], msg["nsec"])

    def step_at(self, sec: int, nsec: int) -> int:
        """Control step of a header stamp."""
        return self.clock.step_at(seconds(sec, nsec))

    def offer(self, key: str, step: int, msg) -> None:
        # a node whose name another holds answers nothing: inputs wait for its admission
        # (sanm_common.run_end.RunEnd.admitted; the lockstep plant resends), the constructor's
        # seed (msg None) is no input
        if msg is None or self.run_end.admitted():
            self.join.offer(key, step, msg)

    def _complete(self, step: int, inputs: dict):
        t = self.input_time(inputs)
        # dt from the stamps, as a controller on real time would: it differs from
        # clock.dt in the last bits (sanm_common.sim), so the graph equals the ROS-free loop
        # to 1e-10, not bit for bit (tests/integration)
        dt = self.nominal_dt if self.t_prev is None or t <= self.t_prev else t - self.t_prev
        t_act = t
        self.t_now = t
        if self.uplink is not None:
            # the state the link delivered, and the time its payload sample describes (the
            # reference is evaluated then); dt stays this node's own period
            inputs["state"], t_act = self.uplink.view(inputs["state"], self.link_now(step))
        try:
            out = self.compute(step, t_act, dt, inputs)
        except InputRejected as exc:
            self.rejects += 1
            self.get_logger().warning(f"step {step}: input rejected ({exc}); holding the last valid output")
            out = self.hold(step, t, inputs)
        else:
            self.t_prev = t
            self.held = out
        return out

    def input_time(self, inputs: dict) -> float:
        """[s] simulation time of a step: the stamp of its ``state`` input."""
        return stamp_of(inputs["state"])

    # -- to implement ------------------------------------------------------
    def compute(self, step: int, t: float, dt: float, inputs: dict):
        """Return the messages to publish (any object ``publish_all`` takes)."""
        raise NotImplementedError

    def hold(self, step: int, t: float, inputs: dict):
        """Messages to publish when this step's input was rejected."""
        raise NotImplementedError

    def publish_outputs(self, out) -> None:
        """Publish a completed step's messages (``out``: what compute/hold returned)."""
        raise NotImplementedError

    def _publish_all(self, out) -> None:
        self.publish_outputs(out)
        if self.link_report is not None:
            self.link_report.publish()

    def report_link(self, step: int, sec: int, nsec: int) -> None:
        """The receiving end's statistics of step ``step`` (stamp sec, nsec) into the LinkStatus."""
        if self.link_report is not None:
            self.link_report.fill(step, sec, nsec)


def run_node(factory: Callable[[], Node], prog: str) -> int:
    """``main()`` of a controller executable (it serves until a signal)."""
    return run(factory, prog)


class LinkReport:
    """A receiving end's sanm_msgs/LinkStatus (topic ``topic``, endpoints ``endpoints`` of
    ``end``: a sanm_common.link.ReceivingEnd), filled per step and published with the
    node's other outputs. Only nodes with a link configured have one."""

    def __init__(self, node: LockstepControllerNode, topic: str, direction: int, end, endpoints: list[int]):
        from sanm_msgs.msg import LinkStatus
        self.msg = LinkStatus(direction=direction)
        self.msg.header.frame_id = "world"
        self.end, self.endpoints, self.node = end, endpoints, node
        self.pub = node.create_publisher(LinkStatus, topic, node.qos)

    def fill(self, step: int, sec: int, nsec: int) -> None:
        m, ch, ix = self.msg, self.end.ch, self.endpoints
        now = self.node.link_now(step)
        m.header.stamp.sec, m.header.stamp.nanosec, m.step = int(sec), int(nsec), int(step)
        m.age = [self.end.age(i, now) for i in ix]
        m.sent, m.lost = [int(ch.sent[i]) for i in ix], [int(ch.lost[i]) for i in ix]
        m.delivered, m.stale = [int(ch.delivered[i]) for i in ix], [int(ch.stale[i]) for i in ix]

    def publish(self) -> None:
        self.pub.publish(self.msg)
