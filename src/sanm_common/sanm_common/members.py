"""The members of a run by name and role, and what a wait for them says when
they do not come (ROS-free: the nodes pass in what their graph shows).

A run is the plant (``/cable_sim``) and, by their fully qualified names, the
payload controller, the cable controller, one attitude controller per vehicle
(``/quad<i>/attitude_controller``) and, when it records, the recorder. A wait
for the graph names who is missing by role and vehicle (:func:`role`), and when
nobody from another process was found at all, says that discovery is the
likely cause, with the discovery settings of this side (:func:`discovery`).
"""
from __future__ import annotations

import os
import re
from typing import Iterable

PLANT = "/cable_sim"


def run_nodes(n: int, recorder: bool = True) -> list[str]:
    """The fully qualified names of a run's nodes other than the plant."""
    names = ["/payload_controller", "/cable_controller"] + [f"/quad{i}/attitude_controller" for i in range(1, n + 1)]
    return names + (["/recorder"] if recorder else [])


_ROLES = {PLANT: "the plant", "/payload_controller": "the payload controller",
          "/cable_controller": "the cable controller", "/recorder": "the recorder"}


def role(name: str) -> str:
    """``quad2's attitude controller (/quad2/attitude_controller)``, ``the recorder (/recorder)``."""
    fq = name if name.startswith("/") else "/" + name
    m = re.fullmatch(r"/quad(\d+)/attitude_controller", fq)
    what = f"quad{m.group(1)}'s attitude controller" if m else _ROLES.get(fq)
    return f"{what} ({fq})" if what else fq


def roles(names: Iterable[str]) -> str:
    return ", ".join(role(n) for n in names)


#: the environment that decides whom a node discovers
DISCOVERY_ENV = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS", "ROS_DISCOVERY_SERVER")


def discovery(env=None) -> str:
    """This side's discovery settings in one clause."""
    env = os.environ if env is None else env
    profiles = env.get("FASTRTPS_DEFAULT_PROFILES_FILE")     # (sanm_common's LOCALHOST over UDP sets it)
    return "this side: " + ", ".join([f"{k}={env[k]}" if env.get(k) else f"{k} unset" for k in DISCOVERY_ENV]
                                     + ([f"FASTRTPS_DEFAULT_PROFILES_FILE={profiles}"] if profiles else []))


def absent(never: list[str], peers: int | None, env=None) -> str:
    """What to say about members that never joined: ``peers`` is how many other
    processes (DDS participants) this one found (None: not known)."""
    if peers == 0:
        return (f"no other process found on this ROS domain: a discovery problem ({discovery(env)}); "
                f"never joined: {roles(never)}")
    if never:
        return f"never joined: {roles(never)} (not started, or not discoverable from here: {discovery(env)})"
    return ""


def graph_incomplete(timeout: float, n_subs: int, state_subs: list[str], min_subs: int, no_odom: list[int],
                     never: list[str], peers: int | None, env=None) -> str:
    """The plant's start-up timeout line: the /system_state subscribers it has (``n_subs``,
    by name), the vehicles nobody takes odometry for, the members that never joined."""
    parts = [f"graph incomplete after {timeout} s: {n_subs} of {min_subs} subscribers of /system_state"
             + (f" ({', '.join(state_subs)})" if state_subs else "")]
    if no_odom:
        parts.append("nobody on " + ", ".join(f"/quad{i}/odom" for i in no_odom))
    tail = absent(never, peers, env)
    if tail:
        parts.append(tail)
    return "; ".join(parts)


def no_plant(timeout: float, peers: int | None, env=None) -> str:
    """A node's line when the plant never appeared within ``timeout`` [s wall]."""
    why = (f"no other process found on this ROS domain: a discovery problem ({discovery(env)})" if peers == 0
           else f"not started, or not discoverable from here ({discovery(env)})")
    return f"no plant ({PLANT}) within {timeout:g} s: {why}"


def strangers(topic: str, pubs: Iterable[tuple[str, bool]], owner: str | tuple[str, ...]) -> list[str]:
    """One line per publisher of a graph ``topic`` that is not the run's: ``pubs`` is
    (its node's fully qualified name, it offers the run's QoS), ``owner`` the node whose
    topic it is, or the nodes (a tuple: /sanm/node_params, every member's)
    (:func:`sanm_common.topics.publishers`)."""
    owners = (owner,) if isinstance(owner, str) else tuple(owner)
    who = role(owners[0]) if len(owners) == 1 else "the run's members"
    out = []
    for fq, run_qos in sorted(set(pubs)):
        if not run_qos:
            out.append(f"{topic}: a publisher of {fq} without the run's QoS (liveliness MANUAL_BY_TOPIC) is "
                       "not connected: its messages are neither used nor recorded")
        elif fq not in owners:
            out.append(f"{topic}: a publisher of {fq} with the run's QoS, where only {who} publish"
                       f"{'es' if len(owners) == 1 else ''}: its messages cannot be told from the run's")
    return out
