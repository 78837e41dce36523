"""Linearised-loop stability check (sanm_bringup.analysis.linearize, docs/closed_loop.md).

Fast (< 60 s together): one Group A operating point, two Jacobians of the 400 Hz loop.
"""
from __future__ import annotations

import numpy as np
import pytest

from sanm_common.config import load_params_file
from sanm_bringup.analysis.linearize import (Chart, Snapshot, StudyLoop, at_state, jacobian, linearize,
                                    merge, operating_point)
from sanm_bringup.analysis.numpy_loop import NumpyLoop
from sanm_bringup.common.scenarios import config_dir, scenario_params

STABLE = load_params_file(config_dir() / "overlays" / "stable.yaml")
PRINTED = load_params_file(config_dir() / "overlays" / "paper_printed.yaml")


def test_jacobian_of_a_linear_map_is_recovered():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(7, 5))
    b = rng.normal(size=7)
    x0 = rng.normal(size=5)
    J = jacobian(lambda x: A @ x + b, x0)
    assert J.shape == (7, 5)
    np.testing.assert_allclose(J, A, atol=1e-8)
    # a nonlinear map: the central difference is second-order accurate
    J2 = jacobian(lambda x: np.array([np.sin(x[0]) * x[1], x[1] ** 3]), np.array([0.3, -1.2]))
    exact = np.array([[np.cos(0.3) * -1.2, np.sin(0.3)], [0.0, 3 * 1.2 ** 2]])
    np.testing.assert_allclose(J2, exact, atol=1e-8)


def test_eigenvalues_of_a_linear_toy_loop():
    """The spectral radius logic on a known map: z_{k+1} = A z_k with eigenvalues 0.9, 1.1."""
    A = np.array([[1.0, 0.2], [0.05, 1.0]])        # eigenvalues 1 +- 0.1
    J = jacobian(lambda z: A @ z, np.zeros(2))
    assert max(abs(np.linalg.eigvals(J))) == pytest.approx(1.1, abs=1e-9)


@pytest.fixture(scope="module")
def group_a_point():
    """Group A, stable configuration, its own trajectory at t = 3 s."""
    p = scenario_params("group_a", merge(STABLE, {"sanm": {"enabled": True}}))
    return operating_point(p, 3.0)


def test_chart_round_trip(group_a_point):
    L = group_a_point
    base = Snapshot.take(L)
    ch = Chart(L, base)
    z = 1e-3 * np.random.default_rng(1).normal(size=ch.size)
    np.testing.assert_allclose(ch.encode(ch.decode(z)), z, atol=1e-12)
    n, l = L.n, L.pc.l
    # plant 12 + 10 n | payload 2*3l + 12 + 3n | cable errors 6n | cable ctrl 9n + 18 | attitude 9n
    assert ch.size == (12 + 10 * n) + (6 * l + 12 + 3 * n) + 6 * n + (9 * n + 18) + 9 * n


def test_study_loop_step_equals_numpy_loop():
    """StudyLoop only adds payload= (for accel 'command') and a lean trace: in a mode
    NumpyLoop supports, both give the same plant state."""
    p = scenario_params("group_b", merge(STABLE, {"controller": {"accel_estimate": "model"},
                                                  "sanm": {"enabled": True}}))
    a, b = NumpyLoop(p), StudyLoop(p)
    for _ in range(40):
        a.step()
        b.advance(record=False)
    np.testing.assert_array_equal(a.plant.state_vector, b.plant.state_vector)


def test_stable_configuration_is_stable_at_group_a(group_a_point):
    r = linearize(group_a_point)
    assert r.residual < 1.0                  # a trajectory point, not a jump (0.025 here)
    assert r.rho < 1.0, [m.s for m in r.modes[:3]]
    assert r.max_re < 0.0


def test_printed_sanm_rates_are_unstable_at_group_a(group_a_point):
    """Same state, the paper's printed SANM rates (shared parts as in stable.yaml): the
    payload-yaw / cable-direction mode driven by the yaw RBF slice goes unstable."""
    p = scenario_params("group_a", merge(STABLE, PRINTED, {"sanm": {"enabled": True}}))
    r = linearize(at_state(p, group_a_point))
    assert r.rho > 1.0
    top = r.modes[0]
    assert top.s.real > 1.0 and abs(top.s.imag) > 1.0       # an oscillatory mode, s = +4.6 + 12j
    assert "SANM W_R" in list(top.groups)[:4]


def test_a_downlink_delay_is_a_pure_lag_of_the_linearised_loop():
    """The commands in flight on a delayed downlink are coordinates of the map (3 per vehicle
    and period); the linearised baseline at hover is stable with 2 periods (5 ms) and not with
    3 (the vertical channel: kd_z = 200 1/s, docs/closed_loop.md §10), and the ROS-free loop
    agrees: Group A completes with 5 ms and diverges with 7.5 ms."""
    hover = {"reference": {"type": "hover"}, "initial": {"mode": "hover"}, "sanm": {"enabled": False}}
    res = {}
    for d in (0, 2, 3):
        p = scenario_params("group_a", {**hover, "link": {"downlink": {"latency": 0.0025 * d}}})
        L = StudyLoop(p)
        for _ in range(200):
            L.advance(False)
        r = linearize(L, n_modes=1)
        n_link = sum(1 for g in r.groups if g == "downlink")
        assert n_link == (3 * 3 * (d + 1) if d else 0)       # held + d in flight, per vehicle
        res[d] = r.max_re
        if d:
            ch = Chart(L, Snapshot.take(L))
            np.testing.assert_allclose(ch.encode(ch.decode(np.full(ch.size, 1e-4))), 1e-4, atol=1e-12)
    assert res[0] < 0 and res[2] < 0 and res[3] > 0, res
    ends = {}
    for lat in (0.005, 0.0075):
        loop = NumpyLoop(scenario_params("group_a", {"sanm": {"enabled": False},
                                                     "link": {"downlink": {"latency": lat}}}))
        loop.run(5.0)
        ends[lat] = loop.ending
    assert ends[0.005] is None and ends[0.0075] is not None, ends


def test_every_controller_memory_field_is_in_the_study(group_a_point):
    """The stability study's state is every controller's whole memory (its kernel's memory
    record, read from the dtype): a controller state missing from the Chart fails here."""
    from sanm_bringup.analysis.linearize import CARRIED, GROUP_OF
    L = group_a_point
    ch = Chart(L, Snapshot.take(L))
    coords = {}
    for name in ch.names:
        prefix = name.rsplit(".", 1)[0]
        coords[prefix] = coords.get(prefix, 0) + 1
    owners = [("", L.pc), ("", L.cc)] + [(f"ac{i + 1}.", a) for i, a in enumerate(L.ac)]
    for prefix, ctrl in owners:
        for f in ctrl.memory.dtype.names:
            if f in CARRIED:
                continue
            assert f in GROUP_OF, f"memory field {f} has no group in sanm_bringup.analysis.linearize.GROUP_OF"
            assert coords.get(prefix + f, 0) > 0, f"memory field {prefix}{f} is not in the stability study"
    # and the chart's decode gives each controller back every field of its memory
    snap = ch.decode(np.zeros(ch.size))
    assert set(snap.pc) == set(L.pc.memory.dtype.names)
    assert set(snap.cc) == set(L.cc.memory.dtype.names)
    assert all(set(d) == set(L.ac[0].memory.dtype.names) for d in snap.ac)
