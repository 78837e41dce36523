"""Private ROS domain IDs for tests, benchmarks and demo runs.

Two test runs on one machine must never hear each other. Each user of the
graph takes a domain ID from a pool and holds an exclusive ``flock`` on
``$TMPDIR/sanm-ros-domain-<id>.lock`` while it runs; a crashed holder's lock
is released by the kernel. Fast DDS maps domain d to UDP ports
7400 + 250 d + ..., valid up to d = 232 on one host.
"""
from __future__ import annotations

import fcntl
import os
import random
import tempfile
from pathlib import Path

POOL = range(100, 230)


class DomainLease:
    """An exclusive ROS domain ID; ``release()`` (or ``with``) gives it back."""

    def __init__(self, pool: range = POOL):
        self.domain_id: int | None = None
        self._fh = None
        ids = list(pool)
        random.Random(os.getpid()).shuffle(ids)  # spread concurrent runs
        lockdir = Path(tempfile.gettempdir())
        for d in ids:
            fh = open(lockdir / f"sanm-ros-domain-{d}.lock", "w")
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                continue
            self.domain_id, self._fh = d, fh
            return
        raise RuntimeError(f"no free ROS domain ID in {pool.start}..{pool.stop - 1}")

    def release(self) -> None:
        if self._fh is not None:
            fcntl.flock(self._fh, fcntl.LOCK_UN)
            self._fh.close()
            self._fh = None

    def __enter__(self) -> "DomainLease":
        return self

    def __exit__(self, *exc) -> None:
        self.release()
