r"""Delay compensation at the ground station: predict the present payload and cable state.

Not in the paper (it assumes no delay; docs/equations.md §6D). The ground station
(payload + cable controllers) acts on the payload and cable state (x0, v0, R0, Omega0,
q_i, omega_i) that the radio uplink delivered, sampled a_up control periods ago, and
its command u_i reaches vehicle i over a downlink of nominal latency d_down periods.
With ``ground_station.prediction: model`` the ground station integrates ITS OWN
NOMINAL MODEL (the controllers' reference model: m0', J0', m_i', l_i, rho_i, g of the
``controller`` section - never the plant's parameters) from the sample time forward
over a_up + d_down periods, with the commands it has sent, so that the next command is
computed for the state at the time it will arrive.

Nominal model (the paper's controller-design assumption)
--------------------------------------------------------
The reduced payload + taut-cables model in which each vehicle's thrust vector IS its
commanded u_i (attitude tracking perfect; the quadrotor attitudes are not part of it,
the ground station does not know them), no disturbances, every cable taut. It is the
plant of :mod:`cable_sim.dynamics` (T. Lee, IEEE TCST 26(1) 2018, Sec. II-III, in ENU;
same conventions, derived from it term by term) with ``f_i R_i e3 + Dxi`` replaced by
``u_i`` and Dx0 = DR0 = phi_x = phi_R = 0. This module does not import cable_sim (the
ground station does not depend on the plant simulator); tests compare the two. What the
two kernels share lives in sanm_common: each taut cable's row of (S) and its (T), (W)
after the solve (:mod:`sanm_common.taut_cables`), the 6x6 solve
(``sanm_common.linalg.chol_solve6``) and the re-projection below (:mod:`sanm_common.so3`).

Symbols (frames: inertial ENU ``I``, payload body ``B0``)
  x0, v0 (3,)   payload position [m, I], velocity [m/s, I]
  R0 (3,3)      payload attitude [-, B0 -> I];  Omega0 = W0 (3,) [rad/s, B0]
  q_i (n,3)     unit vector from quadrotor i to its attachment point C_i [-, I]
  omega_i (n,3) cable angular velocity [rad/s, I], q_i_dot = omega_i x q_i,
                omega_i . q_i = 0
  u_i (n,3)     vehicle i's thrust vector = its command [N, I]
  T_i (n,)      cable tension [N] (> 0 taut): +T_i q_i on quadrotor i, -T_i q_i on
                the payload
  g [m/s^2] (gravity -g e3); m0' [kg]; J0' = diag(J0) [kg m^2, B0]; m_i' [kg];
  l_i [m]; rho_i [m, B0] (C_i = x0 + R0 rho_i); x_i = x0 + R0 rho_i - l_i q_i [m, I].

Reduced equations (primes on m0, J0, m_i dropped below)
  Kinematics::

    x0_dot = v0,   R0_dot = R0 [Omega0]x,   q_i_dot = omega_i x q_i.

  Acceleration of C_i plus gravity (paper Sec. 2.1 Eq. (15), no label; "a_i")::

    a_i = x0_ddot + g e3 + R0 [Omega0]x^2 rho_i - R0 [rho_i]x Omega0_dot     [m/s^2, I]

  Quadrotor i, m_i x_i_ddot = u_i - m_i g e3 + T_i q_i with
  x_i_ddot = a_i - g e3 - l_i q_i_ddot. Its part along q_i
  (q_i . q_i_ddot = -|q_i_dot|^2) gives the tension, its part normal to q_i
  (q_i x q_i_ddot = omega_i_dot) the cable dynamics (paper Eq. (5) Cable Angular
  Velocity Dynamics with Delta_xi = 0)::

    T_i         = m_i q_i . a_i + m_i l_i |q_i_dot|^2 - q_i . u_i                 (T)  [N]
    omega_i_dot = (1/l_i) q_i x (a_i - u_i/m_i)                                   (W)  [rad/s^2, I]

  Payload (Newton-Euler; paper Eqs. (1)-(2) with no disturbance)::

    m0 x0_ddot    = -m0 g e3 - sum_i T_i q_i                                        [N, I]
    J0 Omega0_dot = -Omega0 x J0 Omega0 - sum_i T_i r_i,  r_i = rho_i x R0^T q_i    [N m, B0]

  With G_i = (q_i, r_i) (6,) and q_i . R0 [rho_i]x Omega0_dot = -r_i . Omega0_dot,
  (T) reads T_i = m_i G_i . (x0_ddot, Omega0_dot) + b_i, where::

    b_i = m_i q_i . (g e3 + R0 [Omega0]x^2 rho_i) + m_i l_i |omega_i x q_i|^2 - q_i . u_i   [N]

  and substituting into the payload equations gives one symmetric positive definite
  6x6 solve::

    (diag(m0 I3, J0) + sum_i m_i G_i G_i^T) (x0_ddot, Omega0_dot)
        = (-m0 g e3, -Omega0 x J0 Omega0) - sum_i b_i G_i,                          (S)

  then T_i from (T) and omega_i_dot from (W). (``|omega_i x q_i|^2`` rather than
  ``|omega_i|^2``: robust to a residual component of omega_i along q_i, as the plant.)

Integrator
----------
Fixed-step classic RK4 on the embedded state (R0 as 9 numbers, q_i as 3), with
``ground_station.substeps`` steps per control period (fewer-than-a-period pieces at
an off-grid sample time get proportionally fewer, at least one) and the command held
over each step (the vehicles hold it over a period). After every step the state is
re-projected: R0 onto SO(3) by its polar factor (numpy twin: SVD,
``sanm_common.so3.project_so3``; kernel: Newton-Schulz iteration to rounding level,
``sanm_common.so3.polar_in_place``, the same matrix for a nearly orthogonal input), q_i
onto S^2 (normalised), and the component of omega_i along q_i removed. The projection
error is of the order of the local truncation error, so the order is kept.

Which command when (:class:`StatePredictor`)
--------------------------------------------
The command sent at control step c (``record_command(c, u)``) is assumed applied over
the plant interval [(c + d_down) dt, (c + d_down + 1) dt). The prediction from
t_sample to t_target integrates each plant interval j with the command of step
j - d_down: the newest recorded command of a step <= j - d_down (a step the ground
station sent nothing in: the vehicles hold the previous one); for a step newer than
every recorded one, the newest (not sent yet: it will hold); for one older than the
history, the oldest kept. With t_target = k dt + d_down dt (the time the command of
step k arrives) every interval's command was sent before step k.

Model-error estimate (``ground_station.correction``; docs/equations.md §6D)
----------------------------------------------------------------------------
The plant is not the nominal model (Group B: m0 = 5 kg against m0' = 1 kg, the paper's
payload force, the vehicles' attitude lag), so the nominal prediction drifts. With
``force`` the predictor keeps an estimate F_b (3,) [N, I] of the force on the payload the
model misses; with ``wrench`` also M_b (3,) [N m, B0]. They enter the payload equation
of (S) as the plant's Dx0, DR0 do (cable_sim.dynamics)::

    rhs of (S) = (F_b - m0 g e3, M_b - Omega0 x J0 Omega0) - sum_i b_i G_i

in every prediction, held constant over it. Update (a disturbance observer, the
Smith predictor's model-error term written as a force): each time a sample newer than
the last one arrives (t_n > t_{n-1}), the model predicts it from the previous new
sample with the commands in force over [t_{n-1}, t_n] and the present estimate (a
one-interval prediction) and takes up the innovation nu = measured - predicted of
v0 [m/s, I] (and Omega0 [rad/s, B0]). To first order a wrench error dW held over
Dt = t_n - t_{n-1} changes (v0, Omega0) by Dt A^-1 dW (A of (S) at the new sample), so::

    force:   F_b      += k_b S nu_v / Dt,              S = ((A^-1)_vv)^-1   [kg]
    wrench:  (F_b, M_b) += k_b A (nu_v, nu_Omega) / Dt

S is the effective mass a force on the payload meets while the cables move with it
(m0' plus the vehicles' masses along the cables: ~diag(1, 1, 4) kg for Group B's
hanging cables). For a constant missing force the error shrinks by (1 - k_b) per new
sample: k_b = 1 is deadbeat, smaller is a first-order low-pass of time constant
~ Dt / k_b. No update for the first sample (the reference), a sample not newer than
the reference, a zero-horizon call (nothing predicted), an interval longer than
``max_horizon`` or whose commands the ring no longer holds (then only the new
reference), or a non-finite one-interval prediction. ``none``: F_b = M_b = 0 and the
kernel skips the terms (today's predictions, bit for bit).

Layout of the flat state the kernels take (float64, length 18 + 6n, R0 row-major; the
same order as the first 18 + 6n entries of the plant's flat state)::

    [ x0 (3) | v0 (3) | R0 (9) | W0 (3) | q (3n) | w (3n) ]
      0        3        6        15       18       18+3n

Cost: 4 derivative evaluations per substep (~0.3 us each compiled) plus ~15 us of
Python around the kernel: ~20 us for a 1-period horizon, ~45 us for 10 periods at 2
substeps (2-core dev machine). The model-error estimate adds a one-interval prediction
and a 6x6 solve per new sample: ~40-50 us (16-period horizon: ~50 us none, ~100 us
force, measured on the loaded 2-core machine).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from sanm_common import records
from sanm_common.config import Tracked, count, field_defaults, number, positive
from sanm_common.errors import ConfigError, InputRejected
from sanm_common.linalg import chol_solve6
from sanm_common.so3 import (hat, polar_in_place, project_so3, rotation_rate_to,
                              unit_and_tangent_in_place)
# offsets of the flat state (module docstring; the payload part is the plant's)
from sanm_common.taut_cables import OR0, OV0, OW0, OX0, add_cable_row, cable_rates
from sanm_common.taut_cables import PAYLOAD_SIZE as OQ

from ._jit import njit     # (= sanm_common.jit.jit_for(__file__): this package's cache)
from .params import ControllerParams, as_controller_params

#: ``ground_station.prediction`` values
PREDICTION_MODES = ("none", "model")
#: ``ground_station.correction`` values: no model-error estimate | a force on the payload |
#: a force and a moment on the payload (module docstring, "Model-error estimate")
CORRECTION_MODES = ("none", "force", "wrench")
#: state keys the predictor reads and writes (others pass through untouched)
STATE_KEYS = ("x0", "v0", "R0", "W0", "q", "w")

# times within this many control periods of a grid point are on it (graph stamps are
# rounded to 1 ns = 4e-7 periods at 400 Hz; float k*dt is off by ~1e-16 relative)
_GRID_TOL = 1e-6
# extra ring slots beyond max_horizon/dt (off-grid samples, a re-sent step)
_RING_SPARE = 4


def state_size(n: int) -> int:
    """Length of the flat state of :func:`pack` for n cables."""
    return 18 + 6 * n


# --------------------------------------------------------------------------- parameters
@dataclass(frozen=True, eq=False)
class NominalModel:
    """The ground station's own model (module docstring): the ``controller`` section's
    reference values. Arrays read-only float64."""

    g: float              # [m/s^2]
    m0: float             # m0' [kg]
    J0: np.ndarray        # J0' diagonal (3,) [kg m^2, B0]
    m: np.ndarray         # m_i' (n,) [kg]
    l: np.ndarray         # l_i (n,) [m]
    rho: np.ndarray       # rho_i (n,3) [m, B0]

    @property
    def n(self) -> int:
        return int(self.l.shape[0])

    @classmethod
    def from_controller(cls, p: Any) -> "NominalModel":
        """From :class:`ControllerParams` (or anything ``as_controller_params`` takes)."""
        c: ControllerParams = as_controller_params(p)
        return cls(g=float(c.g), m0=float(c.m0_ref), J0=c.J0_ref, m=c.m_ref, l=c.l, rho=c.rho)

    def constants(self) -> np.ndarray:
        """The record the kernels read (fields g, m0, J0, m, l, rho; units as above, and
        the model-error estimate ``Fb`` (3,) [N, I], ``Mb`` (3,) [N m, B0] the payload
        equation adds, zero here: :class:`StatePredictor` writes its own record's)."""
        return records.record_of([("g", self.g), ("m0", self.m0), ("J0", self.J0),
                                  ("m", self.m), ("l", self.l), ("rho", self.rho),
                                  ("Fb", np.zeros(3)), ("Mb", np.zeros(3))])

    def mass_matrix(self, state: Mapping) -> np.ndarray:
        """A (6,6) of Eq. (S): diag(m0' I3, J0') + sum_i m_i' G_i G_i^T at ``state`` (R0, q
        read) - how the payload's (x0_ddot [m/s^2, I], Omega0_dot [rad/s^2, B0]) answer a
        wrench (F [N, I], M [N m, B0]) added to the payload equation: d acc = A^-1 d wrench."""
        R0, q = np.asarray(state["R0"], dtype=np.float64), np.asarray(state["q"], dtype=np.float64)
        G = np.hstack([q, np.cross(self.rho, q @ R0)])
        return np.diag(np.concatenate([np.full(3, self.m0), self.J0])) + G.T @ (self.m[:, None] * G)


@dataclass(frozen=True)
class GroundStationParams:
    """The ``ground_station`` section (config/base_controller.yaml):

    prediction       ``none`` (act on the delivered state, the paper) | ``model`` (predict it)
    substeps         RK4 steps per control period [-] (integer >= 1)
    max_horizon      longest prediction [s] (>= 0); a longer one stops there
    correction       the model-error estimate of a ``model`` prediction: ``none`` | ``force``
                     (F_b on the payload) | ``wrench`` (F_b and M_b)
    correction_gain  k_b in (0, 1] [-]: the fraction of one sample interval's innovation
                     the estimate takes up per new sample
    align            with ``model``: predict from one instant's samples (each cable sample the
                     one sent with the payload sample held, else its newest older one:
                     sanm_common.link.Channel.sample_at) | false (the newest of each, the
                     default: aligning was measured to change no ending, §6D)
    """

    prediction: str = "none"
    substeps: int = 2
    max_horizon: float = 0.1
    correction: str = "force"
    correction_gain: float = 0.01
    align: bool = False

    @classmethod
    def from_dict(cls, d: Any) -> "GroundStationParams":
        """From the section (None or absent = the defaults); ConfigError with one line
        naming the key otherwise."""
        w = "ground_station"
        d = {} if d is None else d
        if not isinstance(d, Mapping):
            raise ConfigError(f"parameter section '{w}' must be a mapping")
        d = Tracked(d)
        mode = d["prediction"] if "prediction" in d else DEFAULTS["prediction"]
        if mode not in PREDICTION_MODES:
            raise ConfigError(f"{w}.prediction must be one of {list(PREDICTION_MODES)}, got {mode!r}")
        sub = count(d["substeps"] if "substeps" in d else DEFAULTS["substeps"], f"{w}.substeps")
        if sub < 1:
            raise ConfigError(f"{w}.substeps must be >= 1, got {sub}")
        hmax = number(d["max_horizon"] if "max_horizon" in d else DEFAULTS["max_horizon"],
                      f"{w}.max_horizon")
        positive(hmax, f"{w}.max_horizon", strict=False)
        corr = d["correction"] if "correction" in d else DEFAULTS["correction"]
        if corr not in CORRECTION_MODES:
            raise ConfigError(f"{w}.correction must be one of {list(CORRECTION_MODES)}, got {corr!r}")
        kb = number(d["correction_gain"] if "correction_gain" in d else DEFAULTS["correction_gain"],
                    f"{w}.correction_gain")
        if not 0.0 < kb <= 1.0:
            raise ConfigError(f"{w}.correction_gain must be in (0, 1], got {kb!r}")
        align = d["align"] if "align" in d else DEFAULTS["align"]
        if not isinstance(align, bool):
            raise ConfigError(f"{w}.align must be true or false, got {align!r}")
        d.check_all_read(w)
        return cls(prediction=str(mode), substeps=sub, max_horizon=hmax, correction=str(corr),
                   correction_gain=kb, align=align)


#: defaults of the ``ground_station`` section (config/base_controller.yaml; §6D)
DEFAULTS = field_defaults(GroundStationParams)


# --------------------------------------------------------------------------- numpy twin
E3 = np.array([0.0, 0.0, 1.0])


def pack(state: Mapping) -> np.ndarray:
    """Flat state (18 + 6n,) of a state dict (keys :data:`STATE_KEYS`)."""
    return np.concatenate([np.asarray(state[k], dtype=np.float64).reshape(-1) for k in STATE_KEYS])


def unpack(y: np.ndarray, n: int) -> dict:
    """State dict of the flat state y (views into one copy of it)."""
    return _views(np.array(y, dtype=np.float64), n)


def reduced_derivative(state: Mapping, u: np.ndarray, model: NominalModel,
                       bias: np.ndarray | None = None) -> dict:
    """Time derivative of the nominal model (module docstring, Eqs. (S), (T), (W)).

    state: dict x0, v0 [m, m/s, I], R0 [-, B0->I], W0 [rad/s, B0], q (n,3) [-, I],
    w (n,3) [rad/s, I]; u (n,3) thrust vectors [N, I]. Returns a dict of the
    derivatives under the same keys (x0: v0 [m/s]; v0: x0_ddot [m/s^2, I]; R0:
    R0_dot [1/s]; W0: Omega0_dot [rad/s^2, B0]; q: q_dot [1/s, I]; w: omega_dot
    [rad/s^2, I]) plus ``tension`` (n,) T_i [N]. ``bias`` (6,): the model-error
    estimate (F_b [N, I], M_b [N m, B0]) added to the payload equation (None: zero).
    Readable vector form (the kernel, :func:`derivative_kernel`, is the same in scalar code).
    """
    v0, R0, W0 = (np.asarray(state[k], dtype=np.float64) for k in ("v0", "R0", "W0"))
    q, w = np.asarray(state["q"], dtype=np.float64), np.asarray(state["w"], dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    g, m0, J0, m, l, rho = model.g, model.m0, np.asarray(model.J0), model.m, model.l, model.rho
    d = q @ R0                                          # d_i = R0^T q_i [-, B0]
    r = np.cross(rho, d)                                # r_i = rho_i x d_i [m, B0]
    q_dot = np.cross(w, q)                              # [1/s, I]
    cen = np.cross(W0, np.cross(W0, rho)) @ R0.T        # R0 [W0]x^2 rho_i [m/s^2, I]
    b = (m * (q @ (g * E3) + np.sum(q * cen, axis=1)) + m * l * np.sum(q_dot * q_dot, axis=1)
         - np.sum(q * u, axis=1))                       # b_i [N]
    G = np.hstack([q, r])                               # (n, 6)
    A = np.diag(np.concatenate([np.full(3, m0), J0])) + G.T @ (m[:, None] * G)
    rhs = np.concatenate([-m0 * g * E3, -np.cross(W0, J0 * W0)]) - G.T @ b
    if bias is not None:
        rhs = rhs + np.asarray(bias, dtype=np.float64)
    acc = np.linalg.solve(A, rhs)                       # (S)
    x0_ddot, W0_dot = acc[:3], acc[3:]
    T = m * (G @ acc) + b                               # (T)
    a = x0_ddot + g * E3 + cen + np.cross(W0_dot, rho) @ R0.T   # a_i [m/s^2, I]
    w_dot = np.cross(q, a - u / m[:, None]) / l[:, None]        # (W)
    return {"x0": v0.copy(), "v0": x0_ddot, "R0": R0 @ hat(W0), "W0": W0_dot,
            "q": q_dot, "w": w_dot, "tension": T}


def _renormalised(s: dict) -> dict:
    """R0 -> polar factor (SVD), q_i -> unit, omega_i -> its part normal to q_i."""
    q = s["q"] / np.linalg.norm(s["q"], axis=1, keepdims=True)
    w = s["w"] - np.sum(s["w"] * q, axis=1, keepdims=True) * q
    return {**s, "R0": project_so3(s["R0"]), "q": q, "w": w}


def predict_numpy(state: Mapping, h: np.ndarray, rows: np.ndarray, U: np.ndarray,
                  model: NominalModel, bias: np.ndarray | None = None) -> dict:
    """The readable twin of :func:`predict_kernel`: RK4 steps of size h[s] [s] (signed:
    h < 0 integrates backward) with the command U[rows[s]] (n,3) [N, I] held, the state
    re-projected after each (module docstring), ``bias`` (6,) the model-error estimate
    (F_b, M_b) of :func:`reduced_derivative`. Returns the new state dict
    (:data:`STATE_KEYS`); the input is not modified."""
    s = {k: np.asarray(state[k], dtype=np.float64) for k in STATE_KEYS}
    keys = STATE_KEYS

    def add(base, k, c):
        return {key: base[key] + c * k[key] for key in keys}

    for hs, row in zip(np.asarray(h, dtype=np.float64), np.asarray(rows)):
        u = U[row]
        k1 = reduced_derivative(s, u, model, bias)
        k2 = reduced_derivative(add(s, k1, 0.5 * hs), u, model, bias)
        k3 = reduced_derivative(add(s, k2, 0.5 * hs), u, model, bias)
        k4 = reduced_derivative(add(s, k3, hs), u, model, bias)
        s = _renormalised({key: s[key] + (hs / 6.0) * (k1[key] + 2.0 * k2[key] + 2.0 * k3[key]
                                                          + k4[key]) for key in keys})
    return s


# --------------------------------------------------------------------------- compiled kernel
def work_dtype(n: int) -> np.dtype:
    """Scratch the kernels write (a caller-allocated record, one per predictor)."""
    S = state_size(n)
    return np.dtype([("A", "f8", (6, 6)), ("z", "f8", (6,)), ("G", "f8", (n, 6)),
                     ("b", "f8", (n,)), ("cen", "f8", (n, 3)), ("tension", "f8", (n,)),
                     ("k", "f8", (4, S)), ("ys", "f8", (S,))])


@njit(cache=True)
def derivative_kernel(y, u, constants, work, dy):
    """dy = d/dt y of the nominal model (module docstring, Eqs. (S), (T), (W)).

    y (18+6n,) flat state (module docstring layout); u (n,3) thrust vectors [N, I];
    constants the record of :meth:`NominalModel.constants`; work a record of
    :func:`work_dtype` (its ``tension`` holds T_i [N] afterwards); dy (18+6n,) out."""
    c = constants[0]
    wk = work[0]
    g, m0, J0, m, l, rho = c.g, c.m0, c.J0, c.m, c.l, c.rho
    A, z, G, bb, Cc, T = wk.A, wk.z, wk.G, wk.b, wk.cen, wk.tension
    n = l.shape[0]
    oq, ow = OQ, OQ + 3 * n
    w0x, w0y, w0z = y[OW0], y[OW0 + 1], y[OW0 + 2]

    # kinematics: x0_dot = v0, R0_dot = R0 [W0]x (row r: R0_r x W0)
    for k in range(3):
        dy[OX0 + k] = y[OV0 + k]
    rotation_rate_to(y, OR0, w0x, w0y, w0z, dy)

    # (S): payload mass matrix and the wrench without cables
    for a_ in range(6):
        z[a_] = 0.0
        for b_ in range(6):
            A[a_, b_] = 0.0
    for k in range(3):
        A[k, k] = m0
        A[3 + k, 3 + k] = J0[k]
    z[2] = -m0 * g
    jw0, jw1, jw2 = J0[0] * w0x, J0[1] * w0y, J0[2] * w0z
    z[3] = -(w0y * jw2 - w0z * jw1)
    z[4] = -(w0z * jw0 - w0x * jw2)
    z[5] = -(w0x * jw1 - w0y * jw0)
    Fb, Mb = c.Fb, c.Mb               # the model-error estimate (correction: force/wrench)
    for k in range(3):                # (skipped when zero: correction none is today's, bit for bit)
        if Fb[k] != 0.0:
            z[k] += Fb[k]
        if Mb[k] != 0.0:
            z[3 + k] += Mb[k]

    for i in range(n):                # (S), (T): the plant's kernel (sanm_common.taut_cables)
        add_cable_row(y, (oq, ow), i, (rho, m, l), g, u, A, z, (G, bb, Cc))

    chol_solve6(A, z)
    ax, ay, az = z[0], z[1], z[2]
    ex, ey, ez = z[3], z[4], z[5]
    dy[OV0], dy[OV0 + 1], dy[OV0 + 2] = ax, ay, az
    dy[OW0], dy[OW0 + 1], dy[OW0 + 2] = ex, ey, ez

    for i in range(n):                # (T), (W), q_dot = w x q
        T[i], _, _, _ = cable_rates(y, (oq, ow), i, (rho, m, l), g, u, z, (G, bb, Cc), dy)


@njit(cache=True)
def renormalise_kernel(y, n):
    """Project the flat state onto SO(3) x (S^2)^n in place (module docstring)."""
    polar_in_place(y, OR0)            # (the plant's kernels, sanm_common.so3)
    ow = OQ + 3 * n
    for i in range(n):
        unit_and_tangent_in_place(y, OQ + 3 * i, ow + 3 * i)


@njit(cache=True)
def predict_kernel(y, h, rows, U, constants, work):
    """RK4 steps of size h[s] [s] (signed) with the command U[rows[s]] (n,3) [N, I] held,
    y (18+6n,) advanced in place and re-projected after every step. Returns 0, or 1
    when y became non-finite (y is then garbage: the caller rejects it).
    (:func:`predict_numpy` is the readable twin.)"""
    wk = work[0]
    K, ys = wk.k, wk.ys
    N = y.shape[0]
    n = U.shape[1]
    for s in range(h.shape[0]):
        hs = h[s]
        u = U[rows[s]]
        derivative_kernel(y, u, constants, work, K[0])
        for p in range(N):
            ys[p] = y[p] + 0.5 * hs * K[0, p]
        derivative_kernel(ys, u, constants, work, K[1])
        for p in range(N):
            ys[p] = y[p] + 0.5 * hs * K[1, p]
        derivative_kernel(ys, u, constants, work, K[2])
        for p in range(N):
            ys[p] = y[p] + hs * K[2, p]
        derivative_kernel(ys, u, constants, work, K[3])
        for p in range(N):
            y[p] += (hs / 6.0) * (K[0, p] + 2.0 * K[1, p] + 2.0 * K[2, p] + K[3, p])
        renormalise_kernel(y, n)
        for p in range(N):
            if not math.isfinite(y[p]):
                return 1
    return 0


@njit(cache=True)
def _slot_of(steps, head, size, c):
    """The ring slot of the newest recorded step <= c (the oldest kept when none is)."""
    cap = steps.shape[0]
    lo, hi = 0, size              # binary search in time order: first index with step > c
    while lo < hi:
        mid = (lo + hi) // 2
        if steps[(head - size + mid) % cap] <= c:
            lo = mid + 1
        else:
            hi = mid
    return (head - size + max(lo - 1, 0)) % cap


@njit(cache=True)
def schedule_kernel(s, e, dt, substeps, delay_down, steps, head, size):
    """(h (N,) [s], rows (N,)) of the RK4 steps from s to e [control periods, e > s]: the
    pieces between the grid points (integers) strictly inside, ``substeps`` steps per
    full period (ceil, at least one per piece), and the ring slot of the command applied
    in each: piece in plant interval j -> the newest recorded step <= j - delay_down
    (``steps`` the ring's step numbers, ``head`` its next slot, ``size`` slots in use)."""
    total = 0
    a = s
    while e - a > _GRID_TOL:                       # count the steps
        b = min(math.floor(a + _GRID_TOL) + 1.0, e)
        total += max(1, int(math.ceil(substeps * (b - a) - _GRID_TOL)))
        a = b
    h = np.empty(total)
    rows = np.empty(total, dtype=np.int64)
    a = s
    p = 0
    while e - a > _GRID_TOL:
        j = math.floor(a + _GRID_TOL)              # the plant interval [j dt, (j+1) dt)
        b = min(j + 1.0, e)
        k = max(1, int(math.ceil(substeps * (b - a) - _GRID_TOL)))
        slot = _slot_of(steps, head, size, np.int64(j) - delay_down)
        for _ in range(k):
            h[p] = (b - a) * dt / k
            rows[p] = slot
            p += 1
        a = b
    return h, rows


# --------------------------------------------------------------------------- the predictor
class StatePredictor:
    """The ground station's delay compensation (module docstring; docs/equations.md §6D).

    ``StatePredictor(model, dt, prediction="model", substeps=2, max_horizon=0.1,
    correction=DEFAULTS["correction"], correction_gain=DEFAULTS["correction_gain"])`` or
    :meth:`from_params`. API:

    * :meth:`record_command` ``(step, u)`` - what the ground station sent at control
      step ``step`` (u (n,3) [N, I]); keeps the last ``ceil(max_horizon/dt) + 4``.
    * :meth:`predict` ``(state, t_sample, t_target, delay_down=0) -> dict`` - the
      state at t_target predicted from the one sampled at t_sample.
    * :meth:`schedule` ``(t_sample, t_target, delay_down) -> (h, rows)`` - the RK4
      steps and commands :meth:`predict` integrates with (for tests and studies).
    * :meth:`reset` - forget the commands and the model-error estimate.
    * :attr:`bias` - the model-error estimate (F_b [N, I], M_b [N m, B0]) (6,), zero with
      correction ``none``; :meth:`predict` updates it on every new sample.

    ``dt`` [s] is the control period (``sim.control_rate``): the grid on which commands
    switch. Not thread-safe (one per ground station).
    """

    def __init__(self, model: NominalModel, dt: float, prediction: str = "model",
                 substeps: int = DEFAULTS["substeps"],
                 max_horizon: float = DEFAULTS["max_horizon"],
                 correction: str = DEFAULTS["correction"],
                 correction_gain: float = DEFAULTS["correction_gain"],
                 align: bool = DEFAULTS["align"]) -> None:
        gs = GroundStationParams.from_dict({"prediction": prediction, "substeps": substeps,
                                            "max_horizon": max_horizon, "correction": correction,
                                            "correction_gain": correction_gain, "align": align})
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ConfigError(f"control period dt must be > 0, got {dt!r}")
        self.model, self.dt, self.params = model, dt, gs
        self.n = model.n
        self.enabled = gs.prediction == "model"
        self.capacity = int(math.ceil(gs.max_horizon / dt - _GRID_TOL)) + _RING_SPARE
        self._constants = model.constants()
        self._work = records.record(work_dtype(self.n))
        self._U = np.zeros((self.capacity, self.n, 3))      # the ring of commands [N, I]
        self._steps = np.zeros(self.capacity, dtype=np.int64)
        self._size = 0            # slots in use
        self._head = 0            # the next slot to write
        self._buf = np.empty(state_size(self.n))            # the kernel's state, packed
        self._layout = tuple((k, v.shape, v) for k, v in _views(self._buf, self.n).items())
        # the model-error estimate (module docstring): on with a model prediction only
        self.correcting = self.enabled and gs.correction != "none"
        self._bias_view = (self._constants[0]["Fb"], self._constants[0]["Mb"])   # the kernel's
        self._first = 0           # the first step recorded since reset (the vehicles held it before)
        self._ref = np.empty(state_size(self.n))            # the last new sample, packed
        self._ref_t: float | None = None                    # its time [s] (None: none yet)
        self.updates = 0          # innovations taken up since reset (tests, studies)

    @classmethod
    def from_params(cls, params: Mapping, dt: float | None = None) -> "StatePredictor":
        """From the run's nested parameters: ``ground_station`` (absent = defaults:
        prediction none), ``controller`` (the nominal model) and, unless ``dt`` [s] is
        given, ``sim.control_rate``. ConfigError (one line, naming the key) otherwise."""
        gs = GroundStationParams.from_dict(params.get("ground_station"))
        if dt is None:
            from sanm_common.sim import SimClock
            dt = SimClock.from_params(params).dt
        return cls(NominalModel.from_controller(params), dt, gs.prediction, gs.substeps,
                   gs.max_horizon, gs.correction, gs.correction_gain, gs.align)

    @property
    def uplink_keep(self) -> int:
        """How many samples per endpoint the ground station's uplink end keeps for an
        aligned view (``align``; sanm_common.link.GroundStationUplink), 0: not aligned."""
        return self.capacity if self.enabled and self.params.align else 0

    # ------------------------------------------------------------------ commands
    def reset(self) -> None:
        """Forget every recorded command, the last sample and the model-error estimate."""
        self._size = self._head = 0
        self._ref_t = None
        self.updates = 0
        for v in self._bias_view:
            v[...] = 0.0

    @property
    def bias(self) -> np.ndarray:
        """The model-error estimate (F_b (3,) [N, I], M_b (3,) [N m, B0]) as one (6,) copy."""
        return np.concatenate(self._bias_view)

    def record_command(self, step: int, u) -> None:
        """Record the commands u (n,3) [N, I] the ground station sent at control step
        ``step`` (assumed applied d_down periods later). Steps must not decrease; the same
        step again replaces its command (a re-send). InputRejected (nothing recorded) for
        a bad shape, a non-finite u or an older step. No-op with prediction ``none``."""
        if not self.enabled:
            return
        if isinstance(step, bool) or not isinstance(step, (int, np.integer)):
            raise InputRejected(f"command step must be an integer, got {step!r}")
        u = np.asarray(u, dtype=np.float64)
        if u.shape != (self.n, 3):
            raise InputRejected(f"command u must have shape ({self.n}, 3), got {u.shape}")
        if not np.isfinite(u).all():
            raise InputRejected(f"command u of step {step} is not finite (NaN/inf)")
        step = int(step)
        if self._size:
            last = (self._head - 1) % self.capacity
            if step == self._steps[last]:
                self._U[last] = u
                return
            if step < self._steps[last]:
                raise InputRejected(f"command step {step} is older than the last recorded "
                                    f"({int(self._steps[last])})")
        if not self._size:
            self._first = step
        self._U[self._head] = u
        self._steps[self._head] = step
        self._head = (self._head + 1) % self.capacity
        self._size = min(self._size + 1, self.capacity)

    @property
    def commands(self) -> np.ndarray:
        """The ring's command array (capacity, n, 3) [N, I] that ``rows`` index (read only)."""
        v = self._U.view()
        v.flags.writeable = False
        return v

    # ------------------------------------------------------------------ prediction
    def horizon(self, t_sample: float, t_target: float) -> float:
        """How far :meth:`predict` integrates [s]: t_target - t_sample, at most
        ``max_horizon``; 0 when prediction is off, nothing was sent yet, or the
        sample is not older than the target."""
        H = float(t_target) - float(t_sample)
        if not self.enabled or self._size == 0 or not H > _GRID_TOL * self.dt:
            return 0.0
        return min(H, self.params.max_horizon)

    def schedule(self, t_sample: float, t_target: float, delay_down: int = 0):
        """(h (N,) [s], rows (N,) int64): the RK4 steps from t_sample over
        :meth:`horizon`, split at the control grid j dt where the command changes, with
        ``substeps`` steps per full period (at least one per piece), and for each the
        slot of :attr:`commands` applied then: plant interval j gets the command of step
        j - delay_down (module docstring, "Which command when"). Empty for a zero horizon."""
        H = self.horizon(t_sample, t_target)
        if H == 0.0:
            return np.empty(0), np.empty(0, dtype=np.int64)
        s = _snap(float(t_sample) / self.dt)
        return schedule_kernel(s, _snap(s + H / self.dt), self.dt, self.params.substeps,
                               int(delay_down), self._steps, self._head, self._size)

    def predict(self, state: Mapping, t_sample: float, t_target: float, delay_down: int = 0) -> dict:
        """The state at ``t_target`` [s] predicted from ``state`` sampled at ``t_sample``
        [s] (both on the run's clock), the commands sent at step c assumed applied from
        (c + delay_down) dt (delay_down [periods], the downlink's nominal latency).

        ``state``: dict with x0 (3,) [m, I], v0 (3,) [m/s, I], R0 (3,3) [-, B0->I],
        W0 (3,) [rad/s, B0], q (n,3) [-, I], w (n,3) [rad/s, I] (other keys, e.g. R, W,
        are passed through unchanged: not part of the model). Returns a new dict with the
        same keys, those six predicted; with prediction ``none``, a zero horizon (see
        :meth:`horizon`) it returns ``state`` itself (bit for bit, not copied). The
        caller computes the next command for t_target = k dt + delay_down dt.
        InputRejected (the node holds) for a bad shape, a non-finite input or result."""
        for name, t in (("t_sample", t_sample), ("t_target", t_target)):
            if not isinstance(t, (int, float, np.integer, np.floating)) or not math.isfinite(t):
                raise InputRejected(f"{name} must be a finite time [s], got {t!r}")
        if isinstance(delay_down, bool) or not isinstance(delay_down, (int, np.integer)) \
                or delay_down < 0:
            raise InputRejected(f"delay_down must be an integer >= 0 [periods], got {delay_down!r}")
        h, rows = self.schedule(t_sample, t_target, delay_down)
        # the estimate follows every new sample, also one that needs no prediction now (a
        # link whose delay varies - loss, jitter - predicts only now and then: an estimate
        # updated only then lagged, and the predictions it corrected were the worse for it)
        if self.correcting and (self._ref_t is None
                                or float(t_sample) > self._ref_t + _GRID_TOL * self.dt):
            self._observe(self._packed(state), float(t_sample), int(delay_down))   # (the packed y unchanged)
        if h.size == 0:
            return state
        y = self._packed(state)
        if predict_kernel(y, h, rows, self._U, self._constants, self._work):
            raise InputRejected(f"predicted state is not finite (from t = {float(t_sample):.6g} s "
                                f"over {float(np.sum(h)):.3g} s)")
        out = dict(state)
        out.update(_views(y.copy(), self.n))     # views of one fresh array: nobody else's
        return out

    def _observe(self, y: np.ndarray, t: float, delay_down: int) -> None:
        """Take up the innovation of the new sample y (packed) of time t [s]: predict it
        from the previous new sample with the commands in force and the present estimate,
        and move the estimate by k_b times the wrench that would have cancelled the
        velocity (force) / velocity and rate (wrench) innovation over that interval
        (module docstring, "Model-error estimate"). y becomes the previous sample. No
        update (only the new reference) for the first sample, an interval longer than
        ``max_horizon``, one whose commands the ring no longer holds, or a non-finite
        one-interval prediction."""
        ref_t, self._ref_t = self._ref_t, t
        y_meas = y.copy()
        if ref_t is None:
            self._ref[...] = y_meas
            return
        s, e = _snap(ref_t / self.dt), _snap(t / self.dt)
        oldest = int(self._steps[(self._head - self._size) % self.capacity])
        if (e - s) * self.dt > self.params.max_horizon + _GRID_TOL * self.dt or \
                (oldest != self._first and math.floor(s + _GRID_TOL) - delay_down < oldest):
            self._ref[...] = y_meas
            return
        h, rows = schedule_kernel(s, e, self.dt, self.params.substeps, delay_down, self._steps,
                                  self._head, self._size)
        y_pred = self._ref                          # advanced in place, then replaced
        bad = predict_kernel(y_pred, h, rows, self._U, self._constants, self._work)
        if not bad:
            self._take_up(self.innovation(y_meas, y_pred), y_meas, t - ref_t)
        self._ref[...] = y_meas

    def innovation(self, y_meas: np.ndarray, y_pred: np.ndarray) -> np.ndarray:
        """(v0 [m/s, I], Omega0 [rad/s, B0]) measured minus predicted (6,), of packed states."""
        return np.concatenate([y_meas[OV0:OV0 + 3] - y_pred[OV0:OV0 + 3],
                               y_meas[OW0:OW0 + 3] - y_pred[OW0:OW0 + 3]])

    def _take_up(self, nu: np.ndarray, y: np.ndarray, interval: float) -> None:
        """Estimate += k_b x the wrench that turns the innovation nu (6,) into zero over
        ``interval`` [s] in the nominal model at the packed state y (Eq. (S)'s A)."""
        A = self.model.mass_matrix(_views(y, self.n))
        kb = self.params.correction_gain / interval
        Fb, Mb = self._bias_view
        if self.params.correction == "wrench":
            d = kb * (A @ nu)
            Fb += d[:3]
            Mb += d[3:]
        else:       # force only: the Schur complement of A's moment block (M_b stays 0)
            Fb += kb * np.linalg.solve(np.linalg.inv(A)[:3, :3], nu[:3])
        self.updates += 1

    def _packed(self, state: Mapping) -> np.ndarray:
        """``state`` packed into the predictor's buffer (returned); InputRejected naming a
        missing, mis-shaped or non-finite field."""
        for k, shp, view in self._layout:
            try:
                v = state[k]
            except KeyError:
                raise InputRejected(f"state.{k} is missing") from None
            if np.shape(v) != shp:       # (assignment alone would broadcast a wrong shape)
                raise InputRejected(f"state.{k} must have shape {shp}, got {np.shape(v)}")
            try:
                view[...] = v
            except (TypeError, ValueError):
                raise InputRejected(f"state.{k} is not numeric") from None
        y = self._buf
        if not np.isfinite(y).all():
            bad = next(k for k, _, view in self._layout if not np.isfinite(view).all())
            raise InputRejected(f"state.{bad} is not finite (NaN/inf)")
        return y


def _views(y: np.ndarray, n: int) -> dict:
    """{key of :data:`STATE_KEYS`: its view into the flat state y} (no copies)."""
    ow = OQ + 3 * n
    return {"x0": y[OX0:OX0 + 3], "v0": y[OV0:OV0 + 3], "R0": y[OR0:OR0 + 9].reshape(3, 3),
            "W0": y[OW0:OW0 + 3], "q": y[OQ:ow].reshape(n, 3), "w": y[ow:ow + 3 * n].reshape(n, 3)}


def _snap(x: float) -> float:
    """x [periods] on the nearest grid point when within _GRID_TOL of it."""
    r = round(x)
    return float(r) if abs(x - r) < _GRID_TOL else x


__all__ = ["NominalModel", "GroundStationParams", "StatePredictor", "PREDICTION_MODES", "CORRECTION_MODES",
           "DEFAULTS", "STATE_KEYS", "reduced_derivative", "predict_numpy", "predict_kernel",
           "derivative_kernel", "renormalise_kernel", "schedule_kernel", "pack", "unpack", "state_size",
           "work_dtype"]
