"""Process layouts: how one run's nodes are grouped into OS processes.

The nodes and their topics are the same in every layout; only the
grouping differs (a deployment choice, as ROS 2 composition makes it), and
results are identical (tests/integration/test_layouts.py compares bags).

* ``processes`` - one process per node, as in separate terminals
  (``ros2 run <pkg> <node>``): 5 + n processes with the recorder.
* ``split`` - the two sides of the radio link and the recorder:
  ``vehicles`` (plant + attitude controllers), ``ground_station`` (payload +
  cable controller), the recorder alone (``ros2 run sanm_bringup container
  vehicles`` / ``ground_station``).
* ``composed`` - every node in one process (``container all``), as in one
  component container.
"""
from __future__ import annotations

from dataclasses import dataclass

from sanm_common.errors import ConfigError

LAYOUTS = ("processes", "split", "composed")

#: SCHED_FIFO priority of the processes ``run``/``demo`` start (0: the default scheduler).
#: Real-time scheduling lets each node run to its next wait instead of being time-sliced
#: against the other processes on the two cores (measured: the `processes` layout's
#: lockstep step 2.1-2.4 -> 1.5 ms), but a process that spins under it starves the
#: machine; so it is opt-in (``--rt-priority``), the benchmarks use it.
DEFAULT_RT_PRIORITY = 0


def rt_env(priority: int, base=None) -> dict:
    """The environment (``base``, default os.environ) with which every node process
    switches itself to SCHED_FIFO ``priority`` once its nodes are built
    (:func:`sanm_common.ros_spin.apply_rt_priority`); 0: the default scheduler."""
    import os
    env = {k: v for k, v in (os.environ if base is None else base).items() if k != "SANM_RT_PRIORITY"}
    if priority > 0:
        env["SANM_RT_PRIORITY"] = str(int(priority))
    return env


def rt_available(priority: int) -> bool:
    """True when this user may use SCHED_FIFO ``priority`` (root, CAP_SYS_NICE or an
    RLIMIT_RTPRIO that allows it)."""
    import os
    if priority <= 0:
        return False
    try:
        old = os.sched_getscheduler(0), os.sched_getparam(0)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        os.sched_setscheduler(0, old[0], old[1])
        return True
    except OSError:
        return False


@dataclass(frozen=True)
class Proc:
    """One process of a run: ``ros2 run <package> <executable> <args> --ros-args <ros_args>``."""

    name: str
    package: str
    executable: str
    args: tuple[str, ...]
    ros_args: tuple[str, ...]
    has_plant: bool = False


def processes(layout: str, n: int, common: list[str], plant_args: list[str],
              recorder_args: list[str] | None) -> list[Proc]:
    """The processes of one run in ``layout``. ``common``: every node's
    ros args; ``plant_args``: the plant's extra ones; ``recorder_args``: the
    recorder's extra ones, or None for a run without a recorder. Start order:
    the recorder first, the plant last (it waits for the graph anyway)."""
    if layout not in LAYOUTS:
        raise ConfigError(f"unknown layout '{layout}' (layouts: {', '.join(LAYOUTS)})")
    rec = recorder_args is not None
    c = tuple(common)
    if layout == "processes":
        procs = [Proc("recorder", "sanm_bringup", "recorder", (), c + tuple(recorder_args))] if rec else []
        procs += [Proc("payload_controller", "sanm_payload_controller", "payload_controller", (), c),
                  Proc("cable_controller", "sanm_payload_controller", "cable_controller", (), c)]
        procs += [Proc(f"attitude_controller_{i}", "sanm_payload_controller", "attitude_controller", (),
                       c + ("-p", f"vehicle_id:={i}", "-r", f"__ns:=/quad{i}")) for i in range(1, n + 1)]
        procs.append(Proc("cable_sim", "cable_sim", "cable_sim_node", (), c + tuple(plant_args), True))
        return procs
    if layout == "split":
        procs = [Proc("recorder", "sanm_bringup", "recorder", (), c + tuple(recorder_args))] if rec else []
        procs.append(Proc("ground_station", "sanm_bringup", "container", ("ground_station",), c))
        procs.append(Proc("vehicles", "sanm_bringup", "container", ("vehicles",), c + tuple(plant_args), True))
        return procs
    parts = ("all",) if rec else ("vehicles", "ground_station")
    return [Proc("graph", "sanm_bringup", "container", parts,
                 c + tuple(plant_args) + (tuple(recorder_args) if rec else ()), True)]
