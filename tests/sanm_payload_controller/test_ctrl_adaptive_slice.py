"""adaptive_slice.py (Sec. 3.3): the three switching cases, bounds, discretisation."""
import numpy as np
import pytest

from sanm_payload_controller.adaptive_slice import inertia_law_step, mass_law_step, switching_law_step

ETA, S, MAX, MIN, DT = 0.01, 0.1, 6.0, 0.1, 0.0025


def test_case1_positive_drive_shrinks_estimate():
    m, y, U = 2.0, 0.3, 4.0                  # chi = 1.2 > 0
    m1, case = mass_law_step(m, y, U, ETA, S, MAX, MIN, DT)
    assert case == 1 and m1 < m
    # explicit Euler in 1/m: 1/m1 = 1/m + dt chi/eta  (continuous law m' = -m^2 chi/eta)
    assert 1 / m1 == pytest.approx(1 / m + DT * y * U / ETA, rel=1e-15)


def test_case2_negative_drive_grows_estimate_below_max():
    m, chi = 2.0, -0.5
    m1, case = switching_law_step(m, chi, ETA, S, MAX, MIN, DT)
    assert case == 2 and m1 > m
    assert 1 / m1 == pytest.approx(1 / m + DT * chi / ETA, rel=1e-15)
    # first order in dt this is Euler on m itself: m1 - m ~ dt (-m^2 chi / eta)
    m1s, _ = switching_law_step(m, chi, ETA, S, MAX, MIN, 1e-7)
    assert (m1s - m) / 1e-7 == pytest.approx(-m * m * chi / ETA, rel=1e-4)


def test_case2_stops_at_max():
    m1, case = switching_law_step(5.9, -1e3, ETA, S, MAX, MIN, DT)
    assert case == 2 and m1 == pytest.approx(MAX, rel=1e-15)


def test_case3_at_max_leaks_back():
    m1, case = switching_law_step(MAX, -1.0, ETA, S, MAX, MIN, DT)
    assert case == 3 and m1 < MAX
    assert 1 / m1 == pytest.approx(1 / MAX + DT * S / ETA, rel=1e-15)
    m2, case2 = switching_law_step(7.0, 0.0, ETA, S, MAX, MIN, DT)   # chi = 0 counts as <= 0
    assert case2 == 3 and m2 < 7.0


def test_positive_drive_above_max_is_case1():
    m1, case = switching_law_step(MAX, 1.0, ETA, S, MAX, MIN, DT)
    assert case == 1 and m1 < MAX


def test_bounds_hold_for_any_drive():
    rng = np.random.default_rng(0)
    m = 1.0
    for k in range(20000):
        chi = rng.normal(scale=10 ** rng.uniform(-3, 4))
        m, case = switching_law_step(m, chi, ETA, S, MAX, MIN, DT)
        assert MIN <= m <= MAX * (1 + 1e-12) and np.isfinite(m) and case in (1, 2, 3)


def test_floor_under_huge_positive_drive():
    m1, case = switching_law_step(1.0, 1e12, ETA, S, MAX, MIN, DT)
    assert case == 1 and m1 == pytest.approx(MIN)


def test_inertia_law_uses_e_Omega_plus_cR_eR_times_U_R():
    J, sR, UR = 0.2, 0.05, -2.0
    J1, case = inertia_law_step(J, sR, UR, ETA, S, 0.75, 0.0125, DT)
    J2, case2 = switching_law_step(J, sR * UR, ETA, S, 0.75, 0.0125, DT)
    assert (J1, case) == (J2, case2) and case == 2


def test_lyapunov_cancellation_continuous():
    """eta m~ m_bar'/m_bar^2 + m~ chi = 0 for cases 1/2 (m~ = 1/m0 - 1/m_bar)."""
    m, chi, m0 = 2.0, 0.7, 3.0
    dt = 1e-8
    m1, _ = switching_law_step(m, chi, ETA, S, MAX, MIN, dt)
    mdot = (m1 - m) / dt
    mt = 1 / m0 - 1 / m
    assert ETA * mt * mdot / m ** 2 + mt * chi == pytest.approx(0.0, abs=1e-5)
