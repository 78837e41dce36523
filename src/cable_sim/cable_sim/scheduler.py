"""When the plant steps, and with which commands: the plant node's scheduler.
Plain Python/numpy, no rclpy: every wall time is an argument ([s wall],
``time.monotonic()`` in the node), so the logic is tested without sleeping
(tests/cable_sim/test_scheduler.py). The node (:mod:`cable_sim.plant_node`)
converts messages to command dicts, calls this, steps the plant and publishes.

Modes (``sim.mode``, parameters of :class:`cable_sim.run_config.PlantRunConfig`):

* ``lockstep``: step k is integrated once a command stamped k arrived from
  every vehicle (:meth:`Scheduler.offer`); a repeat of an answered step or a
  stale one is ignored. While the graph discovers itself the node resends
  the state of step k every ``sim.resend_period`` (the controllers answer
  repeats idempotently); a vehicle silent for ``sim.lockstep_timeout`` stops
  the run with one line naming the silent vehicles and the step.
* ``realtime``: a step per wall-clock tick of ``1 / sim.control_rate`` with a
  zero-order hold on each vehicle's latest command. Real time starts armed:
  once every vehicle answered step 0, or after ``sim.realtime.arm_timeout``.

In both modes the rotors apply the held commands through the actuator delay
``plant.actuator_delay`` [s] (ESC/motor latency, off by default; lockstep: whole
periods): :meth:`Scheduler.applied`. The radio link between the ground station
and the vehicles is not here: its receiving ends are in the controller nodes
(sanm_common.link, docs/link_study.md).

Both modes start when the node reports its graph complete and
``sim.start_delay`` has passed. Every command is checked
(:class:`CommandHold`): NaN/inf, a vehicle_id not matching its topic, |thrust|
beyond ``sim.max_thrust`` [N] or a moment component beyond ``sim.max_moment``
[N m] is rejected with a line naming the vehicle and the field, and the
vehicle's last valid command is held.
"""
from __future__ import annotations

from typing import Callable, Mapping

import numpy as np

from sanm_common import topics
from sanm_common.link import delay_line

from .run_config import PlantRunConfig

#: what the node does after :meth:`Scheduler.start_up` / :meth:`Scheduler.tick`
WAIT, PUBLISH, STEP, STALLED, INCOMPLETE = range(5)


def _ignore(line: str) -> None:
    pass


class CommandHold:
    """The last valid command of each vehicle: thrust ``f`` (n) [N], moment
    ``M`` (n, 3) [N m], and ``step`` (n) the newest step held (-1: none yet).

    A command is a dict ``thrust``, ``moment``, ``step``, ``vehicle_id`` (as
    :func:`sanm_common.wire.subscribe` reads QuadrotorCommand)."""

    def __init__(self, f0: np.ndarray, M0: np.ndarray, max_thrust: float, max_moment: float,
                 warn: Callable[[str], None] = _ignore):
        self.f, self.M = np.array(f0, dtype=float), np.array(M0, dtype=float)
        self.step = np.full(self.f.size, -1, dtype=np.int64)
        self.max_thrust, self.max_moment = max_thrust, max_moment
        self.warn = warn
        self.rejected = 0

    def reason(self, i: int, m: Mapping) -> str | None:
        """Why vehicle ``i``'s (0-based) command is unfit to hold, or None."""
        if m["vehicle_id"] != i + 1:
            return f"vehicle_id {m['vehicle_id']} on {topics.quad_command(i + 1)}"
        if not (np.isfinite(m["thrust"]) and np.isfinite(m["moment"]).all()):
            return "non-finite thrust/moment"
        if abs(float(m["thrust"])) > self.max_thrust:
            return f"thrust {float(m['thrust']):.4g} N beyond sim.max_thrust {self.max_thrust:g} N"
        if float(np.abs(m["moment"]).max()) > self.max_moment:
            return (f"moment {np.round(m['moment'], 4).tolist()} N m beyond sim.max_moment "
                    f"{self.max_moment:g} N m")
        return None

    @staticmethod
    def rejected_line(i: int, m: Mapping, why: str) -> str:
        """The warning of vehicle ``i``'s command ``m`` rejected for ``why``."""
        return f"rejected command for quad{i + 1} at step {m['step']}: {why}; holding its last valid command"

    def accept(self, i: int, m: Mapping) -> bool:
        """Hold the command if it is valid; else count it, warn, keep the old one."""
        why = self.reason(i, m)
        if why is not None:
            self.rejected += 1
            self.warn(self.rejected_line(i, m, why))
            return False
        self.f[i] = m["thrust"]
        self.M[i] = m["moment"]
        self.step[i] = max(self.step[i], int(m["step"]))
        return True


class ActuatorDelay:
    """``plant.actuator_delay`` [s] (one value or n): ESC/motor latency, the rotors apply
    each vehicle's held command that much later (sanm_common.link.delay_line; lockstep:
    whole periods, ``dt`` given). Before the delay first passes: ``f0`` (n) [N], ``M0``
    (n, 3) [N m]. :meth:`of` is None when the delay is zero (the rotors apply the hold)."""

    def __init__(self, delay, f0, M0, dt: float | None = None):
        self.n = n = len(f0)
        self.line = delay_line(delay, n, [(float(f0[i]), np.array(M0[i], dtype=float)) for i in range(n)], dt)

    @classmethod
    def of(cls, delay, f0, M0, dt: float | None = None) -> "ActuatorDelay | None":
        return cls(delay, f0, M0, dt) if np.any(np.asarray(delay, dtype=float)) else None

    def apply(self, f: np.ndarray, M: np.ndarray, now: float) -> tuple[np.ndarray, np.ndarray]:
        """The held (f, M) enter at ``now`` (step or [s wall]); returns what the rotors apply."""
        a = self.line
        for i in range(self.n):
            a.send(i, (float(f[i]), M[i].copy()), now)
        a.poll(now)
        return (np.array([a.latest(i)[0] for i in range(self.n)]),
                np.array([a.latest(i)[1] for i in range(self.n)]))


class Series:
    """A per-step statistic of bounded memory: values in a buffer allocated (and
    touched, so the process's memory does not grow while it fills) at the start for
    ``capacity`` values; beyond that the rest are not kept (``dropped`` counts them).
    Reads as the array of the values kept (``len``, indexing, ``np.asarray``)."""

    #: the most values kept: 2**22 steps (2.9 h at 400 Hz; 32 MB of float64)
    MAX = 1 << 22

    def __init__(self, capacity: int, dtype=np.float64):
        self._buf = np.zeros(max(1, min(int(capacity), self.MAX)), dtype=dtype)
        self._buf.fill(0)
        self._n = 0
        self.dropped = 0

    def append(self, v) -> None:
        if self._n < self._buf.size:
            self._buf[self._n] = v
            self._n += 1
        else:
            self.dropped += 1

    def extend(self, vs) -> None:
        for v in vs:
            self.append(v)

    def values(self) -> np.ndarray:
        return self._buf[:self._n]

    def __array__(self, dtype=None, copy=None):
        v = self.values()
        return v if dtype is None else v.astype(dtype)

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i):
        return self.values()[i]

    def tolist(self) -> list:
        return self.values().tolist()


def command_age_clause(ages) -> str:
    """Held command ages [steps] (0: the current step's) as one clause of the run's last line."""
    if len(ages) == 0:
        return "; no command from every vehicle arrived"
    a = np.asarray(ages)
    return (f"; held command age median {np.median(a):.0f}, p99 {np.percentile(a, 99):.0f}, "
            f"max {a.max()} steps ({np.mean(a <= 1):.0%} of steps within 1)")


def step_time_clause(walls, period: float) -> str:
    """Wall time of a step [ms] after the first fifth (start-up), median and p99, and
    the real-time factor over those steps; ``walls`` [s wall] when each step was taken,
    ``period`` [s] simulated per step. Empty under 20 steps."""
    w = np.asarray(walls)
    if w.size < 20:
        return ""
    d = np.diff(w[w.size // 5:])
    rtf = period * d.size / max(1e-9, float(w[-1] - w[w.size // 5]))
    return (f"; step wall median {1e3 * np.median(d):.3f} ms, p99 {1e3 * np.percentile(d, 99):.3f} ms, "
            f"real-time factor {rtf:.2f}")


class Scheduler:
    """The run of one plant: start-up, the step k to integrate next, the held
    commands (``hold``) and what the rotors apply (:meth:`applied`), the run's end and
    its statistics.

    ``f0`` (n) [N], ``M0`` (n, 3) [N m]: the initial hold; ``now`` [s wall]:
    construction (the start-up timeout counts from it); ``warn``: takes the
    rejected-command and arm-timeout lines."""

    def __init__(self, cfg: PlantRunConfig, f0: np.ndarray, M0: np.ndarray, now: float,
                 warn: Callable[[str], None] = _ignore):
        self.cfg, self.warn = cfg, warn
        self.hold = CommandHold(f0, M0, cfg.max_thrust, cfg.max_moment, warn)
        self.n = self.hold.f.size
        self.lockstep = cfg.mode == "lockstep"
        #: the actuator delay (sanm_common.link.delay_line) between the held commands and the rotors
        self.actuator = ActuatorDelay.of(cfg.actuator_delay, self.hold.f, self.hold.M,
                                         cfg.period if self.lockstep else None)
        self.k = 0
        self.n_steps = int(round(cfg.duration / cfg.period))
        self.got: dict[int, Mapping] = {}      # lockstep: the commands of step k so far
        self.started = self.armed = False      # armed (realtime): real time has begun
        self.done = self.failed = False
        self.message = ""
        self.t_progress = now                  # [s wall] start-up, then the last step taken
        self.t_sent = 0.0                      # [s wall] the state of step k last published
        self.t_wall0: float | None = None      # [s wall] simulated time 0
        self.t_done: float | None = None
        self._ready_at: float | None = None    # [s wall] the graph was first complete
        # bounded and allocated now: a long run's statistics must not grow its memory (the soak)
        self.step_walls = Series(self.n_steps + 1)               # [s wall] each step taken (perf_counter)
        self.cmd_age = Series(self.n_steps + 1, np.int64)        # realtime: age of the oldest held command [steps]

    # -- start-up ------------------------------------------------------------
    def start_up(self, now: float, ready: bool) -> int:
        """Before step 0 (``ready``: the node's graph is complete): PUBLISH step 0 once
        ``sim.start_delay`` passed since it first was, INCOMPLETE after
        ``sim.startup_timeout`` (in either mode), else WAIT."""
        if ready:
            if self._ready_at is None:
                self._ready_at = now
            if now - self._ready_at < self.cfg.start_delay:
                return WAIT
            self.started = True
            self.t_wall0 = self.t_progress = now
            return PUBLISH
        if now - self.t_progress > self.cfg.startup_timeout:
            return INCOMPLETE
        return WAIT

    # -- commands ------------------------------------------------------------
    def offer(self, i: int, m: Mapping) -> bool:
        """Lockstep: vehicle ``i``'s command; True when it completed step k (every
        command of the step is then checked and held: integrate it)."""
        if not self.take(i, m["step"], m):
            return False
        got = self.got
        accept = self.hold.accept
        for j, cmd in got.items():
            accept(j, cmd)
        got.clear()
        return True

    def take(self, i: int, step: int, item) -> bool:
        """Lockstep: vehicle ``i``'s command ``item`` answering ``step``, kept in :attr:`got`
        (a repeat of an answered step, or a stale one, is not); True when it completed step
        k - the caller then holds the step's commands (:meth:`offer`'s accept, or the plant
        node's compiled step) and clears :attr:`got`."""
        if self.done or step != self.k or i in self.got:
            return False
        self.got[i] = item
        return len(self.got) >= self.n

    def send(self, i: int, m: Mapping, now: float) -> None:
        """Realtime: vehicle ``i``'s command received at ``now`` [s wall]: checked and held."""
        if not self.done:
            self.hold.accept(i, m)

    def applied(self, now: float) -> tuple[np.ndarray, np.ndarray]:
        """(f (n,) [N], M (n, 3) [N m]) the rotors apply in step k: the held commands, or
        with ``plant.actuator_delay`` the ones held that long ago (lockstep: ``now`` is
        ignored, the clock is the step k; realtime: ``now`` [s wall]). Before the delay has
        passed once: the initial hold."""
        h = self.hold
        if self.actuator is None:
            return h.f, h.M
        return self.actuator.apply(h.f, h.M, self.k if self.lockstep else now)

    # -- the timer -----------------------------------------------------------
    def tick(self, now: float) -> int:
        """After start-up, the node's timer at ``now`` [s wall]. Lockstep (every
        ``sim.resend_period / 4``): STALLED after ``sim.lockstep_timeout`` without a
        step, PUBLISH (resend) after ``sim.resend_period`` without a publication.
        Realtime (every period): STEP, or while not yet armed PUBLISH (resend step 0)
        / WAIT."""
        cfg = self.cfg
        if self.lockstep:
            if now - self.t_progress > cfg.lockstep_timeout:
                return STALLED
            return PUBLISH if now - self.t_sent > cfg.resend_period else WAIT
        held = self.hold.step
        if not self.armed:
            # real time starts once every vehicle answered step 0: the loop closes from
            # its first step, as in lockstep, instead
            # of running open-loop while the chain's first messages are under way
            if held.min() < 0 and now - self.t_progress <= cfg.rt_arm_timeout:
                return PUBLISH if now - self.t_sent > cfg.resend_period else WAIT
            if held.min() < 0:
                silent = ", ".join(self._quads(lambda i: held[i] < 0))
                self.warn(f"realtime start: no command for step 0 from {silent} "
                          f"within sim.realtime.arm_timeout = {cfg.rt_arm_timeout} s; "
                          "starting with their initial hold")
            self.armed = True
            self.t_wall0 = self.t_progress = now
        oldest = int(held.min())
        if oldest >= 0:
            self.cmd_age.append(self.k - oldest)
        return STEP

    def stepped(self, now: float, perf: float) -> bool:
        """The plant integrated step k at ``now`` [s wall] (``perf``: perf_counter [s]);
        True when that was the run's last step."""
        self.k += 1
        self.t_progress = now
        self.step_walls.append(perf)
        return self.k >= self.n_steps

    # -- the run's end -------------------------------------------------------
    def finish(self, failed: bool, message: str, now: float) -> None:
        self.done, self.failed, self.message = True, failed, message
        self._t_final = now

    def repeat_final(self, now: float, every: float = 0.1) -> bool:
        """True every ``every`` s [wall] after :meth:`finish`: while the plant lingers it
        repeats its final status (a node that missed it would see only silence)."""
        if now - self._t_final < every:
            return False
        self._t_final = now
        return True

    def finished(self, now: float) -> bool:
        """Done, and ``sim.linger`` [s wall] passed since it was first asked at ``now``."""
        if not self.done:
            return False
        if self.t_done is None:
            self.t_done = now
        return now - self.t_done >= self.cfg.linger

    def exit_code(self) -> int:
        """0 when the run completed."""
        return 1 if self.failed or not self.done else 0

    def real_time_factor(self, now: float, t: float) -> float:
        """Simulated ``t`` [s] over the wall time since it began (0 before)."""
        if self.t_wall0 is None or now <= self.t_wall0:
            return 0.0
        return t / (now - self.t_wall0)

    def _quads(self, pick: Callable[[int], bool]) -> list[str]:
        return [f"quad{i + 1}" for i in range(self.n) if pick(i)]

    def silent(self) -> list[str]:
        """Lockstep: the vehicles whose command of step k has not arrived."""
        return self._quads(lambda i: i not in self.got)

    def timeout_message(self, t: float) -> str:
        """The STALLED line; ``t`` [s] the plant's time."""
        return (f"lockstep timeout at step {self.k} (t = {t:.4f} s): "
                f"no command from {', '.join(self.silent())} within {self.cfg.lockstep_timeout} s")

    def _where(self, t: float) -> str:
        return f"at step {self.k} (t = {t:.4f} s)" if self.started else "during start-up"

    def gone_message(self, name: str, t: float, verb: str = "went silent",
                     detail: str = "its process ended or hangs") -> str:
        """Node ``name`` ``left`` (``detail``: its reason) or ``went silent`` (lost its
        liveliness); ``t`` [s] the plant's time."""
        return f"{name} {verb} {self._where(t)}: {detail}"

    def stopped_message(self, why: str, t: float) -> str:
        """The plant itself leaves before the end for ``why`` (``cable_sim stopped by signal SIGTERM``)."""
        return f"{why} {self._where(t)}"

    def end_clause(self, completed: bool) -> str:
        """The statistics clause of the run's last line: the held commands' ages
        (realtime), the step wall times (lockstep, when the run ``completed``)."""
        if not self.lockstep:
            return command_age_clause(self.cmd_age)
        return step_time_clause(self.step_walls, self.cfg.period) if completed else ""
