r"""The taut/slack hybrid cable model's discrete part (docs/equations.md §P,
Eqs. (H5)-(H9)): the switches between the modes and the impact when a slack
cable comes taut. Plain numpy on the plant's hybrid state (cable_sim.state:
the flat state, then x_i, v_i of every vehicle, and the modes ``taut`` (n,)
int, 1 taut / 0 slack); the continuous part is cable_sim.dynamics.eval_kernel,
the event location cable_sim.plant.

Frames and units as in cable_sim.dynamics: x0, v0 [m, m/s, I]; R0 body->I;
Omega0 [rad/s, B0]; rho_i [m, B0]; x_i, v_i [m, m/s, I]; impulses [N s].

Impact (H6)-(H8)
----------------
Velocities V = (v0, Omega0, v_1 .. v_n), mass matrix M = diag(m0 I, J0,
m_1 I, .., m_n I). Cable k: q_k = (C_k - x_k)/d_k, r_k = rho_k x R0^T q_k, the
rate of its length d_k_dot = J_k V = q_k . v0 + r_k . Omega0 - q_k . v_k. A
tension impulse P_k >= 0 acts as -P_k q_k on the payload at C_k and +P_k q_k
on vehicle k: M dV = -sum_k P_k J_k^T, so

    v0+ = v0 - sum P_k q_k / m0,  Omega0+ = Omega0 - J0^-1 sum P_k r_k,  v_k+ = v_k + P_k q_k / m_k,
    d_dot+ = d_dot- - A P,    A_kl = J_k M^-1 J_l^T = q_k . q_l / m0 + r_k . J0^-1 r_l + delta_kl / m_k.

Every taut cable takes part (its taut vehicle is a rigid link to the payload),
and every slack one that has reached its length. With the rebound target
t_k = -e_k max(d_dot-_k, 0) (e_k the restitution for a cable coming taut, 0 for
one that was taut) the impulses solve the linear complementarity problem

    sigma = A P + (t - d_dot-) >= 0,   P >= 0,   P . sigma = 0              (H8)

(sigma_k = t_k - d_dot+_k: a cable either pulls, P_k > 0, and its ends move as
the target says, or it does not and they approach faster). A is symmetric
positive definite (M is, the J_k are independent), so the LCP has one solution
(a P-matrix); Murty's principal pivoting finds it in finitely many steps.
Linear and angular momentum are conserved (the impulses are internal, pairwise
along the line C_k x_k); the kinetic energy changes by
sum_k -P_k (d_dot-_k + d_dot+_k)/2 <= 0, and by 0 with e = 1 (H9).
"""
from __future__ import annotations

import numpy as np

from .params import PlantParams
from .state import OR0, OV0, OW0, PAYLOAD_SIZE, offsets

#: a slack cable within this fraction of its length that is closing on it takes part in
#: an impact of another cable (simultaneous impacts: within ~1e-9 s of each other)
NEAR_TOL = 1e-9
#: Murty's pivoting stops after this many pivots (it is finite for a P-matrix; a guard)
_MAX_PIVOTS = 200


class ImpactError(RuntimeError):
    """The impact's complementarity problem could not be solved (a degenerate geometry)."""


def lcp_murty(A: np.ndarray, b: np.ndarray, bilateral: np.ndarray | None = None) -> np.ndarray:
    """P >= 0 with A P + b >= 0 and P . (A P + b) = 0 for a symmetric positive definite
    A (m,m), b (m,): Murty's least-index principal pivoting (K. G. Murty, Linear
    Complementarity, 1988, ch. 4), from the active set {b_k < 0}. ``bilateral`` (m,)
    bool: those rows are equalities instead, (A P + b)_k = 0 with P_k of either sign
    (a mixed LCP; on the others the pivoting acts on the Schur complement, which is
    positive definite too). Tolerances relative to the scale of b. Raises ImpactError
    when it does not converge."""
    m = b.size
    if m == 0:
        return np.zeros(0)
    fixed = np.zeros(m, dtype=bool) if bilateral is None else np.asarray(bilateral, dtype=bool)
    tol = 1e-13 * max(1.0, float(np.max(np.abs(b))))
    active = (b < 0.0) | fixed
    for _ in range(_MAX_PIVOTS):
        P = np.zeros(m)
        if active.any():
            P[active] = np.linalg.solve(A[np.ix_(active, active)], -b[active])
        sigma = A @ P + b
        bad = np.flatnonzero(~fixed & ((active & (P < -tol)) | (~active & (sigma < -tol))))
        if bad.size == 0:
            return np.where(fixed, P, np.maximum(P, 0.0))
        active[bad[0]] = ~active[bad[0]]
    raise ImpactError("the impact's complementarity problem did not converge")


def _parts(z: np.ndarray, n: int):
    """Views of the hybrid state: x0, v0, R0, W0, q, w, xs, vs."""
    o = offsets(n)
    return (z[o["x0"]], z[o["v0"]], z[o["R0"]].reshape(3, 3), z[o["W0"]], z[o["q"]].reshape(n, 3),
            z[o["w"]].reshape(n, 3), z[o["xs"]].reshape(n, 3), z[o["vs"]].reshape(n, 3))


def attachment(z: np.ndarray, params: PlantParams) -> tuple[np.ndarray, np.ndarray]:
    """(C_i, v_Ci) (n,3) [m, m/s, I]: C_i = x0 + R0 rho_i, v_Ci = v0 + R0 (Omega0 x rho_i)."""
    x0, v0, R0, W0 = _parts(z, params.n)[:4]
    return x0 + params.rho @ R0.T, v0 + np.cross(W0, params.rho) @ R0.T


def vehicles(z: np.ndarray, taut: np.ndarray, params: PlantParams) -> tuple[np.ndarray, np.ndarray]:
    """(x_i, v_i) (n,3) [m, m/s, I]: taut, x_i = C_i - l_i q_i, v_i = v_Ci - l_i omega_i x q_i;
    slack, the vehicle's own state."""
    q, w, xs, vs = _parts(z, params.n)[4:]
    C, vC = attachment(z, params)
    l = params.l[:, None]
    t = (np.asarray(taut) != 0)[:, None]
    return np.where(t, C - l * q, xs), np.where(t, vC - l * np.cross(w, q), vs)


def lengths(z: np.ndarray, taut: np.ndarray, params: PlantParams) -> tuple[np.ndarray, np.ndarray]:
    """(d_i, d_dot_i) (n,) [m, m/s]: l_i and 0 for a taut cable; |C_i - x_i| and
    q_i . (v_Ci - v_i) for a slack one (Eq. (H3))."""
    C, vC = attachment(z, params)
    x, v = vehicles(z, taut, params)
    h = C - x
    d = np.linalg.norm(h, axis=1)
    rate = np.sum(h * (vC - v), axis=1) / np.where(d > 0.0, d, 1.0)
    t = np.asarray(taut) != 0
    return np.where(t, params.l, d), np.where(t, 0.0, rate)


def to_slack(z: np.ndarray, taut: np.ndarray, i: int, params: PlantParams) -> None:
    """Cable i goes slack (H5), in place: its vehicle's own state starts as the taut
    kinematics of this instant (the state is continuous; q_i, omega_i keep their values)."""
    x, v = vehicles(z, taut, params)
    xs, vs = _parts(z, params.n)[6:]
    xs[i], vs[i] = x[i], v[i]
    taut[i] = 0


def refresh(z: np.ndarray, taut: np.ndarray, params: PlantParams) -> None:
    """A slack cable's q_i = (C_i - x_i)/d_i and omega_i = q_i x (v_Ci - v_i)/d_i from the
    geometry, in place (Eq. (H3); dynamics.refresh_slack_kernel is the same in numba)."""
    q, w, xs, vs = _parts(z, params.n)[4:]
    C, vC = attachment(z, params)
    s = np.asarray(taut) == 0
    h = C[s] - xs[s]
    d = np.linalg.norm(h, axis=1)[:, None]
    q[s] = h / d
    w[s] = np.cross(q[s], vC[s] - vs[s]) / d


def impact(z: np.ndarray, taut: np.ndarray, hit: np.ndarray, params: PlantParams,
           before: list | None = None) -> np.ndarray:
    """The impact of the slack cables ``hit`` (n,) bool coming taut (Eqs. (H6)-(H8)), in
    place on the hybrid state z and the modes taut. Every taut cable takes part. The
    vehicles of ``hit`` are first put at d_k = l_k along q_k (they are within the event
    tolerance of it). After the impact a cable is taut when its target was 0 (no
    rebound) and its ends do not approach (sigma_k ~ 0); the others are slack (a
    rebound with e > 0, or a taut cable that the impact unloads). Returns the impulses
    P (n,) [N s] (0 for the cables not taking part). ``before``: a list to which the
    state just before the impulses (after putting the vehicles on their lengths) is
    appended as (z copy, taut copy)."""
    n, e = params.n, params.restitution
    taut_before = np.asarray(taut) != 0
    hit = np.asarray(hit, dtype=bool) & ~taut_before
    x0, v0, R0, W0, q, w, xs, vs = _parts(z, n)
    C, vC = attachment(z, params)
    h = C[hit] - xs[hit]
    q[hit] = h / np.linalg.norm(h, axis=1)[:, None]
    xs[hit] = C[hit] - params.l[hit, None] * q[hit]  # on the length (within the event tolerance)
    refresh(z, taut, params)
    if before is not None:
        before.append((z.copy(), np.array(taut).copy()))
    idx = np.flatnonzero(taut_before | hit)
    x, v = vehicles(z, taut, params)
    qk = q[idx].copy()
    lk = params.l[idx]
    rk = np.cross(params.rho[idx], qk @ R0)          # rho_k x R0^T q_k [m, B0]
    mk = params.m[idx]
    J0inv = np.linalg.inv(params.J0)
    dminus = np.sum(qk * (vC[idx] - v[idx]), axis=1)
    A = qk @ qk.T / params.m0 + rk @ J0inv @ rk.T + np.diag(1.0 / mk)
    coming = ~taut_before[idx]
    closing = np.maximum(dminus, 0.0)
    e_eff = np.where(coming & (e * closing >= params.min_rebound_speed), e, 0.0)
    target = -e_eff * closing
    P = lcp_murty(A, target - dminus)
    # a taut cable that this impact would leave with its ends approaching slower than
    # min_rebound_speed stays taut (its row an equality): else it goes slack and comes
    # back within microseconds, and two cables trade such impacts for ever (H8')
    sigma = A @ P + target - dminus
    keep = ~coming & (P == 0.0) & (sigma < params.min_rebound_speed)
    if keep.any():
        P = lcp_murty(A, target - dminus, bilateral=keep)
    v0 -= P @ qk / params.m0
    W0 -= J0inv @ (P @ rk)
    v[idx] += (P / mk)[:, None] * qk
    sigma = A @ P + target - dminus
    tol = 1e-12 * max(1.0, float(np.max(np.abs(dminus))))
    stays = keep | ((e_eff == 0.0) & (sigma <= tol))
    C, vC = attachment(z, params)                    # the payload's new velocity
    for j, k in enumerate(idx):
        if stays[j]:
            q[k] = qk[j]
            w[k] = np.cross(qk[j], vC[k] - v[k]) / lk[j]
            taut[k] = 1
        else:
            xs[k], vs[k] = x[k], v[k]
            taut[k] = 0
    refresh(z, taut, params)
    out = np.zeros(n)
    out[idx] = P
    return out


def momentum(z: np.ndarray, taut: np.ndarray, params: PlantParams) -> tuple[np.ndarray, np.ndarray]:
    """Linear momentum [kg m/s, I] and angular momentum about the origin [kg m^2/s, I]
    of the payload and the vehicles' translation (the vehicles' spin is left out: no
    impulse acts on it)."""
    x0, v0, R0, W0 = _parts(z, params.n)[:4]
    x, v = vehicles(z, taut, params)
    p = params.m0 * v0 + params.m @ v
    L = params.m0 * np.cross(x0, v0) + R0 @ params.J0 @ W0 + np.sum(params.m[:, None] * np.cross(x, v), axis=0)
    return p, L


def kinetic_energy(z: np.ndarray, taut: np.ndarray, params: PlantParams) -> float:
    """Kinetic energy [J] of the payload and the vehicles' translation."""
    v0, W0 = z[OV0:OR0], z[OW0:PAYLOAD_SIZE]
    v = vehicles(z, taut, params)[1]
    return float(0.5 * params.m0 * v0 @ v0 + 0.5 * W0 @ params.J0 @ W0
                 + 0.5 * np.sum(params.m * np.sum(v * v, axis=1)))
