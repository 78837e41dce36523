"""Consistent initial states, exact hover inputs."""
import numpy as np
import pytest

from cable_sim.dynamics import accelerations
from cable_sim.initial import (hover_thrusts, inputs_on_reference, min_norm_cable_forces,
                               state_on_reference)
from cable_sim.params import PlantParams
from cable_sim.plant import Plant
from cable_sim.state import PlantState
from sanm_common.errors import InputRejected
from sanm_common.so3 import expm_so3

E1, E3 = np.eye(3)[0], np.eye(3)[2]


def sym_params(n, radius=1.0, m0=1.0, integrator="ode3"):
    a = 2 * np.pi * np.arange(n) / n
    return PlantParams(n=n, g=9.81, m0=m0, J0=np.diag([1 / 8, 1 / 8, 1 / 6]),
                       rho=(radius * np.c_[np.cos(a), np.sin(a), np.zeros(n)]).ravel(),
                       l=np.ones(n), m=np.ones(n), J=np.tile(np.diag([0.04, 0.04, 0.08]), (n, 1, 1)),
                       physics_dt=1e-3, integrator=integrator)


def splayed_state(p, tilt):
    """Symmetric rest configuration with every cable tilted outward by `tilt`
    [rad] and each quadrotor's b3 along the force it needs (yaw 0)."""
    n = p.n
    rad = p.rho / np.linalg.norm(p.rho, axis=1, keepdims=True)
    q = -(np.cos(tilt) * E3 + np.sin(tilt) * rad)          # quad -> C_i points down and in
    T = p.m0 * p.g / (n * np.cos(tilt))
    u = p.m[:, None] * p.g * E3 - T * q
    R = []
    for ui in u:
        b3 = ui / np.linalg.norm(ui)
        b1 = E1 - (E1 @ b3) * b3
        b1 /= np.linalg.norm(b1)
        R.append(np.column_stack([b1, np.cross(b3, b1), b3]))
    z = np.zeros(3)
    return PlantState(np.array([0.3, -0.2, 1.0]), z, np.eye(3), z, q, np.zeros((n, 3)),
                      np.array(R), np.zeros((n, 3)))


def _hold(p, s0, seconds):
    f, M = hover_thrusts(p, s0)
    plant = Plant(p, s0)
    x0, xi = s0.x0.copy(), s0.quad_positions(p)
    dev = 0.0
    for k in range(int(seconds)):
        plant.step(float(k), f, M, period=1.0)
        st = plant.state
        dev = max(dev, np.max(np.abs(st.x0 - x0)), np.max(np.abs(st.quad_positions(p) - xi)))
    return plant, f, dev


@pytest.mark.parametrize("n,tilt", [(3, 0.0), (4, 0.0), (3, 0.4), (6, 0.25)])
def test_exact_hover_holds_rest_for_10_s(n, tilt):
    p = sym_params(n)
    z = np.zeros(3)
    s0 = (state_on_reference(p, np.array([0.3, -0.2, 1.0]), z, z, np.eye(3), z, z)
          if tilt == 0.0 else splayed_state(p, tilt))
    plant, f, dev = _hold(p, s0, 10)
    assert dev < 1e-9
    out = plant.outputs()
    T = out["tensions"]
    assert np.all(T > 0)
    # vertical components of the cable forces on the payload carry its weight
    assert np.sum(T * -s0.q[:, 2]) == pytest.approx(p.m0 * p.g, rel=1e-12)
    np.testing.assert_allclose(T, p.m0 * p.g / (n * np.cos(tilt)), rtol=1e-12)
    # and the thrusts carry everything
    assert np.sum(f * s0.R[:, 2, 2]) == pytest.approx(p.total_mass * p.g, rel=1e-12)


def test_hover_with_wrong_thrust_drifts():
    """The 1e-9 hold is meaningful: a 1e-6 relative thrust error moves it."""
    p = sym_params(3)
    z = np.zeros(3)
    s0 = state_on_reference(p, z, z, z, np.eye(3), z, z)
    f, M = hover_thrusts(p, s0)
    plant = Plant(p, s0)
    plant.step(0.0, f * (1 + 1e-6), M, period=10.0)
    assert abs(plant.state.x0[2]) > 1e-6


def test_hover_thrusts_rejects_non_equilibria():
    p = sym_params(3)
    z = np.zeros(3)
    s0 = state_on_reference(p, z, z, z, np.eye(3), z, z)
    moving = s0.copy()
    moving.v0 = np.array([0.1, 0.0, 0.0])
    with pytest.raises(InputRejected):
        hover_thrusts(p, moving)
    bent = s0.copy()                          # one cable tilted: net horizontal force
    bent.q[0] = expm_so3(np.array([0.2, 0.0, 0.0])) @ bent.q[0]
    with pytest.raises(InputRejected):
        hover_thrusts(p, bent)
    tilted_quad = s0.copy()                   # b3 not along the needed force
    tilted_quad.R[1] = expm_so3(np.array([0.0, 0.1, 0.0]))
    with pytest.raises(InputRejected):
        hover_thrusts(p, tilted_quad)


def _paper_reference(t):
    """Paper Sec. 5 trajectory x0d = (-4 + 4 cos(pi t/5), 4 sin(pi t/5), 1)
    and R0d facing the velocity, with derivatives."""
    w = np.pi / 5
    x = np.array([-4 + 4 * np.cos(w * t), 4 * np.sin(w * t), 1.0])
    v = np.array([-4 * w * np.sin(w * t), 4 * w * np.cos(w * t), 0.0])
    a = np.array([-4 * w * w * np.cos(w * t), -4 * w * w * np.sin(w * t), 0.0])
    b1 = v / np.linalg.norm(v)
    R = np.column_stack([b1, np.cross(E3, b1), E3])
    return x, v, a, R, np.array([0.0, 0.0, w]), np.zeros(3)


@pytest.mark.parametrize("n,radius,m0", [(3, 1.0, 1.0), (4, 0.5, 5.0), (6, 1.0, 2.0)])
def test_state_on_reference_is_consistent_with_the_true_plant(n, radius, m0):
    p = sym_params(n, radius, m0)
    x, v, a, R0, W0, dW0 = _paper_reference(0.0)
    s = state_on_reference(p, x, v, a, R0, W0, dW0)
    np.testing.assert_allclose(s.x0, x)
    np.testing.assert_allclose(s.v0, v)
    np.testing.assert_allclose(np.linalg.norm(s.q, axis=1), 1.0, atol=1e-15)
    np.testing.assert_array_equal(s.w, 0.0)
    np.testing.assert_array_equal(s.W, 0.0)
    for Ri in s.R:
        np.testing.assert_allclose(Ri.T @ Ri, np.eye(3), atol=1e-14)
        assert np.linalg.det(Ri) == pytest.approx(1.0)
        assert abs(Ri[:, 1] @ E1) < 1e-14       # b1 in the plane of e1 and b3 (closest to e1)
        assert Ri[:, 0] @ E1 > 0
    # the cable forces are the planner's minimum-norm solution for the needed wrench
    mu = min_norm_cable_forces(p, R0, m0 * (a + p.g * E3), p.J0 @ dW0 + np.cross(W0, p.J0 @ W0))
    np.testing.assert_allclose(-mu / np.linalg.norm(mu, axis=1, keepdims=True), s.q, atol=1e-14)
    # with the matching thrusts, the TRUE plant has the reference accelerations now
    f, M = inputs_on_reference(p, s, a, dW0)
    acc = accelerations(s.pack(), f, M, None, p)
    np.testing.assert_allclose(acc["x0_ddot"], a, atol=1e-11)
    np.testing.assert_allclose(acc["W0_dot"], dW0, atol=1e-11)
    np.testing.assert_allclose(acc["w_dot"], 0.0, atol=1e-11)
    np.testing.assert_allclose(acc["W_dot"], 0.0, atol=1e-11)
    np.testing.assert_allclose(acc["tensions"], np.linalg.norm(mu, axis=1), rtol=1e-11)
    assert np.all(f > 0)


def test_state_on_reference_rejects_degenerate_requests():
    p = sym_params(3)
    z = np.zeros(3)
    with pytest.raises(InputRejected):       # free fall asks for zero tension
        state_on_reference(p, z, z, -p.g * E3, np.eye(3), z, z)
    with pytest.raises(InputRejected):
        state_on_reference(p, z, z, np.array([np.nan, 0, 0]), np.eye(3), z, z)
    with pytest.raises(InputRejected):
        state_on_reference(p, z, z, z, np.eye(2), z, z)
