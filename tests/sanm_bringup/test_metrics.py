"""sanm_bringup.metrics against hand-computed values (docs/results.md's table).

Every expected number below is worked out by hand in the comments (or by a plain
formula written here, never by metrics.py's own helpers), on small synthetic traces
whose numbers are chosen so that a typical slip gives a different value: mean of the
norms instead of RMS (missing square root or square), per-component instead of per-sample
norms, the first/last sample left out (window off by one), Rd R instead of Rd^T R,
a lost factor 1/2 in e_R0, a wrong vee index.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from sanm_bringup.analysis.metrics import attitude_error_norms, rms, run_metrics


def rot(axis, angle: float) -> np.ndarray:
    """Rodrigues: R = I + sin(a) [k]x + (1 - cos(a)) [k]x^2, k the unit axis."""
    k = np.asarray(axis, float)
    k = k / np.linalg.norm(k)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


def make_run(**over) -> dict:
    """A 4-step run (the keys bagio.load_run gives), every number chosen by hand."""
    run = {
        "step": np.array([0, 1, 2, 3]),
        "t": np.array([0.5, 0.75, 1.0, 2.0]),
        # x0 - x0d per step: (3,4,0) |.|=5; (0,0,0) 0; (1,2,2) 3; (0,0,-1) 1
        "x0d": np.array([[1.0, 1.0, 1.0]] * 4),
        "x0": np.array([[4.0, 5.0, 1.0], [1.0, 1.0, 1.0], [2.0, 3.0, 3.0], [1.0, 1.0, 0.0]]),
        # attitude: R0 = R0d Exp(phi_k a), phi = 0, pi/6, pi/2, 0 -> ||e_R0|| = |sin phi| = 0, 1/2, 1, 0
        "R0d": np.array([rot([1, 0, 0], 0.3), rot([0, 1, 0], -0.7), rot([1, 1, 1], 1.1), np.eye(3)]),
        # (K=2 cable steps, n=4 cables, 3): norms [[1, 1, 2, 2], [3, 3, 2, 0]]; n != 3 so
        # that a norm over the cable axis instead of the vector axis gives another number
        "e_q": np.array([
            [[0.6, 0.8, 0.0], [0.0, -1.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.2, 1.6]],
            [[0.0, 0.0, 3.0], [1.0, 2.0, 2.0], [0.0, 0.0, -2.0], [0.0, 0.0, 0.0]]]),
        "m0_hat": np.array([[1.0, 1.0, 1.0], [1.1, 1.2, 1.3], [1.2, 1.3, 1.4], [1.25, 1.5, 0.75]]),
        "j0_hat": np.array([[0.1, 0.2, 0.3]] * 3 + [[0.4, 0.5, 0.6]]),
        "min_tension": np.array([4.0, 2.5, 3.0, 7.0]),
        "slack": np.array([False, False, False, False]),
        "status": {"state": 2, "sim_time": 30.0, "rtf": 4.0, "message": "done"},
    }
    phis = [0.0, math.pi / 6, math.pi / 2, 0.0]
    axes = [[0, 0, 1], [1, 0, 0], [0.3, -0.5, 0.8], [0, 1, 0]]
    run["R0"] = np.array([Rd @ rot(a, p) for Rd, a, p in zip(run["R0d"], axes, phis)])
    run.update(over)
    return run


# ---------------------------------------------------------------- rms


def test_rms_by_hand():
    # sqrt((1 + 4 + 4 + 16) / 4) = sqrt(25/4) = 2.5   (mean of |x| would be 9/4, mean square 6.25)
    assert rms(np.array([1.0, -2.0, 2.0, 4.0])) == pytest.approx(2.5, abs=1e-15)
    # a constant signal: its magnitude; one sample: that sample's magnitude
    assert rms(np.full(7, -0.3)) == pytest.approx(0.3, abs=1e-15)
    assert rms(np.array([-3.0])) == 3.0
    # over every element of a 2-D array: sqrt((9 + 16 + 0 + 0) / 4) = 2.5
    assert rms(np.array([[3.0, 4.0], [0.0, 0.0]])) == pytest.approx(2.5, abs=1e-15)


def test_rms_of_nothing_is_nan_and_nan_propagates():
    assert math.isnan(rms(np.array([])))
    # a diverged sample makes the RMS nan (not silently dropped)
    assert math.isnan(rms(np.array([1.0, np.nan, 2.0])))


# ---------------------------------------------------------------- attitude error


@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0.3, -0.5, 0.8]])
@pytest.mark.parametrize("phi", [0.0, 0.01, math.pi / 6, math.pi / 2, 2.5])
def test_attitude_error_norm_is_sine_of_the_relative_angle(axis, phi):
    # Exp(phi a) - Exp(phi a)^T = 2 sin(phi) [a]x, so e_R0 = sin(phi) a and ||e_R0|| = |sin phi|
    # (a lost 1/2 gives 2 sin phi; a wrong vee index loses the x or y axis case)
    Rd = rot([0.2, 0.9, -0.4], 0.8)          # a non-trivial desired attitude
    R = Rd @ rot(axis, phi)                  # R0 = R0d Exp(phi a): Rd^T R = Exp(phi a)
    got = attitude_error_norms(R[None], Rd[None])
    assert got.shape == (1,)
    assert got[0] == pytest.approx(abs(math.sin(phi)), abs=1e-14)


def test_attitude_error_uses_rd_transpose_r():
    # with R0 = R0d Exp(phi a) the error is |sin phi| only for Rd^T R; Rd R (or R Rd^T, a
    # different relative rotation when Rd and Exp do not commute) gives another number here
    Rd = rot([1, 0, 0], math.pi / 2)
    R = Rd @ rot([0, 0, 1], math.pi / 6)
    assert attitude_error_norms(R[None], Rd[None])[0] == pytest.approx(0.5, abs=1e-14)
    wrong = Rd @ R                           # Rd R = Exp(x, pi) Exp(z, pi/6)
    e_wrong = 0.5 * np.linalg.norm([wrong[2, 1] - wrong[1, 2], wrong[0, 2] - wrong[2, 0],
                                    wrong[1, 0] - wrong[0, 1]])
    assert abs(e_wrong - 0.5) > 0.1


def test_attitude_error_is_per_sample_of_a_stack():
    # (K,3,3) stacks: one norm per sample, in order; a half-turn error reads sin(pi) = 0
    # (the vee of the skew part cannot see it: a known property of e_R0, not of the code)
    Rd = np.stack([np.eye(3)] * 3)
    R = np.stack([rot([0, 0, 1], math.pi / 2), np.eye(3), rot([0, 1, 0], math.pi)])
    np.testing.assert_allclose(attitude_error_norms(R, Rd), [1.0, 0.0, 0.0], atol=1e-15)


# ---------------------------------------------------------------- run_metrics


def test_run_metrics_by_hand():
    m = run_metrics(make_run())
    # ||x0 - x0d|| = 5, 0, 3, 1: RMS = sqrt((25 + 0 + 9 + 1) / 4) = sqrt(8.75) = 2.958039891549808
    # (mean of norms 2.25; without sample 0 sqrt(10/3) = 1.826; without sample 3 sqrt(34/3) = 3.367)
    assert m["rms_pos_err_m"] == pytest.approx(math.sqrt(8.75), abs=1e-15)
    assert m["rms_pos_err_m"] == pytest.approx(2.958039891549808, abs=1e-15)
    assert m["max_pos_err_m"] == pytest.approx(5.0, abs=1e-15)
    # ||e_R0|| = 0, 1/2, 1, 0: RMS = sqrt((0 + 1/4 + 1 + 0) / 4) = sqrt(5/16) = 0.5590169943749475
    assert m["rms_att_err"] == pytest.approx(math.sqrt(5.0) / 4.0, abs=1e-14)
    assert m["max_att_err"] == pytest.approx(1.0, abs=1e-14)
    # ||e_qi|| over every cable and cable step: 1, 1, 2, 2, 3, 3, 2, 0:
    # RMS = sqrt((1 + 1 + 4 + 4 + 9 + 9 + 4 + 0) / 8) = sqrt(32 / 8) = 2
    # (mean of norms 14/8 = 1.75; norms over the cable axis: sqrt(32 / 6) = 2.309)
    assert m["rms_cable_dir_err"] == pytest.approx(2.0, abs=1e-15)
    # last estimates, minimum over steps, any slack
    assert m["final_m0_hat"] == [1.25, 1.5, 0.75]
    assert m["final_j0_hat"] == [0.4, 0.5, 0.6]
    assert m["min_tension_n"] == 2.5
    assert m["slack"] is False
    # sim_s = t[-1] - t[0] = 2.0 - 0.5 = 1.5; wall = status sim_time / rtf = 30 / 4 = 7.5
    assert m["sim_s"] == 1.5
    assert m["wall_s"] == 7.5
    assert m["completed"] is True
    assert m["status_message"] == "done"
    assert m["steps"] == 4


def test_run_metrics_types_are_plain_python():
    # summary.csv is formatted from these (report._fmt): floats, bools, lists, ints
    m = run_metrics(make_run())
    for k in ("rms_pos_err_m", "max_pos_err_m", "rms_att_err", "max_att_err", "rms_cable_dir_err",
              "min_tension_n", "sim_s", "wall_s"):
        assert type(m[k]) is float, k
    assert type(m["slack"]) is bool and type(m["completed"]) is bool and type(m["steps"]) is int
    assert all(type(x) is float for x in m["final_m0_hat"] + m["final_j0_hat"])


def test_one_slack_step_marks_the_run():
    m = run_metrics(make_run(slack=np.array([False, False, True, False])))
    assert m["slack"] is True


def test_completed_only_in_state_done():
    # RunStatus: STARTING 0, RUNNING 1, DONE 2, FAILED 3
    for state, done in ((0, False), (1, False), (2, True), (3, False)):
        st = {"state": state, "sim_time": 12.0, "rtf": 3.0, "message": f"s{state}"}
        m = run_metrics(make_run(status=st))
        assert m["completed"] is done
        assert m["status_message"] == f"s{state}"
        assert m["wall_s"] == 4.0                       # 12 / 3


def test_no_status_message():
    # a bag without /run_status: not completed, no wall time, empty message; the rest as usual
    m = run_metrics(make_run(status=None))
    assert m["completed"] is False
    assert math.isnan(m["wall_s"])
    assert m["status_message"] == ""
    assert m["rms_pos_err_m"] == pytest.approx(math.sqrt(8.75), abs=1e-15)


@pytest.mark.parametrize("rtf", [0.0, None, -1.0])
def test_wall_time_needs_a_positive_rtf(rtf):
    m = run_metrics(make_run(status={"state": 2, "sim_time": 30.0, "rtf": rtf, "message": ""}))
    assert math.isnan(m["wall_s"])


def test_wall_time_falls_back_to_the_bag_span():
    # status without sim_time: the bag's own span, 1.5 s, over rtf 0.5 -> 3.0 s
    m = run_metrics(make_run(status={"state": 2, "rtf": 0.5}))
    assert m["wall_s"] == 3.0
    assert m["status_message"] == ""


def test_single_step_run():
    # one sample: span 0, RMS = max = that sample's error (|(3,4,0)| = 5)
    r = make_run()
    one = {k: (v[:1] if isinstance(v, np.ndarray) else v) for k, v in r.items()}
    m = run_metrics(one)
    assert m["sim_s"] == 0.0
    assert m["rms_pos_err_m"] == pytest.approx(5.0, abs=1e-15)
    assert m["max_pos_err_m"] == pytest.approx(5.0, abs=1e-15)
    assert m["rms_att_err"] == pytest.approx(0.0, abs=1e-15)
    # e_q[:1]: norms 1, 1, 2, 2 -> sqrt((1 + 1 + 4 + 4) / 4) = sqrt(5/2)
    assert m["rms_cable_dir_err"] == pytest.approx(math.sqrt(2.5), abs=1e-15)
    assert m["steps"] == 1
    assert m["final_m0_hat"] == [1.0, 1.0, 1.0]
    assert m["min_tension_n"] == 4.0


def test_no_cable_setpoints_gives_nan_cable_error():
    # bagio gives e_q of shape (0, 0, 3) when no /cable_setpoints was recorded
    m = run_metrics(make_run(e_q=np.zeros((0, 0, 3))))
    assert math.isnan(m["rms_cable_dir_err"])
    assert m["rms_pos_err_m"] == pytest.approx(math.sqrt(8.75), abs=1e-15)


def test_a_non_finite_sample_shows_in_rms_and_max():
    # a diverged state (NaN position) is not averaged away: RMS and max read nan
    r = make_run()
    r["x0"] = r["x0"].copy()
    r["x0"][2] = np.nan
    m = run_metrics(r)
    assert math.isnan(m["rms_pos_err_m"]) and math.isnan(m["max_pos_err_m"])
    assert m["rms_att_err"] == pytest.approx(math.sqrt(5.0) / 4.0, abs=1e-14)   # untouched


def test_empty_run_is_refused():
    # bagio.load_run never returns a run without a control step (BagError); run_metrics on
    # one raises instead of writing a made-up row
    r = make_run()
    empty = {k: (v[:0] if isinstance(v, np.ndarray) else v) for k, v in r.items()}
    empty["e_q"] = np.zeros((0, 0, 3))
    with pytest.raises((ValueError, IndexError)):
        run_metrics(empty)


def test_trace_metrics_of_a_hand_made_trace():
    import numpy as np
    from sanm_bringup.analysis.metrics import trace_metrics
    tr = {"t": np.array([0.0, 0.5]), "e_x": np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 1.0]]),
          "e_R": np.array([[0.0, 0.0, 2.0], [0.0, 0.0, 0.0]]), "e_q": np.array([[1.0, 1.0], [1.0, 1.0]]),
          "min_T": np.array([5.0, -1.0]), "m0_hat": np.array([[1.0, 1.0, 1.0], [2.0, 3.0, 4.0]]),
          "J0_hat": np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])}
    m = trace_metrics(tr, 0.5)
    assert m["rms_pos_err_m"] == np.sqrt((25.0 + 1.0) / 2) and m["max_pos_err_m"] == 5.0
    assert m["rms_att_err"] == np.sqrt(2.0) and m["max_att_err"] == 2.0 and m["rms_cable_dir_err"] == 1.0
    assert m["min_tension_n"] == -1.0 and m["final_m0_hat"] == [2.0, 3.0, 4.0]
    assert m["final_j0_hat"] == [0.4, 0.5, 0.6] and m["sim_s"] == 1.0
    empty = trace_metrics({k: np.zeros((0,)) for k in tr}, 0.5)
    assert np.isnan(empty["rms_pos_err_m"]) and empty["final_m0_hat"] == [] and empty["sim_s"] == 0.0
