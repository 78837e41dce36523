"""Slow end-to-end: one node of a multi-process lockstep run leaves it - SIGKILL
(a crash: its liveliness lapses), SIGTERM or SIGINT (a clean exit: it says that
it leaves and why). Every other node notices within 2 s of wall time, names the
node that went silent or left, and exits by itself; the run ends FAILED with that
reason on one line (never "completed" with a bag cut short); a node that was
signalled exits non-zero by itself; the bag holds every step up to the fault and
opens with `bag info` and rosbags' AnyReader (after `bag reindex` when the
recorder itself was killed)."""
from __future__ import annotations

import time

import pytest

from sanm_bringup.orchestration.departures import KINDS, notice_time, wait_ended

#: (victim, signal): every node kind killed; the plant, the recorder and two controllers signalled
CASES = [(v, "SIGKILL") for v in KINDS] + [("cable_sim", "SIGTERM"), ("cable_sim", "SIGINT"),
                                          ("recorder", "SIGTERM"), ("payload_controller", "SIGINT"),
                                          ("attitude_controller_2", "SIGTERM")]
NOTICE_S = 2.0           # [s wall] the bound for noticing
EXIT_S = 6.0             # [s wall] noticing + linger + DDS teardown (bounded by ros_spin.TEARDOWN_LIMIT)


@pytest.mark.slow
@pytest.mark.parametrize("victim, sig", CASES, ids=[f"{v}-{s}" for v, s in CASES])
def test_a_node_that_leaves_ends_the_run_with_its_name(victim, sig, tmp_path):
    from rosbags.highlevel import AnyReader
    from sanm_bringup.bags import bag_cli
    from sanm_bringup.orchestration.departures import leave_once
    from sanm_common.typestore import typestore

    d = leave_once(victim, sig, tmp_path / "bag", tmp_path / "logs")
    ended, logs = dict(d.ended), d.logs
    others = list(d.notice)
    assert set(others) <= set(ended), f"still running 30 s after the kill: {set(others) - set(ended)}"
    if sig != "SIGKILL":      # the signalled node itself ends at once, non-zero, and says why
        assert victim in ended and ended[victim] <= EXIT_S, f"{victim} did not end by itself"
        assert d.codes[victim] == 1, (d.codes[victim], logs[victim][-1500:])
        assert f"stopped by signal {sig}" in logs[victim], logs[victim][-1500:]
        del ended[victim]
    slow = {n: round(t, 2) for n, t in ended.items() if t > EXIT_S}
    assert not slow, f"nodes took too long to end: {slow}\n" + "\n".join(
        f"--- {n}:\n{logs[n][-1500:]}" for n in slow)
    silent = KINDS[victim]
    # the plant (or, when the plant died, each node) names the silent node; everyone says why it ends
    for name, t_notice in d.notice.items():
        assert t_notice is not None, f"{name} never said that {silent} went silent:\n{logs[name][-1500:]}"
        assert t_notice <= NOTICE_S, f"{name} noticed after {t_notice:.2f} s"
    assert not d.ok and silent in d.message.replace("ended by SIGKILL", "went silent"), d.message
    # the bag: every step up to the fault, readable by the standard readers
    killed_recorder = victim == "recorder" and sig == "SIGKILL"
    if killed_recorder:
        assert bag_cli.main(["info", str(d.bag)]) == 2      # one line: use reindex
        assert bag_cli.main(["reindex", str(d.bag)]) == 0
    assert bag_cli.main(["info", str(d.bag)]) == 0
    if not killed_recorder:       # the bag says how the run ended, never "completed"
        from sanm_bringup.bags.bagio import custom_data, open_reader
        r = open_reader(d.bag)
        end = custom_data(r).get("sanm.run_end", "")
        r.close()
        assert end.startswith("failed: ") and silent in end, end
    steps: dict[str, list[int]] = {}
    with AnyReader([d.bag], default_typestore=typestore()) as r:
        for c, _t, raw in r.messages():
            if c.topic in ("/system_state", "/payload/wrench_command", "/cable_setpoints", "/quad1/command"):
                steps.setdefault(c.topic, []).append(r.deserialize(raw, c.msgtype).step)
    for topic, ks in steps.items():
        # (the lockstep plant resends its last state while nobody answers: repeats are fine)
        assert sorted(set(ks)) == list(range(max(ks) + 1)), f"{topic}: steps missing before the fault"
    if killed_recorder:
        # what reached the disk: the recorder puts its chunks there every recorder.flush_period
        # (0.25 s of wall time, a few hundred steps at most)
        assert max(steps["/system_state"]) >= d.step_at_kill - 400, (max(steps["/system_state"]), d.step_at_kill)
    else:
        # every step up to the fault (the run's last status came at most 40 steps before it)
        assert max(steps["/system_state"]) >= d.step_at_kill, (max(steps["/system_state"]), d.step_at_kill)


def _steps(bag) -> list[int]:
    from rosbags.highlevel import AnyReader
    from sanm_common.typestore import typestore
    with AnyReader([bag], default_typestore=typestore()) as r:
        return sorted({r.deserialize(raw, c.msgtype).step for c, _t, raw in r.messages()
                       if c.topic == "/system_state"})


def _ended_within(run, limit: float) -> dict[str, float]:
    """Every process of ``run`` ends within ``limit`` s (asserted): name -> seconds it took."""
    ended = wait_ended(run, time.monotonic())
    assert len(ended) == len(run.procs), f"still running: {set(run.procs) - set(ended)}"
    slow = {n: round(t, 2) for n, t in ended.items() if t > limit}
    assert not slow, f"took too long to end: {slow}"
    return ended


def _own_mounts():
    """A command that starts a process in a user and mount namespace of its own (so that the
    test can change what a path is under that process alone: :func:`_read_only_over`);
    skips where such namespaces are not allowed."""
    import shutil
    import subprocess
    if shutil.which("unshare") is None or shutil.which("nsenter") is None:
        pytest.skip("no unshare/nsenter here")
    if subprocess.run(["unshare", "-rm", "true"], capture_output=True).returncode:
        pytest.skip("user and mount namespaces are not allowed here")
    return ["unshare", "-rm", "--"]


def _read_only_over(pid: int, path) -> None:
    """Mount a read-only file system over ``path`` in process ``pid``'s mount namespace: to
    that process the directory turns read-only (and empty) mid-run; the files it had open
    stay where they were, and outside it nothing changes."""
    import subprocess
    r = subprocess.run(["nsenter", "-t", str(pid), "-U", "-m", "--preserve-credentials", "mount", "-t", "tmpfs",
                        "-o", "ro", "tmpfs", str(path)], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r.stderr


@pytest.mark.slow
@pytest.mark.parametrize("fault", ["disk full", "read-only", "directory vanished"])
def test_a_bag_that_cannot_be_written_ends_the_run_failed(fault, tmp_path):
    """The disk fills mid-run (a file-size limit on the recorder, EFBIG, stands in for ENOSPC:
    the same failed write), the bag directory turns read-only under the recorder (a read-only
    file system mounted over it in the recorder's own mount namespace: EROFS), or the bag
    directory is removed: was a traceback of the recorder and a run "completed" with exit 0.
    Now the run ends FAILED with one line naming the path and the cause, every node ends, and
    the bag up to that point is readable (after `bag reindex` when the write failed; at once
    when the directory was made again)."""
    import resource
    import shutil
    from sanm_bringup.bags import bag_cli
    from sanm_bringup.orchestration.run import GraphRun

    wrap = {"recorder": _own_mounts()} if fault == "read-only" else {}
    bag = tmp_path / "bag"
    run = GraphRun("group_a", "baseline", bag, tmp_path / "logs", layout="processes",
                   extra={"sim.duration": 60.0}, wrap=wrap).start()
    try:
        last = run.wait_until(0.5)
        assert last is not None and last.sim_time >= 0.5, "the run never got going"
        step = int(last.step)
        if fault == "disk full":
            # the disk fills after `step`: what the recorder has received up to `step` may still be
            # in its pending chunk (recorder.flush_period 0.25 s wall), so the limit is taken after
            # two flush periods; taken at once, it could fall inside that chunk, and the steps
            # before `step` were lost with it (a race of the test, not the claim it tests)
            time.sleep(0.6)
            size = (bag / "bag.mcap").stat().st_size
            resource.prlimit(run.procs["recorder"].popen.pid, resource.RLIMIT_FSIZE,
                             (size + (1 << 20), resource.RLIM_INFINITY))
        elif fault == "read-only":
            _read_only_over(run.procs["recorder"].popen.pid, bag)
        else:
            shutil.rmtree(bag)
        _ended_within(run, EXIT_S + 3.0)
        rec_log = run.procs["recorder"].output()
        res = run.wait(timeout=30)
    finally:
        run.close()
    assert not res.ok and "Traceback" not in rec_log, rec_log[-2000:]
    if fault != "directory vanished":
        cause = "File too large" if fault == "disk full" else "Read-only file system"
        assert "recorder left at step" in res.message, res.message
        assert f"cannot write {bag / 'bag.mcap'}: {cause}" in res.message, res.message
        assert "bag reindex" in res.message, res.message
        assert bag_cli.main(["reindex", str(bag)]) == 0
    else:
        assert f"recorder left at step" in res.message and f"bag directory {bag} vanished" in res.message
    assert bag_cli.main(["info", str(bag)]) == 0
    steps = _steps(bag)
    assert steps == list(range(len(steps))) and len(steps) > step, (step, steps[-3:])
