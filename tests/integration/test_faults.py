"""Slow end-to-end: SIGKILL of any one node of a multi-process lockstep run.
Every other node notices within 2 s of wall time, says which node went
silent, and exits by itself; the run ends FAILED with that reason on one
line; the bag holds every step up to the fault and opens with `bag info`
and rosbags' AnyReader (after `bag reindex` when the recorder itself died)."""
from __future__ import annotations

import re
import signal
import time

import pytest

#: the process to kill -> the name the others must give
KINDS = {"cable_sim": "cable_sim", "payload_controller": "payload_controller",
         "cable_controller": "cable_controller", "attitude_controller_2": "quad2/attitude_controller",
         "recorder": "recorder"}
NOTICE_S = 2.0           # [s wall] the bound for noticing
EXIT_S = 6.0             # [s wall] noticing + linger + DDS teardown (bounded by ros_spin.TEARDOWN_LIMIT)
_STAMP = re.compile(r"\[(?:ERROR|WARN|INFO)\] \[(\d+\.\d+)\] \[[^\]]+\]: (.*)")


def _notice_time(log: str, silent: str):
    """Wall time [s, epoch] of the first log line naming ``silent`` as gone."""
    for line in log.splitlines():
        m = _STAMP.search(line)
        if m and silent in m.group(2) and ("went silent" in m.group(2) or "ended by" in m.group(2)):
            return float(m.group(1))
    return None


@pytest.mark.slow
@pytest.mark.parametrize("victim", list(KINDS))
def test_sigkill_of_one_node_ends_the_run_with_its_name(victim, tmp_path):
    from rosbags.highlevel import AnyReader
    from sanm_bringup import bag_cli
    from sanm_bringup.run import GraphRun
    from sanm_common.typestore import typestore

    run = GraphRun("group_a", "baseline", tmp_path / "bag", tmp_path / "logs", layout="processes",
                   extra={"sim.duration": 60.0}).start()
    try:
        last = run.wait_until(0.5)
        assert last is not None and last.sim_time >= 0.5, "the run never got going"
        step_at_kill = int(run.mon.last.step)
        t_kill_epoch = time.time()
        t_kill = time.monotonic()
        run.kill(victim, signal.SIGKILL)
        ended: dict[str, float] = {}
        while len(ended) < len(run.procs) - 1 and time.monotonic() - t_kill < 30:
            for name, p in run.procs.items():
                if name != victim and name not in ended and p.poll() is not None:
                    ended[name] = time.monotonic() - t_kill
            time.sleep(0.02)
        logs = {name: p.output() for name, p in run.procs.items()}
        res = run.wait(timeout=30)
    finally:
        run.close()
    others = [n for n in run.procs if n != victim]
    assert sorted(ended) == sorted(others), f"still running 30 s after the kill: {set(others) - set(ended)}"
    slow = {n: round(t, 2) for n, t in ended.items() if t > EXIT_S}
    assert not slow, f"nodes took too long to end: {slow}"
    silent = KINDS[victim]
    # the plant (or, when the plant died, each node) names the silent node; everyone says why it ends
    for name in others:
        t_notice = _notice_time(logs[name], silent)
        assert t_notice is not None, f"{name} never said that {silent} went silent:\n{logs[name][-1500:]}"
        assert t_notice - t_kill_epoch <= NOTICE_S, f"{name} noticed after {t_notice - t_kill_epoch:.2f} s"
    assert not res.ok and silent in res.message.replace("ended by SIGKILL", "went silent"), res.message
    # the bag: every step up to the fault, readable by the standard readers
    if victim == "recorder":
        assert bag_cli.main(["info", str(res.bag)]) == 2      # one line: use reindex
        assert bag_cli.main(["reindex", str(res.bag)]) == 0
    assert bag_cli.main(["info", str(res.bag)]) == 0
    steps: dict[str, list[int]] = {}
    with AnyReader([res.bag], default_typestore=typestore()) as r:
        for c, _t, raw in r.messages():
            if c.topic in ("/system_state", "/payload/wrench_command", "/cable_setpoints", "/quad1/command"):
                steps.setdefault(c.topic, []).append(r.deserialize(raw, c.msgtype).step)
    for topic, ks in steps.items():
        # (the lockstep plant resends its last state while nobody answers: repeats are fine)
        assert sorted(set(ks)) == list(range(max(ks) + 1)), f"{topic}: steps missing before the fault"
    if victim == "recorder":
        # what reached the disk: the recorder puts its chunks there every recorder.flush_period
        # (0.25 s of wall time, a few hundred steps at most)
        assert max(steps["/system_state"]) >= step_at_kill - 400, (max(steps["/system_state"]), step_at_kill)
    else:
        # every step up to the fault (the run's last status came at most 40 steps before it)
        assert max(steps["/system_state"]) >= step_at_kill, (max(steps["/system_state"]), step_at_kill)
