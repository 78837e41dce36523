"""Project-wide pytest fixtures.

* ``ros_graph``  - an :class:`sanm_bringup.orchestration.graph.InProcessGraph`: nodes in
  this process on their own rclpy Context and a private ROS domain, spun on
  an executor in the background, torn down even when the test fails.
* ``ros_processes`` - a :class:`sanm_bringup.orchestration.graph.ProcessGraph`: nodes as
  separate OS processes (``ros2 run``), always reaped; their logs are in the
  test's tmp_path and are printed when the test fails.

Every process a test starts carries ``$SANM_TEST_SESSION`` (this session's pid):
after each test module, and at the end of the session, a ROS node process of
this session still running is an error (it is killed and named), and `fastdds
shm clean` removes what killed participants left in /dev/shm
(pytest_sessionfinish).
"""
from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config"
SESSION_ENV = "SANM_TEST_SESSION"
os.environ.setdefault(SESSION_ENV, str(os.getpid()))     # inherited by every process a test starts


def alive(pid: int) -> bool:
    """``pid`` runs (exists and is no zombie)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def processes_with(marker: str) -> list[int]:
    """The live processes whose environment holds ``marker`` (``NAME=value``)."""
    out, want = [], marker.encode()
    for p in os.listdir("/proc"):
        if not p.isdigit() or int(p) == os.getpid():
            continue
        try:
            with open(f"/proc/{p}/environ", "rb") as fh:
                if want in fh.read().split(b"\0") and alive(int(p)):
                    out.append(int(p))
        except OSError:
            continue
    return out


def leftover_nodes() -> dict[int, str]:
    """This session's ROS node processes still running: pid -> command line."""
    out = {}
    for pid in processes_with(f"{SESSION_ENV}={os.environ[SESSION_ENV]}"):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as fh:
                cmd = fh.read().replace(b"\0", b" ").decode(errors="replace").strip()
        except OSError:
            continue
        if "--ros-args" in cmd:
            out[pid] = cmd
    return out


def _end_leftovers() -> dict[int, str]:
    left = leftover_nodes()
    if left:
        import time
        time.sleep(2.0)                    # (one that is just ending is no leftover)
        left = {pid: cmd for pid, cmd in leftover_nodes().items() if pid in left}
    for pid in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return left


@pytest.fixture(scope="module", autouse=True)
def no_node_left_behind():
    """No ROS node process a test of this module started may outlive the module."""
    yield
    left = _end_leftovers()
    if left:
        pytest.fail("ROS processes left running (killed now): "
                    + "; ".join(f"{pid}: {cmd[:200]}" for pid, cmd in left.items()), pytrace=False)


@pytest.fixture
def ros_graph():
    from sanm_bringup.orchestration.graph import InProcessGraph

    g = InProcessGraph()
    try:
        yield g
    finally:
        g.close()


@pytest.fixture
def ros_processes(tmp_path, request):
    from sanm_bringup.orchestration.graph import ProcessGraph

    g = ProcessGraph(tmp_path / "proc-logs")
    try:
        yield g
    finally:
        g.close()
        rep = getattr(request.node, "rep_call", None)
        if rep is not None and rep.failed:
            for mp in g.procs:
                print(f"----- {mp.name} (exit {mp.poll()}) -----\n{mp.output()[-4000:]}")


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, "rep_" + rep.when, rep)


def pytest_sessionfinish(session, exitstatus):
    """No node of this session may be left running; then remove the shared-memory files
    of the Fast DDS participants this session's tests killed (the fault tests SIGKILL
    nodes, and a killed participant leaves its segments in /dev/shm: 250 MB had gathered
    here by session 7). ``fastdds shm clean`` (Fast DDS's own tool, in the wheel) removes
    only those no live process holds; ProcessGraph runs it too whenever one of its
    processes died by a signal."""
    left = _end_leftovers()
    if left:
        print("\nROS processes of this session left running (killed now): "
              + "; ".join(f"{pid}: {cmd[:200]}" for pid, cmd in left.items()))
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
    try:
        from sanm_bringup.orchestration.graph import shm_clean, shm_clean_orphan_ports
    except ImportError:           # (a tree of before issue 21: its tests of the new rules fail, not this)
        import shutil
        import subprocess

        def shm_clean():
            if shutil.which("fastdds"):
                subprocess.run([shutil.which("fastdds"), "shm", "clean"], capture_output=True, timeout=60)

        def shm_clean_orphan_ports():
            return []
    shm_clean()
    shm_clean_orphan_ports()      # what fastdds shm clean cannot judge (no lock file beside the port)
