"""The plant node's scheduler (cable_sim.scheduler) without ROS: lockstep join
and timeout, start-up, realtime pacing and armed start, the actuator delay,
command validation and hold, statistics. Wall times are arguments here:
nothing sleeps."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cable_sim import scheduler as sch
from cable_sim.run_config import PlantRunConfig
from sanm_common.config import load_params
from sanm_common.errors import ConfigError

CONFIG = Path(__file__).resolve().parents[2] / "config"
N = 3
F0 = np.array([9.0, 9.5, 10.0])          # [N] the initial hold
M0 = np.arange(9.0).reshape(3, 3) / 100  # [N m]


def config(plant=None, **sim) -> PlantRunConfig:
    p = load_params([CONFIG / "base_sim.yaml"])
    p["sim"].update(sim)
    p["plant"].update(plant or {})
    return PlantRunConfig.from_params(p)


def cmd(i: int, step: int, thrust=5.0, moment=(0.0, 0.0, 0.0), vehicle_id=None) -> dict:
    """A command dict as sanm_common.wire.subscribe reads a QuadrotorCommand."""
    return {"thrust": np.array(float(thrust)), "moment": np.array(moment, dtype=float),
            "step": step, "vehicle_id": i + 1 if vehicle_id is None else vehicle_id}


def started(now=0.0, plant=None, **sim) -> tuple[sch.Scheduler, list[str]]:
    """A scheduler past start-up at ``now`` [s wall] (step 0 published then), and its warnings."""
    lines: list[str] = []
    s = sch.Scheduler(config(plant, start_delay=0.0, **sim), F0, M0, now, warn=lines.append)
    assert s.start_up(now, ready=True) == sch.PUBLISH and s.started
    s.t_sent = now
    return s, lines


def test_never_imports_ros():
    code = "import sys, cable_sim.scheduler; sys.exit('rclpy' in sys.modules or 'sanm_msgs' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


# -- lockstep ------------------------------------------------------------------
def test_step_advances_only_when_every_vehicle_answered_it():
    s, _ = started()
    assert not s.offer(0, cmd(0, 0, thrust=4.0))
    assert not s.offer(2, cmd(2, 0, thrust=6.0))
    np.testing.assert_array_equal(s.hold.f, F0)       # nothing held before the step is complete
    assert s.k == 0 and s.silent() == ["quad2"]
    assert s.offer(1, cmd(1, 0, thrust=5.0, moment=(0.1, -0.2, 0.3)))
    np.testing.assert_array_equal(s.hold.f, [4.0, 5.0, 6.0])
    np.testing.assert_array_equal(s.hold.M[1], [0.1, -0.2, 0.3])
    np.testing.assert_array_equal(s.hold.M[[0, 2]], 0.0)
    assert not s.got and s.silent() == ["quad1", "quad2", "quad3"]
    assert not s.stepped(1.0, 1.0) and s.k == 1 and s.t_progress == 1.0


def test_repeat_is_idempotent_and_stale_step_is_ignored():
    s, _ = started()
    assert not s.offer(0, cmd(0, 0, thrust=4.0))
    assert not s.offer(0, cmd(0, 0, thrust=99.0))     # a repeat (resent state answered twice)
    assert not s.offer(1, cmd(1, 0))
    assert s.offer(2, cmd(2, 0))
    assert s.hold.f[0] == 4.0                          # the first answer, not the repeat
    s.stepped(1.0, 1.0)
    for i in range(N):
        assert not s.offer(i, cmd(i, 0, thrust=1.0))  # step 0 again, after it was taken: stale
    assert not s.got and s.k == 1
    assert not s.offer(0, cmd(0, 2))                   # ahead of k: not this step either
    assert not s.got
    assert [s.offer(i, cmd(i, 1, thrust=3.0)) for i in range(N)] == [False, False, True]
    np.testing.assert_array_equal(s.hold.f, 3.0)
    np.testing.assert_array_equal(s.hold.step, 1)


def test_no_step_after_the_run_ended():
    s, _ = started()
    s.finish(True, "x", 0.0)
    assert [s.offer(i, cmd(i, 0)) for i in range(N)] == [False] * N
    s2, _ = started(mode="realtime")
    s2.finish(False, "y", 0.0)
    s2.send(0, cmd(0, 0, thrust=3.0), 0.0)
    assert s2.hold.step[0] == -1 and s2.hold.f[0] == F0[0]


def test_lockstep_timeout_names_exactly_the_silent_vehicles():
    s, _ = started(now=5.0, lockstep_timeout=2.0, resend_period=100.0)
    s.offer(0, cmd(0, 0))
    s.offer(2, cmd(2, 0))
    assert s.tick(6.99) == sch.WAIT
    assert s.tick(7.01) == sch.STALLED
    assert s.timeout_message(0.0) == "lockstep timeout at step 0 (t = 0.0000 s): no command from quad2 within 2.0 s"
    # the timeout counts from the last step taken
    assert s.offer(1, cmd(1, 0))
    s.stepped(7.5, 7.5)
    assert s.tick(9.4) == sch.WAIT and s.tick(9.6) == sch.STALLED
    assert s.timeout_message(0.0025) == ("lockstep timeout at step 1 (t = 0.0025 s): "
                                         "no command from quad1, quad2, quad3 within 2.0 s")


def test_state_is_resent_every_resend_period_without_a_publication():
    s, _ = started(now=1.0, resend_period=0.25, lockstep_timeout=10.0)
    assert s.tick(1.24) == sch.WAIT
    assert s.tick(1.26) == sch.PUBLISH
    s.t_sent = 1.26                                    # the node published
    assert s.tick(1.50) == sch.WAIT and s.tick(1.52) == sch.PUBLISH


def test_start_up_waits_for_the_graph_then_the_start_delay():
    s = sch.Scheduler(config(start_delay=0.5, startup_timeout=30.0), F0, M0, 100.0)
    assert s.start_up(110.0, ready=False) == sch.WAIT
    assert s.start_up(129.0, ready=True) == sch.WAIT   # first complete at 129 s
    assert s.start_up(129.4, ready=False) == sch.WAIT
    assert s.start_up(129.49, ready=True) == sch.WAIT and not s.started
    assert s.start_up(129.5, ready=True) == sch.PUBLISH
    assert s.started and s.t_wall0 == s.t_progress == 129.5
    s2 = sch.Scheduler(config(startup_timeout=30.0), F0, M0, 100.0)
    assert s2.start_up(129.9, ready=False) == sch.WAIT
    assert s2.start_up(130.1, ready=False) == sch.INCOMPLETE
    # real time waits for its graph as long, no longer (it used to wait for ever)
    s3 = sch.Scheduler(config(mode="realtime", startup_timeout=30.0), F0, M0, 100.0)
    assert s3.start_up(129.9, ready=False) == sch.WAIT
    assert s3.start_up(130.1, ready=False) == sch.INCOMPLETE


# -- realtime ------------------------------------------------------------------
def rt(now=0.0, actuator_delay=0.0, **sim):
    return started(now, {"actuator_delay": actuator_delay}, mode="realtime", realtime={"arm_timeout": 2.0},
                   resend_period=0.25, **sim)


def test_realtime_starts_armed_once_every_vehicle_answered_step_0():
    s, lines = rt(now=10.0)
    assert s.tick(10.1) == sch.WAIT and not s.armed
    for i in range(2):
        s.send(i, cmd(i, 0), 10.15)
    assert s.tick(10.2) == sch.WAIT and not s.armed  # quad3 still missing
    assert s.tick(10.3) == sch.PUBLISH               # resend step 0 while waiting
    s.t_sent = 10.3
    s.send(2, cmd(2, 0), 10.31)
    assert s.tick(10.32) == sch.STEP and s.armed
    assert s.t_wall0 == s.t_progress == 10.32 and s.cmd_age.tolist() == [0] and not lines
    # armed: every tick is a step, whether commands come or not; ages grow without them
    for j in range(1, 4):
        s.stepped(10.32 + 0.01 * j, 0.0)
        assert s.tick(10.33 + 0.01 * j) == sch.STEP
    assert s.cmd_age.tolist() == [0, 1, 2, 3]
    assert s.real_time_factor(10.42, 0.1) == pytest.approx(1.0)


def test_realtime_arm_timeout_starts_with_the_initial_hold_of_the_silent():
    s, lines = rt(now=10.0)
    s.send(1, cmd(1, 0, thrust=7.0), 10.1)
    s.t_sent = 11.99
    assert s.tick(11.99) == sch.WAIT                 # within sim.realtime.arm_timeout = 2 s
    assert s.tick(12.01) == sch.STEP and s.armed
    assert lines == ["realtime start: no command for step 0 from quad1, quad3 within "
                     "sim.realtime.arm_timeout = 2.0 s; starting with their initial hold"]
    np.testing.assert_array_equal(s.hold.f, [F0[0], 7.0, F0[2]])
    assert s.cmd_age.tolist() == []                           # no age while a vehicle never answered
    assert s.end_clause(True) == "; no command from every vehicle arrived"


def test_realtime_actuator_delay_applies_each_held_command_that_much_later():
    """plant.actuator_delay (ESC/motor latency) in real time: a command is held when it
    arrives (checked at once) and the rotors apply it ``actuator_delay`` [s wall] later;
    before that the initial hold; per vehicle."""
    s, _ = rt(now=0.0, actuator_delay=[0.0, 0.05, 0.0])
    for i in range(N):
        s.send(i, cmd(i, 0, thrust=6.0), 1.0)
    np.testing.assert_array_equal(s.hold.f, 6.0)             # held on arrival
    f, M = s.applied(1.0)
    np.testing.assert_array_equal(f, [6.0, F0[1], 6.0])      # quad2's rotors: 50 ms behind
    assert s.applied(1.0499)[0][1] == F0[1]
    np.testing.assert_array_equal(s.applied(1.0501)[0], 6.0)
    np.testing.assert_array_equal(M, [[0.0] * 3, M0[1], [0.0] * 3])    # the moments likewise


def test_lockstep_actuator_delay_is_whole_periods_on_the_step_clock():
    """In lockstep the delay is round(delay / period) steps: step k applies the commands
    held at step k - d (the initial hold before); zero delay applies the hold itself."""
    s, _ = started(plant={"actuator_delay": 0.0051})            # 2.04 periods at 400 Hz -> 2
    got = []
    for k in range(5):
        for i in range(N):
            s.offer(i, cmd(i, k, thrust=1.0 + k))
        got.append(s.applied(123.0)[0].copy())                  # (the wall time is ignored)
        s.stepped(0.0, 0.0)
    np.testing.assert_array_equal(np.array(got)[:, 0], [F0[0], F0[0], 1.0, 2.0, 3.0])
    z, _ = started()
    assert z.actuator is None and z.applied(0.0)[0] is z.hold.f


def test_the_old_command_link_keys_are_refused_with_where_they_went():
    for key in ("latency", "loss", "seed"):
        with pytest.raises(ConfigError, match=f"sim.realtime.{key} is gone: .*link.uplink.*plant.actuator_delay"):
            config(mode="realtime", realtime={key: [0.0]})
    with pytest.raises(ConfigError, match="plant.actuator_delay must be"):
        config(plant={"actuator_delay": -0.01})


# -- validation and hold -------------------------------------------------------
@pytest.mark.parametrize("bad, why", [
    (cmd(1, 4, vehicle_id=3), "vehicle_id 3 on /quad2/command"),
    (cmd(1, 4, thrust=float("nan")), "non-finite thrust/moment"),
    (cmd(1, 4, moment=(0.0, float("inf"), 0.0)), "non-finite thrust/moment"),
    (cmd(1, 4, thrust=1e6), "thrust 1e+06 N beyond sim.max_thrust 200 N"),
    (cmd(1, 4, thrust=-200.5), "thrust -200.5 N beyond sim.max_thrust 200 N"),
    (cmd(1, 4, moment=(0.0, -1e4, 0.123456)),
     "moment [0.0, -10000.0, 0.1235] N m beyond sim.max_moment 500 N m"),
])
def test_rejected_command_is_named_and_the_last_valid_one_held(bad, why):
    lines = []
    h = sch.CommandHold(F0, M0, max_thrust=200.0, max_moment=500.0, warn=lines.append)
    assert h.accept(1, cmd(1, 3, thrust=5.0, moment=(1.0, 2.0, 3.0)))
    assert h.reason(1, bad) == why
    assert not h.accept(1, bad)
    assert lines == [f"rejected command for quad2 at step 4: {why}; holding its last valid command"]
    assert h.rejected == 1 and h.f[1] == 5.0 and list(h.M[1]) == [1.0, 2.0, 3.0] and h.step[1] == 3
    np.testing.assert_array_equal(h.f[[0, 2]], F0[[0, 2]])
    np.testing.assert_array_equal(h.step[[0, 2]], -1)


def test_bounds_are_inclusive_and_the_initial_hold_is_a_copy():
    f0 = F0.copy()
    h = sch.CommandHold(f0, M0, max_thrust=200.0, max_moment=500.0)
    assert h.accept(0, cmd(0, 0, thrust=-200.0, moment=(500.0, -500.0, 0.0)))
    assert h.f[0] == -200.0 and f0[0] == F0[0]
    assert h.accept(0, cmd(0, 0, thrust=1.0)) and h.step[0] == 0
    assert h.reason(0, cmd(0, 7, thrust=200.0001)) is not None


def test_lockstep_checks_each_command_of_the_step_and_holds_the_bad_ones():
    s, lines = started()
    s.offer(0, cmd(0, 0, thrust=5.0))
    s.offer(1, cmd(1, 0, thrust=float("nan")))
    assert s.offer(2, cmd(2, 0, thrust=1e6))
    assert list(s.hold.f) == [5.0, F0[1], F0[2]] and s.hold.rejected == 2
    assert [ln.split(":")[0] for ln in lines] == ["rejected command for quad2 at step 0",
                                                  "rejected command for quad3 at step 0"]


# -- statistics and the run's end ----------------------------------------------
def test_command_age_clause_against_hand_computed_values():
    # median 1; p99: 0.99 * 4 = 3.96 between 2 and 5 -> 4.88; 3 of 5 within 1 step
    assert sch.command_age_clause([0, 1, 5, 0, 2]) == (
        "; held command age median 1, p99 5, max 5 steps (60% of steps within 1)")
    assert sch.command_age_clause([3, 3, 3, 3]) == (
        "; held command age median 3, p99 3, max 3 steps (0% of steps within 1)")
    assert sch.command_age_clause([]) == "; no command from every vehicle arrived"


def test_step_time_clause_against_hand_computed_values():
    # 20 steps: the first fifth (4) is start-up at 1 s each; of the 15 intervals after it
    # 14 take 2 ms and one 10 ms: median 2 ms, p99 at 0.99 * 14 = 13.86 -> 2 + 0.86 * 8
    # = 8.88 ms, real-time factor 15 * 2.5 ms / 38 ms = 0.987
    d = [1.0] * 4 + [0.002] * 7 + [0.010] + [0.002] * 7
    walls = np.concatenate(([0.0], np.cumsum(d)))
    assert walls.size == 20
    assert sch.step_time_clause(walls, 0.0025) == (
        "; step wall median 2.000 ms, p99 8.880 ms, real-time factor 0.99")
    assert sch.step_time_clause(walls[:19], 0.0025) == ""


def test_end_clause_by_mode():
    s, _ = started()
    for k in range(25):
        s.stepped(0.0, 0.005 * k)
    assert s.end_clause(False) == ""                    # a failed lockstep run: no timing
    assert s.end_clause(True) == "; step wall median 5.000 ms, p99 5.000 ms, real-time factor 0.50"
    r, _ = rt()
    r.cmd_age.extend([0, 0, 2])
    assert r.end_clause(False) == r.end_clause(True) == (
        "; held command age median 0, p99 2, max 2 steps (67% of steps within 1)")


def test_run_end_lingers_and_sets_the_exit_code():
    s = sch.Scheduler(config(linger=0.5), F0, M0, 0.0)
    assert not s.finished(1.0) and s.exit_code() == 1   # not done: not a success
    assert s.gone_message("/payload_controller", 0.0) == (
        "/payload_controller went silent during start-up: its process ended or hangs")
    s.start_up(1.0, ready=True)
    s.start_up(2.0, ready=True)
    s.stepped(2.1, 0.0)
    assert s.gone_message("/recorder", 0.0025) == (
        "/recorder went silent at step 1 (t = 0.0025 s): its process ended or hangs")
    assert s.gone_message("recorder", 0.0025, "left", "stopped by signal SIGTERM") == (
        "recorder left at step 1 (t = 0.0025 s): stopped by signal SIGTERM")
    assert s.stopped_message("cable_sim stopped by signal SIGINT", 0.0025) == (
        "cable_sim stopped by signal SIGINT at step 1 (t = 0.0025 s)")
    s.finish(False, "completed", 3.0)
    assert s.done and not s.failed and s.message == "completed" and s.exit_code() == 0
    assert not s.finished(3.0) and not s.finished(3.49) and s.finished(3.5)
    # the final status is repeated every 0.1 s while the plant lingers
    assert [s.repeat_final(t) for t in (3.05, 3.1, 3.15, 3.21, 3.25)] == [False, True, False, True, False]
    s.finish(True, "broken", 3.5)
    assert s.exit_code() == 1
    assert s.n_steps == int(round(30.0 * 400))
    last = sch.Scheduler(config(duration=2 / 400), F0, M0, 0.0)
    assert [last.stepped(0.0, 0.0) for _ in range(2)] == [False, True]


def test_per_step_statistics_have_bounded_memory():
    """The step times and command ages of a run live in buffers allocated at the start;
    a run longer than the cap keeps the first values and counts the others."""
    from cable_sim.scheduler import Series
    s = Series(5)
    s.extend([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
    assert s.tolist() == [1.0, 2.0, 3.0, 4.0, 5.0] and s.dropped == 2 and len(s) == 5
    np.testing.assert_array_equal(np.asarray(s), [1, 2, 3, 4, 5])
    buf = s._buf
    s.append(8.0)
    assert s._buf is buf                         # never reallocated
    assert Series(10 ** 12)._buf.size == Series.MAX
