"""Every topic of the graph, named once (nodes, recorder, benchmarks and tests use these).

Per control step k (lockstep), with n quadrotors:

=============================  =========================  ==========================  ============
topic                          type                       publisher -> subscribers    rate
=============================  =========================  ==========================  ============
/system_state                  sanm_msgs/SystemState      plant -> payload, cable     every step
/disturbances                  sanm_msgs/Disturbances     plant (ground truth)        every step
/quad<i>/odom                  nav_msgs/Odometry          plant -> attitude i         every step
/clock                         rosgraph_msgs/Clock        plant (for sim-time tools)  sim.clock_decimation
/payload/odom                  nav_msgs/Odometry          plant (standard view)       sim.odometry_decimation
/tf                            tf2_msgs/TFMessage         plant (world -> payload,    sim.odometry_decimation
                                                          quad<i>: standard view)
/sanm/markers                  visualization_msgs/        plant (3D view)             sim.marker_decimation
                               MarkerArray
/run_status                    sanm_msgs/RunStatus        plant -> recorder, run      sim.status_decimation
/payload/wrench_command        sanm_msgs/PayloadWrench-   payload -> cable            every step
                               Command
/sanm/diagnostics              sanm_msgs/SanmDiagnostics  payload                     sim.diagnostics_decimation
                                                                                      + the run's last step
/payload/wrench                geometry_msgs/             payload (standard view)     sim.wrench_decimation
                               WrenchStamped
/cable_setpoints               sanm_msgs/CableSetpoints   cable -> payload (k+1)      every step
/quad<i>/cable_setpoint        sanm_msgs/VehicleSetpoint  cable -> attitude i (u_i:   every step
                                                          the downlink)
/quad<i>/command               sanm_msgs/QuadrotorCommand attitude i -> plant         every step
/link/uplink                   sanm_msgs/LinkStatus       cable (the ground station's every step,
                                                          end of the uplink)          with a link
/quad<i>/link                  sanm_msgs/LinkStatus       attitude i (its end of the  every step,
                                                          downlink)                   with a link
/sanm/node_params              sanm_msgs/NodeParameters   every node -> plant,        once per node,
                                                          recorder                    latched
=============================  =========================  ==========================  ============

The two link topics exist only when a radio link is configured (``link`` section not
ideal, sanm_common.link): the functions below take ``link`` (bool) for them.

/sanm/node_params has one writer per node, each TRANSIENT_LOCAL with depth 1: a reader
that comes later gets every node's one message (sanm_common.run_params: the plant
compares what must agree before it starts the run, the recorder keeps them in the bag).

The recorder takes every topic but those ``recorder.exclude_regex`` names (as shipped:
/quad<i>/odom and /quad<i>/cable_setpoint, which repeat /system_state and
/cable_setpoints; docs/usage.md §5). The views for standard tools (/clock,
/payload/odom, /tf, /payload/wrench, /sanm/markers) duplicate what a custom topic
carries at full rate, so they run decimated (docs/usage.md §5).

Every topic a node publishes through :class:`sanm_common.wire.Outgoing` (all the
per-step ones above) also has a hidden live tap, ``/_live<topic>``: the same
messages at most ``sim.live_tap_rate`` times a wall second, for the live view
(:mod:`sanm_common.live_tap`). ``ros2 topic list`` and the recorder leave hidden
topics out unless asked.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

SYSTEM_STATE = "/system_state"
DISTURBANCES = "/disturbances"
CLOCK = "/clock"
PAYLOAD_ODOM = "/payload/odom"
TF = "/tf"
MARKERS = "/sanm/markers"
RUN_STATUS = "/run_status"
WRENCH_COMMAND = "/payload/wrench_command"
DIAGNOSTICS = "/sanm/diagnostics"
PAYLOAD_WRENCH = "/payload/wrench"
CABLE_SETPOINTS = "/cable_setpoints"
LINK_UPLINK = "/link/uplink"
#: every node's effective parameters, once and latched (sanm_common.run_params)
NODE_PARAMS = "/sanm/node_params"
#: prefix of the liveliness beacons (sanm_common.liveliness: one topic per node, no data)
ALIVE_PREFIX = "/sanm/alive"

#: relative names inside a vehicle's namespace /quad<i> (the attitude controller's view)
ODOM, CABLE_SETPOINT, COMMAND, LINK = "odom", "cable_setpoint", "command", "link"


def vehicle_ns(i: int) -> str:
    """Namespace of vehicle i (1..n)."""
    return f"/quad{i}"


def quad_odom(i: int) -> str:
    return f"{vehicle_ns(i)}/{ODOM}"


def quad_cable_setpoint(i: int) -> str:
    return f"{vehicle_ns(i)}/{CABLE_SETPOINT}"


def quad_command(i: int) -> str:
    return f"{vehicle_ns(i)}/{COMMAND}"


def quad_link(i: int) -> str:
    return f"{vehicle_ns(i)}/{LINK}"


def link_topics(n: int, link: bool) -> list[str]:
    """The link's diagnostic topics (none over an ideal link)."""
    return [LINK_UPLINK] + [quad_link(i) for i in range(1, n + 1)] if link else []


def _vehicle_topics(n: int) -> list[str]:
    """Each vehicle's odometry, cable setpoint and command, vehicle by vehicle."""
    return [t for i in range(1, n + 1) for t in (quad_odom(i), quad_cable_setpoint(i), quad_command(i))]


def graph_topics(n: int, link: bool = False) -> list[str]:
    """Every topic of an n-quadrotor run: what a complete bag of it holds
    (the recorder waits for each before it lets the lockstep plant start)."""
    plant = [CLOCK, SYSTEM_STATE, DISTURBANCES, RUN_STATUS, PAYLOAD_ODOM, MARKERS, TF]
    payload = [WRENCH_COMMAND, DIAGNOSTICS, PAYLOAD_WRENCH]
    cable = [CABLE_SETPOINTS]
    return plant + payload + cable + _vehicle_topics(n) + link_topics(n, link) + [NODE_PARAMS]


def per_step_topics(n: int, link: bool = False) -> list[str]:
    """The topics that carry one message per control step (/sanm/diagnostics: per
    sim.diagnostics_decimation steps, and always the last), stamped with the step's
    simulated time: a complete bag has each of them up to the stamp of the plant's
    last published state (the recorder waits for that at the end)."""
    return ([SYSTEM_STATE, DISTURBANCES, WRENCH_COMMAND, DIAGNOSTICS, CABLE_SETPOINTS] + _vehicle_topics(n)
            + link_topics(n, link))


def hidden(topic: str) -> bool:
    """ROS 2's hidden names (a token starting with ``_``: rclpy's own test, as ros2cli and
    rosbag2 use it), e.g. the live taps ``/_live/...``."""
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
    return topic_or_service_is_hidden(topic)


def graph_topic_types(n: int, link: bool = False) -> dict[str, str]:
    """Every topic of an n-quadrotor run -> its message type (``pkg/msg/Name``): the
    types the graph defines (the recorder subscribes with these, never with a
    stranger's type seen on the same topic)."""
    t = {CLOCK: "rosgraph_msgs/msg/Clock", SYSTEM_STATE: "sanm_msgs/msg/SystemState",
         DISTURBANCES: "sanm_msgs/msg/Disturbances", RUN_STATUS: "sanm_msgs/msg/RunStatus",
         PAYLOAD_ODOM: "nav_msgs/msg/Odometry", MARKERS: "visualization_msgs/msg/MarkerArray",
         TF: "tf2_msgs/msg/TFMessage",
         WRENCH_COMMAND: "sanm_msgs/msg/PayloadWrenchCommand", DIAGNOSTICS: "sanm_msgs/msg/SanmDiagnostics",
         PAYLOAD_WRENCH: "geometry_msgs/msg/WrenchStamped", CABLE_SETPOINTS: "sanm_msgs/msg/CableSetpoints",
         NODE_PARAMS: "sanm_msgs/msg/NodeParameters"}
    for i in range(1, n + 1):
        t.update({quad_odom(i): "nav_msgs/msg/Odometry", quad_cable_setpoint(i): "sanm_msgs/msg/VehicleSetpoint",
                  quad_command(i): "sanm_msgs/msg/QuadrotorCommand"})
    t.update({topic: "sanm_msgs/msg/LinkStatus" for topic in link_topics(n, link)})
    return t


def msg_class(type_name: str):
    """``pkg/msg/Name`` -> the rclpy message class."""
    import importlib
    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def publishers(n: int, link: bool = False) -> dict[str, str | tuple[str, ...]]:
    """Every topic of an n-quadrotor run -> the fully qualified name of the one node
    that publishes it (its role: a publisher of another node there is a stranger);
    /sanm/node_params -> every member's name (each publishes its own parameters)."""
    plant, payload, cable = "/cable_sim", "/payload_controller", "/cable_controller"
    out = {t: plant for t in (CLOCK, SYSTEM_STATE, DISTURBANCES, RUN_STATUS, PAYLOAD_ODOM, MARKERS)}
    out.update({t: payload for t in (WRENCH_COMMAND, DIAGNOSTICS, PAYLOAD_WRENCH)})
    out[CABLE_SETPOINTS] = cable
    for i in range(1, n + 1):
        out.update({quad_odom(i): plant, quad_cable_setpoint(i): cable,
                    quad_command(i): f"{vehicle_ns(i)}/attitude_controller"})
    if link:
        out[LINK_UPLINK] = cable
        out.update({quad_link(i): f"{vehicle_ns(i)}/attitude_controller" for i in range(1, n + 1)})
    from .members import PLANT, run_nodes
    out[NODE_PARAMS] = (PLANT, *run_nodes(n))
    return out


@dataclass(frozen=True)
class Decimations:
    """[steps] Every how many control steps each decimated topic goes out (the ``sim``
    keys of the table above; the one parser of them): ``clock`` (/clock), ``odometry``
    (/payload/odom and /tf), ``marker`` (/sanm/markers), ``wrench`` (/payload/wrench),
    each 0 = never; ``diagnostics`` (/sanm/diagnostics, default 1) >= 1, and always at the
    run's last step as well (a per-step topic the recorder waits for at the end)."""
    clock: int
    odometry: int
    marker: int
    wrench: int
    diagnostics: int = 1

    @classmethod
    def from_sim(cls, sim: Mapping) -> "Decimations":
        """From the ``sim`` section (a Tracked one records the keys as read); ConfigError
        naming the key that is missing or not a count."""
        from .config import count, require
        from .errors import ConfigError
        views = {f: count(require(sim, f"{f}_decimation", "sim"), f"sim.{f}_decimation")
                 for f in ("clock", "odometry", "marker", "wrench")}
        d = cls(**views, diagnostics=count(sim.get("diagnostics_decimation", 1), "sim.diagnostics_decimation"))
        if d.diagnostics < 1:
            raise ConfigError("sim.diagnostics_decimation must be >= 1 [steps] (a per-step topic the "
                              f"recorder waits for at the run's end), got {d.diagnostics}")
        return d

    def by_topic(self) -> dict[str, int]:
        """Topic -> its decimation (0: not published)."""
        return {CLOCK: self.clock, PAYLOAD_ODOM: self.odometry, TF: self.odometry, MARKERS: self.marker,
                PAYLOAD_WRENCH: self.wrench, DIAGNOSTICS: self.diagnostics}
