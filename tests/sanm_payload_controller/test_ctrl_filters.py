"""filters.py: exact discretisation, stability at any dt, log-map differences."""
import numpy as np
import pytest
from scipy.linalg import expm

from sanm_common.so3 import expm_so3, so3_log
from sanm_payload_controller.filters import (LowPassCoefficients, lowpass_matrices, lowpass_step,
                                             s2_rate, so3_rate)

from spc_testkit import random_rotation


@pytest.mark.parametrize("zeta", [0.3, 0.8, 1.0, 2.5])
@pytest.mark.parametrize("dt", [1e-4, 0.0025, 0.1, 3.0])
def test_matches_expm_and_is_stable(zeta, dt):
    wn = 2 * np.pi * 5.0
    Ad, Bd = lowpass_matrices(wn, zeta, dt)
    A = np.array([[0, 1], [-wn * wn, -2 * zeta * wn]])
    Maug = expm(np.block([[A, np.array([[0], [wn * wn]])], [np.zeros((1, 3))]]) * dt)
    np.testing.assert_allclose(Ad, Maug[:2, :2], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(Bd, Maug[:2, 2], rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(np.linalg.eigvals(Ad))) < 1.0


def test_unit_dc_gain_and_ramp_derivative():
    Ad, Bd = lowpass_matrices(2 * np.pi * 2.0, 1.0, 0.0025)
    y, yd = np.zeros(3), np.zeros(3)
    for k in range(4000):
        lowpass_step(Ad, Bd, y, yd, np.array([1.0, -2.0, 0.5]))
    np.testing.assert_allclose(y, [1.0, -2.0, 0.5], rtol=1e-9)
    np.testing.assert_allclose(yd, 0.0, atol=1e-9)
    y, yd = np.zeros(1), np.zeros(1)
    for k in range(4000):                         # ramp input 0.3 t: y' -> 0.3 (ZOH staircase)
        lowpass_step(Ad, Bd, y, yd, np.array([0.3 * k * 0.0025]))
    assert yd[0] == pytest.approx(0.3, rel=1e-3)


def test_coefficient_cache():
    c = LowPassCoefficients(2.0, 1.0)
    A1, _ = c.get(0.0025)
    A2, _ = c.get(0.0025 * (1 + 1e-9))
    assert A1 is A2
    A3, _ = c.get(0.005)
    assert A3 is not A1


def test_so3_log_inverts_exp_including_near_pi():
    rng = np.random.default_rng(0)
    for th in [0.0, 1e-9, 1e-5, 0.3, 2.0, np.pi - 1e-3, np.pi - 1e-6]:
        for _ in range(5):
            a = rng.normal(size=3)
            w = th * a / np.linalg.norm(a)
            np.testing.assert_allclose(so3_log(expm_so3(w)), w, atol=1e-6 if th > 3 else 1e-12)


def test_so3_log_is_accurate_relative_to_small_angles():
    """The per-period rotations of the feedforward are small (1e-7..1e-2 rad): the
    rate must come out to the last digits, not to acos's half of them (an angle of
    1e-6 rad from acos((tr R - 1)/2) is 1e-4 wrong relative)."""
    rng = np.random.default_rng(3)
    for th in [2e-7, 1e-6, 3e-6, 1e-5, 1e-4, 1e-3, 1e-2]:
        for _ in range(5):
            a = rng.normal(size=3)
            w = th * a / np.linalg.norm(a)
            np.testing.assert_allclose(so3_log(expm_so3(w)), w, rtol=1e-9, atol=0)


def test_so3_and_s2_rates_exact_for_constant_rate():
    rng = np.random.default_rng(1)
    for _ in range(20):
        R = random_rotation(rng)
        W = rng.normal(size=3)
        dt = 0.0025
        np.testing.assert_allclose(so3_rate(R, R @ expm_so3(W * dt), dt), W, rtol=1e-9)
        q = rng.normal(size=3)
        q /= np.linalg.norm(q)
        w = np.cross(q, rng.normal(size=3))                 # perpendicular to q
        q1 = expm_so3(w * dt) @ q
        np.testing.assert_allclose(s2_rate(q, q1, dt), w, rtol=1e-9, atol=1e-12)
    assert np.all(s2_rate(np.array([0, 0, 1.0]), np.array([0, 0, 1.0]), 0.01) == 0)
