"""rbf_slice.py (Sec. 3.4): activation, output and one update step by hand."""
import math

import numpy as np
import pytest

from sanm_payload_controller.rbf_slice import RbfSlice, rbf_activation_to, rbf_output, weight_step

C = np.array([[-1, -.5, 0, .5, 1], [-1, -.5, 0, .5, 1]], dtype=float)


def test_activation_by_hand():
    x = (0.2, -0.4)
    h = np.empty(5)
    rbf_activation_to(x[0], x[1], C, np.full(5, 1.0), h)
    # neuron 3 (centre 0,0): exp(-(0.04 + 0.16)/2) ; neuron 5 (1,1): exp(-(0.64 + 1.96)/2)
    assert h[2] == pytest.approx(math.exp(-0.1), rel=1e-15)
    assert h[4] == pytest.approx(math.exp(-1.3), rel=1e-15)
    h2 = np.empty(5)
    rbf_activation_to(x[0], x[1], C, np.full(5, 2.0), h2)           # b = 2: /(2*4)
    assert h2[0] == pytest.approx(math.exp(-(1.44 + 0.36) / 8), rel=1e-15)


def test_output_and_one_update_step_by_hand():
    s = RbfSlice(C, 1.0, gamma=5000.0, r=100.0, W0=[0.1, 0, -0.2, 0, 0.3])
    x = np.array([0.0, 0.0])
    h = np.exp(-np.array([2, .5, 0, .5, 2]) / 2)                     # |c_k|^2 = 2 c^2
    assert s.output(x) == pytest.approx(0.1 * h[0] - 0.2 * h[2] + 0.3 * h[4], rel=1e-15)
    drive, dt = 0.01, 0.0025                                          # E^T P B [m/s]
    W_expected = np.array([0.1, 0, -0.2, 0, 0.3]) + dt * 5000.0 * drive * h
    nrm = s.update(x, drive, dt)
    np.testing.assert_allclose(s.W, W_expected, rtol=1e-15)
    assert nrm == pytest.approx(np.linalg.norm(W_expected), rel=1e-15)


def test_projection_keeps_ball():
    W = np.array([3.0, 4.0, 0, 0, 0])
    h = np.ones(5)
    nrm = weight_step(W, 1.0, h, 1000.0, 5.0, 0.01)                   # huge step outwards
    assert nrm == pytest.approx(5.0) and np.linalg.norm(W) == pytest.approx(5.0, rel=1e-14)
    # the projection never moves W away from any point inside the ball
    rng = np.random.default_rng(1)
    for _ in range(200):
        Wstar = rng.normal(size=5)
        Wstar *= rng.uniform(0, 5) / np.linalg.norm(Wstar)
        W0 = rng.normal(size=5)
        W0 *= rng.uniform(0, 5) / np.linalg.norm(W0)
        h = rng.uniform(0, 1, size=5)
        drive = rng.normal(scale=10)
        Wfree = W0 + 0.01 * 100 * drive * h
        Wp = W0.copy()
        weight_step(Wp, drive, h, 100.0, 5.0, 0.01)
        assert np.linalg.norm(Wp) <= 5.0 * (1 + 1e-12)
        assert np.linalg.norm(Wstar - Wp) <= np.linalg.norm(Wstar - Wfree) + 1e-12


def test_rbf_output_kernel():
    assert rbf_output(np.array([1.0, 2.0]), np.array([0.5, 0.25])) == 1.0
