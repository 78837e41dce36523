"""Who is still there: every node's beacon, and the departures the others see.

Every node keeps one publisher on its own topic ``/sanm/alive/<its name>``
(e.g. ``/sanm/alive/quad2/attitude_controller``): its **beacon**
(:class:`Beacon`). A departure is noticed through it, one mechanism for every
way of leaving:

* **a node that leaves** - the end of its run, SIGINT, SIGTERM, its launcher
  gone, an error - says so on its beacon on its way out (``leaving <token>
  <why>``, :func:`leave`, waiting for the readers' acknowledgement), and its
  writer then disappears (the readers see its alive count drop to 0 without a
  liveliness loss);
* **a node that dies** (SIGKILL, a crash, a hang) stops asserting its
  liveliness: the beacon's liveliness is AUTOMATIC with a lease of
  ``sim.liveliness_lease`` [s], which DDS asserts from its own threads, busy
  Python or not, so every reader gets a liveliness-lost event within about one
  lease.

:func:`watch` turns both into one callback, ``on_gone(name, verb, detail)``:
``left`` with the node's own reason (at once), or ``went silent`` with "its
process ended or hangs" (once the loss has not been undone within a grace:
:data:`RUN_GRACE` while the run steps, :data:`START_GRACE` before: start-up
compiles can starve a process's DDS threads on two cores).

**Identity.** A beacon's first message is ``hello <token> <start time>``
(durability TRANSIENT_LOCAL: a node that comes later gets it as history; as
that history did not reach a whole second graph that came up at once beside a
running one, a member also greets every later node of its name again). The
watchers take the earliest hello of a name as the member of the run with that
name, and act only on that member's ``leaving``; a node that finds an earlier
hello than its own on its own topic has found its role taken (a second
``/cable_sim``, a second graph on the same ROS domain) and leaves
(:meth:`Beacon.displaced`), and the watchers name it (``on_second``).

The plant is the run's owner: it watches every other node's beacon and ends
the run as FAILED naming the node that left or went silent; every other node
watches the plant's (and /run_status, :mod:`sanm_common.run_end`), so that all
of them end with the run. Between the nodes of one process (the composed
layout) a lost liveliness is not a departure (:func:`in_this_process`), and a
removed writer is not reported by DDS at all, but the ``leaving`` message
arrives.
"""
from __future__ import annotations

import secrets
import time
import weakref
from typing import Callable

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from .members import PLANT, run_nodes  # noqa: F401  (re-exported: liveliness.PLANT, liveliness.run_nodes)
from .topics import ALIVE_PREFIX as PREFIX


def alive_topic(fq_name: str) -> str:
    """``/sanm/alive`` + a node's fully qualified name (``/cable_sim``, ``/quad1/attitude_controller``)."""
    return PREFIX + (fq_name if fq_name.startswith("/") else "/" + fq_name)


def qos(lease: float) -> QoSProfile:
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL, liveliness=LivelinessPolicy.AUTOMATIC,
                      liveliness_lease_duration=Duration(seconds=lease))


# -- the beacon's messages (std_msgs/String), ROS-free ----------------------
def hello(token: str, t0: float) -> str:
    """The first message of a beacon: its token and its start [s, epoch]."""
    return f"hello {token} {t0:.6f}"


def leaving(token: str, why: str) -> str:
    """The last message of a beacon: its token and why it leaves (one line)."""
    return f"leaving {token} {' '.join(why.split())}"


def parse(text: str) -> tuple[str, str, str] | None:
    """(kind, token, rest) of a beacon message (kind ``hello``: rest the start time;
    ``leaving``: the reason), or None for anything else."""
    parts = text.split(" ", 2)
    if len(parts) < 2 or parts[0] not in ("hello", "leaving"):
        return None
    return parts[0], parts[1], parts[2] if len(parts) > 2 else ""


#: the words a displaced node's leaving reason carries (``another <name> runs on ...``)
DISPLACED = "runs on this ROS domain"


def is_displacement(reason: str) -> bool:
    """A ``leaving`` reason of a node that found its role taken (:attr:`Beacon.displaced`):
    such a node never was a run's member, so its leaving is no departure."""
    return reason.startswith("another ") and f" {DISPLACED} (since " in reason


def earlier(a: tuple[float, str], b: tuple[float, str]) -> bool:
    """Hello ``a`` = (start, token) came first (ties by token: every node decides alike)."""
    return a < b


_beacons: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()

#: [s wall] how long a departing node waits for its ``leaving`` to be acknowledged
ACK_WAIT = 0.5
#: [s wall] how long a beacon listens for an earlier hello of its name before its node takes part
ADMIT_WAIT = 1.0
#: [s wall] a displaced node stays at least this long after it found its role taken, and at
#: most DISPLACED_WAIT, until every reader the graph shows on its beacon has matched it: its
#: leaving must reach the run's plant, which names it (one that left before the plant had
#: matched its beacon was never named)
DISPLACED_LINGER, DISPLACED_WAIT = 1.0, 3.0


class Beacon:
    """One node's beacon (module docstring). ``on_displaced(line)``: called once when an
    earlier hello than this node's own appears on its topic (its role is taken)."""

    def __init__(self, node, lease: float, on_displaced: Callable[[str], None] | None = None) -> None:
        from std_msgs.msg import String
        self.name = node.get_fully_qualified_name()
        self.token = secrets.token_hex(4)
        self.t0 = time.time()
        self.left = False
        self.displaced: str | None = None
        self._on_displaced = on_displaced
        self._answered: set[str] = set()    # tokens of later nodes of this name, greeted again
        self._others: set[str] = set()      # tokens of every other node of this name heard of
        self._admitted = False
        self._t_displaced = None            # [s, monotonic] when the role was found taken
        self._node = weakref.ref(node)      # (a strong one would keep the node in _beacons for ever)
        topic = self.topic = alive_topic(self.name)
        self.pub = node.create_publisher(String, topic, qos(lease))
        self.sub = node.create_subscription(String, topic, self._on_own, qos(lease))
        self.pub.publish(String(data=hello(self.token, self.t0)))
        _beacons[node] = self

    def _on_own(self, m) -> None:
        p = parse(m.data)
        if p is None or p[1] == self.token or p[0] != "hello" or self.displaced is not None:
            return
        try:
            other = (float(p[2]), p[1])
        except ValueError:
            return
        self._others.add(other[1])
        if not earlier(other, (self.t0, self.token)):
            # a later node of this name: say hello again, to it. (Its reader should have had the
            # first one as TRANSIENT_LOCAL history, but did not when a whole second graph came
            # up at once beside a running one; a live sample it does get.)
            if other[1] not in self._answered:
                self._answered.add(other[1])
                from std_msgs.msg import String
                self.pub.publish(String(data=hello(self.token, self.t0)))
            return
        started = time.strftime("%H:%M:%S", time.localtime(other[0]))
        self._t_displaced = time.monotonic()
        self.displaced = (f"another {self.name} {DISPLACED} (since {started}): this one "
                          "leaves (a role is taken once; a second graph needs its own ROS_DOMAIN_ID)")
        if self._on_displaced is not None:
            self._on_displaced(self.displaced)

    def admitted(self) -> bool:
        """The node may take its place in the run (once true, for good): ADMIT_WAIT s passed
        since its hello, no earlier hello of its name came, and the hello of every other
        publisher of its name that the graph shows is in (a twin still unheard of could be
        the earlier one). Until then the plant does not start and a controller answers
        nothing (an input it drops the lockstep plant resends)."""
        if self._admitted:
            return True
        if self.displaced is not None or time.time() - self.t0 < ADMIT_WAIT:
            return False
        node = self._node()
        if node is None or node.count_publishers(self.topic) - 1 > len(self._others):
            return False
        self._admitted = True
        return True

    def leave(self, why: str) -> None:
        """Say that this node leaves and why, once; wait up to ACK_WAIT s for the readers."""
        if self.left:
            return
        self.left = True
        from std_msgs.msg import String
        if self._t_displaced is not None:
            self._linger()
        self.pub.publish(String(data=leaving(self.token, why)))
        try:
            self.pub.wait_for_all_acked(Duration(seconds=ACK_WAIT))
        except Exception:
            pass


    def _linger(self) -> None:
        """A displaced node's wait before its leaving (DISPLACED_LINGER .. DISPLACED_WAIT s):
        discovery goes on in DDS's own threads, so the graph's count of readers and the
        writer's matches move without spinning."""
        node = self._node()
        while node is not None:
            since = time.monotonic() - self._t_displaced
            if since >= DISPLACED_WAIT or (since >= DISPLACED_LINGER and
                                           self.pub.get_subscription_count() >= node.count_subscribers(self.topic)):
                return
            time.sleep(0.05)


def beacon(node, lease: float, on_displaced: Callable[[str], None] | None = None) -> Beacon:
    """The node's beacon (keep the returned object); :func:`leave` finds it by the node.
    By default a displaced node asks its process to leave with exit code 2
    (:func:`sanm_common.ros_spin.request_exit`)."""
    if on_displaced is None:
        def on_displaced(line: str) -> None:
            node.get_logger().error(line)
            from .ros_spin import request_exit
            request_exit(line, 2)
    return Beacon(node, lease, on_displaced)


def beacon_of(node) -> Beacon | None:
    return _beacons.get(node)


def leave(node, why: str) -> None:
    """``node`` leaves (its beacon's last message); nothing for a node without a beacon."""
    b = _beacons.get(node)
    if b is not None:
        b.leave(why)


def watch(node, fq_names, lease: float, on_gone: Callable[[str, str, str], None],
          grace: Callable[[], float] = lambda: 0.0,
          on_second: Callable[[str, str], None] | None = None, seen: set | None = None,
          members: dict | None = None) -> list:
    """Follow the beacons of ``fq_names``: ``on_gone(name, verb, detail)`` once a node
    seen alive leaves (``left``, its reason; at once) or loses its liveliness (``went
    silent``, "its process ended or hangs"; once it has not come back within
    ``grace()`` s). ``on_second(name, line)``: a second node of that name appeared
    (a later hello than the member's). ``seen``: gets each name whose beacon was seen
    (a wait for the graph names the others); ``members``: name -> (start, token) of the
    member of that name (a plant's status carries its token). Returns the entities."""
    seen = set() if seen is None else seen
    from rclpy.event_handler import SubscriptionEventCallbacks
    from std_msgs.msg import String

    pending: dict[str, tuple[float, float, str, str]] = {}   # name -> (since, grace, verb, detail)
    member: dict[str, tuple[float, str]] = {} if members is None else members   # name -> (start, token)
    reasons: dict[str, str] = {}                             # name -> its member's leaving reason
    gone: set[str] = set()                                   # names reported (until alive again)
    ended: set[str] = set()                                  # tokens of members that left or died
    seconds: set[str] = set()                                # tokens of second nodes named
    displaced: set[str] = set()                              # names whose only writer heard was a second node

    def report(name: str, verb: str, detail: str) -> None:
        pending.pop(name, None)
        if name in member:
            ended.add(member[name][1])
        if name not in gone:
            gone.add(name)
            on_gone(name.lstrip("/"), verb, detail)

    def check() -> None:
        now = time.monotonic()
        for name, (t, g, verb, detail) in list(pending.items()):
            if now - t >= g:
                if detail == REMOVED and name not in reasons and node.count_publishers(alive_topic(name)) > 0:
                    pending.pop(name)      # another writer of the name is still there
                    continue
                report(name, verb, reasons.get(name, detail))
        if not pending:
            timer.cancel()

    def later(name: str, grace_s: float, verb: str, detail: str) -> None:
        if name not in pending and name not in gone:
            pending[name] = (time.monotonic(), grace_s, verb, detail)
            timer.reset()

    def on_hello(name: str, h: tuple[float, str]) -> None:
        displaced.discard(name)
        first = member.get(name)
        if first is None or first[1] in ended:
            member[name] = h           # the first, or a node that took the place of one that left
            reasons.pop(name, None)
            return
        if h[1] == first[1]:
            return
        member[name], second = min(first, h), max(first, h)
        if second[1] not in seconds and on_second is not None:
            seconds.add(second[1])
            started = time.strftime("%H:%M:%S", time.localtime(second[0]))
            on_second(name.lstrip("/"), f"a second {name} (started {started}) appeared on this ROS domain; "
                                        "it is not this run's and leaves")

    # the grace is counted by a timer that runs only while a loss is pending: an idle
    # timer fire costs its process ~0.2 ms of CPU on the EventsExecutor
    # (bench/executor_idle_cost.py), and this one ran 20 times a second in every node
    timer = node.create_timer(CHECK_PERIOD, check)
    timer.cancel()
    subs = []
    for name in fq_names:
        def on_event(ev, name=name):
            if ev.alive_count == 0 and ev.alive_count_change < 0:
                if ev.not_alive_count_change > 0:
                    if not in_this_process(node, alive_topic(name)):
                        later(name, grace(), "went silent", "its process ended or hangs")
                elif name not in displaced:
                    # the writer was removed: the node closed (its leaving message, when it
                    # comes a moment later, names why); a second node's that left is not, nor
                    # one removed while another writer of the name remains (checked when the
                    # grace is over: a second graph's twin leaving while the member's
                    # liveliness lapsed for a moment; that one's own events tell)
                    later(name, LEFT_GRACE, "left", REMOVED)
            elif ev.alive_count > 0:
                seen.add(name)
                pending.pop(name, None)
                gone.discard(name)

        def on_msg(m, name=name):
            p = parse(m.data)
            if p is None:
                return
            kind, token, rest = p
            seen.add(name)
            if kind == "hello":
                try:
                    on_hello(name, (float(rest), token))
                except ValueError:
                    pass
            elif is_displacement(rest):
                # a second node of that name that found its role taken (its hello may have
                # reached us before the member's): never the run's member, so not a departure
                if name in member and member[name][1] == token:
                    del member[name]
                    displaced.add(name)
                    pending.pop(name, None)
                if token not in seconds and on_second is not None:
                    seconds.add(token)
                    on_second(name.lstrip("/"), f"a second {name} appeared on this ROS domain and left: {rest}")
            elif name not in member or token == member[name][1]:
                reasons[name] = rest
                report(name, "left", rest)
            elif token not in seconds and on_second is not None:
                # a second node of that name leaves (it never was the run's member); named here
                # when its hello did not come (TRANSIENT_LOCAL history did not always reach us)
                seconds.add(token)
                on_second(name.lstrip("/"), f"a second {name} appeared on this ROS domain and left: {rest}")

        subs.append(node.create_subscription(
            String, alive_topic(name), on_msg, qos(lease),
            event_callbacks=SubscriptionEventCallbacks(liveliness=on_event)))
    subs.append(timer)
    return subs


def in_this_process(node, topic: str) -> bool:
    """A publisher of ``topic`` lives in ``node``'s own DDS participant (process).

    Between two nodes of one process Fast DDS does not assert AUTOMATIC liveliness:
    a beacon that has sent a message is reported lost one lease later while its
    node is alive (seen in the composed layout). In one process the nodes end
    together, and a node that leaves says so, so such a loss is no departure.
    (Participant = the first 12 bytes of an endpoint's GUID.)"""
    me = {bytes(i.endpoint_gid)[:12] for i in node.get_subscriptions_info_by_topic(topic)
          if i.node_name == node.get_name() and i.node_namespace == node.get_namespace()}
    return any(bytes(i.endpoint_gid)[:12] in me for i in node.get_publishers_info_by_topic(topic))


def peers(node) -> int | None:
    """How many DDS participants (processes) other than ``node``'s own this one has
    discovered (by the GUIDs of the /rosout and /parameter_events publishers every
    node has), or None when its own cannot be told."""
    prefixes, own = set(), set()
    for topic in ("/rosout", "/parameter_events"):
        for i in node.get_publishers_info_by_topic(topic):
            pre = bytes(i.endpoint_gid)[:12]
            prefixes.add(pre)
            if i.node_name == node.get_name() and i.node_namespace == node.get_namespace():
                own.add(pre)
    return len(prefixes - own) if own else None


CHECK_PERIOD = 0.05   # [s] how often a pending loss is looked at against its grace
RUN_GRACE = 0.3       # [s] a node silent this long after its lease ran out is gone
START_GRACE = 10.0    # [s] the same before the first step (JIT compiles, imports)
LEFT_GRACE = 0.1      # [s] a removed writer counts as left after this (its leaving message names why)
REMOVED = "its process ended"   # what is said of a node whose writer was removed without a word
