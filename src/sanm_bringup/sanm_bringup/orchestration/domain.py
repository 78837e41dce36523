"""Private ROS domain IDs for tests, benchmarks and demo runs.

Two test runs on one machine must never hear each other. Each user of the
graph takes a domain ID from a pool and holds an exclusive ``flock`` on
``$TMPDIR/sanm-ros-domain-<id>.lock`` while it runs; a crashed holder's lock
is released by the kernel. Fast DDS maps domain d to UDP ports
7400 + 250 d + ..., valid up to d = 232 on one host.

A released ID rests for ``QUARANTINE_S`` before it is handed out again: a
participant killed with SIGKILL never announces its end, and other
participants keep its endpoints until its lease expires (Fast DDS default
20 s). Handing the ID straight to the next test made stale publishers and
subscriptions look like the new graph's (a recorder opening its gate on a
dead run's publishers, a plant's wait "seeing" a vehicle that was killed).
The release time is written into the lock file, so the rest holds across
processes too.

And an ID some live process uses already is passed over, leased or not (a node a
crashed test left behind, a ``ros2 run`` by hand with that ROS_DOMAIN_ID): a
Fast DDS participant on this host holds its metatraffic unicast port
7410 + 250 d + 2 p (participant p = 0, 1, ...) for as long as it lives
(:func:`occupied`).
"""
from __future__ import annotations

import fcntl
import os
import random
import socket
import tempfile
import time
from pathlib import Path

POOL = range(100, 230)
#: seconds a released ID rests; > Fast DDS's default participant lease (20 s)
QUARANTINE_S = 30.0


class DomainLease:
    """An exclusive ROS domain ID; ``release()`` (or ``with``) gives it back."""

    def __init__(self, pool: range = POOL, quarantine_s: float = QUARANTINE_S):
        self.domain_id: int | None = None
        self._fh = None
        ids = list(pool)
        random.Random(os.getpid()).shuffle(ids)  # spread concurrent runs
        lockdir = Path(tempfile.gettempdir())
        resting = []   # (released at, id, open locked file): used only if no rested ID is free
        now = time.time()
        for d in ids:
            fh = open(lockdir / f"sanm-ros-domain-{d}.lock", "a+")
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                continue
            if occupied(d):
                fcntl.flock(fh, fcntl.LOCK_UN)
                fh.close()
                continue
            released = _released_at(fh)
            if now - released < quarantine_s:
                resting.append((released, d, fh))
                continue
            self.domain_id, self._fh = d, fh
            break
        else:
            if resting:   # every free ID was released recently: take the longest rested
                resting.sort(key=lambda r: r[0])
                _, self.domain_id, self._fh = resting.pop(0)
        for _, _, fh in resting:
            fcntl.flock(fh, fcntl.LOCK_UN)
            fh.close()
        if self._fh is None:
            raise RuntimeError(f"no free ROS domain ID in {pool.start}..{pool.stop - 1}")

    def release(self) -> None:
        if self._fh is not None:
            self._fh.seek(0)
            self._fh.truncate()
            self._fh.write(f"{time.time():.3f}\n")
            self._fh.flush()
            fcntl.flock(self._fh, fcntl.LOCK_UN)
            self._fh.close()
            self._fh = None

    def __enter__(self) -> "DomainLease":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


#: participants per domain looked for by :func:`occupied`
PARTICIPANTS = 10


def occupied(domain_id: int, participants: int = PARTICIPANTS) -> bool:
    """Some process on this host has a DDS participant on ``domain_id``: one of the
    metatraffic unicast ports of participants 0 .. participants-1 (RTPS's port
    mapping: 7400 + 250 d + 10 + 2 p) cannot be bound."""
    for p in range(participants):
        port = 7400 + 250 * domain_id + 10 + 2 * p
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind(("0.0.0.0", port))
            except OSError:
                return True
    return False


def _released_at(fh) -> float:
    """The release time a previous holder wrote into the lock file [s, Unix]; 0 if none."""
    fh.seek(0)
    try:
        return float(fh.read().strip() or 0.0)
    except ValueError:
        return 0.0
