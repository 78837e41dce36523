"""sanm_bringup.orchestration.graph.ProcessGraph: a node process whose launcher was killed
(so that ProcessGraph.close never ran) ends itself instead of running on."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests.conftest import alive

ROOT = Path(__file__).resolve().parents[2]

_LAUNCHER = """
import sys, time
from sanm_bringup.orchestration.graph import ProcessGraph
g = ProcessGraph(sys.argv[1])
p = g.popen([sys.executable, sys.argv[2] + "/bench/floor.py", "attitude_controller:1", "--ros-args",
             "--params-file", sys.argv[2] + "/config/base_sim.yaml",
             "--params-file", sys.argv[2] + "/config/base_controller.yaml",
             "-p", "vehicle_id:=1", "-r", "__ns:=/quad1"], "node")
print(p.popen.pid, flush=True)
time.sleep(600)
"""


def _threads(pid: int) -> int:
    try:
        return len(os.listdir(f"/proc/{pid}/task"))
    except OSError:
        return 0




def test_a_node_ends_when_its_launcher_is_killed(tmp_path):
    launcher = subprocess.Popen([sys.executable, "-c", _LAUNCHER, str(tmp_path), str(ROOT)],
                                stdout=subprocess.PIPE, text=True)
    try:
        child = int(launcher.stdout.readline())
        log = tmp_path / "node.log"
        t0 = time.monotonic()
        while _threads(child) < 4 and time.monotonic() - t0 < 60:
            time.sleep(0.2)      # until rclpy is up (DDS's threads run)
        time.sleep(1.0)
        assert alive(child)
        launcher.send_signal(signal.SIGKILL)
        launcher.wait(10)
        t1 = time.monotonic()
        while alive(child) and time.monotonic() - t1 < 10:
            time.sleep(0.1)
        assert not alive(child), log.read_text()[-2000:]
        assert "is gone; leaving" in log.read_text()
    finally:
        launcher.kill()
        try:
            os.kill(child, signal.SIGKILL)
        except (ProcessLookupError, UnboundLocalError):
            pass


def test_orphan_shm_ports_are_removed_and_used_ones_kept(tmp_path):
    """A port file with no listener's lock file and no process mapping it goes (with its mutex);
    one with a lock file, and one this process has mapped, stay."""
    import mmap
    from sanm_bringup.orchestration.graph import shm_clean_orphan_ports
    for n in ("fastrtps_port101", "fastrtps_port102", "fastrtps_port103"):
        (tmp_path / n).write_bytes(b"\0" * 4096)
        (tmp_path / f"sem.{n}_mutex").write_bytes(b"\0" * 32)
    (tmp_path / "fastrtps_port102_el").write_bytes(b"")          # a listener holds it
    (tmp_path / "fastrtps_e41f4f5e61cb86db").write_bytes(b"\0")   # a segment: not a port, left alone
    with open(tmp_path / "fastrtps_port103", "r+b") as fh:
        mapped = mmap.mmap(fh.fileno(), 4096)                    # a process uses it
        removed = shm_clean_orphan_ports(tmp_path)
        mapped.close()
    assert sorted(removed) == ["fastrtps_port101", "sem.fastrtps_port101_mutex"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "fastrtps_e41f4f5e61cb86db", "fastrtps_port102", "fastrtps_port102_el", "fastrtps_port103",
        "sem.fastrtps_port102_mutex", "sem.fastrtps_port103_mutex"]
