"""Exposure: DDS discovery stays on this host unless the user opens it, and what
killed processes leave behind (Fast DDS shared-memory segments and locks) does
not break the next run."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

#: the smallest project node, in a process of its own (not a `ros2 run` executable: setup.py)
SMOKE = [sys.executable, "-m", "sanm_bringup.orchestration.smoke"]
PROBE = "import sanm_common, os; print(os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE'))"


def _env_without(var: str) -> dict:
    return {k: v for k, v in os.environ.items() if k != var}


def test_discovery_is_localhost_by_default_and_the_users_choice_wins():
    var = "ROS_AUTOMATIC_DISCOVERY_RANGE"
    out = subprocess.run([sys.executable, "-c", PROBE], env=_env_without(var), capture_output=True, text=True)
    assert out.stdout.strip() == "LOCALHOST", out.stderr
    out = subprocess.run([sys.executable, "-c", PROBE], env={**_env_without(var), var: "SUBNET"},
                         capture_output=True, text=True)
    assert out.stdout.strip() == "SUBNET"
    # and the shell setup for by-hand use
    root = os.environ.get("SANM_ROOT", ".")
    sh = subprocess.run(["bash", "-c", f"unset {var}; source {root}/scripts/env.sh; echo ${var}"],
                        capture_output=True, text=True)
    assert sh.stdout.strip().splitlines()[-1] == "LOCALHOST", sh.stderr


@pytest.mark.slow
def test_a_graph_killed_with_sigkill_does_not_break_the_next_run(tmp_path):
    from sanm_bringup.orchestration.run import GraphRun, run_scenario

    run = GraphRun("group_a", "baseline", tmp_path / "bag1", tmp_path / "logs1", layout="processes",
                   extra={"sim.duration": 60.0}).start()
    try:
        assert run.wait_until(0.3) is not None, "the first run never got going"
        for name in run.procs:                       # every process at once: nothing cleans up
            run.kill(name, signal.SIGKILL)
        time.sleep(0.5)
    finally:
        run.close()
    # Fast DDS leaves /dev/shm segments and port locks of the dead processes behind
    res = run_scenario("group_a", "baseline", tmp_path / "bag2", tmp_path / "logs2", layout="processes",
                       extra={"sim.duration": 0.5}, timeout=300.0)
    assert res.ok, res.message


def test_a_killed_node_leaves_no_shared_memory_behind(tmp_path):
    """A SIGKILLed participant leaves its Fast DDS segment in /dev/shm (181 such were found
    after a probe run); ProcessGraph.close removes what no live process holds
    (`fastdds shm clean`) whenever one of its processes died by a signal."""
    import re
    from pathlib import Path
    from sanm_bringup.orchestration.graph import ProcessGraph

    def own_segments(pid: int) -> set[str]:
        try:
            with open(f"/proc/{pid}/maps") as fh:
                return set(re.findall(r"(/dev/shm/fastrtps_[0-9a-f]{16})$", fh.read(), re.M))
        except OSError:
            return set()
    with ProcessGraph(tmp_path) as g:
        p = g.popen(SMOKE, "smoke")
        t0 = time.monotonic()
        while not own_segments(p.popen.pid) and time.monotonic() - t0 < 60:
            assert p.poll() is None, p.output()
            time.sleep(0.2)
        segments = own_segments(p.popen.pid)
        assert segments, "the node mapped no Fast DDS segment"
        os.killpg(p.popen.pid, signal.SIGKILL)
        p.popen.wait(10)
        assert all(Path(s).exists() for s in segments)         # the kill left them behind
    assert not any(Path(s).exists() for s in segments), segments
