"""A node of a running multi-process graph made to leave it, and when the others noticed:
what ``tests/integration/test_faults.py`` asserts and ``studies/kill_notice.py`` measures
(docs/reliability.md §1: a killed node never stalls the others).

A node notices a departure when it logs a line naming the node gone (``went silent``,
``ended by``, `` left ``, ``stopped by signal``: sanm_common.liveliness and the plant's
run end); each process's log lines carry ROS's epoch stamps, so a notice is that stamp
minus the wall time of the signal.
"""
from __future__ import annotations

import re
import time
from dataclasses import dataclass
from pathlib import Path

#: the process that leaves -> the name the others must give
KINDS = {"cable_sim": "cable_sim", "payload_controller": "payload_controller",
         "cable_controller": "cable_controller", "attitude_controller_2": "quad2/attitude_controller",
         "recorder": "recorder"}
_STAMP = re.compile(r"\[(?:ERROR|WARN|INFO)\] \[(\d+\.\d+)\] \[[^\]]+\]: (.*)")
_GONE = ("went silent", "ended by", " left ", "stopped by signal")


def notice_time(log: str, silent: str) -> float | None:
    """Wall time [s, epoch] of the first line of ``log`` naming ``silent`` as gone (None: none)."""
    for line in log.splitlines():
        m = _STAMP.search(line)
        if m and silent in m.group(2) and any(w in m.group(2) for w in _GONE):
            return float(m.group(1))
    return None


def wait_ended(run, t0: float, timeout: float = 30.0) -> dict[str, float]:
    """Wait (at most ``timeout`` s) until every process of ``run`` (a GraphRun) ended:
    name -> seconds from ``t0`` [monotonic] until it had."""
    ended: dict[str, float] = {}
    while len(ended) < len(run.procs) and time.monotonic() - t0 < timeout:
        for name, p in run.procs.items():
            if name not in ended and p.poll() is not None:
                ended[name] = time.monotonic() - t0
        time.sleep(0.02)
    return ended


@dataclass
class Departure:
    """One run's departure: ``notice`` other node -> [s wall] from the signal to its line
    naming the victim (None: it never said so); ``ended`` process -> [s wall] from the
    signal to its exit (those that ended within the wait), ``codes`` its exit code (None:
    still running) and ``logs`` its output; the run's ``message``, ``ok`` and ``bag``; the
    step the plant had published when the signal went (``step_at_kill``)."""
    victim: str
    signal: str
    notice: dict[str, float | None]
    ended: dict[str, float]
    codes: dict[str, int | None]
    logs: dict[str, str]
    message: str
    ok: bool
    bag: Path
    step_at_kill: int

    def wrong(self, notice_limit: float) -> str | None:
        """Why this departure went wrong (a node that never named the victim, or named it
        later than ``notice_limit`` s; a run whose end does not name it), or None."""
        silent = KINDS[self.victim]
        missing = sorted(n for n, t in self.notice.items() if t is None)
        if missing:
            return f"never named {silent}: {', '.join(missing)}"
        late = {n: round(t, 2) for n, t in self.notice.items() if t > notice_limit}
        if late:
            return f"named {silent} late: {late}"
        if self.ok or silent not in self.message.replace("ended by SIGKILL", "went silent"):
            return f"the run's end does not name {silent}: {self.message}"
        return None


def leave_once(victim: str, sig: str, bag, logs, at: float = 0.5, duration: float = 60.0,
               scenario: str = "group_a", controller: str = "baseline") -> Departure:
    """Start ``scenario`` in the ``processes`` layout, send ``sig`` (a signal's name) to
    ``victim`` once the run is ``at`` s [sim] in, and wait for every process to end."""
    import signal as signals

    from .run import GraphRun
    run = GraphRun(scenario, controller, bag, logs, layout="processes",
                   extra={"sim.duration": duration}).start()
    try:
        last = run.wait_until(at)
        if last is None or last.sim_time < at:
            raise RuntimeError("the run never got going")
        step = int(run.mon.last.step)
        t_epoch, t0 = time.time(), time.monotonic()
        run.kill(victim, getattr(signals, sig))
        ended = wait_ended(run, t0)
        out = {name: p.output() for name, p in run.procs.items()}
        res = run.wait(timeout=30)
    finally:
        run.close()
    notice = {}
    for name in run.procs:
        if name != victim:
            t = notice_time(out[name], KINDS[victim])
            notice[name] = None if t is None else t - t_epoch
    codes = {name: p.poll() for name, p in run.procs.items()}
    return Departure(victim, sig, notice, ended, codes, out, res.message, res.ok, Path(res.bag), step)
