"""Integral compensation Delta_bar_x0, Delta_bar_R0, Delta_bar_xi (paper Sec. 3.1).

Re-derived from the paper's Lyapunov function (docs/equations.md §3.1.4);
the printed Eqs. (26) "integral compensations0" / (27) "integral
compensations" (printed numbers, docs/equations.md) have three defects,
corrected here:

* translational payload term, as printed (Eq. (26) integral compensations0):

      Delta_bar_x0'^[j] = (h_x0 / m0') E_xj^T P_j B

* rotational payload term: V_R pairs every rotational disturbance with
  s_R = e_Omega0 + c_R e_R0 (not e_Omega0 alone), so

      Delta_bar_R0'^[j] = (h_R0 / J0'^[j]) (e_Omega0^[j] + c_R e_R0^[j])

* quadrotor terms: the payload part must act on the parallel component and
  the cable part on the normal component (inside the projection q q^T it
  vanishes identically, q . (q x v) = 0); J0'^-1 acts on the body-frame
  vector s_R *before* [rho_i]x and R0 (the printed J0'^-1 R0 [rho_i]x
  multiplies an inertial vector by a body-frame inertia); h_xi appears once:

      Delta_bar_xi' = h_xi { (q_i q_i^T) [ y_x / m0' - R0 [rho_i]x J0'^-1 s_R ]
                             + (1/(m_i' l_i)) [q_i]x (e_omega_i + c_q e_q_i) }

  with y_x = sum_j u_j E_xj^T P_j B (the vector of the three E^T P B).

All states integrate by explicit Euler at the control period. The cable
errors e_q_i, e_omega_i come from the cable controller's previous step
(separate nodes: a one-period delay is inherent); before the first cable
step they are taken as zero (only the parallel part integrates).
"""
from __future__ import annotations

import numpy as np

from ._jit import njit


@njit
def delta_x0_rate_to(y_x, h_x0, m0_ref, out):
    """Eq. (26) integral compensations0 (translational): d/dt Delta_bar_x0 [N/s, inertial].

    y_x    : (3,) E_xj^T P_j B per inertial axis [m/s]
    h_x0   : gain [-];  m0_ref : m0' reference payload mass [kg]
    out    : (3,) rate"""
    f = h_x0 / m0_ref
    for j in range(3):
        out[j] = f * y_x[j]


@njit
def delta_R0_rate_to(s_R, h_R0, J0_ref, out):
    """Eq. (26) integral compensations0 (rotational, corrected): d/dt Delta_bar_R0 [N m/s, body].

    s_R    : (3,) e_Omega0 + c_R e_R0 [rad/s, payload body]
    h_R0   : gain [-];  J0_ref : (3,) J0' diagonal [kg m^2]
    out    : (3,) rate"""
    for j in range(3):
        out[j] = h_R0 * s_R[j] / J0_ref[j]


@njit
def delta_xi_rate_to(q, y_x, s_R, R0, c, e_q, e_w, use_cable, out):
    """Eq. (27) integral compensations (re-derived): d/dt Delta_bar_xi [N/s, inertial], all i.

    q      : (n,3) cable directions q_i [-, inertial]
    y_x    : (3,) E_xj^T P_j B [m/s];  s_R : (3,) e_Omega0 + c_R e_R0 [rad/s, body]
    R0     : (3,3) payload attitude (body -> inertial)
    c      : the controller's constants (a record, payload_control.constants_record, or
             anything with these fields): rho (n,3) rho_i [m, body], J0_ref (3,) J0'
             [kg m^2], m0_ref m0' [kg], m_ref (n,) m_i' [kg], l (n,) l_i [m], gains
             h_xi [-], cq [1/s]
    e_q, e_w : (n,3) cable errors of the previous cable step [-], [rad/s] (inertial)
    use_cable: False before the first cable step (cable part omitted)
    out    : (n,3) rates"""
    rho, J0_ref, m0_ref, m_ref, l, h_xi, cq = c.rho, c.J0_ref, c.m0_ref, c.m_ref, c.l, c.h_xi, c.cq
    # body-frame J0'^-1 s_R, shared by all cables
    v0 = s_R[0] / J0_ref[0]
    v1 = s_R[1] / J0_ref[1]
    v2 = s_R[2] / J0_ref[2]
    inv_m0 = 1.0 / m0_ref
    for i in range(q.shape[0]):
        # c = [rho_i]x J0'^-1 s_R (body), r = R0 c (inertial)
        c0 = rho[i, 1] * v2 - rho[i, 2] * v1
        c1 = rho[i, 2] * v0 - rho[i, 0] * v2
        c2 = rho[i, 0] * v1 - rho[i, 1] * v0
        g0 = y_x[0] * inv_m0 - (R0[0, 0] * c0 + R0[0, 1] * c1 + R0[0, 2] * c2)
        g1 = y_x[1] * inv_m0 - (R0[1, 0] * c0 + R0[1, 1] * c1 + R0[1, 2] * c2)
        g2 = y_x[2] * inv_m0 - (R0[2, 0] * c0 + R0[2, 1] * c1 + R0[2, 2] * c2)
        qx, qy, qz = q[i, 0], q[i, 1], q[i, 2]
        p = qx * g0 + qy * g1 + qz * g2                 # (q q^T) g = p q
        r0, r1, r2 = p * qx, p * qy, p * qz
        if use_cable:
            k = 1.0 / (m_ref[i] * l[i])
            a0 = e_w[i, 0] + cq * e_q[i, 0]
            a1 = e_w[i, 1] + cq * e_q[i, 1]
            a2 = e_w[i, 2] + cq * e_q[i, 2]
            r0 += k * (qy * a2 - qz * a1)               # [q]x (e_w + cq e_q) / (m l)
            r1 += k * (qz * a0 - qx * a2)
            r2 += k * (qx * a1 - qy * a0)
        out[i, 0] = h_xi * r0
        out[i, 1] = h_xi * r1
        out[i, 2] = h_xi * r2


def parallel_part(q: np.ndarray, delta_xi: np.ndarray) -> np.ndarray:
    """Delta_bar_xi^par = (q_i q_i^T) Delta_bar_xi, (n,3) (used in F_d, M_d)."""
    q = np.asarray(q, dtype=float)
    return np.einsum("ij,ij->i", q, delta_xi)[:, None] * q


def normal_part(q: np.ndarray, delta_xi: np.ndarray) -> np.ndarray:
    """Delta_bar_xi^perp = -[q_i]x^2 Delta_bar_xi, (n,3) (used in u_i^perp)."""
    return np.asarray(delta_xi, dtype=float) - parallel_part(q, delta_xi)
