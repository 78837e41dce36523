"""Neural-network "slices" of SANM: phi_x_bar^[j], phi_R_bar^[j] (paper Sec. 3.4).

Each slice is a 2-input, l-neuron, 1-output Gaussian RBF network:

    h_k(x) = exp(-||x - c_k||^2 / (2 b_k^2))              (Eq. (35) Gaussian activation function)
    phi_bar = W^T h(x)                                     (Eq. (36) Phi_hat)

with inputs x_xj = (e_x0^[j], e_v0^[j]) [m, m/s] (inertial axis e_j) for the
translational slices and x_Rj = (e_R0^[j], e_Omega0^[j]) [-, rad/s] (body
axis b_0j) for the rotational ones. Weights follow the Lyapunov adaptation

    W_xj' = gamma_xj (E_xj^T P_j B) h(x_xj)               (Eq. (37) Estimated Weights_x)
    W_Rj' = gamma_Rj (e_Omega0^[j] + c_R e_R0^[j]) h(x_Rj) (Eq. (38) Estimated Weights_R)

and are kept in the ball ||W|| <= r (the set W_oj of Sec. 3.4). Equation
numbers: the printed ones (docs/equations.md, "Printed equation numbers").

Discretisation: explicit Euler at the control period followed by the
Euclidean projection onto the ball, W <- W r/||W|| when ||W|| > r. The
projection is non-expansive and the optimal weights W* lie in the ball, so
||W* - W_{k+1}|| never exceeds what the unprojected Euler step gives: the
discrete analogue of the continuous projection operator, which removes
the outward radial component on the boundary.
"""
from __future__ import annotations

import math

import numpy as np

from ._jit import njit


@njit
def rbf_activation_to(x1, x2, centres, widths, out):
    """h(x) (Eq. (35) Gaussian activation function) for one slice, written into ``out``.

    x1, x2  : the two inputs of the slice (e.g. e_x0^[j] [m], e_v0^[j] [m/s])
    centres : (2, l) centre vectors c_k (column k) [units of x]
    widths  : (l,) Gaussian widths b_k [units of x]
    out     : (l,) activations h_k in (0, 1]"""
    for k in range(out.size):
        d1 = x1 - centres[0, k]
        d2 = x2 - centres[1, k]
        out[k] = math.exp(-(d1 * d1 + d2 * d2) / (2.0 * widths[k] * widths[k]))


@njit
def rbf_output(W, h):
    """phi_bar = W^T h (Eq. (36) Phi_hat)."""
    acc = 0.0
    for k in range(h.size):
        acc += W[k] * h[k]
    return acc


@njit
def weight_step(W, drive, h, gamma, r, dt):
    """One projected explicit-Euler step of Eqs. (37)/(38) Estimated Weights_x / _R, in place.

    W     : (l,) weights of the slice (updated in place)
    drive : E_xj^T P_j B [m/s]  or  e_Omega0^[j] + c_R e_R0^[j] [rad/s]
    h     : (l,) activations at this step
    gamma : learning rate gamma_j;  r : ball radius r_j;  dt : control period [s]
    returns ||W|| after the step"""
    g = dt * gamma * drive
    for k in range(W.size):
        W[k] += g * h[k]
    return clamp_ball(W, r)


@njit
def clamp_ball(p, radius):
    """p <- p radius/||p|| when ||p|| > radius (the Euclidean projection onto the ball);
    returns ||p|| after it."""
    nn = 0.0
    for k in range(p.size):
        nn += p[k] * p[k]
    nrm = math.sqrt(nn)
    if nrm > radius:
        f = radius / nrm
        for k in range(p.size):
            p[k] *= f
        return radius
    return nrm


class RbfSlice:
    """Convenience object for one slice (tests, offline analysis); the
    controller calls the kernels above directly."""

    def __init__(self, centres, widths, gamma: float, r: float, W0=None) -> None:
        self.centres = np.ascontiguousarray(centres, dtype=float).reshape(2, -1)
        l = self.centres.shape[1]
        self.widths = np.ascontiguousarray(np.broadcast_to(widths, (l,)), dtype=float)
        self.gamma, self.r = float(gamma), float(r)
        self.W = np.zeros(l) if W0 is None else np.array(W0, dtype=float).reshape(l)

    def activation(self, x) -> np.ndarray:
        h = np.empty(self.centres.shape[1])
        rbf_activation_to(float(x[0]), float(x[1]), self.centres, self.widths, h)
        return h

    def output(self, x) -> float:
        return float(rbf_output(self.W, self.activation(x)))

    def update(self, x, drive: float, dt: float) -> float:
        """Weight step with the activation at x; returns ||W||."""
        return float(weight_step(self.W, float(drive), self.activation(x), self.gamma, self.r, dt))
