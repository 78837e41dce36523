"""``--live`` of ``run`` and ``demo``: the live view (:mod:`sanm_bringup.live.live_view_node`)
as one more process on the run's ROS domain, started before the run's nodes so
that a client sees the run from its first step.

* :func:`add_arguments` - ``--live``, ``--live-host``, ``--live-port``;
* :class:`LiveProcess` - ``ros2 run sanm_bringup live_view`` on a domain of its
  own lease (the run is started on it), waits until it serves
  (:meth:`LiveProcess.wait_ready`: a port in use is the live view's own one
  line, as a ConfigError), :meth:`LiveProcess.linger` keeps it serving the
  run's end until Ctrl-C, :meth:`LiveProcess.close` reaps it.

The live view is never composed into the graph's process: whatever it costs, it
costs in its own process (and a client only costs what it subscribes).
"""
from __future__ import annotations

import signal
import time
from pathlib import Path

from sanm_common.errors import ConfigError


def add_arguments(ap) -> None:
    ap.add_argument("--live", action="store_true",
                    help="also serve the run over the Foxglove WebSocket protocol (ros2 run sanm_bringup "
                         "live_view; Foxglove: Open connection -> ws://HOST:PORT)")
    ap.add_argument("--live-host", default="127.0.0.1", metavar="HOST",
                    help="the live view's address (default 127.0.0.1: this machine only)")
    ap.add_argument("--live-port", type=int, default=8765, metavar="PORT", bounds=(1, 65535),
                    help="the live view's port (default 8765, Foxglove's default)")


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port free on ``host`` now (for tests and benchmarks: it may be taken again)."""
    import socket
    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def ros_args(host: str, port: int) -> tuple[str, ...]:
    """config/live.yaml, then the address given on the command line."""
    from ..common.scenarios import config_dir
    return ("--params-file", str(config_dir() / "live.yaml"), "-p", f"live.host:={host}", "-p", f"live.port:={port}")


def print_command(host: str, port: int) -> str:
    """The live view's command, as ``run --print`` prints each process."""
    from .graph import portable_cmd, ros2_run_cmd
    return f"# live_view\n{portable_cmd(ros2_run_cmd('sanm_bringup', 'live_view', (), ros_args(host, port)))}"


class LiveProcess:
    def __init__(self, logdir: Path, host: str, port: int, ros_args_more: tuple[str, ...] = ()) -> None:
        """``ros_args_more``: more of the live view's ``--ros-args`` (e.g. ``-p live.max_rate:=60``)."""
        from .domain import DomainLease
        from .graph import ProcessGraph
        if not 0 <= port <= 65535:
            raise ConfigError(f"--live-port must be in [0, 65535], got {port}")
        self.domain = DomainLease()
        self.graph = ProcessGraph(logdir, domain=self.domain)
        self.proc = self.graph.run("sanm_bringup", "live_view", ros_args=ros_args(host, port) + tuple(ros_args_more),
                                   name="live_view")
        self.url = f"ws://{host}:{port}"

    def wait_ready(self, timeout: float = 60.0) -> str:
        """Wait until it serves; returns its URL. ConfigError (its own last line) when it ended."""
        import re
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            m = re.search(r"serving (ws://\S+)", self.proc.output())
            if m:
                self.url = m.group(1)
                return self.url
            if self.proc.poll() is not None:
                lines = [ln for ln in self.proc.output().splitlines() if ln.strip()]
                raise ConfigError((lines[-1] if lines else f"live view exited with code {self.proc.poll()}")
                                  .removeprefix("live_view: "))
            time.sleep(0.1)
        raise ConfigError(f"the live view did not start within {timeout:.0f} s (its log: {self.proc.log})")

    def linger(self) -> None:
        """Until SIGINT/SIGTERM (or the live view's own end): it keeps serving the run's end."""
        got: list[int] = []
        old = {s: signal.signal(s, lambda n, _f: got.append(n)) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            while not got and self.proc.poll() is None:
                time.sleep(0.1)
        finally:
            for s, h in old.items():
                signal.signal(s, h)

    def close(self) -> None:
        try:
            self.graph.close()
        finally:
            self.domain.release()
