"""Run-level settings of the plant node (scenario section ``sim``) and the
initial state (section ``initial``). Pure Python: no rclpy.

``sim`` keys (all required unless a default is named here in the table of
config/base.yaml; every value lives in config/):
  control_rate [Hz], duration [s], max_duration [s] (the longest duration accepted:
  :func:`check_duration`), mode (lockstep|realtime),
  lockstep_timeout [s wall], startup_timeout [s wall], resend_period [s wall], start_delay [s wall],
  min_state_subscribers [-], wait_for_vehicles (bool), odometry_decimation,
  marker_decimation, clock_decimation, wrench_decimation, diagnostics_decimation [steps]
  (sanm_common.topics.Decimations; the last two are the payload controller's),
  liveliness_lease [s] (sanm_common.liveliness; 0 = off), exit_on_done (read by the other nodes),
  max_thrust [N], max_moment [N m]: commands beyond these (per vehicle, |f_i|, max |M_i|) are
  rejected like NaN ones (the attitude controllers reject setpoints |u_i| > max_thrust),
  status_decimation [steps], qos_depth [-], linger [s wall], live_tap_rate [Hz wall] (every
  node's outgoing topics copied that often for the live view: sanm_common.live_tap; 0 = off),
  realtime.arm_timeout [s wall] (real time starts when every vehicle answered
  step 0, or after this long).
``plant.actuator_delay`` [s] (one value or n): ESC/motor latency between a held command
and the rotors (cable_sim.scheduler.Scheduler.applied; 0 = off). The radio link is the
``link`` section (sanm_common.link), applied by the controller nodes.
``initial.mode``: ``on_reference`` (payload on the reference at t = 0,
moving with it, cables along the planned tension directions) or ``hover``
(at rest at ``initial.x0`` [m, ENU], identity attitude).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from sanm_common.config import Tracked, check_known, count, number, positive, require, section
from sanm_common import live_tap
from sanm_common.errors import ConfigError
from sanm_common.sim import SimClock
from sanm_common.topics import Decimations

from .initial import hover_thrusts, inputs_on_reference, state_on_reference
from .params import PlantParams


def _positive(d: Mapping, key: str, where: str) -> float:
    name = f"{where}.{key}"
    v = number(require(d, key, where), name)
    positive(v, name)
    return v


def _nonneg(d: Mapping, key: str, where: str) -> float:
    v = require(d, key, where)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0:
        raise ConfigError(f"{where}.{key} must be a number >= 0, got {v!r}")
    return float(v)


def _bool(d: Mapping, key: str, where: str) -> bool:
    v = require(d, key, where)
    if not isinstance(v, bool):
        raise ConfigError(f"{where}.{key} must be true or false, got {v!r}")
    return v


def _nonneg_int(d: Mapping, key: str, where: str) -> int:
    return count(require(d, key, where), f"{where}.{key}")


def check_duration(sim: Mapping) -> float:
    """``sim.duration`` [s], a positive number no longer than ``sim.max_duration``: a run
    of 1e12 s would be 4e14 steps and fill the disk; ConfigError naming both."""
    d = _positive(sim, "duration", "sim")
    m = _positive(sim, "max_duration", "sim")
    if d > m:
        raise ConfigError(f"sim.duration {d:g} s is longer than sim.max_duration {m:g} s "
                          f"(for a run that long: --set sim.max_duration:={d:g}, or -p sim.max_duration:={d:g})")
    return d


@dataclass(frozen=True)
class PlantRunConfig:
    period: float
    duration: float
    mode: str
    lockstep_timeout: float
    startup_timeout: float
    resend_period: float
    start_delay: float
    min_state_subscribers: int
    wait_for_vehicles: bool
    #: [steps] the decimated topics (sanm_common.topics.Decimations: the plant's /clock,
    #: /payload/odom and /tf, /sanm/markers; the payload controller's two, checked here too)
    decimation: Decimations
    status_decimation: int
    liveliness_lease: float
    exit_on_done: bool
    max_thrust: float
    max_moment: float
    qos_depth: int
    linger: float
    live_tap_rate: float
    actuator_delay: np.ndarray
    rt_arm_timeout: float

    @classmethod
    def from_params(cls, params: Mapping) -> "PlantRunConfig":
        sim = Tracked(section(params, "sim"))     # a misspelt key is an error, not ignored
        n = int(require(section(params, "plant"), "n", "plant"))
        mode = str(require(sim, "mode", "sim"))
        if mode not in ("lockstep", "realtime"):
            raise ConfigError(f"sim.mode must be 'lockstep' or 'realtime', got '{mode}'")
        rt = Tracked(sim.get("realtime", {}) or {})
        for old in ("latency", "loss", "seed"):
            if old in rt:
                raise ConfigError(f"sim.realtime.{old} is gone: the radio link is link.uplink / link.downlink "
                                  "(applied between the ground station and the vehicles), the rotors' "
                                  "delay plant.actuator_delay")
        from sanm_common.link import delay_line
        act = section(params, "plant").get("actuator_delay", 0.0)
        delay_line(act, n, [None] * n)          # checks it (one clear line naming the key)
        act = np.broadcast_to(np.asarray(act, dtype=float).reshape(-1), (n,)).copy()
        status_dec = _nonneg_int(sim, "status_decimation", "sim")
        if status_dec < 1:
            raise ConfigError("sim.status_decimation must be >= 1")
        cfg = cls(
            period=SimClock.from_params({"sim": sim}).dt,     # (the Tracked section: read)
            duration=check_duration(sim),
            mode=mode,
            lockstep_timeout=_positive(sim, "lockstep_timeout", "sim"),
            startup_timeout=_positive(sim, "startup_timeout", "sim"),
            resend_period=_positive(sim, "resend_period", "sim"),
            start_delay=float(require(sim, "start_delay", "sim")),
            min_state_subscribers=_nonneg_int(sim, "min_state_subscribers", "sim"),
            wait_for_vehicles=bool(require(sim, "wait_for_vehicles", "sim")),
            decimation=Decimations.from_sim(sim),
            status_decimation=status_dec,
            liveliness_lease=_nonneg(sim, "liveliness_lease", "sim"),
            exit_on_done=_bool(sim, "exit_on_done", "sim"),
            max_thrust=_positive(sim, "max_thrust", "sim"),
            max_moment=_positive(sim, "max_moment", "sim"),
            qos_depth=max(1, _nonneg_int(sim, "qos_depth", "sim")),
            linger=float(sim.get("linger", 0.5)),
            live_tap_rate=live_tap.check_rate(sim.get("live_tap_rate", live_tap.DEFAULT_RATE)),
            actuator_delay=act,
            rt_arm_timeout=_positive(rt, "arm_timeout", "sim.realtime") if "arm_timeout" in rt else 2.0,
        )
        sim.check_all_read("sim")
        rt.check_all_read("sim.realtime")
        from sanm_common.link import LinkSpec
        LinkSpec.from_params(params, n)          # a bad link section fails here too
        if round(cfg.duration / cfg.period) < 1:
            raise ConfigError(f"sim.duration {cfg.duration:g} s is shorter than one control period "
                              f"({cfg.period:g} s)")
        return cfg


def initial_condition(params: Mapping):
    """(state, f0, M0) at t = 0 from the ``initial`` section (see module doc):
    the state and the thrusts [N] / moments [N m] consistent with it (the
    plant reports them as the held command until the first real one)."""
    plant = PlantParams.from_dict(section(params, "plant"))
    init = section(params, "initial")
    check_known(init, ("mode", "x0"), "initial")
    mode = str(require(init, "mode", "initial"))
    if mode == "on_reference":
        from sanm_common.reference import Reference
        r = Reference.from_dict(section(params, "reference")).evaluate(0.0)
        st = state_on_reference(plant, r["x"], r["v"], r["a"], r["R"], r["W"], r["W_dot"])
        return (st, *inputs_on_reference(plant, st, r["a"], r["W_dot"]))
    if mode == "hover":
        x0 = np.asarray(require(init, "x0", "initial"), dtype=float)
        if x0.shape != (3,) or not np.all(np.isfinite(x0)):
            raise ConfigError("initial.x0 must be 3 finite values [m]")
        z = np.zeros(3)
        st = state_on_reference(plant, x0, z, z, np.eye(3), z, z)
        return (st, *hover_thrusts(plant, st))
    raise ConfigError(f"initial.mode must be 'on_reference' or 'hover', got '{mode}'")


def initial_state(params: Mapping):
    """The plant's state at t = 0 (see :func:`initial_condition`)."""
    return initial_condition(params)[0]
