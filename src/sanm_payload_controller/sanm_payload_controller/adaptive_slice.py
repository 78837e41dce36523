"""Adaptive-law "slices" of SANM: m0_bar^[j], J0_bar^[j] (paper Sec. 3.3).

Continuous-time laws (Eqs. (31) "Adaptive Law of mass" / (32) "Adaptive Law
of Inertia Tensor"; printed numbers, docs/equations.md), with the scalar drive
chi_j of slice j:

    mass:    chi_j = (E_xj^T P_j B) U_x^[j]                  (E_xj^T P_j B [m/s], U_x [N])
    inertia: chi_j = (e_Omega0^[j] + c_R e_R0^[j]) U_R^[j]   ([rad/s], U_R [N m])

    case 1  chi > 0                :  m' = -m^2 chi / eta     (estimate shrinks)
    case 2  chi <= 0, m <  m_max   :  m' = -m^2 chi / eta     (estimate grows)
    case 3  chi <= 0, m >= m_max   :  m' = -s m^2 / eta       (slow leak back below m_max)

(m stands for m0_bar^[j] or J0_bar^[j], eta for eta_mj / eta_Jj, s for the
scaling factor s_mj / s_Jj, m_max for m0_max / J0_max^[j].)

Discretisation (documented choice). All three cases are linear in the
reciprocal theta = 1/m (the paper's own estimation-error coordinate
m~_j = 1/m0 - 1/m_bar, Eq. (33) "Estimation errors of mass and inertia
features"):  theta' = -m'/m^2 = chi/eta (cases 1, 2) or s/eta (case 3).
Explicit Euler on theta at the control period,

    theta_{k+1} = theta_k + dt chi_k / eta      (cases 1, 2)
    theta_{k+1} = theta_k + dt s / eta          (case 3),

is exact for a drive held over the period, keeps the Lyapunov term
eta m~^2 / 2 exactly quadratic in the state, and never makes m negative
(theta only grows in cases 1 and 3). The bound is applied as the law
intends: case 2 stops at m_max (the continuous law switches to case 3
there, so theta_{k+1} is clamped to 1/m_max), and a project floor m_min > 0
(``sanm.m0_min`` / ``sanm.J0_min``; the paper has none, in continuous time
m only tends to 0) keeps the estimate, hence the control authority
U = m_bar(...), from collapsing under a long positive drive.
"""
from __future__ import annotations

from ._jit import njit


@njit
def switching_law_step(est, chi, eta, s, est_max, est_min, dt, leak=0.0, est0=1.0):
    """One explicit-Euler step (in 1/est) of the bounded switching law.

    est     : current estimate m0_bar^[j] [kg] or J0_bar^[j] [kg m^2] (> 0)
    chi     : drive (E^T P B) U_x^[j] or (e_Omega + c_R e_R)^[j] U_R^[j]
    eta     : eta_mj or eta_Jj (> 0); 1/eta is the rate of 1/est per unit drive
    s       : leak scaling factor s_mj / s_Jj (> 0) of case 3
    est_max : m0_max or J0_max^[j] (case switch and clamp)
    est_min : project floor (> 0)
    dt      : control period [s]
    leak    : sanm.robust's leak rate [1/s] towards the prior est0 (robust_adaptation.py:
              kinds sigma and e_mod; 0 = the printed law, bit for bit)
    returns (est_next, case) with case in {1, 2, 3} as in the paper."""
    theta = 1.0 / est
    if chi > 0.0:
        case = 1
        rate = chi / eta
    elif est < est_max:
        case = 2
        rate = chi / eta
    else:
        case = 3
        rate = s / eta
    theta = theta + dt * rate - dt * leak * (theta - 1.0 / est0)
    if case == 2 and theta < 1.0 / est_max:      # would pass the maximum: the law switches there
        theta = 1.0 / est_max
    if theta > 1.0 / est_min:          # project floor, est stays > 0
        theta = 1.0 / est_min
    return 1.0 / theta, case


@njit
def mass_law_step(m_bar, y, U_x, eta_m, s_m, m0_max, m0_min, dt):
    """Eq. (31) "Adaptive Law of mass", slice j, one control period.

    m_bar : m0_bar^[j] estimated payload mass along e_j [kg]
    y     : E_xj^T P_j B [m/s]; U_x : U_x^[j] [N, inertial axis e_j]
    eta_m, s_m, m0_max [kg], m0_min [kg], dt [s]
    returns (m_bar_next [kg], case 1|2|3)"""
    return switching_law_step(m_bar, y * U_x, eta_m, s_m, m0_max, m0_min, dt)


@njit
def inertia_law_step(J_bar, s_R, U_R, eta_J, s_J, J0_max, J0_min, dt):
    """Eq. (32) "Adaptive Law of Inertia Tensor", slice j, one control period.

    J_bar : J0_bar^[j] estimated principal inertia about b_0j [kg m^2]
    s_R   : e_Omega0^[j] + c_R e_R0^[j] [rad/s, payload body]; U_R : U_R^[j] [N m, body]
    eta_J, s_J, J0_max [kg m^2], J0_min [kg m^2], dt [s]
    returns (J_bar_next [kg m^2], case 1|2|3)"""
    return switching_law_step(J_bar, s_R * U_R, eta_J, s_J, J0_max, J0_min, dt)
