r"""True equations of motion of n quadrotors carrying a rigid body on rigid cables.

Source: T. Lee, "Geometric Control of Quadrotor UAVs Transporting a
Cable-Suspended Rigid Body", IEEE TCST 26(1), 2018, Sec. II (equations of
motion) and Sec. III (the form with the attachment-point accelerations
a_i); written here in ENU (z up, gravity -g e3) like the seed paper
(sanm-centralized-transport.tex, Sec. 2.1). Unlike the paper's Eqs. (1)-(7)
("Payload Translational Dynamics" .. "quadrotor rotational kinematics")
this is the plant, not the controller-reduced model: the inputs are the
quadrotor thrusts and moments, and the cable tensions follow from the
constraints. Disturbances are the paper's (Sec. 2.1, Eqs. (1)-(2), (4)-(6)).
Equation numbers are the printed ones (docs/equations.md, "Printed equation
numbers").

Symbols (frames: inertial ENU ``I``, payload body ``B0``, quadrotor body ``Bi``)
-----------------------------------------------------------------------------
State (layout: :mod:`cable_sim.state`)
  x0, v0 [m, m/s, I]; R0 [-, B0->I]; Omega0 = W0 [rad/s, B0];
  q_i [-, I] unit vector quadrotor i -> C_i; omega_i = w_i [rad/s, I],
  q_i_dot = omega_i x q_i; R_i [-, Bi->I]; Omega_i = W_i [rad/s, Bi].
Inputs
  f_i (n,) thrust along R_i e3 [N]; M_i (n,3) moment [N m, Bi].
Disturbances (:class:`cable_sim.disturbances.Disturbances`)
  Dx0 (3,) force on the payload [N, I]; DR0 (3,) moment on the payload
  [N m, B0]; Dxi (n,3) force on quadrotor i [N, I]; DRi (n,3) moment on
  quadrotor i [N m, Bi]; phi_x (3,) [m/s^2, I], phi_R (3,) [rad/s^2, B0].
Parameters (:class:`cable_sim.params.PlantParams`)
  g [m/s^2], m0 [kg], J0 [kg m^2, B0], rho_i [m, B0], l_i [m], m_i [kg],
  J_i [kg m^2, Bi].
Outputs
  T_i (n,) cable tension [N], > 0 when taut (the force of cable i is
  +T_i q_i on quadrotor i and -T_i q_i on the payload); x0_ddot [m/s^2, I];
  Omega0_dot [rad/s^2, B0]; xi_ddot (n,3) [m/s^2, I]; omega_i_dot [rad/s^2, I];
  Omega_i_dot [rad/s^2, Bi].

Derivation
----------
Kinematics: x_i = x0 + R0 rho_i - l_i q_i, R0_dot = R0 [Omega0]x,
R_i_dot = R_i [Omega_i]x, q_i_dot = omega_i x q_i. The acceleration of C_i
plus gravity (Lee's a_i, paper Sec. 2.1, Eq. (15), no label) is

    a_i = x0_ddot + g e3 + R0 [Omega0]x^2 rho_i - R0 [rho_i]x Omega0_dot.

Quadrotor i (Newton), with u_i = f_i R_i e3 + Dxi the non-gravity,
non-cable force::

    m_i xi_ddot = u_i - m_i g e3 + T_i q_i,
    xi_ddot     = a_i - g e3 - l_i q_i_ddot,
    q_i_ddot    = omega_i_dot x q_i + omega_i x q_i_dot.

Its component along q_i (q_i . q_i_ddot = -|q_i_dot|^2) gives the tension

    T_i = m_i q_i . a_i + m_i l_i |q_i_dot|^2 - q_i . u_i,              (T)

and its component normal to q_i (q_i x q_i_ddot = omega_i_dot) gives the
cable dynamics (paper Eq. (5) Cable Angular Velocity Dynamics with the
thrust written out)

    omega_i_dot = (1/l_i) q_i x a_i - 1/(m_i l_i) q_i x u_i.           (W)

Payload (Newton-Euler; phi_x, phi_R enter as the paper's Eqs. (1)-(2) write
them, i.e. as an equivalent force m0 phi_x and moment J0 phi_R, so the
cables react to them)::

    m0 x0_ddot = Dx0 + m0 phi_x - m0 g e3 - sum_i T_i q_i,
    J0 Omega0_dot = DR0 + J0 phi_R - Omega0 x J0 Omega0 - sum_i T_i r_i,

with d_i = R0^T q_i and r_i = rho_i x d_i [m, B0]. Since
q_i . R0 [rho_i]x Omega0_dot = -r_i . Omega0_dot, (T) reads
T_i = m_i G_i . (x0_ddot, Omega0_dot) + b_i with G_i = (q_i, r_i) and

    b_i = m_i q_i . (g e3 + R0 [Omega0]x^2 rho_i) + m_i l_i |q_i_dot|^2 - q_i . u_i.

Substituting into the payload equations gives ONE symmetric positive
definite 6x6 solve (Lee 2018's coupled payload equations)::

    (diag(m0 I, J0) + sum_i m_i G_i G_i^T) (x0_ddot, Omega0_dot)
        = (Dx0 + m0 phi_x - m0 g e3, DR0 + J0 phi_R - Omega0 x J0 Omega0)
          - sum_i b_i G_i,

then T_i from (T), omega_i_dot from (W), and the quadrotor attitude
(paper Eqs. (6)-(7) quadrotor rotational dynamics / kinematics):
J_i Omega_i_dot = M_i - Omega_i x J_i Omega_i + DRi.
The model is two-sided: T_i < 0 means a real cable would be slack.

Implementation
--------------
The kernel :func:`eval_kernel` is scalar numba code (``@njit(cache=True)``)
because small numpy calls cost ~1 us each. A taut cable's row of the 6x6 solve and its
(T), (W) after it are the kernels of :mod:`sanm_common.taut_cables`, the 6x6 solve
``sanm_common.linalg.chol_solve6``: the ground station's nominal model
(sanm_payload_controller.delay_prediction) calls the same ones. The first call in a fresh
checkout compiles the kernels (~5 s on the 2-core dev machine); later
processes load them from numba's cache (``__pycache__`` beside this file,
or numba's user cache directory if that is not writable; ~0.5 s). Without numba the
same code runs as plain (slow) Python.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from sanm_common import records
from sanm_common.linalg import chol_solve6
from sanm_common.so3 import rotation_rate_to
from sanm_common.taut_cables import add_cable_row, cable_rates

from .disturbances import Disturbances, as_table
from .params import PlantParams
from .state import OR0, OV0, OW0, OX0, PlantState, hybrid_size, state_size, vehicle_offsets
from .tableaus import TABLEAUS

from ._jit import njit


# ---------------------------------------------------------------------------
# The kernel contract (as the controllers': sanm_common.records)
# ---------------------------------------------------------------------------

def constants_dtype(n: int, stages: int) -> np.dtype:
    """The plant's parameters as the kernels read them (units as in PlantParams), and
    the Butcher tableau of its integrator (``stages`` stages; cable_sim.integrators)."""
    return np.dtype([("g", "f8"), ("m0", "f8"), ("J0", "f8", (3, 3)), ("rho", "f8", (n, 3)),
                     ("l", "f8", (n,)), ("m", "f8", (n,)), ("J", "f8", (n, 3, 3)),
                     ("Jinv", "f8", (n, 3, 3)),
                     ("tab_A", "f8", (stages, stages)), ("tab_b", "f8", (stages,))])


def plant_constants(params: PlantParams, tableau) -> np.ndarray:
    """The record of :func:`constants_dtype` for ``params`` and the method ``tableau``
    (a cable_sim.tableaus.Tableau)."""
    c = records.record(constants_dtype(params.n, tableau.b.size))
    for k, v in (("g", params.g), ("m0", params.m0), ("J0", params.J0), ("rho", params.rho),
                 ("l", params.l), ("m", params.m), ("J", params.J), ("Jinv", params.J_inv),
                 ("tab_A", tableau.A), ("tab_b", tableau.b)):
        c[k] = v
    return c


def derivative_dtype(n: int) -> np.dtype:
    """What :func:`eval_kernel` writes (a caller-allocated record)."""
    return np.dtype([("dy", "f8", (hybrid_size(n),)),  # the derivative of the hybrid state z
                     ("tension", "f8", (n,)),        # cable tensions T_i [N] (0 when slack)
                     ("acc", "f8", (6,)),            # x0_ddot [m/s^2, I], Omega0_dot [rad/s^2, B0]
                     ("xdd", "f8", (n, 3)),          # quadrotor accelerations [m/s^2, I]
                     ("gap", "f8", (n,))])           # l_i - d_i [m] of a slack cable (0 taut)


@njit(cache=True)
def eval_kernel(y, taut, f, M, table, row, constants, out):
    """Derivative of the hybrid state and the tensions (module docstring, Eqs. (H1)-(H4)).

    In: y (18+24n,) hybrid state (:func:`cable_sim.state.hybrid_size`: the flat
    state, then the free position and velocity of every vehicle); taut (n,) int
    (1 = cable i taut, 0 = slack); f (n,) [N]; M (n,3) [N m, Bi]; the
    disturbances of this instant are record ``row`` of ``table``
    (cable_sim.disturbances.as_table: the fields of
    :class:`~cable_sim.disturbances.Disturbances`); constants the record of
    :func:`constants_dtype`. Out: ``out`` a record of :func:`derivative_dtype`,
    written in place. A taut cable's slots of the free state have derivative 0
    (they are not its state), so do a slack cable's q_i, omega_i (they follow
    from the geometry: :func:`refresh_slack_kernel`).
    """
    d = table[row]
    c = constants[0]
    g, m0, J0, rho, l, m, J, Jinv = c.g, c.m0, c.J0, c.rho, c.l, c.m, c.J, c.Jinv
    Dx0, DR0, Dxi, DRi, phx, phr = d.payload_force, d.payload_moment, d.quad_force, d.quad_moment, \
        d.phi_x, d.phi_r
    o = out[0]
    dy, T, acc, xdd, gap = o.dy, o.tension, o.acc, o.xdd, o.gap
    n = l.shape[0]
    oq, ow, oR, oW, oX, oV = vehicle_offsets(n)
    w0x, w0y, w0z = y[OW0], y[OW0 + 1], y[OW0 + 2]

    # payload kinematics: x0_dot = v0, R0_dot = R0 [W0]x (row_r x W0, row-major)
    for k in range(3):
        dy[OX0 + k] = y[OV0 + k]
    rotation_rate_to(y, OR0, w0x, w0y, w0z, dy)

    # payload external wrench (no cables)
    A = np.zeros((6, 6))
    z = np.empty(6)
    jw0 = J0[0, 0] * w0x + J0[0, 1] * w0y + J0[0, 2] * w0z
    jw1 = J0[1, 0] * w0x + J0[1, 1] * w0y + J0[1, 2] * w0z
    jw2 = J0[2, 0] * w0x + J0[2, 1] * w0y + J0[2, 2] * w0z
    for k in range(3):
        A[k, k] = m0
        z[k] = Dx0[k] + m0 * phx[k]
        z[3 + k] = DR0[k] + J0[k, 0] * phr[0] + J0[k, 1] * phr[1] + J0[k, 2] * phr[2]
        for c in range(3):
            A[3 + k, 3 + c] = J0[k, c]
    z[2] -= m0 * g
    z[3] -= w0y * jw2 - w0z * jw1
    z[4] -= w0z * jw0 - w0x * jw2
    z[5] -= w0x * jw1 - w0y * jw0

    # per-cable terms (sanm_common.taut_cables, shared with the ground station's nominal
    # model): G_i = (q_i, r_i), b_i; keep u_i and c_i for after the solve.
    # A slack cable adds nothing: its constraint is dropped (H1).
    G = np.empty((n, 6))
    bb = np.empty(n)
    U = np.empty((n, 3))
    Cc = np.empty((n, 3))
    for i in range(n):
        base = oR + 9 * i
        ux = f[i] * y[base + 2] + Dxi[i, 0]     # thrust along b3 = R_i e3 (column 2)
        uy = f[i] * y[base + 5] + Dxi[i, 1]
        uz = f[i] * y[base + 8] + Dxi[i, 2]
        U[i, 0], U[i, 1], U[i, 2] = ux, uy, uz
        if taut[i] == 0:
            continue
        add_cable_row(y, (oq, ow), i, (rho, m, l), g, U, A, z, (G, bb, Cc))     # (S), (T)

    chol_solve6(A, z)
    ax, ay, az = z[0], z[1], z[2]
    ex, ey, ez = z[3], z[4], z[5]
    for k in range(6):
        acc[k] = z[k]
    dy[OV0], dy[OV0 + 1], dy[OV0 + 2] = ax, ay, az
    dy[OW0], dy[OW0 + 1], dy[OW0 + 2] = ex, ey, ez

    for i in range(n):
        if taut[i] == 0:
            # (H2) free flight: m_i x_i'' = u_i - m_i g e3; q_i, omega_i follow the geometry
            T[i] = 0.0
            for k in range(3):
                a = U[i, k] / m[i]
                if k == 2:
                    a -= g
                xdd[i, k] = a
                dy[oq + 3 * i + k] = 0.0
                dy[ow + 3 * i + k] = 0.0
                dy[oX + 3 * i + k] = y[oV + 3 * i + k]
                dy[oV + 3 * i + k] = a
            # gap l_i - |C_i - x_i| (the slack -> taut event function)
            px, py, pz = rho[i, 0], rho[i, 1], rho[i, 2]
            hx = y[OX0] + y[OR0] * px + y[OR0 + 1] * py + y[OR0 + 2] * pz - y[oX + 3 * i]
            hy = y[OX0 + 1] + y[OR0 + 3] * px + y[OR0 + 4] * py + y[OR0 + 5] * pz - y[oX + 3 * i + 1]
            hz = y[OX0 + 2] + y[OR0 + 6] * px + y[OR0 + 7] * py + y[OR0 + 8] * pz - y[oX + 3 * i + 2]
            gap[i] = l[i] - np.sqrt(hx * hx + hy * hy + hz * hz)
        else:
            gap[i] = 0.0
            for k in range(3):
                dy[oX + 3 * i + k] = 0.0
                dy[oV + 3 * i + k] = 0.0
            T[i], aix, aiy, aiz = cable_rates(y, (oq, ow), i, (rho, m, l), g, U, z, (G, bb, Cc), dy)
            qx, qy, qz = G[i, 0], G[i, 1], G[i, 2]
            wx, wy, wz = y[ow + 3 * i], y[ow + 3 * i + 1], y[ow + 3 * i + 2]
            odx, ody, odz = dy[ow + 3 * i], dy[ow + 3 * i + 1], dy[ow + 3 * i + 2]    # (W)
            vx, vy, vz = dy[oq + 3 * i], dy[oq + 3 * i + 1], dy[oq + 3 * i + 2]       # q_dot
            # xi_ddot = a_i - g e3 - l (omega_dot x q + w x q_dot)
            qddx = (ody * qz - odz * qy) + (wy * vz - wz * vy)
            qddy = (odz * qx - odx * qz) + (wz * vx - wx * vz)
            qddz = (odx * qy - ody * qx) + (wx * vy - wy * vx)
            xdd[i, 0] = aix - l[i] * qddx
            xdd[i, 1] = aiy - l[i] * qddy
            xdd[i, 2] = aiz - g - l[i] * qddz

        # quadrotor attitude: R_dot = R [W]x, J W_dot = M - W x J W + DRi
        base = oR + 9 * i
        Wx, Wy, Wz = y[oW + 3 * i], y[oW + 3 * i + 1], y[oW + 3 * i + 2]
        rotation_rate_to(y, base, Wx, Wy, Wz, dy)
        Ji = J[i]
        j0 = Ji[0, 0] * Wx + Ji[0, 1] * Wy + Ji[0, 2] * Wz
        j1 = Ji[1, 0] * Wx + Ji[1, 1] * Wy + Ji[1, 2] * Wz
        j2 = Ji[2, 0] * Wx + Ji[2, 1] * Wy + Ji[2, 2] * Wz
        tq0 = M[i, 0] + DRi[i, 0] - (Wy * j2 - Wz * j1)
        tq1 = M[i, 1] + DRi[i, 1] - (Wz * j0 - Wx * j2)
        tq2 = M[i, 2] + DRi[i, 2] - (Wx * j1 - Wy * j0)
        Ki = Jinv[i]
        for k in range(3):
            dy[oW + 3 * i + k] = Ki[k, 0] * tq0 + Ki[k, 1] * tq1 + Ki[k, 2] * tq2


# ---------------------------------------------------------------------------
# Python-level API
# ---------------------------------------------------------------------------

def _f64(a: Any, shape: tuple[int, ...]) -> np.ndarray:
    """C-contiguous float64 array of the given shape (no copy when it already is)."""
    a = np.asarray(a, dtype=np.float64)
    if a.shape != shape:
        a = np.broadcast_to(a, shape)
    return a if a.flags.c_contiguous else np.ascontiguousarray(a)


def _dist_arrays(dist: Any, n: int) -> Disturbances:
    """Disturbances of float64 arrays; None -> zeros."""
    if dist is None:
        return Disturbances.zeros(n)
    return Disturbances(_f64(dist.payload_force, (3,)), _f64(dist.payload_moment, (3,)),
                        _f64(dist.quad_force, (n, 3)), _f64(dist.quad_moment, (n, 3)),
                        _f64(dist.phi_x, (3,)), _f64(dist.phi_r, (3,)))


def hybrid_of(y, params: PlantParams) -> tuple[np.ndarray, np.ndarray]:
    """(hybrid state z (18+24n,), taut (n,) int64) of a PlantState (with its modes)
    or of a flat state vector (18+18n,: every cable taut)."""
    n = params.n
    if isinstance(y, PlantState):
        return y.hybrid(params), y.taut.astype(np.int64)
    y = _f64(y, np.shape(y))
    if y.shape != (state_size(n),):
        raise ValueError(f"state vector must have shape ({state_size(n)},), got {y.shape}")
    xq, vq = quad_kinematics(y, params)
    return np.concatenate([y, xq.reshape(-1), vq.reshape(-1)]), np.ones(n, dtype=np.int64)


def _run(y, f, M, dist, params: PlantParams):
    n = params.n
    z, taut = hybrid_of(y, params)
    out = records.record(derivative_dtype(n))
    eval_kernel(z, taut, _f64(f, (n,)), _f64(M, (n, 3)), as_table(_dist_arrays(dist, n), n), 0,
                plant_constants(params, TABLEAUS[params.integrator]), out)
    o = out[0]
    return o["dy"], o["tension"], o["acc"], o["xdd"]


@njit(cache=True)
def quad_kinematics_kernel(y, taut, rho, l, xq, vq):
    """Quadrotor positions xq (n,3) [m, I] and velocities vq (n,3) [m/s, I]
    of the hybrid state y, written in place: taut, x_i = x0 + R0 rho_i - l_i q_i,
    v_i = v0 + R0 (Omega0 x rho_i) - l_i (omega_i x q_i); slack, the vehicle's
    own x_i, v_i (cable_sim.state)."""
    n = l.shape[0]
    oq, ow, _, _, oX, oV = vehicle_offsets(n)
    w0x, w0y, w0z = y[OW0], y[OW0 + 1], y[OW0 + 2]
    for i in range(n):
        if taut[i] == 0:
            for r in range(3):
                xq[i, r] = y[oX + 3 * i + r]
                vq[i, r] = y[oV + 3 * i + r]
            continue
        px, py, pz = rho[i, 0], rho[i, 1], rho[i, 2]
        sx = w0y * pz - w0z * py
        sy = w0z * px - w0x * pz
        sz = w0x * py - w0y * px
        qx, qy, qz = y[oq + 3 * i], y[oq + 3 * i + 1], y[oq + 3 * i + 2]
        wx, wy, wz = y[ow + 3 * i], y[ow + 3 * i + 1], y[ow + 3 * i + 2]
        qd = (wy * qz - wz * qy, wz * qx - wx * qz, wx * qy - wy * qx)
        for r in range(3):
            R0r = OR0 + 3 * r
            xq[i, r] = (y[OX0 + r] + y[R0r] * px + y[R0r + 1] * py + y[R0r + 2] * pz
                        - l[i] * y[oq + 3 * i + r])
            vq[i, r] = y[OV0 + r] + y[R0r] * sx + y[R0r + 1] * sy + y[R0r + 2] * sz - l[i] * qd[r]


@njit(cache=True)
def _ends(y, i, rho, h, u):
    """h = C_i - x_i [m, I] and u = v_Ci - v_i [m/s, I] of a slack cable i (the vehicle's
    own x_i, v_i in the hybrid state y), written into h, u (3,) (Eq. (H3))."""
    n = rho.shape[0]
    _, _, _, _, oX, oV = vehicle_offsets(n)
    w0x, w0y, w0z = y[OW0], y[OW0 + 1], y[OW0 + 2]
    px, py, pz = rho[i, 0], rho[i, 1], rho[i, 2]
    sx = w0y * pz - w0z * py          # Omega0 x rho (body)
    sy = w0z * px - w0x * pz
    sz = w0x * py - w0y * px
    for r in range(3):
        R0r = OR0 + 3 * r
        h[r] = y[OX0 + r] + y[R0r] * px + y[R0r + 1] * py + y[R0r + 2] * pz - y[oX + 3 * i + r]
        u[r] = y[OV0 + r] + y[R0r] * sx + y[R0r + 1] * sy + y[R0r + 2] * sz - y[oV + 3 * i + r]


@njit(cache=True)
def refresh_slack_kernel(y, taut, rho):
    """Write a slack cable's q_i, omega_i into the flat part of the hybrid state y
    (in place) from its vehicle's x_i, v_i and the attachment point (Eq. (H3)):
    q_i = (C_i - x_i)/d_i, omega_i = q_i x (v_Ci - v_i)/d_i, d_i = |C_i - x_i|.
    Taut cables are left alone."""
    n = rho.shape[0]
    oq, ow, _, _, _, _ = vehicle_offsets(n)
    h = np.empty(3)
    u = np.empty(3)
    for i in range(n):
        if taut[i] != 0:
            continue
        _ends(y, i, rho, h, u)
        d = np.sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2])
        if d == 0.0:
            continue
        qx, qy, qz = h[0] / d, h[1] / d, h[2] / d
        y[oq + 3 * i], y[oq + 3 * i + 1], y[oq + 3 * i + 2] = qx, qy, qz
        y[ow + 3 * i] = (qy * u[2] - qz * u[1]) / d
        y[ow + 3 * i + 1] = (qz * u[0] - qx * u[2]) / d
        y[ow + 3 * i + 2] = (qx * u[1] - qy * u[0]) / d


@njit(cache=True)
def lengths_kernel(y, taut, rho, l, d, rate):
    """d_i [m] and d_i' [m/s] of every cable (Eq. (H3)) into d, rate (n,): l_i and 0 for a
    taut cable; |C_i - x_i| and q_i . (v_Ci - v_i) for a slack one (the vehicle's own
    state in y). Returns min_i d_i / l_i over the slack cables (inf when none).
    (cable_sim.hybrid.lengths is the same in numpy.)"""
    n = rho.shape[0]
    h = np.empty(3)
    u = np.empty(3)
    worst = np.inf
    for i in range(n):
        if taut[i] != 0:
            d[i] = l[i]
            rate[i] = 0.0
            continue
        _ends(y, i, rho, h, u)
        d[i] = np.sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2])
        rate[i] = (h[0] * u[0] + h[1] * u[1] + h[2] * u[2]) / d[i] if d[i] > 0.0 else 0.0
        worst = min(worst, d[i] / l[i])
    return worst


def quad_kinematics(y: np.ndarray, params: PlantParams, taut=None) -> tuple[np.ndarray, np.ndarray]:
    """(x_i, v_i), each (n,3) [m, m/s, inertial], of the flat state y (every cable
    taut) or of the hybrid state y with the modes ``taut`` (n,)."""
    n = params.n
    y = _f64(y, np.shape(y))
    if taut is None:
        taut = np.ones(n, dtype=np.int64)
        y = np.concatenate([y, np.zeros(6 * n)]) if y.size == state_size(n) else y
    xq = np.empty((n, 3))
    vq = np.empty((n, 3))
    quad_kinematics_kernel(y, np.asarray(taut, dtype=np.int64), params.rho, params.l, xq, vq)
    return xq, vq


def derivative(y, f, M, dist, params: PlantParams) -> np.ndarray:
    """State derivative dy/dt of the true plant.

    y: flat state (18+18n,) in the :mod:`cable_sim.state` layout (every cable
    taut), or a PlantState (with its cable modes); f (n,) thrusts [N]; M (n,3)
    moments [N m, quadrotor body]; dist: a
    :class:`~cable_sim.disturbances.Disturbances` (or None for none); params:
    :class:`PlantParams`. Returns dy (18+18n,) in the flat layout:
    (v0, x0_ddot, R0_dot, Omega0_dot, q_dot, omega_dot, R_dot, Omega_dot) (a slack
    cable's q_dot, omega_dot are 0 there: its vehicle's own state moves instead, see
    ``dz`` of :func:`accelerations`). Equations: module docstring.
    """
    return _run(y, f, M, dist, params)[0][:state_size(params.n)].copy()


def accelerations(y, f, M, dist, params: PlantParams) -> dict:
    """Derivative plus the constraint quantities.

    Returns a dict: ``dy`` (as :func:`derivative`); ``dz`` the derivative of the
    hybrid state (18+24n,, cable_sim.state); ``tensions`` (n,) [N] (> 0
    taut, 0 slack); ``x0_ddot`` (3,) [m/s^2, inertial]; ``W0_dot`` (3,)
    Omega0_dot [rad/s^2, payload body]; ``x_ddot`` (n,3) quadrotor accelerations
    [m/s^2, inertial]; ``w_dot`` (n,3) cable angular accelerations [rad/s^2,
    inertial] (0 for a slack cable: not its state); ``W_dot`` (n,3) quadrotor
    angular accelerations [rad/s^2, quadrotor body].
    """
    dy, T, acc, xdd = _run(y, f, M, dist, params)
    n = params.n
    _, ow, _, oW, _, _ = vehicle_offsets(n)
    return {"dy": dy[:state_size(n)], "dz": dy, "tensions": T,
            "x0_ddot": acc[:3].copy(), "W0_dot": acc[3:].copy(),
            "x_ddot": xdd, "w_dot": dy[ow:ow + 3 * n].reshape(n, 3).copy(),
            "W_dot": dy[oW:oW + 3 * n].reshape(n, 3).copy()}


def energy(state: PlantState, params: PlantParams) -> float:
    """Total mechanical energy [J]: kinetic (payload translation and rotation,
    quadrotor translation and rotation) plus gravitational potential, zero
    at z = 0. Conserved with zero thrust, zero moments and no disturbance."""
    ke0 = 0.5 * params.m0 * state.v0 @ state.v0 + 0.5 * state.W0 @ params.J0 @ state.W0
    vi = state.quad_velocities(params)
    xi = state.quad_positions(params)
    ke = 0.5 * np.sum(params.m * np.sum(vi * vi, axis=1))
    ke += 0.5 * np.einsum("ni,nij,nj->", state.W, params.J, state.W)
    pe = params.g * (params.m0 * state.x0[2] + np.sum(params.m * xi[:, 2]))
    return float(ke0 + ke + pe)
