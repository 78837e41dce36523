"""Slow end-to-end: every layout obeys a signal. SIGINT or SIGTERM to ``run``,
``demo`` or a container in the middle of a run - in ``processes``, ``split`` and
``composed`` (where one process carries the whole lockstep and its executor never
runs dry) - ends every node of the run within 5 s, leaves no process behind,
closes the bag with the run end "stopped by signal ..." and exits non-zero."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tests.conftest import alive, processes_with

END_S = 5.0          # [s wall] the bound: every node of the run has ended
RUN = [sys.executable, "-m", "sanm_bringup.run"]
DEMO = [sys.executable, "-m", "sanm_bringup.demo"]


def launched_by(pid: int) -> list[int]:
    """The processes a ProcessGraph of process ``pid`` started (their $SANM_LAUNCHER_PID)."""
    return processes_with(f"SANM_LAUNCHER_PID={pid}")


class Started:
    """A ``run``/``demo`` subprocess whose output is collected as it comes."""

    def __init__(self, cmd, cwd: Path):
        self.p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=cwd)
        self.buf: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for ch in iter(lambda: self.p.stdout.read(1), ""):
            self.buf.append(ch)

    def text(self) -> str:
        return "".join(self.buf)

    def wait_for(self, phrase: str, timeout: float) -> bool:
        t0 = time.monotonic()
        while phrase not in self.text() and self.p.poll() is None and time.monotonic() - t0 < timeout:
            time.sleep(0.05)
        return phrase in self.text()

    def wait_for_sim(self, pattern: str, timeout: float, lo: float = 0.5, hi: float = 60.0) -> bool:
        """Wait until a progress line shows a simulated time in [lo, hi] s: the middle of the run.
        (A lockstep run goes several times faster than real time and the launcher's monitor may
        join /run_status late, so no particular sim-time string is ever guaranteed to be printed.)"""
        t0 = time.monotonic()
        rx = re.compile(pattern)
        while self.p.poll() is None and time.monotonic() - t0 < timeout:
            if any(lo <= float(m) <= hi for m in rx.findall(self.text())):
                return True
            time.sleep(0.05)
        return False


def _run_end(bag: Path) -> str:
    from sanm_bringup.bags.bagio import custom_data, open_reader
    r = open_reader(bag)
    try:
        return custom_data(r).get("sanm.run_end", "")
    finally:
        r.close()


def _end_all(started: Started, members: list[int], sig: int, target: int) -> tuple[float, float]:
    """Send ``sig`` to ``target``; (seconds until every member ended, until the launcher ended)."""
    t0 = time.monotonic()
    os.kill(target, sig)
    t_members = t_launcher = None
    while time.monotonic() - t0 < 60 and (t_members is None or t_launcher is None):
        now = time.monotonic() - t0
        if t_members is None and not any(alive(m) for m in members):
            t_members = now
        if t_launcher is None and started.p.poll() is not None:
            t_launcher = now
        time.sleep(0.02)
    for m in members:                      # (never leave one behind, whatever the verdict)
        if alive(m):
            os.kill(m, signal.SIGKILL)
    if started.p.poll() is None:
        started.p.kill()
    assert t_members is not None, f"processes of the run still there 60 s after {signal.Signals(sig).name}"
    assert t_launcher is not None, started.text()[-2000:]
    return t_members, t_launcher


@pytest.mark.slow
@pytest.mark.parametrize("layout, sig", [("processes", "SIGTERM"), ("split", "SIGTERM"), ("composed", "SIGTERM"),
                                         ("composed", "SIGINT")])
def test_a_signal_to_run_ends_every_node_and_closes_the_bag(layout, sig, tmp_path):
    bag = tmp_path / "bag"
    run = Started(RUN + ["group_a", "--controller", "baseline", "--duration", "120", "--layout", layout,
                         "--bag", str(bag), "--logs", str(tmp_path / "logs")], tmp_path)
    assert run.wait_for_sim(r"sim +(\d+\.\d+)/", 180), run.text()[-2000:]
    members = launched_by(run.p.pid)
    assert members, "no process of the run found"
    t_members, t_run = _end_all(run, members, getattr(signal, sig), run.p.pid)
    out = run.text()
    assert t_members <= END_S, f"the run's processes took {t_members:.2f} s to end"
    assert run.p.returncode == 128 + getattr(signal, sig), (run.p.returncode, out[-1500:])
    assert "Traceback" not in out
    assert "\r" not in out, "progress redrawn in place on a pipe (cli.Progress: whole lines there)"
    last = out.strip().splitlines()[-1]
    assert last.startswith("FAILED: stopped by signal " + sig), last
    end = _run_end(bag)
    assert end.startswith("failed: ") and "stopped by signal" in end, end


@pytest.mark.slow
def test_a_signal_to_demo_ends_its_runs(tmp_path):
    bags = tmp_path / "bags"
    demo = Started(DEMO + ["--groups", "group_a", "--controllers", "baseline", "--duration", "120", "--jobs", "1",
                           "--bags", str(bags), "--out", str(tmp_path / "report")], tmp_path)
    assert demo.wait_for_sim(r"group_a/baseline +(\d+\.\d)s RTF", 180), demo.text()[-2000:]
    time.sleep(0.5)
    members = launched_by(demo.p.pid)
    assert members, "no process of the demo's run found"
    t_members, _ = _end_all(demo, members, signal.SIGINT, demo.p.pid)
    out = demo.text()
    assert t_members <= END_S, f"the run's processes took {t_members:.2f} s to end"
    assert demo.p.returncode == 128 + signal.SIGINT, (demo.p.returncode, out[-1500:])
    assert "Traceback" not in out and "sanm-demo: stopped by signal SIGINT" in out, out[-1500:]
    assert "\r" not in out, "progress redrawn in place on a pipe (cli.Progress: whole lines there)"
    assert "stopped by signal" in _run_end(bags / "group_a_baseline")


@pytest.mark.slow
def test_a_signal_to_the_container_ends_it_and_closes_the_bag(tmp_path):
    """The composed container on its own (as `ros2 run sanm_bringup container all`), signalled
    while its lockstep runs flat out in one process."""
    from sanm_bringup.orchestration.run import node_commands
    bag = tmp_path / "bag"
    (proc,) = node_commands("group_a", "baseline", bag, {"sim.duration": 120.0}, layout="composed")
    log = tmp_path / "container.log"
    from sanm_bringup.orchestration.domain import DomainLease
    from sanm_bringup.orchestration.graph import ros2_run_cmd
    with DomainLease() as dom, open(log, "w") as fh:
        env = dict(os.environ, ROS_DOMAIN_ID=str(dom.domain_id))
        p = subprocess.Popen(ros2_run_cmd(proc.package, proc.executable, proc.args, proc.ros_args), env=env,
                             stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            t0 = time.monotonic()
            while "expected topics connected" not in log.read_text() and time.monotonic() - t0 < 180:
                assert p.poll() is None, log.read_text()[-2000:]
                time.sleep(0.1)
            time.sleep(2.0)                  # the lockstep under way
            t1 = time.monotonic()
            p.send_signal(signal.SIGTERM)
            rc = p.wait(timeout=60)
            took = time.monotonic() - t1
        finally:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
    text = log.read_text()
    assert took <= END_S, f"the container took {took:.2f} s to end:\n{text[-1500:]}"
    assert rc != 0 and "Traceback" not in text, (rc, text[-1500:])
    assert "stopped by signal SIGTERM" in _run_end(bag)
