"""Who is still there: DDS liveliness between the plant and the other nodes of a run.

Every node keeps one publisher on its own topic ``/sanm/alive/<its name>``
(e.g. ``/sanm/alive/quad2/attitude_controller``) that never sends data:
with liveliness AUTOMATIC, DDS itself asserts that the process is alive
every fraction of the lease (``sim.liveliness_lease`` [s]), from its own
threads, busy Python or not. A process that dies (SIGKILL included) stops
asserting, and every subscriber of its topic gets a liveliness-lost event
within about one lease.

The plant is the run's owner: it watches every other node's topic and ends
the run as FAILED naming the node that went silent; every other node watches
the plant's topic (and /run_status, :mod:`sanm_common.run_end`), so that all of
them end with the run. Nodes that never appeared are not watched for: their
absence is the start-up wait's business. A lost liveliness counts once it
has not come back within a grace (:data:`RUN_GRACE` while the run steps,
:data:`START_GRACE` before: start-up compiles can starve a process's DDS
threads on two cores).
"""
from __future__ import annotations

import time
from typing import Callable

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from .topics import ALIVE_PREFIX as PREFIX


def alive_topic(fq_name: str) -> str:
    """``/sanm/alive`` + a node's fully qualified name (``/cable_sim``, ``/quad1/attitude_controller``)."""
    return PREFIX + (fq_name if fq_name.startswith("/") else "/" + fq_name)


def qos(lease: float) -> QoSProfile:
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE, liveliness=LivelinessPolicy.AUTOMATIC,
                      liveliness_lease_duration=Duration(seconds=lease))


def beacon(node, lease: float):
    """The node's own alive publisher (keep the returned object)."""
    from std_msgs.msg import Empty
    return node.create_publisher(Empty, alive_topic(node.get_fully_qualified_name()), qos(lease))


def watch(node, fq_names, lease: float, on_lost: Callable[[str], None],
          grace: Callable[[], float] = lambda: 0.0) -> list:
    """Subscribe to the alive topics of ``fq_names``; ``on_lost(name)`` when one of
    them, once seen alive, loses liveliness (its process died or hangs) and does not
    regain it within ``grace()`` s. The grace covers a starved, not dead, process:
    on two cores a node busy compiling at start-up can keep another's DDS threads
    from running for a while (callers give a long grace before the run steps)."""
    from rclpy.event_handler import SubscriptionEventCallbacks
    from std_msgs.msg import Empty

    lost: dict[str, float] = {}       # name -> when its liveliness was lost [s monotonic]

    def check() -> None:
        now = time.monotonic()
        for name, t in list(lost.items()):
            if now - t >= grace():
                del lost[name]
                on_lost(name.lstrip("/"))
        if not lost:
            timer.cancel()

    # the grace is counted by a timer that runs only while a loss is pending: an idle
    # timer fire costs its process ~0.2 ms of CPU on the EventsExecutor
    # (scripts/executor_idle_cost.py), and this one ran 20 times a second in every node
    timer = node.create_timer(CHECK_PERIOD, check)
    timer.cancel()
    subs = []
    for name in fq_names:
        def on_event(ev, name=name):
            if ev.not_alive_count_change > 0 and ev.alive_count == 0:
                if name not in lost:
                    lost[name] = time.monotonic()
                    timer.reset()
            elif ev.alive_count > 0:
                lost.pop(name, None)
        subs.append(node.create_subscription(
            Empty, alive_topic(name), lambda _m: None, qos(lease),
            event_callbacks=SubscriptionEventCallbacks(liveliness=on_event)))
    subs.append(timer)
    return subs


def run_nodes(n: int, recorder: bool = True) -> list[str]:
    """The fully qualified names of a run's nodes other than the plant."""
    names = ["/payload_controller", "/cable_controller"] + [f"/quad{i}/attitude_controller" for i in range(1, n + 1)]
    return names + (["/recorder"] if recorder else [])


PLANT = "/cable_sim"
CHECK_PERIOD = 0.05   # [s] how often a pending loss is looked at against its grace
RUN_GRACE = 0.3       # [s] a node silent this long after its lease ran out is gone
START_GRACE = 10.0    # [s] the same before the first step (JIT compiles, imports)
