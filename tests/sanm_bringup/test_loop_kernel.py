"""sanm_bringup.analysis.loop_kernel: the ROS-free loop's compiled periods against its
readable Python loop (NumpyLoop(engine="python"), the definition). Groups B and C, both
controllers: every trace array, the ending, the plant's, the hold's and the controllers'
states after the run equal to TOL (relative to the value's size, at least 1); the runs
that hand periods to the Python loop (slack cables, cable events, limits, rejected
commands) equal the same way; and a run the compiled path does not cover falls back,
saying why (issue 25 item 1)."""
from __future__ import annotations

import logging

import numpy as np
import pytest

#: the largest difference allowed, |a - b| <= TOL * max(1, |b|) (issue 25: "to 1e-12")
TOL = 1e-12


def _loop(name, overrides=None, overlays=None, engine="auto"):
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import DEFAULT_OVERLAYS, scenario_params
    return NumpyLoop(scenario_params(name, overrides or {}, overlays or DEFAULT_OVERLAYS), engine=engine)


def _state(loop) -> dict:
    """Everything a run leaves behind that the next period would read, as float arrays."""
    p = loop.plant
    out = {"plant.z": p.hybrid_view, "plant.taut": p.taut, "plant.f": p._f, "plant.M": p._M,
           "plant.scalars": [p.t, p.k, p._tmin_step, p._tmin_run, p._slack_ever, p.max_q_error, p.max_R_error,
                             p.slack_episodes, p.max_impulse, p.n_events],
           "plant.slack_time": p.slack_time,
           "hold": [*loop.hold.f, *loop.hold.M.ravel(), *loop.hold.step, loop.hold.rejected],
           "limits": loop.limits._out_of_range, "loop.k": [loop.k],
           "steps": [c.steps for c in (loop.pc, loop.cc, *loop.ac)]}
    if loop.cable_errors is not None:
        out["cable_errors"] = np.concatenate(loop.cable_errors)
    for name, c in (("payload", loop.pc), ("cable", loop.cc), *((f"attitude{i}", a) for i, a in enumerate(loop.ac))):
        for k, v in c.state().items():
            out[f"{name}.{k}"] = v
    return {k: np.asarray(v, dtype=float) for k, v in out.items()}


def _worst(a: dict, b: dict) -> tuple[float, str]:
    """(the largest |a - b| / max(1, |b|) over every array of both dicts, its name)."""
    assert a.keys() == b.keys()
    worst, where = 0.0, ""
    for k in a:
        x, y = np.asarray(a[k], dtype=float), np.asarray(b[k], dtype=float)
        assert x.shape == y.shape, (k, x.shape, y.shape)
        if x.size:
            d = float(np.max(np.abs(x - y) / np.maximum(1.0, np.abs(y))))
            if not d <= worst:
                worst, where = d, k
    return worst, where


def _both(name, seconds, overrides=None, overlays=None, stop_err=50.0, listen=False):
    """The run of ``name`` on each path: (compiled loop, its trace), (Python loop, its trace),
    and with ``listen`` the hold's warning lines of each."""
    out = []
    for engine in ("compiled", "python"):
        loop = _loop(name, overrides, overlays, engine)
        lines = []
        if listen:
            loop.hold.warn = lines.append
        tr = loop.run(seconds, stop_err=stop_err)
        assert loop.path == engine
        out.append((loop, tr, lines))
    return out


def _assert_equal(c, p):
    (cl, ct, clines), (pl, pt, plines) = c, p
    worst, where = _worst(ct, pt)
    assert worst <= TOL, f"trace {where}: {worst:.3g}"
    worst, where = _worst(_state(cl), _state(pl))
    assert worst <= TOL, f"state {where}: {worst:.3g}"
    assert cl.ending == pl.ending
    assert clines == plines
    assert cl.cable_summary() == pl.cable_summary()


@pytest.mark.parametrize("group,seconds", [("group_b", 3.0), ("group_c", 6.0)])    # (C's moment from t = 5 s)
@pytest.mark.parametrize("sanm", [False, True], ids=["baseline", "sanm"])
def test_the_compiled_loop_is_the_python_loop(group, seconds, sanm):
    c, p = _both(group, seconds, {"sanm": {"enabled": sanm}})
    assert len(c[1]["t"]) == round(seconds / c[0].dt) and c[0].ending is None
    assert c[0].python_periods == 0                      # every period compiled
    _assert_equal(c, p)


def test_a_larger_team():
    """n = 6 (team_n6; tests/integration/test_graph_matches_numpy_loop.py runs it too: the
    kernel compiled for n = 6 is cached once)."""
    c, p = _both("team_n6", 0.5, {"sanm": {"enabled": True}})
    assert c[0].n == 6 and c[0].python_periods == 0
    _assert_equal(c, p)


def test_periods_with_slack_cables_and_events_are_handed_over():
    """A 200 N push up unloads the cables (test_numpy_loop's case): periods that start slack
    and those with a cable event run in Python, the rest compiled; the run ends at a limit."""
    push = {"disturbances": {"payload_force": {"type": "step", "value": [0.0, 0.0, 200.0], "t_start": 0.1}}}
    c, p = _both("group_a", 1.0, push)
    assert 0 < c[0].python_periods < len(c[1]["t"]) and (~c[1]["taut"]).any()
    _assert_equal(c, p)


def test_rejected_commands_and_a_limit_end_the_same():
    """The printed SANM rates on Group A: moments beyond sim.max_moment from t = 2.2 s are held
    (the hold's lines, in order), then a tension passes its limit."""
    c, p = _both("group_a", 3.0, {"sanm": {"enabled": True}}, ("stable", "paper_printed"), listen=True)
    assert c[0].ending is not None and c[0].hold.rejected > 0 and c[2]
    _assert_equal(c, p)


@pytest.mark.parametrize("plant", [{"collision_distance": 2.0}, {"thrust_range": [0.0, 10.0], "saturation_time": 0.1}],
                         ids=["collision", "saturation"])
def test_each_limit_ends_both_loops_alike(plant):
    c, p = _both("group_a", 0.5, {"plant": plant})
    assert c[0].ending is not None and c[0].ending.kind in ("collision", "saturation")
    _assert_equal(c, p)


def test_a_divergence_ends_both_loops_alike():
    c, p = _both("group_b", 1.0, {"sanm": {"enabled": True}}, stop_err=0.02)
    assert c[0].ending is not None and c[0].ending.kind == "diverged"
    _assert_equal(c, p)


def test_the_comparison_sees_a_small_change():
    """The equality above is not vacuous: a gain changed by one part in 1e9 shows in the trace."""
    a = _loop("group_b", {"sanm": {"enabled": True}}).run(0.5)
    b = _loop("group_b", {"sanm": {"enabled": True}, "controller": {"kR0": 20.0 * (1 + 1e-9)}}).run(0.5)
    assert _loop("group_b").params["controller"]["kR0"] == 20.0
    assert _worst(a, b)[0] > TOL


@pytest.mark.parametrize("overrides,why", [
    ({"link": {"uplink": {"latency": 0.005}}}, "radio link"),
    ({"plant": {"actuator_delay": 0.005}}, "actuator delay"),
])
def test_what_the_compiled_loop_does_not_cover_runs_in_python(overrides, why, caplog):
    from sanm_bringup.analysis import numpy_loop
    numpy_loop._logged.clear()
    with caplog.at_level(logging.INFO, logger=numpy_loop.__name__):
        for _ in range(2):
            loop = _loop("group_b", overrides)
            tr = loop.run(0.05)
            assert loop.path == "python" and why in loop.fallback and len(tr["t"]) == 20
    lines = [r.getMessage() for r in caplog.records if why in r.getMessage()]
    assert len(lines) == 1, lines                        # once per reason
    with pytest.raises(ValueError, match=why):
        _loop("group_b", overrides, engine="compiled").run(0.05)


def test_a_subclass_that_changes_a_step_runs_in_python():
    from sanm_bringup.analysis.linearize import StudyLoop
    from sanm_bringup.analysis.loop_kernel import fallback_reason
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params

    class Louder(NumpyLoop):
        def record(self, t, po, co):
            return super().record(t, po, co)

    loop = Louder(scenario_params("group_b"))
    loop.run(0.01)
    assert loop.path == "python" and loop.fallback == "Louder, which overrides NumpyLoop.record"
    assert fallback_reason(StudyLoop(scenario_params("group_b"))) == "StudyLoop, which overrides NumpyLoop.step"
    assert fallback_reason(NumpyLoop(scenario_params("group_b"))) == ""


def test_the_loop_goes_on_from_a_compiled_run():
    """After run() the loop's objects are the run's state: a Python step and a second run
    go on from it as after a Python run, and the trace holds every period since the start."""
    c, p = _loop("group_b", {"sanm": {"enabled": True}}), _loop("group_b", {"sanm": {"enabled": True}}, engine="python")
    for loop in (c, p):
        loop.run(0.5)
        loop.step()
    np.testing.assert_array_equal(c.errors[0], p.errors[0])
    np.testing.assert_array_equal(c.applied_f, p.applied_f)
    a, b = c.run(0.5), p.run(0.5)
    assert c.path == "compiled" and len(a["t"]) == 401 and a["t"][200] == pytest.approx(0.5)
    assert _worst(a, b)[0] <= TOL and _worst(_state(c), _state(p))[0] <= TOL
