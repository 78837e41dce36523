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
PROBE = ("import sanm_common, os; print(os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE'), "
         "os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE'))")
RANGE, PROFILES = "ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTRTPS_DEFAULT_PROFILES_FILE"


def _env_without(*names: str) -> dict:
    return {k: v for k, v in os.environ.items() if k not in names + ("SANM_FASTDDS_SHM", "SANM_FASTDDS_PROFILE")}


def _probe(**env) -> list[str]:
    out = subprocess.run([sys.executable, "-c", PROBE], env={**_env_without(RANGE, PROFILES), **env},
                         capture_output=True, text=True)
    return out.stdout.split()


def test_discovery_is_localhost_over_udp_by_default_and_the_users_choice_wins():
    # unset or LOCALHOST: rmw's LOCALHOST setup over UDPv4 alone (config/fastdds/localhost_udp.xml)
    for env in ({}, {RANGE: "LOCALHOST"}):
        rng, xml = _probe(**env)
        assert rng == "SYSTEM_DEFAULT" and xml.endswith("config/fastdds/localhost_udp.xml"), (env, rng, xml)
    assert _probe(**{RANGE: "SUBNET"}) == ["SUBNET", "None"]
    assert _probe(**{RANGE: "LOCALHOST", "SANM_FASTDDS_SHM": "1"}) == ["LOCALHOST", "None"]
    assert _probe(**{PROFILES: "/x/mine.xml"}) == ["LOCALHOST", "/x/mine.xml"]
    # a process started from one of the project's with another range drops the inherited profile
    from sanm_common import localhost_over_udp
    inherited = dict(os.environ)
    localhost_over_udp(inherited)
    for told, want in (({RANGE: "SUBNET"}, ("SUBNET", None)), ({"SANM_FASTDDS_SHM": "1"}, ("LOCALHOST", None)),
                       ({}, ("SYSTEM_DEFAULT", inherited[PROFILES]))):
        env = {**inherited, **told}
        localhost_over_udp(env)
        assert (env[RANGE], env.get(PROFILES)) == want, told
    # and the shell setup for by-hand use (the ros2 CLI in that shell stays on this host too)
    root = os.environ.get("SANM_ROOT", ".")
    sh = subprocess.run(["bash", "-c", f"unset {RANGE}; source {root}/scripts/env.sh; echo ${RANGE}"],
                        capture_output=True, text=True)
    assert sh.stdout.strip().splitlines()[-1] == "LOCALHOST", sh.stderr


def test_a_project_process_uses_no_shared_memory_transport():
    """Its DDS participant maps no Fast DDS shared-memory port or segment (with rmw's own
    LOCALHOST setup, SANM_FASTDDS_SHM=1, it does: the probe can tell)."""
    code = ("import sanm_common, rclpy; rclpy.init(); n = rclpy.create_node('shm_probe'); "
            "print(sum('/dev/shm/fastrtps' in ln for ln in open('/proc/self/maps')))")
    counts = {}
    for shm in ("0", "1"):
        env = {**_env_without(RANGE, PROFILES), "SANM_FASTDDS_SHM": shm}
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
        counts[shm] = int(out.stdout.split()[-1])
    assert counts["0"] == 0 and counts["1"] > 0, counts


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
    (`fastdds shm clean`) whenever one of its processes died by a signal. (The project's own
    processes use no shared memory unless told SANM_FASTDDS_SHM=1, as here; the ros2 CLI does.)"""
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
        g.env.pop(PROFILES, None)
        g.env.update({RANGE: "LOCALHOST", "SANM_FASTDDS_SHM": "1"})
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
