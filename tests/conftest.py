"""Project-wide pytest fixtures.

* ``ros_graph``  - an :class:`sanm_bringup.graph.InProcessGraph`: nodes in
  this process on their own rclpy Context and a private ROS domain, spun on
  an executor in the background, torn down even when the test fails.
* ``ros_processes`` - a :class:`sanm_bringup.graph.ProcessGraph`: nodes as
  separate OS processes (``ros2 run``), always reaped; their logs are in the
  test's tmp_path and are printed when the test fails.

At the end of a session `fastdds shm clean` removes what killed participants left in
/dev/shm (pytest_sessionfinish).
"""
from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config"


@pytest.fixture
def ros_graph():
    from sanm_bringup.graph import InProcessGraph

    g = InProcessGraph()
    try:
        yield g
    finally:
        g.close()


@pytest.fixture
def ros_processes(tmp_path, request):
    from sanm_bringup.graph import ProcessGraph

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
    """Remove the shared-memory files of the Fast DDS participants this session's
    tests killed (the fault tests SIGKILL nodes, and a killed participant leaves its
    segments in /dev/shm: 250 MB had gathered here by session 7). ``fastdds shm clean``
    (Fast DDS's own tool, in the wheel) removes only those no live process holds;
    ProcessGraph runs it too whenever one of its processes died by a signal."""
    from sanm_bringup.graph import shm_clean
    shm_clean()
