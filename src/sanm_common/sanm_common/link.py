"""The radio link between the ground station and the vehicles (ROS-free, explicit clock).

The centralized scheme has one radio hop each way (docs/link_study.md):

* **uplink**   vehicles / motion capture -> ground station: the payload and cable
  state the payload and cable controllers act on;
* **downlink** ground station -> vehicle i: its cable command u_i (what its onboard
  attitude controller acts on; the attitude loop itself never crosses the radio).

One :class:`Channel` is one direction with ``m`` endpoints (the uplink: one per vehicle
and one for the payload's motion-capture sample, or one for the whole state; the
downlink: one per vehicle). Per endpoint a message sent at ``t`` is

* lost with probability ``loss`` (``model: bernoulli``), or by a Gilbert-Elliott
  two-state chain (``model: gilbert_elliott``: state good/bad, per message
  P(good -> bad) = ``p_gb``, P(bad -> good) = ``p_bg``, loss probability
  ``loss_good`` / ``loss_bad`` in each state: bursts of mean length 1/p_bg messages);
* otherwise due at t + latency + jitter, jitter drawn from ``jitter`` [s] and
  ``jitter_dist`` (``uniform``: U[0, 2 jitter], mean jitter; ``exponential``: mean
  jitter; ``normal``: |N(0, jitter)|) - never negative, so latency is the minimum;
* delivered in order (``order: fifo``: never before a message sent earlier on that
  endpoint) or as due (``order: reorder``); the receiver keeps the newest sample it
  has (by send time): an older one arriving later is counted ``stale`` and dropped.

Clock: every call takes ``now`` in the caller's unit. In lockstep the unit is the
control period (integer steps) and delays are whole periods: :meth:`ChannelSpec.in_periods`
rounds latency + jitter to the nearest period, so a run is deterministic from the seed;
in real time the unit is seconds on the wall clock. Draws come from one
``numpy.random.Generator`` per endpoint, spawned from ``seed`` (endpoint i's sequence
does not depend on the traffic of the others).

``ChannelSpec.ideal()`` (no latency, no loss) delivers every message at the time it
was sent: the loop is exactly the one without a link.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace
from typing import Any, Mapping

import numpy as np

from .config import check_known, floats, number
from .errors import ConfigError

LOSS_MODELS = ("bernoulli", "gilbert_elliott")
ORDERS = ("fifo", "reorder")
JITTER_DISTS = ("uniform", "exponential", "normal")
_KEYS = ("latency", "jitter", "jitter_dist", "model", "loss", "p_gb", "p_bg", "loss_good", "loss_bad",
         "order")


@dataclass(frozen=True)
class ChannelSpec:
    """One direction's parameters; arrays are per endpoint (m,). Units: latency,
    jitter [s] (or [periods] after :meth:`in_periods`); probabilities [-]."""

    latency: np.ndarray
    jitter: np.ndarray
    jitter_dist: str = "uniform"
    model: str = "bernoulli"
    loss: np.ndarray | None = None
    p_gb: np.ndarray | None = None
    p_bg: np.ndarray | None = None
    loss_good: np.ndarray | None = None
    loss_bad: np.ndarray | None = None
    order: str = "fifo"
    periods: bool = False          # True: latency/jitter are in control periods (lockstep)

    @classmethod
    def ideal(cls, m: int) -> "ChannelSpec":
        z = np.zeros(m)
        return cls(z, z, loss=z, p_gb=z, p_bg=np.ones(m), loss_good=z, loss_bad=z)

    @classmethod
    def from_dict(cls, d: Mapping | None, m: int, where: str) -> "ChannelSpec":
        """From a ``link.uplink`` / ``link.downlink`` mapping (scalars or m values each)."""
        d = {} if d is None else d
        if not isinstance(d, Mapping):
            raise ConfigError(f"parameter section '{where}' must be a mapping")
        check_known(d, _KEYS, where)

        def arr(key, default, hi=None):
            a = floats(d.get(key, default), f"{where}.{key}", (1, m), broadcast=m)
            if a.size == 1:
                a = np.full(m, a[0])
            if np.any(a < 0) or (hi is not None and np.any(a > hi)):
                rng = f"in [0, {hi}]" if hi is not None else ">= 0"
                raise ConfigError(f"{where}.{key} must be {rng}, got {a.tolist()}")
            return a

        def choice(key, options, default):
            v = d.get(key, default)
            if v not in options:
                raise ConfigError(f"{where}.{key} must be one of {list(options)}, got {v!r}")
            return v

        spec = cls(latency=arr("latency", 0.0, 10.0), jitter=arr("jitter", 0.0, 10.0),
                   jitter_dist=choice("jitter_dist", JITTER_DISTS, "uniform"),
                   model=choice("model", LOSS_MODELS, "bernoulli"), loss=arr("loss", 0.0, 1.0),
                   p_gb=arr("p_gb", 0.0, 1.0), p_bg=arr("p_bg", 1.0, 1.0),
                   loss_good=arr("loss_good", 0.0, 1.0), loss_bad=arr("loss_bad", 1.0, 1.0),
                   order=choice("order", ORDERS, "fifo"))
        if spec.model == "gilbert_elliott" and np.any(spec.p_bg <= 0):
            raise ConfigError(f"{where}.p_bg must be > 0 (the bad state must end), got {spec.p_bg.tolist()}")
        return spec

    @property
    def is_ideal(self) -> bool:
        lossless = (not np.any(self.loss)) if self.model == "bernoulli" else \
            (not np.any(self.loss_good) and (not np.any(self.p_gb) or not np.any(self.loss_bad)))
        return not np.any(self.latency) and not np.any(self.jitter) and lossless

    def in_periods(self, dt: float) -> "ChannelSpec":
        """The same channel on the lockstep clock: latency and jitter in control periods."""
        if self.periods:
            return self
        return replace(self, latency=self.latency / dt, jitter=self.jitter / dt, periods=True)

    def mean_loss(self) -> np.ndarray:
        """Long-run loss probability per endpoint (the chain's stationary mix for GE)."""
        if self.model == "bernoulli":
            return self.loss
        pb = np.divide(self.p_gb, self.p_gb + self.p_bg, out=np.zeros_like(self.p_gb),
                       where=(self.p_gb + self.p_bg) > 0)
        return (1 - pb) * self.loss_good + pb * self.loss_bad


class Channel:
    """One direction of the link (module doc): ``send`` what leaves at ``now``,
    ``poll(now)`` what has arrived since; :meth:`latest` / :meth:`age` the receiver's view."""

    def __init__(self, spec: ChannelSpec, seed: int, initial: list | None = None, t0: float = 0.0,
                 keep: int = 0):
        self.spec = spec
        self.m = m = len(spec.latency)
        ss = np.random.SeedSequence(int(seed))
        self.rng = [np.random.default_rng(s) for s in ss.spawn(m)]
        self._bad = np.zeros(m, bool)               # Gilbert-Elliott state per endpoint
        self._queue: list[deque] = [deque() for _ in range(m)]   # (due, t_sent, seq, msg)
        self._last_due = np.full(m, -np.inf)
        self._seq = 0
        #: the receiver's newest sample per endpoint: (t_sent, msg) or None
        self.held: list = [None if initial is None else (t0, initial[i]) for i in range(m)]
        #: keep > 0: the last ``keep`` samples each receiver got, (t_sent, msg) oldest first
        #: (:meth:`sample_at`: the ground station's aligned view)
        self.history: list[deque] | None = None
        if keep > 0:
            self.history = [deque([] if h is None else [h], maxlen=keep) for h in self.held]
        self.sent = np.zeros(m, np.int64)
        self.lost = np.zeros(m, np.int64)
        self.delivered = np.zeros(m, np.int64)
        self.stale = np.zeros(m, np.int64)
        self.ideal = spec.is_ideal

    # ---------------------------------------------------------------- sending
    def _lost(self, i: int) -> bool:
        s, r = self.spec, self.rng[i]
        if s.model == "bernoulli":
            return bool(s.loss[i] > 0 and r.random() < s.loss[i])
        # Gilbert-Elliott: move the chain, then lose with the state's probability
        u = r.random()
        self._bad[i] = (u >= s.p_bg[i]) if self._bad[i] else (u < s.p_gb[i])
        p = s.loss_bad[i] if self._bad[i] else s.loss_good[i]
        return bool(r.random() < p)

    def _delay(self, i: int) -> float:
        s, r = self.spec, self.rng[i]
        j = s.jitter[i]
        if j > 0:
            if s.jitter_dist == "uniform":
                x = r.uniform(0.0, 2.0 * j)
            elif s.jitter_dist == "exponential":
                x = r.exponential(j)
            else:
                x = abs(r.normal(0.0, j))
        else:
            x = 0.0
        d = s.latency[i] + x
        return float(np.rint(d)) if s.periods else float(d)

    def send(self, i: int, msg: Any, now: float) -> bool:
        """Endpoint ``i``'s message leaves at ``now``; False when the link lost it."""
        self.sent[i] += 1
        if self.ideal:
            self._queue[i].append((now, now, self._seq, msg))
            self._seq += 1
            return True
        if self._lost(i):
            self.lost[i] += 1
            return False
        due = now + self._delay(i)
        if self.spec.order == "fifo":
            due = max(due, self._last_due[i])
            self._last_due[i] = due
            self._queue[i].append((due, now, self._seq, msg))
        else:
            q = self._queue[i]
            q.append((due, now, self._seq, msg))
            if len(q) > 1 and q[-2][0] > due:            # keep the queue sorted by due time
                self._queue[i] = deque(sorted(q, key=lambda e: (e[0], e[2])))
        self._seq += 1
        return True

    # ---------------------------------------------------------------- receiving
    def poll(self, now: float) -> list[int]:
        """Deliver everything due by ``now``; returns the endpoints whose held sample
        changed."""
        changed = []
        for i, q in enumerate(self._queue):
            got = False
            while q and q[0][0] <= now:
                _, t_sent, _, msg = q.popleft()
                h = self.held[i]
                if h is not None and t_sent < h[0]:
                    self.stale[i] += 1
                    continue
                self.held[i] = (t_sent, msg)
                if self.history is not None:
                    self.history[i].append(self.held[i])
                self.delivered[i] += 1
                got = True
            if got:
                changed.append(i)
        return changed

    def latest(self, i: int):
        """The newest sample endpoint ``i``'s receiver has (None before the first)."""
        h = self.held[i]
        return None if h is None else h[1]

    def sample_at(self, i: int, t: float):
        """Endpoint ``i``'s newest received sample sent at or before ``t`` (the receiver's
        clock: what another endpoint's held sample was sent at), from the last ``keep``
        (the channel's): the cable sample of the payload sample's instant when it arrived,
        else the newest older one; the oldest kept when every kept one is newer; None
        before the first. Needs ``keep`` > 0."""
        hist = self.history[i]
        for h in reversed(hist):
            if h[0] <= t:
                return h[1]
        return hist[0][1] if hist else None

    def age(self, i: int, now: float) -> float:
        """now - send time of the held sample (inf before the first)."""
        h = self.held[i]
        return float("inf") if h is None else float(now - h[0])

    def in_flight(self) -> int:
        return sum(len(q) for q in self._queue)

    def stats(self) -> dict:
        return {"sent": self.sent.copy(), "lost": self.lost.copy(), "delivered": self.delivered.copy(),
                "stale": self.stale.copy()}


@dataclass(frozen=True)
class LinkSpec:
    """``link`` section: ``uplink`` (m = n + 1 endpoints: vehicle i's cable state, then
    the payload's sample) and ``downlink`` (n: vehicle i's command) and ``seed``."""

    uplink: ChannelSpec
    downlink: ChannelSpec
    seed: int = 1

    @classmethod
    def from_params(cls, params: Mapping, n: int) -> "LinkSpec":
        d = params.get("link") or {}
        if not isinstance(d, Mapping):
            raise ConfigError("parameter section 'link' must be a mapping")
        check_known(d, ("uplink", "downlink", "seed"), "link")
        seed = number(d.get("seed", 1), "link.seed")
        if seed < 0 or seed != int(seed):
            raise ConfigError(f"link.seed must be a non-negative integer, got {d.get('seed')!r}")
        return cls(ChannelSpec.from_dict(d.get("uplink"), n + 1, "link.uplink"),
                   ChannelSpec.from_dict(d.get("downlink"), n, "link.downlink"), int(seed))

    @property
    def is_ideal(self) -> bool:
        return self.uplink.is_ideal and self.downlink.is_ideal

    def channels(self, dt: float | None = None, up0=None, down0=None, t0: float = 0.0, keep_up: int = 0):
        """(uplink, downlink) Channels; ``dt`` given: on the lockstep clock (periods);
        ``keep_up``: the uplink's receivers keep that many samples (Channel.sample_at)."""
        return (self.channel("uplink", dt, up0, t0, keep_up), self.channel("downlink", dt, down0, t0))

    def nominal_downlink_periods(self, dt: float) -> int:
        """[periods] the downlink latency the ground station plans with (delay
        compensation, sanm_payload_controller.delay_prediction): latency + the jitter's
        mean, the slowest vehicle's, in whole control periods of ``dt`` [s]."""
        s = self.downlink
        return int(np.rint(np.max(s.latency + s.jitter) / dt)) if s.latency.size else 0

    def channel(self, direction: str, dt: float | None = None, initial=None, t0: float = 0.0,
                keep: int = 0) -> "Channel":
        """One direction's Channel (``uplink`` | ``downlink``), seeded as in :meth:`channels`:
        every receiving end built from the same spec draws the same losses and delays (the
        ground station's two nodes see one uplink; vehicle i's node uses endpoint i of the
        downlink, whose draws do not depend on the other endpoints' traffic)."""
        spec = {"uplink": self.uplink, "downlink": self.downlink}[direction]
        if dt is not None:
            spec = spec.in_periods(dt)
        seed = np.random.SeedSequence(self.seed).generate_state(2)[0 if direction == "uplink" else 1]
        return Channel(spec, int(seed), initial, t0, keep)


def delay_line(delay, m: int, initial: list, dt: float | None = None) -> Channel:
    """A fixed delay of ``delay`` [s] (scalar or m values) on m endpoints, lossless, in order:
    the plant's actuator delay (``plant.actuator_delay``, ESC/motor latency: the rotors
    apply each vehicle's command that much later). ``initial``: what each endpoint holds
    before the first delivery; ``dt`` given: on the lockstep clock (whole periods)."""
    lat = floats(delay, "plant.actuator_delay", (1, m), broadcast=m)
    lat = np.full(m, lat[0]) if lat.size == 1 else lat
    if np.any(lat < 0) or np.any(lat > 10.0):
        raise ConfigError(f"plant.actuator_delay must be in [0, 10] s, got {lat.tolist()}")
    z = np.zeros(m)
    spec = ChannelSpec(lat, z, loss=z, p_gb=z, p_bg=np.ones(m), loss_good=z, loss_bad=z)
    if dt is not None:
        spec = spec.in_periods(dt)
    return Channel(spec, 0, initial, -np.inf)


class ReceivingEnd:
    """One receiving end of the link inside a node (ROS-free; the graph's controller
    nodes hold one): what arrives at ``now`` is sent into its :class:`Channel` at
    ``now`` and the node acts on what the channel delivered by then. ``now``: the step
    k in lockstep (``period`` [s] given: delays are whole periods, ages are reported in
    seconds), the wall clock [s] in real time. Before anything was delivered an endpoint
    holds the first sample that reached it (the start's state, known before the run),
    as the ROS-free loop's ends do (sanm_bringup.analysis.numpy_loop). ``slack`` [s]: in
    real time a node acts once per tick of its own, so it takes what is due by the
    nearest tick (now + half its period): the delay rounds to whole ticks as in lockstep,
    instead of a tick's jitter adding a period to a latency of whole periods."""

    def __init__(self, channel: Channel, period: float | None = None, slack: float = 0.0):
        self.ch = channel
        self.period = period
        self.slack = slack

    def send(self, i: int, sample: Any, now: float) -> None:
        """Endpoint ``i``'s ``sample`` (copied by the caller) leaves now."""
        ch = self.ch
        if ch.held[i] is None:
            ch.held[i] = (-np.inf, sample)
            if ch.history is not None:
                ch.history[i].append(ch.held[i])
        ch.send(i, sample, now)

    def take(self, i: int, now: float) -> Any:
        """What the receiver holds for endpoint ``i`` once everything due by ``now``
        arrived (None before anything was sent)."""
        self.ch.poll(now + self.slack)
        h = self.ch.held[i]
        return None if h is None else h[1]

    def deliver(self, i: int, sample: Any, now: float) -> Any:
        """:meth:`send` then :meth:`take` (lockstep: the sample of step k leaves at k)."""
        self.send(i, sample, now)
        return self.take(i, now)

    def age(self, i: int, now: float) -> float:
        """[s] how old endpoint ``i``'s held sample is (0 at the start's seed)."""
        h = self.ch.held[i]
        if h is None or h[0] == -np.inf:
            return 0.0
        a = float(now - h[0])
        return a * self.period if self.period is not None else a


#: the ground station's uplink fields: vehicle i's (its cable), the payload's (motion capture)
VEHICLE_FIELDS = ("q", "w")
PAYLOAD_FIELDS = ("x0", "quat0", "v0", "W0", "sec", "nsec")


class GroundStationUplink:
    """The uplink's end at a ground-station node (payload or cable controller): the
    state message of step k (a dict of arrays as sanm_common.wire.subscribe reads
    SystemState; (n, 3) ``q``/``w`` and the payload's fields, whichever are there) goes
    out endpoint by endpoint (vehicle i's cable state on endpoint i, the payload sample
    on endpoint n, as LinkSpec defines them) and :meth:`view` returns the state the
    ground station acts on: the newest delivered sample of each endpoint, with the
    current message's ``step`` and stamp kept (what the node publishes is stamped with
    the step it answers), and ``t_sample`` [s] the time the payload sample describes."""

    def __init__(self, spec: LinkSpec, n: int, period: float | None, slack: float = 0.0, keep: int = 0):
        self.n = n
        #: keep > 0: the view is aligned (each cable sample from the payload sample's instant)
        self.aligned = keep > 0
        self.end = ReceivingEnd(spec.channel("uplink", period, keep=keep), period, slack)

    def view(self, m: Mapping, now: float) -> tuple[dict, float]:
        n, end = self.n, self.end
        out = dict(m)
        pay = {k: (np.array(m[k]) if isinstance(m[k], np.ndarray) else m[k]) for k in PAYLOAD_FIELDS if k in m}
        pay = end.deliver(n, pay, now)
        for k, v in pay.items():
            if k not in ("sec", "nsec"):
                out[k] = v
        t_sample = pay["sec"] + pay["nsec"] * 1e-9          # (sanm_common.wire.seconds)
        keys = [k for k in VEHICLE_FIELDS if k in m]
        rows = {k: np.empty_like(m[k]) for k in keys}
        t_ref = end.ch.held[n][0]       # when the payload sample was sent (the link's clock)
        for i in range(n):
            got = end.deliver(i, tuple(m[k][i].copy() for k in keys), now)
            if self.aligned:
                got = end.ch.sample_at(i, t_ref)
            for k, v in zip(keys, got):
                rows[k][i] = v
        out.update(rows)
        return out, t_sample

    def ages(self, now: float) -> np.ndarray:
        """[s] (n + 1,) the held samples' ages: vehicles 1..n, then the payload."""
        return np.array([self.end.age(i, now) for i in range(self.n + 1)])
