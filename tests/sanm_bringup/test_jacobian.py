"""jacobian.py: finite differences, disconnected coordinates, modes of a known map."""
import math

import numpy as np

from sanm_bringup.analysis.jacobian import disconnected, jacobian, modes_of


def test_jacobian_of_an_affine_map_is_its_matrix():
    rng = np.random.default_rng(0)
    A, b = rng.normal(size=(4, 3)), rng.normal(size=4)
    np.testing.assert_allclose(jacobian(lambda x: A @ x + b, rng.normal(size=3)), A, atol=1e-9)


def test_jacobian_of_a_nonlinear_map_to_second_order():
    f = lambda x: np.array([np.sin(x[0]) * x[1], x[1] ** 3])   # noqa: E731
    x = np.array([0.3, 1.2])
    want = np.array([[np.cos(0.3) * 1.2, np.sin(0.3)], [0.0, 3 * 1.2 ** 2]])
    np.testing.assert_allclose(jacobian(f, x, 1e-5), want, atol=1e-8)


def test_disconnected_coordinates_are_found():
    J = np.array([[0.9, 0.1, 0.0], [0.2, 0.8, 0.0], [0.0, 0.0, 1.0]])
    active, inactive = disconnected(J)
    assert active.tolist() == [0, 1] and inactive == [2]
    J[0, 2] = 0.5                      # now coordinate 2 drives coordinate 0
    assert disconnected(J)[1] == []


def test_modes_of_a_known_map():
    """A block of a damped rotation (z = r e^{+-i th}), a slow integrator and a fast
    decay: s = ln(z)/dt, the slow one counted apart, rho_without leaving out a group."""
    dt, r, th = 0.0025, 0.99, 0.2
    A = np.zeros((4, 4))
    A[:2, :2] = r * np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    A[2, 2] = math.exp(-0.001 * dt)     # |s| = 0.001 < s_slow
    A[3, 3] = 0.995
    m = modes_of(A, dt, ["a", "b", "c", "d"], ["osc", "osc", "slow", "decay"], exclude=("osc",))
    assert m.n_slow == 1 and math.isclose(m.slow_max_re, -0.001, rel_tol=1e-6)
    assert math.isclose(m.rho, 0.995) and math.isclose(m.max_re, math.log(0.995) / dt)
    assert math.isclose(m.rho_without, 0.995)            # the oscillation (0.99) is left out anyway
    osc = next(md for md in m.modes if md.z.imag > 0)
    assert math.isclose(osc.s.real, math.log(r) / dt, rel_tol=1e-9)
    assert math.isclose(osc.s.imag, th / dt, rel_tol=1e-9)
    assert math.isclose(osc.groups["osc"], 1.0) and osc.groups["decay"] == 0.0 and [n for n, _ in osc.top[:2]] == ["a", "b"]
    m2 = modes_of(A, dt, list("abcd"), ["osc", "osc", "slow", "decay"], exclude=("decay",))
    assert math.isclose(m2.rho_without, 0.99)
