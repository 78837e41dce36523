r"""The taut cables of the payload's Newton-Euler equations, in compiled kernels shared by
the plant and the ground station.

Both the plant's true dynamics (:mod:`cable_sim.dynamics`, ``eval_kernel``) and the ground
station's nominal model (:mod:`sanm_payload_controller.delay_prediction`,
``derivative_kernel``) eliminate the cable tensions of the taut cables from the payload's
equations in the same way (T. Lee, IEEE TCST 26(1) 2018, Sec. II-III, written in ENU like
the seed paper, Sec. 2.1); this module holds what they share: each taut cable's row of the
one 6x6 solve, and after it the cable's tension and rates. What differs stays with the
callers: the payload's wrench without cables (the plant's disturbances and full J0, the
nominal model's diagonal J0' and its model-error estimate), what u_i is (the plant:
f_i R_i e3 + Dxi; the nominal model: the command), a slack cable (the plant only). The
ground station does not import the plant (it does not ship the simulator), hence here.

Symbols (frames: inertial ENU ``I``, payload body ``B0``)
  x0, v0 [m, m/s, I]; R0 [-, B0 -> I]; Omega0 = W0 [rad/s, B0];
  q_i [-, I] unit vector quadrotor i -> attachment point C_i = x0 + R0 rho_i;
  omega_i [rad/s, I], q_i_dot = omega_i x q_i; rho_i [m, B0]; l_i [m]; m_i [kg];
  g [m/s^2] (gravity -g e3); u_i (3,) [N, I] the non-gravity, non-cable force on
  quadrotor i; T_i [N] the tension (+T_i q_i on quadrotor i, -T_i q_i on the payload).

Equations (primes of the nominal model's parameters dropped)
  The acceleration of C_i plus gravity (Lee's a_i; paper Sec. 2.1, Eq. (15), no label)::

    a_i = x0_ddot + g e3 + R0 [Omega0]x^2 rho_i - R0 [rho_i]x Omega0_dot          [m/s^2, I]

  Quadrotor i along q_i and normal to it give the tension and the cable dynamics (paper
  Eq. (5) Cable Angular Velocity Dynamics with the thrust written out)::

    T_i         = m_i q_i . a_i + m_i l_i |q_i_dot|^2 - q_i . u_i                 (T)  [N]
    omega_i_dot = (1/l_i) q_i x (a_i - u_i / m_i)                                 (W)  [rad/s^2, I]

  With G_i = (q_i, r_i) (6,), r_i = rho_i x R0^T q_i [m, B0], (T) is
  T_i = m_i G_i . (x0_ddot, Omega0_dot) + b_i with::

    b_i = m_i q_i . (g e3 + R0 [Omega0]x^2 rho_i) + m_i l_i |omega_i x q_i|^2 - q_i . u_i   [N]

  and the payload's equations (paper Eqs. (1)-(2)) become the one SPD 6x6 solve::

    (diag(m0 I3, J0) + sum_i m_i G_i G_i^T) (x0_ddot, Omega0_dot)
        = (payload force without cables [N, I], moment without cables [N m, B0])
          - sum_i b_i G_i                                                       (S)

  (``|omega_i x q_i|^2`` rather than ``|omega_i|^2``: robust to a residual component of
  omega_i along q_i.)

Kernels (scalar numba, ``@njit(inline="always")``: compiled into the callers' loops, no call
per cable, sanm_common.jit; the callers' arrays, written in place)
  :func:`add_cable_row`  cable i's m_i G_i G_i^T into A and -b_i G_i into z of (S), and
                         G_i, b_i, R0 [Omega0]x^2 rho_i kept for after the solve
  :func:`cable_rates`    after the solve: T_i (T), a_i, omega_i_dot (W) and q_i_dot

Flat state: the kernels read R0 (row-major) and Omega0 of y at :data:`OR0`, :data:`OW0`,
the payload part's layout of both flat states (defined here once; cable_sim.state and
delay_prediction import it)::

    [ x0 (3) | v0 (3) | R0 (9) | W0 (3) | ... ]    and cable i's q_i at oq + 3 i,
      0        3        6        15       18        omega_i at ow + 3 i (the caller's oq, ow)

Tests: tests/sanm_common/test_taut_cables.py (against a numpy reading of the equations);
the two callers against their own readable twins (tests/cable_sim/test_dynamics.py,
tests/sanm_payload_controller/test_delay_prediction.py).
"""
from __future__ import annotations

from .jit import njit

#: offsets of x0, v0, R0 (row-major), Omega0 in a flat state, and the payload part's size
OX0, OV0, OR0, OW0, PAYLOAD_SIZE = 0, 3, 6, 15, 18


@njit(inline="always")
def add_cable_row(y, at, i, cab, g, u, A, z, keep):
    """Add taut cable i's terms to Eq. (S), in place.

    In: y the flat state (R0, Omega0 at :data:`OR0`, :data:`OW0`); at = (oq, ow): q_i at
    oq + 3 i [-, I], omega_i at ow + 3 i [rad/s, I]; cab = (rho (n,3) [m, B0], m (n,) [kg],
    l (n,) [m]) the cables and quadrotors; g [m/s^2]; u (n,3) [N, I] (row i read).
    Out: A (6,6) += m_i G_i G_i^T [kg, kg m, kg m^2]; z (6,) -= b_i G_i [N, N m]; and in
    keep = (G, b, cen) for after the solve: G[i] (6,) = G_i = (q_i [-], r_i [m]);
    b[i] = b_i [N]; cen[i] (3,) = R0 [Omega0]x^2 rho_i [m/s^2, I] (a_i's centripetal part)."""
    oq, ow = at
    rho, m, l = cab
    G, b, cen = keep
    w0x, w0y, w0z = y[OW0], y[OW0 + 1], y[OW0 + 2]
    qx, qy, qz = y[oq + 3 * i], y[oq + 3 * i + 1], y[oq + 3 * i + 2]
    wx, wy, wz = y[ow + 3 * i], y[ow + 3 * i + 1], y[ow + 3 * i + 2]
    # d = R0^T q (payload body), r = rho x d
    dx = y[OR0] * qx + y[OR0 + 3] * qy + y[OR0 + 6] * qz
    dy = y[OR0 + 1] * qx + y[OR0 + 4] * qy + y[OR0 + 7] * qz
    dz = y[OR0 + 2] * qx + y[OR0 + 5] * qy + y[OR0 + 8] * qz
    px, py, pz = rho[i, 0], rho[i, 1], rho[i, 2]
    rx = py * dz - pz * dy
    ry = pz * dx - px * dz
    rz = px * dy - py * dx
    # centripetal part of a_i: R0 (W0 x (W0 x rho))
    sx = w0y * pz - w0z * py
    sy = w0z * px - w0x * pz
    sz = w0x * py - w0y * px
    tx = w0y * sz - w0z * sy
    ty = w0z * sx - w0x * sz
    tz = w0x * sy - w0y * sx
    cx = y[OR0] * tx + y[OR0 + 1] * ty + y[OR0 + 2] * tz
    cy = y[OR0 + 3] * tx + y[OR0 + 4] * ty + y[OR0 + 5] * tz
    cz = y[OR0 + 6] * tx + y[OR0 + 7] * ty + y[OR0 + 8] * tz
    # |q_dot|^2 = |w x q|^2 (robust to a residual component of w along q)
    vx = wy * qz - wz * qy
    vy = wz * qx - wx * qz
    vz = wx * qy - wy * qx
    qd2 = vx * vx + vy * vy + vz * vz
    mi = m[i]
    bi = (mi * (qx * cx + qy * cy + qz * (cz + g)) + mi * l[i] * qd2
          - (qx * u[i, 0] + qy * u[i, 1] + qz * u[i, 2]))
    Gi = G[i]
    Gi[0], Gi[1], Gi[2], Gi[3], Gi[4], Gi[5] = qx, qy, qz, rx, ry, rz
    for a in range(6):
        z[a] -= bi * Gi[a]
        for c in range(6):
            A[a, c] += mi * Gi[a] * Gi[c]
    b[i] = bi
    cen[i, 0], cen[i, 1], cen[i, 2] = cx, cy, cz


@njit(inline="always")
def cable_rates(y, at, i, cab, g, u, acc, keep, dy):
    """Taut cable i after the solve of Eq. (S): returns (T_i [N], a_i (3 floats) [m/s^2, I])
    and writes omega_i_dot (W) [rad/s^2, I] to dy[ow + 3 i:] and q_i_dot = omega_i x q_i
    [1/s, I] to dy[oq + 3 i:].

    In: y, at = (oq, ow), i, cab = (rho, m, l), g, u as :func:`add_cable_row`; acc (6,) the
    solution (x0_ddot [m/s^2, I], Omega0_dot [rad/s^2, B0]); keep = (G, b, cen) what
    :func:`add_cable_row` kept for cable i."""
    oq, ow = at
    rho, m, l = cab
    G, b, cen = keep
    ax, ay, az = acc[0], acc[1], acc[2]
    ex, ey, ez = acc[3], acc[4], acc[5]
    Gi = G[i]
    T = m[i] * (Gi[0] * ax + Gi[1] * ay + Gi[2] * az
                + Gi[3] * ex + Gi[4] * ey + Gi[5] * ez) + b[i]                    # (T)
    qx, qy, qz = Gi[0], Gi[1], Gi[2]
    wx, wy, wz = y[ow + 3 * i], y[ow + 3 * i + 1], y[ow + 3 * i + 2]
    px, py, pz = rho[i, 0], rho[i, 1], rho[i, 2]
    # a_i = x0_ddot + g e3 + centripetal + R0 (Omega0_dot x rho)
    sx = ey * pz - ez * py
    sy = ez * px - ex * pz
    sz = ex * py - ey * px
    aix = ax + cen[i, 0] + y[OR0] * sx + y[OR0 + 1] * sy + y[OR0 + 2] * sz
    aiy = ay + cen[i, 1] + y[OR0 + 3] * sx + y[OR0 + 4] * sy + y[OR0 + 5] * sz
    aiz = az + g + cen[i, 2] + y[OR0 + 6] * sx + y[OR0 + 7] * sy + y[OR0 + 8] * sz
    # (W): omega_dot = q x (a_i - u_i / m_i) / l_i
    hx = aix - u[i, 0] / m[i]
    hy = aiy - u[i, 1] / m[i]
    hz = aiz - u[i, 2] / m[i]
    il = 1.0 / l[i]
    dy[ow + 3 * i] = (qy * hz - qz * hy) * il
    dy[ow + 3 * i + 1] = (qz * hx - qx * hz) * il
    dy[ow + 3 * i + 2] = (qx * hy - qy * hx) * il
    dy[oq + 3 * i] = wy * qz - wz * qy                                         # q_dot = w x q
    dy[oq + 3 * i + 1] = wz * qx - wx * qz
    dy[oq + 3 * i + 2] = wx * qy - wy * qx
    return T, aix, aiy, aiz
