"""Consistent initial states and exact equilibrium inputs.

``state_on_reference`` builds the start the closed-loop findings ask for
(notes/closed-loop-findings.md, point 4): the payload on its reference pose
and moving with it, each cable along the direction of the minimum-norm
tension that produces the wrench the reference acceleration needs (the
paper's tension planner, Sec. 3.5, with the TRUE plant parameters), no
cable swing, and each quadrotor at rest in the attitude whose b3 is along
the force it must produce. With :func:`inputs_on_reference` thrusts the
true plant then has exactly the reference accelerations at t = 0 (when
the wrench is reachable, e.g. n >= 3 non-collinear attachment points).

Symbols and frames as in :mod:`cable_sim.dynamics`:
x0 [m, I], v0 [m/s, I], a0 = x0_ddot [m/s^2, I], R0 [-], W0 = Omega0
[rad/s, B0], dW0 = Omega0_dot [rad/s^2, B0]; mu_i (n,3) cable force on the
payload [N, I], mu_i = -T_i q_i; u_i (n,3) force quadrotor i must produce
(thrust plus no disturbance) [N, I].

Without cable swing u_i = m_i a_i + mu_i, i.e. u_i^par = mu_i + m_i q_i q_i^T a_i
(+ m_i l_i |omega_i|^2 q_i in general), as tension equation (T) of
:mod:`cable_sim.dynamics` requires. The seed paper prints
``- m_i (q_i (x) q_i) a_i`` in its u_i^par equation (Sec. 2.1), which
contradicts (T) and its own u_i^perp; the plant follows the physics.
"""
from __future__ import annotations

import numpy as np

from sanm_common.errors import InputRejected
from sanm_common.so3 import hat

from .params import PlantParams
from .state import PlantState

_E1 = np.array([1.0, 0.0, 0.0])
_E2 = np.array([0.0, 1.0, 0.0])
_E3 = np.array([0.0, 0.0, 1.0])
# relative size below which a tension or a force is "zero" (direction undefined)
_DEGENERATE_RTOL = 1e-9
# relative residual above which a rest state is not an equilibrium
_EQUILIBRIUM_RTOL = 1e-9


def _vec(a, shape, name) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise InputRejected(f"{name} must be finite with shape {shape}")
    return arr


def planner_matrix(params: PlantParams) -> np.ndarray:
    """P = [I .. I; [rho_1]x .. [rho_n]x] (6, 3n), paper Sec. 3.5."""
    return np.vstack([np.hstack([np.eye(3)] * params.n),
                      np.hstack([hat(r) for r in params.rho])])


def min_norm_cable_forces(params: PlantParams, R0: np.ndarray, F: np.ndarray,
                          Mb: np.ndarray) -> np.ndarray:
    """mu (n,3) [N, I]: minimum-norm cable forces on the payload with
    sum mu_i = F [N, I] and sum rho_i x R0^T mu_i = Mb [N m, B0]."""
    mu_b = np.linalg.pinv(planner_matrix(params)) @ np.concatenate([R0.T @ F, Mb])
    return mu_b.reshape(params.n, 3) @ R0.T


def _attitude_b3(b3: np.ndarray) -> np.ndarray:
    """R = [b1 b2 b3] with b1 the unit vector closest to e1 normal to b3."""
    b1 = _E1 - (_E1 @ b3) * b3
    if np.linalg.norm(b1) < _DEGENERATE_RTOL:   # b3 along e1: fall back to e2
        b1 = _E2 - (_E2 @ b3) * b3
    b1 /= np.linalg.norm(b1)
    return np.column_stack([b1, np.cross(b3, b1), b3])


def _reference_forces(params, R0, W0, a0, dW0):
    """mu (n,3) and the force u (n,3) each quadrotor must produce when the
    payload follows (a0, dW0) and the cables do not swing."""
    F = params.m0 * (a0 + params.g * _E3)
    Mb = params.J0 @ dW0 + np.cross(W0, params.J0 @ W0)
    mu = min_norm_cable_forces(params, R0, F, Mb)
    # acceleration of C_i plus g e3 (Lee's a_i) with omega_i = omega_i_dot = 0
    ai = a0 + params.g * _E3 + (np.cross(dW0, params.rho)
                                + np.cross(W0, np.cross(W0, params.rho))) @ R0.T
    # quadrotor: m_i xi_ddot = u_i - m_i g e3 + T_i q_i with T_i q_i = -mu_i and,
    # without swing, xi_ddot = a_i - g e3, hence u_i = m_i a_i + mu_i
    u = params.m[:, None] * ai + mu
    return mu, u


def state_on_reference(params: PlantParams, x0, v0, a0, R0, W0, dW0) -> PlantState:
    """Plant state on the payload reference (see module docstring).

    Raises InputRejected if a planned tension or a quadrotor force is zero
    (its direction, hence q_i or b3, is undefined)."""
    x0, v0, a0 = (_vec(a, (3,), k) for a, k in ((x0, "x0"), (v0, "v0"), (a0, "a0")))
    W0, dW0 = _vec(W0, (3,), "W0"), _vec(dW0, (3,), "dW0")
    R0 = _vec(R0, (3, 3), "R0")
    mu, u = _reference_forces(params, R0, W0, a0, dW0)
    scale = params.total_mass * max(params.g, np.linalg.norm(a0), np.finfo(float).tiny)
    nmu = np.linalg.norm(mu, axis=1)
    nu = np.linalg.norm(u, axis=1)
    if np.any(nmu <= _DEGENERATE_RTOL * scale):
        i = int(np.argmin(nmu))
        raise InputRejected(f"planned tension of cable {i} is zero: its direction is undefined")
    if np.any(nu <= _DEGENERATE_RTOL * scale):
        i = int(np.argmin(nu))
        raise InputRejected(f"quadrotor {i} needs zero force: its attitude is undefined")
    q = -mu / nmu[:, None]
    R = np.array([_attitude_b3(ui / ni) for ui, ni in zip(u, nu)])
    n = params.n
    return PlantState(x0, v0, R0, W0, q, np.zeros((n, 3)), R, np.zeros((n, 3)))


def inputs_on_reference(params: PlantParams, state: PlantState, a0, dW0
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Thrusts f (n,) [N] and moments M (n,3) [N m] that give the state from
    :func:`state_on_reference` exactly the reference accelerations
    (a0, dW0) and no cable or quadrotor angular acceleration at that instant."""
    a0, dW0 = _vec(a0, (3,), "a0"), _vec(dW0, (3,), "dW0")
    _, u = _reference_forces(params, state.R0, state.W0, a0, dW0)
    f = np.einsum("ni,ni->n", u, state.R[:, :, 2])
    M = np.cross(state.W, np.einsum("nij,nj->ni", params.J, state.W))
    return f, M


def hover_thrusts(params: PlantParams, state: PlantState) -> tuple[np.ndarray, np.ndarray]:
    """Exact f (n,) [N], M (n,3) [N m] that keep a rest configuration at rest.

    The state must be at rest (v0, W0, omega_i = 0; Omega_i keeps its value
    via M_i = Omega_i x J_i Omega_i), its cables must hold the payload's
    weight with zero net moment (e.g. a symmetric configuration), and each
    b3 must be along the force its quadrotor needs. Otherwise raises
    InputRejected. Tensions are the least-norm solution of the payload
    equilibrium sum_i T_i q_i = -m0 g e3, sum_i T_i rho_i x R0^T q_i = 0."""
    st = state
    weight = params.m0 * params.g
    scale = max(params.total_mass * params.g, np.finfo(float).tiny)
    rest = np.concatenate([st.v0, st.W0, st.w.reshape(-1)])
    if np.any(np.abs(rest) > 0.0):
        raise InputRejected("hover_thrusts needs v0 = W0 = omega_i = 0")
    d = st.q @ st.R0                  # R0^T q_i, rows
    G = np.vstack([st.q.T, np.cross(params.rho, d).T])          # (6, n)
    rhs = np.concatenate([-weight * _E3, np.zeros(3)])
    T, *_ = np.linalg.lstsq(G, rhs, rcond=None)
    if np.linalg.norm(G @ T - rhs) > _EQUILIBRIUM_RTOL * scale:
        raise InputRejected("cables cannot hold the payload at rest in this configuration")
    u = params.m[:, None] * params.g * _E3 - T[:, None] * st.q  # m_i g e3 = u_i + T_i q_i
    b3 = st.R[:, :, 2]
    f = np.einsum("ni,ni->n", u, b3)
    if np.max(np.linalg.norm(u - f[:, None] * b3, axis=1)) > _EQUILIBRIUM_RTOL * scale:
        raise InputRejected("quadrotor b3 axes are not along the forces needed for rest")
    M = np.cross(st.W, np.einsum("nij,nj->ni", params.J, st.W))
    return f, M
