"""The end of a run, as every node other than the plant sees it.

A run ends when the plant says so on /run_status (DONE or FAILED, with its
reason), or when the plant leaves or goes silent (its beacon,
:mod:`sanm_common.liveliness`). :class:`RunEnd` follows both; with
``sim.exit_on_done`` (default true) the node is then ``finished()`` after a
short linger (its last outputs still go out and get recorded), and its exit
code says how the run ended: 0 completed, 1 failed - or left before the end
(a signal, its launcher gone: :func:`sanm_common.ros_spin.departing`). So a
node started by hand ends with the run it served, and nothing of a run
outlives it. The node's own beacon is made here too.
"""
from __future__ import annotations

import time
from typing import Mapping

from . import liveliness, members
from .ros_params import data_qos
from .ros_spin import departing

LINGER = 0.3      # [s wall] after the end, before finished()
#: [s wall] the same after the plant's silence: a plant that is alive may still say how the run
#: ended. Seen: after a vehicle's SIGKILL every node lost the plant's liveliness for about a
#: second (most likely its DDS sends to the dead process stalled), and the plant then ended the run FAILED
#: naming the vehicle; that reason is the run's.
SILENCE_LINGER = 1.5


class RunEnd:
    def __init__(self, node, sim: Mapping) -> None:
        from sanm_msgs.msg import RunStatus

        from .topics import RUN_STATUS
        self.node = node
        self.exit_on_done = bool(sim.get("exit_on_done", True))
        self.lease = float(sim.get("liveliness_lease", 1.0))
        self.failed = False
        self.reason = ""
        self.t_end: float | None = None
        #: the stamp [ns, sim time] of the plant's final status (that of its last published
        #: state); None when the run ended by the plant's silence
        self.final_stamp: int | None = None
        self.by_silence = False     # the run ended by the plant's departure (so far: its final status may still come)
        self._done_states = (RunStatus.STATE_DONE, RunStatus.STATE_FAILED)
        self._failed_state = RunStatus.STATE_FAILED
        # the run's QoS: a stranger's status cannot end the run (sanm_common.ros_params.data_qos)
        node.create_subscription(RunStatus, RUN_STATUS, self._on_status, data_qos(10))
        self._beacon = liveliness.beacon(node, self.lease) if self.lease > 0 else None
        self._stepping = False      # the plant's first state arrived: the run grace applies
        self.seen: set[str] = set()  # the plant (its beacon or a status) was seen
        self.members: dict = {}      # the run's plant: (start, token) of its beacon's hello
        self._watch = (liveliness.watch(node, [liveliness.PLANT], self.lease, self._on_gone,
                                        grace=lambda: liveliness.RUN_GRACE if self._stepping
                                        else liveliness.START_GRACE, seen=self.seen,
                                        on_second=lambda _n, line: node.get_logger().warning(line),
                                        members=self.members)
                       if self.lease > 0 else [])
        # a plant that never comes ends the wait too (sim.startup_timeout), saying why it may not
        self.startup_timeout = float(sim.get("startup_timeout", 120.0))
        self._startup = node.create_timer(self.startup_timeout, self._on_startup_timeout)
        self._on_end: list = []

    def on_end(self, callback) -> None:
        """Call ``callback()`` once, when the run ends (the plant's final status, its
        silence or no plant at all); before the linger, so what it publishes is recorded."""
        self._on_end.append(callback)

    def _ended(self) -> None:
        for callback in self._on_end:
            callback()

    def from_the_plant(self, m) -> bool:
        """The status comes from the run's plant: its header.frame_id is the token of the
        plant's beacon (a second plant on the domain has another; a status without one, of
        a plant with liveliness off or of a test, counts)."""
        if not m.header.frame_id:
            return True
        plant = self.members.get(liveliness.PLANT)
        if plant is None:       # (its hello not seen yet: the first plant that speaks is the run's)
            self.members[liveliness.PLANT] = plant = (0.0, m.header.frame_id)
        return m.header.frame_id == plant[1]

    def _on_startup_timeout(self) -> None:
        self._startup.cancel()
        if self.t_end is None and not self.seen:
            line = members.no_plant(self.startup_timeout, liveliness.peers(self.node))
            self.node.get_logger().error(line)
            self.failed, self.reason, self.t_end = True, line, time.monotonic()
            self._ended()

    def _on_status(self, m) -> None:
        if not self.from_the_plant(m):
            return
        self.seen.add(liveliness.PLANT)
        if m.state != 0:                 # RUNNING (or ended): the plant is stepping
            self._stepping = True
        # the plant's own final word counts, also when its silence ended the run a moment ago
        if m.state in self._done_states and (self.t_end is None or self.by_silence):
            failed = m.state == self._failed_state
            self.final_stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
            if failed:
                self.node.get_logger().error(f"the run failed: {m.message}; ending")
            self.failed, self.reason, self.by_silence = failed, m.message, False
            if self.t_end is None:
                self.t_end = time.monotonic()
                self._ended()

    def _on_gone(self, name: str, verb: str, detail: str) -> None:
        if self.t_end is None:
            self.node.get_logger().error(f"{name} {verb} ({detail}); the run is over")
            self.failed, self.reason, self.t_end = True, f"{name} {verb}: {detail}", time.monotonic()
            self._ended()
            # the plant's final status may still come: after a silence the plant may still be
            # alive, and after its leaving the status it sent before may arrive later (two
            # writers: DDS keeps no order between them; seen as a recorder's "failed: cable_sim
            # left: finished" of a completed run)
            self.by_silence = True

    @property
    def beacon(self):
        """The node's beacon (None with ``sim.liveliness_lease`` 0)."""
        return self._beacon

    def admitted(self) -> bool:
        """This node may take part in the run (its beacon: :meth:`liveliness.Beacon.admitted`)."""
        return self._beacon is None or self._beacon.admitted()

    @property
    def ended(self) -> bool:
        """The run ended, or this node leaves before its end (:func:`departing`)."""
        return self.t_end is not None or departing() is not None

    def finished(self) -> bool:
        """The run ended at least LINGER s ago (SILENCE_LINGER when by the plant's
        departure) and this node should exit."""
        linger = SILENCE_LINGER if self.by_silence else LINGER
        return self.exit_on_done and self.t_end is not None and time.monotonic() - self.t_end >= linger

    def exit_code(self) -> int:
        """1 when the run failed, or when this node leaves before the run's end."""
        if self.t_end is None:
            return 1 if departing() is not None else 0
        return 1 if self.failed else 0

    def verdict(self) -> str | None:
        """The run's end in one line (a bag's ``sanm.run_end``): ``completed: ...``,
        ``failed: ...``, or None when this node has not seen it."""
        if self.t_end is not None:
            return ("failed: " if self.failed else "completed: ") + self.reason
        why = departing()
        return None if why is None else f"failed: {self.node.get_name()} left before the run's end: {why}"
