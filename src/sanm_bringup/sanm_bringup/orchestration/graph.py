"""Run project nodes without launch: in one process, or as OS processes.

:class:`InProcessGraph` creates any set of nodes in this process on their own
rclpy Context and a private ROS domain (:mod:`.domain`), spins them on an
executor in a background thread and tears everything down on ``close()``,
even when the caller failed. :class:`ProcessGraph` starts nodes the way a
user's terminals do (``ros2 run <pkg> <exe> --ros-args ...``) and always
reaps them (SIGINT, then SIGTERM, then SIGKILL, per process group).
"""
from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import Callable, Iterable, Sequence

from .domain import DomainLease


class _Graph:
    """What both graphs share: ``with`` closes them, and the domain is released by the
    graph that leased it."""

    def _release_domain(self) -> None:
        if self._own_domain:
            self.domain.release()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class InProcessGraph(_Graph):
    """Nodes in this process on a private Context and domain.

    ``executor``: 'single' (rclpy SingleThreadedExecutor) or 'events'
    (rclpy.experimental.EventsExecutor, much faster in one process).
    """

    def __init__(self, executor: str = "single", domain: DomainLease | None = None):
        import rclpy
        from rclpy.context import Context

        self._own_domain = domain is None
        self.domain = domain or DomainLease()
        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain.domain_id)
        if executor == "events":
            from rclpy.experimental import EventsExecutor
            self.executor = EventsExecutor(context=self.context)
        elif executor == "single":
            from rclpy.executors import SingleThreadedExecutor
            self.executor = SingleThreadedExecutor(context=self.context)
        else:
            raise ValueError(f"unknown executor '{executor}' (use 'single' or 'events')")
        self.nodes: list = []
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.errors: list[BaseException] = []

    def add(self, factory: Callable[..., object], *args, **kwargs):
        """Create a node with ``factory(*args, context=self.context, **kwargs)``."""
        node = factory(*args, context=self.context, **kwargs)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def start(self) -> "InProcessGraph":
        """Spin the executor in a background thread."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._spin, name="sanm-graph-spin", daemon=True)
            self._thread.start()
        return self

    def _spin(self) -> None:
        from sanm_common.ros_spin import drive
        try:
            drive(self.executor, self._stop.is_set, period=0.02, ok=self.context.ok, nodes=self.nodes)
        except Exception as exc:  # keep it for the test to see, stop spinning
            self.errors.append(exc)

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Wait (spinning in the background) until ``predicate()`` or timeout."""
        self.start()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.errors:
                raise self.errors[0]
            if predicate():
                return True
            time.sleep(0.002)
        return bool(predicate())

    def spin_here_until(self, predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Spin in the calling thread (no background thread: fastest) until
        ``predicate()`` or timeout; the project's drive loop
        (:func:`sanm_common.ros_spin.drive`), the predicate checked every 20 ms."""
        from sanm_common.ros_spin import drive
        if self._thread is not None:
            raise RuntimeError("already spinning in the background; use spin_until")
        deadline = time.monotonic() + timeout
        drive(self.executor, lambda: predicate() or time.monotonic() > deadline, period=0.02,
              ok=self.context.ok, nodes=self.nodes)
        return bool(predicate())

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        for node in self.nodes:
            try:
                self.executor.remove_node(node)
                node.destroy_node()
            except Exception:
                pass
        self.nodes.clear()
        try:
            self.executor.shutdown(timeout_sec=1.0)
        except Exception:
            pass
        if self.context.ok():
            import rclpy
            rclpy.shutdown(context=self.context)
        self._release_domain()


def ros2_run_cmd(package: str, executable: str, args: Sequence[str] = (), ros_args: Sequence[str] = ()) -> list[str]:
    """The argv of ``ros2 run package executable [args] --ros-args [ros_args]``."""
    return ["ros2", "run", package, executable, *args] + (["--ros-args", *ros_args] if ros_args else [])


#: how a printed command names the checkout: scripts/env.sh exports it on every machine
ROOT_VAR = "SANM_ROOT"


def portable_cmd(argv: Sequence[str], root=None) -> str:
    """``argv`` as one shell line (``shlex.join``), every path inside the checkout (``root``,
    default :func:`sanm_bringup.common.scenarios.repo_root`) written ``"$SANM_ROOT"/<path in
    it>`` - a whole argument or the value of a ``name:=value`` - so that the line works on
    another machine whose checkout lies elsewhere (``run --print``)."""
    import shlex
    from pathlib import Path

    if root is None:
        from ..common.scenarios import repo_root
        root = repo_root()
    roots = {str(Path(root)).rstrip("/"), str(Path(root).resolve()).rstrip("/")}

    def inside(text: str) -> str | None:
        for r in sorted(roots, key=len, reverse=True):
            if text == r:
                return f'"${ROOT_VAR}"'
            if text.startswith(r + "/"):
                return f'"${ROOT_VAR}"/' + shlex.quote(text[len(r) + 1:])
        return None

    out = []
    for a in argv:
        name, sep, value = a.partition(":=")
        if sep and "/" not in name:
            v = inside(value)
            if v is not None:
                out.append(shlex.quote(name + sep) + v)
                continue
        v = inside(a)
        out.append(v if v is not None else shlex.quote(a))
    return " ".join(out)


class ManagedProcess:
    """One started process with its log file."""

    def __init__(self, name: str, popen: subprocess.Popen, log: Path):
        self.name, self.popen, self.log = name, popen, log

    def poll(self):
        return self.popen.poll()

    def output(self) -> str:
        try:
            return self.log.read_text(errors="replace")
        except OSError:
            return ""


def shm_clean() -> None:
    """``fastdds shm clean`` (Fast DDS's own tool, in the wheel): remove the shared-memory
    segments of participants that died (a SIGKILLed process leaves them in /dev/shm);
    segments a live process holds are kept."""
    import shutil
    tool = shutil.which("fastdds")
    if tool is None:
        return
    try:
        subprocess.run([tool, "shm", "clean"], capture_output=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        pass


SHM_DIR = Path("/dev/shm")


def shm_clean_orphan_ports(shm_dir: Path = SHM_DIR) -> list[str]:
    """Remove the Fast DDS port files (``fastrtps_port<N>`` and its ``sem.fastrtps_port<N>_mutex``)
    that nobody listens on and no process maps; returns the names removed.

    A listening participant holds ``fastrtps_port<N>_el`` (or ``_sl``) beside its port;
    ``fastdds shm clean`` judges a port by that lock file alone, so a port whose lock
    file is gone while the port stays (what SIGKILLed runs leave: 12 files per killed
    graph here, 640 after a day of tests) is never removed by it. Here a port without
    a lock file is removed when no live process has it (or its mutex) mapped or open
    (/proc/<pid>/maps, /proc/<pid>/fd). For the end of a test session, when no node of
    it runs: a participant creating a port this instant could lose it."""
    try:
        names = set(os.listdir(shm_dir))
    except OSError:
        return []
    ports = [n for n in names if n.startswith("fastrtps_port") and n[len("fastrtps_port"):].isdigit()
             and f"{n}_el" not in names and f"{n}_sl" not in names]
    if not ports:
        return []
    used: set[str] = set()
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/maps") as fh:
                used.update(line.split()[-1] for line in fh if str(shm_dir) in line)
            for fd in os.listdir(f"/proc/{pid}/fd"):
                try:
                    used.add(os.readlink(f"/proc/{pid}/fd/{fd}"))
                except OSError:
                    pass
        except OSError:
            continue
    removed = []
    for n in ports:
        files = [n, f"sem.{n}_mutex"]
        if any(str(shm_dir / f) in used for f in files):
            continue
        for f in files:
            try:
                (shm_dir / f).unlink()
                removed.append(f)
            except FileNotFoundError:
                pass
            except OSError:
                break
    return removed


class ProcessGraph(_Graph):
    """Nodes as separate OS processes on a private domain; always reaped."""

    def __init__(self, logdir: str | Path, domain: DomainLease | None = None,
                 env: dict | None = None, prefix: Sequence[str] = ()):
        """``prefix``: a command every process is started under (e.g. :func:`.layouts.rt_prefix`)."""
        self._own_domain = domain is None
        self.domain = domain or DomainLease()
        self.logdir = Path(logdir)
        self.logdir.mkdir(parents=True, exist_ok=True)
        self.env = dict(os.environ if env is None else env)
        self.env["ROS_DOMAIN_ID"] = str(self.domain.domain_id)
        self.env.setdefault("PYTHONUNBUFFERED", "1")
        # a node whose launcher died (killed before close() ran) ends itself (sanm_common.ros_spin)
        from sanm_common.ros_spin import LAUNCHER_ENV
        self.env[LAUNCHER_ENV] = str(os.getpid())
        self.procs: list[ManagedProcess] = []
        self.prefix = list(prefix)

    def run(self, package: str, executable: str, ros_args: Sequence[str] = (),
            args: Sequence[str] = (), name: str | None = None, prefix: Sequence[str] = ()) -> ManagedProcess:
        """``ros2 run package executable [args] --ros-args [ros_args]`` (under ``prefix``
        too, after the graph's own)."""
        return self.popen(ros2_run_cmd(package, executable, args, ros_args), name or executable, prefix)

    def popen(self, cmd: Iterable[str], name: str, prefix: Sequence[str] = ()) -> ManagedProcess:
        from sanm_common import localhost_over_udp
        env = dict(self.env)
        localhost_over_udp(env)     # (the DDS transport as the range this process is given asks: also
        log = self.logdir / f"{name}.log"   # for a non-Python one, e.g. `fastdds discovery`)
        fh = open(log, "w")
        p = subprocess.Popen(self.prefix + list(prefix) + list(cmd), stdout=fh, stderr=subprocess.STDOUT,
                             stdin=subprocess.DEVNULL, env=env, start_new_session=True)
        fh.close()
        mp = ManagedProcess(name, p, log)
        self.procs.append(mp)
        return mp

    @staticmethod
    def _signal_group(p: subprocess.Popen, sig: int) -> None:
        try:
            os.killpg(p.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def stop(self, mp: ManagedProcess, grace: float = 5.0, first: int = signal.SIGINT) -> int | None:
        """``first`` (SIGINT), then SIGTERM, then SIGKILL the process group; return the exit code."""
        self.stop_all([mp], grace, first)
        return mp.popen.poll()

    def stop_all(self, procs: Sequence[ManagedProcess], grace: float = 5.0, first: int = signal.SIGINT) -> None:
        """Stop ``procs`` together: ``first`` to every process group at once, SIGTERM to
        those still there after ``grace`` s, SIGKILL after 2 s more; then SIGKILL whatever
        a node left behind in its group. Where a process died by a signal, Fast DDS's
        ``fastdds shm clean`` removes the shared memory it left in /dev/shm (only what no
        live process holds)."""
        for sig, wait in ((first, grace), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            live = [mp.popen for mp in procs if mp.popen.poll() is None]
            if not live:
                break
            for p in live:
                self._signal_group(p, sig)
            deadline = time.monotonic() + wait
            while any(p.poll() is None for p in live) and time.monotonic() < deadline:
                time.sleep(0.02)
        for mp in procs:
            self._signal_group(mp.popen, signal.SIGKILL)      # children the node left behind in its group
        if any((mp.popen.poll() or 0) < 0 for mp in procs):
            shm_clean()

    def close(self, first: int = signal.SIGINT) -> None:
        """Stop every process (:meth:`stop_all`, ``first`` the first signal) and release the domain."""
        self.stop_all(list(reversed(self.procs)), first=first)
        self._release_domain()
