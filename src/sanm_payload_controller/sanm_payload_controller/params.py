"""Controller parameters: the nested ``controller`` and ``sanm`` sections.

Both sections come from a ROS 2 params file (``config/base_controller.yaml``
plus scenario overrides) loaded as a nested dict. ROS 2 parameters are flat
arrays of one primitive type, so every vector here is a *flat* list:
``rho`` is 3n values ``[rho_1x, rho_1y, rho_1z, rho_2x, ...]`` [m, payload
body], RBF centres are ``2*l`` values (first input's centres, then the
second input's, shared by the three slices) or ``6*l`` (per slice), widths
are 3 (one per slice) or ``3*l`` (per slice and neuron). A 3-vector
parameter may also be given as one scalar (used for all three axes).

Symbols (paper Sec. 3 / Sec. 5; ``'`` = reference-model value):

``controller`` section -> :class:`ControllerParams`
    kind        the controller: ``baseline`` (the existing geometric method), ``sanm``, or a
                plug-in of the payload wrench stage, ``package.module:Class`` or
                ``path/to/file.py:Class`` (sanm_payload_controller.plugins, docs/plugins.md);
                "" (the shipped files) = not told here: the payload controller runs
                ``sanm`` (sanm_common.run_params: the choice, and why the ground station
                alone needs it)
    cable_kind  the cable stage: "" (the built-in tension planner + cable controller) or a
                plug-in, ``package.module:Class`` / ``path/to/file.py:Class``
    g           gravitational acceleration, gravity is -g e3 [m/s^2]
    m0_ref      m0' payload reference mass [kg]
    J0_ref      J0' payload reference inertia, diagonal (3) [kg m^2, payload body]
    m_ref       m_i' quadrotor reference masses (n) [kg]
    J_ref       J_i' quadrotor reference inertias, diagonal, 3 (shared) or 3n [kg m^2, quad body]
    rho         rho_i attachment points C_i, flat 3n [m, payload body]
    l           l_i cable lengths (n) [m]
    kp, kd      translational PD gains per inertial axis (3) [1/s^2], [1/s]
    kR0, kOmega0  payload attitude gains [1/s^2], [1/s] (Eq. (23): U_R acts on accelerations)
    kq, kw      cable direction / angular-velocity gains [1/s^2], [1/s]
    kR, kOmega  quadrotor attitude gains [N m], [N m s]
    cq          cable cross-term constant c_q of V_q [1/s]
    h_x0, h_R0, h_xi  integral-compensation gains [-]
    b1d         quadrotor heading b_i1d (3, normalised) [-, inertial]
    gyro_feedforward  add Omega0 x J0_bar Omega0 to U_R (False = paper, Remark 1) [bool]
    cable_feedforward   'filtered' (omega_id, d/dt omega_id from a filtered S^2 difference
                        of q_id) or 'none' (omega_id = d/dt omega_id = 0)
    cable_ff_hz, cable_ff_zeta        bandwidth [Hz] / damping [-] of that filter
    attitude_feedforward  'filtered' (Omega_ic, d/dt Omega_ic from a filtered SO(3)
                        difference of R_ic) or 'none'
    attitude_ff_hz, attitude_ff_zeta  bandwidth [Hz] / damping [-] of that filter
    accel_estimate  x0'', d/dt Omega0 in a_i: 'command' (the payload controller's commanded
                    accelerations U_x/m0_bar - g e3 and U_R/J0_bar, default), 'model'
                    (F_d/m0' - g e3, J0'^-1(M_d - Omega0 x J0' Omega0)) or 'filtered'
                    (filtered differences of the measured v0, Omega0; unstable with the
                    cable feedforward, kept for experiments - docs/equations.md §6F.3)
    accel_filter_hz, accel_filter_zeta  bandwidth [Hz] / damping [-] of that filter
    mu_min      ||mu_id|| below which q_id is held at its last value [N]
    u_min       ||u_i|| below which b_i3 is held at its last value [N]
    tension_floor  'off' (the paper: mu_id as planned) or 'project' (a planned tension
                along the measured cable below tension_min is raised to it and q_id held;
                not in the paper, docs/equations.md §5.1)
    tension_min T_min of tension_floor 'project' [N] (> 0)

``sanm`` section -> :class:`SanmParams`
    enabled     (optional) the older spelling of ``controller.kind``: false = baseline, true =
                sanm. :attr:`SanmParams.enabled` is what the payload controller runs:
                SANM on, or the paper baseline (m0_bar = m0', J0_bar = J0', phi_bar = 0,
                integral terms kept)
    eta_m, eta_J  adaptive-law constants eta (3 each): per step 1/m0_bar (1/J0_bar) moves by
                dt chi/eta, chi = the slice drive (docs/equations.md §3.3)
    c_R         rotational cross-term constant of V_R [1/s]
    s_m, s_J    leak scaling factors (3 each) [-]
    m0_max      maximum mass estimate [kg];  J0_max maximum inertia estimate (3) [kg m^2]
    m0_min, J0_min  project floor keeping the estimates > 0 (paper: none) [kg], [kg m^2]
    Q1, Q2, Q3  diagonals of the Lyapunov-equation matrices Q_j (2 each) [-]
    rbf_neurons l neurons per RBF slice (paper: 5)
    rbf_x_centres, rbf_x_widths, rbf_R_centres, rbf_R_widths  RBF slices (see above)
    gamma_x, gamma_R  NN learning rates (3 each)
    r_x, r_R    weight-ball radii (3 each): ||W_j|| <= r_j (paper: not given)
    W_x_init, W_R_init  initial weights, scalar fill or 3*l values (paper: 0)
    robust      bounded adaptation (not in the paper; robust_adaptation.py,
                docs/equations.md §3.6) -> :class:`RobustParams`:
        kind        none (as printed) | projection | sigma | e_mod
        integral    also apply the remedy to the integral terms Delta_bar (SANM only) [bool]
        epsilon     projection boundary layer [-] (relative width; 0 < eps <= 1)
        sigma.m, sigma.J, sigma.W_x, sigma.W_R (3 each), sigma.delta   leak rates [1/s]
        e_mod.m, ... (as sigma)   leak per unit learning error [1/s per (m/s) for m, W_x,
                    delta; per (rad/s) for J, W_R]
        delta_x0_max [N], delta_R0_max [N m], delta_xi_max [N]   projection balls of the
                    integral terms

Every failure raises :class:`sanm_common.errors.ConfigError` naming the key,
e.g. ``"controller.kq must be > 0, got -1.0"``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from sanm_common.config import Tracked, floats, load_params_file, positive, readonly, section
from sanm_common.errors import ConfigError
from sanm_common.run_params import check_cable_kind, check_kind, controller_choice

CABLE_FF_MODES = ("filtered", "none")
ATTITUDE_FF_MODES = ("filtered", "none")
ACCEL_MODES = ("command", "model", "filtered")
TENSION_FLOOR_MODES = ("off", "project")


# --------------------------------------------------------------------------- parsing helpers
def _get(d: Mapping, key: str, where: str, default: Any = ...) -> Any:
    if key in d:
        return d[key]
    if default is ...:
        raise ConfigError(f"missing parameter {where}.{key}")
    return default


def _floats(d: Mapping, key: str, where: str, sizes: tuple[int, ...],
            default: Any = ..., broadcast: int | None = None) -> np.ndarray:
    """Flat float array of one of ``sizes``; a scalar is broadcast to ``broadcast``."""
    return floats(_get(d, key, where, default), f"{where}.{key}", sizes, broadcast)


def _scalar(d: Mapping, key: str, where: str, default: Any = ...) -> float:
    return float(_floats(d, key, where, (1,), default)[0])


_positive = positive


def _bool(d: Mapping, key: str, where: str, default: Any = ...) -> bool:
    v = _get(d, key, where, default)
    if not isinstance(v, (bool, np.bool_)):
        raise ConfigError(f"{where}.{key} must be true or false, got {v!r}")
    return bool(v)


def _choice(d: Mapping, key: str, where: str, options: tuple[str, ...], default: str) -> str:
    v = _get(d, key, where, default)
    if v not in options:
        raise ConfigError(f"{where}.{key} must be one of {list(options)}, got {v!r}")
    return str(v)




# --------------------------------------------------------------------------- controller
@dataclass(frozen=True, eq=False)
class ControllerParams:
    """Reference model and gains of the whole control chain (``controller`` section).

    Arrays are read-only contiguous float64; see the module docstring for
    symbols, units and frames."""

    n: int
    g: float
    m0_ref: float
    J0_ref: np.ndarray        # (3,)
    m_ref: np.ndarray         # (n,)
    J_ref: np.ndarray         # (n, 3) diagonals
    rho: np.ndarray           # (n, 3)
    l: np.ndarray             # (n,)
    kp: np.ndarray            # (3,)
    kd: np.ndarray            # (3,)
    kR0: float
    kOmega0: float
    kq: float
    kw: float
    kR: float
    kOmega: float
    cq: float
    h_x0: float
    h_R0: float
    h_xi: float
    b1d: np.ndarray           # (3,) unit
    gyro_feedforward: bool
    cable_feedforward: str
    cable_ff_hz: float
    cable_ff_zeta: float
    attitude_feedforward: str
    attitude_ff_hz: float
    attitude_ff_zeta: float
    accel_estimate: str
    accel_filter_hz: float
    accel_filter_zeta: float
    mu_min: float
    u_min: float
    tension_floor: str = "off"
    tension_min: float = 0.5
    tension_max: float = 1.0e9
    kind: str = ""            # controller.kind as given ("" = not told: Params.kind is the choice)
    cable_kind: str = ""      # controller.cable_kind: "" = the built-in cable controller, else a plug-in

    @classmethod
    def from_dict(cls, d: Mapping) -> "ControllerParams":
        w = "controller"
        if not isinstance(d, Mapping):
            raise ConfigError(f"parameter section '{w}' must be a mapping")
        d = Tracked(d)
        kind = _get(d, "kind", w, "")
        if kind not in ("", None):
            check_kind(kind, f"{w}.kind")
        cable_kind = check_cable_kind(_get(d, "cable_kind", w, ""), f"{w}.cable_kind")
        m_ref = _floats(d, "m_ref", w, tuple(range(1, 65)))
        n = int(m_ref.size)
        _positive(m_ref, f"{w}.m_ref")
        l = _floats(d, "l", w, (n,))
        _positive(l, f"{w}.l")
        rho = _floats(d, "rho", w, (3 * n,)).reshape(n, 3)
        J_ref = _floats(d, "J_ref", w, (3, 3 * n))
        J_ref = np.tile(J_ref, (n, 1)) if J_ref.size == 3 and n > 1 else J_ref.reshape(n, 3)
        _positive(J_ref, f"{w}.J_ref")
        g = _scalar(d, "g", w)
        _positive(g, f"{w}.g", strict=False)
        m0_ref = _scalar(d, "m0_ref", w)
        _positive(m0_ref, f"{w}.m0_ref")
        J0_ref = _floats(d, "J0_ref", w, (3,))
        _positive(J0_ref, f"{w}.J0_ref")
        kp = _floats(d, "kp", w, (3,), broadcast=3)
        kd = _floats(d, "kd", w, (3,), broadcast=3)
        _positive(kp, f"{w}.kp")
        _positive(kd, f"{w}.kd")
        sc = {}
        for key in ("kR0", "kOmega0", "kq", "kw", "kR", "kOmega", "cq", "h_x0", "h_R0", "h_xi"):
            sc[key] = _scalar(d, key, w)
            _positive(sc[key], f"{w}.{key}")
        b1d = _floats(d, "b1d", w, (3,))
        nb = float(np.linalg.norm(b1d))
        if nb < 1e-9:
            raise ConfigError(f"{w}.b1d must be a non-zero vector, got {b1d.tolist()}")
        cff = _choice(d, "cable_feedforward", w, CABLE_FF_MODES, "filtered")
        aff = _choice(d, "attitude_feedforward", w, ATTITUDE_FF_MODES, "filtered")
        acc = _choice(d, "accel_estimate", w, ACCEL_MODES, "command")
        filt = {}
        for key in ("cable_ff_hz", "cable_ff_zeta", "attitude_ff_hz", "attitude_ff_zeta",
                    "accel_filter_hz", "accel_filter_zeta"):
            filt[key] = _scalar(d, key, w)
            _positive(filt[key], f"{w}.{key}")
        mu_min = _scalar(d, "mu_min", w, 1e-3)
        u_min = _scalar(d, "u_min", w, 1e-6)
        _positive(mu_min, f"{w}.mu_min")
        _positive(u_min, f"{w}.u_min")
        gyro = _bool(d, "gyro_feedforward", w, False)
        tfloor = _choice(d, "tension_floor", w, TENSION_FLOOR_MODES, "off")
        tmin = _scalar(d, "tension_min", w, 0.5)
        _positive(tmin, f"{w}.tension_min")
        tmax = _scalar(d, "tension_max", w, 1.0e9)
        if not tmax > tmin:
            raise ConfigError(f"{w}.tension_max = {tmax} must exceed tension_min = {tmin}")
        d.check_all_read(w)
        # Lyapunov condition of V_q (paper Sec. 4.2: Z > 0 for c_q small enough)
        kq, kw, cq = sc["kq"], sc["kw"], sc["cq"]
        if not (cq < kw and cq * kq * (kw - cq) > (cq * kw / 2.0) ** 2):
            raise ConfigError(
                f"{w}.cq = {cq} too large for kq = {kq}, kw = {kw}: the paper's matrix Z = "
                f"[[cq kq, cq kw/2], [cq kw/2, kw - cq]] must be positive definite (Sec. 4.2)")
        return cls(n=n, g=g, m0_ref=m0_ref, J0_ref=readonly(J0_ref), m_ref=readonly(m_ref),
                   J_ref=readonly(J_ref), rho=readonly(rho), l=readonly(l), kp=readonly(kp), kd=readonly(kd),
                   b1d=readonly(b1d / nb), gyro_feedforward=gyro,
                   cable_feedforward=cff, attitude_feedforward=aff, accel_estimate=acc,
                   mu_min=mu_min, u_min=u_min, tension_floor=tfloor, tension_min=tmin, tension_max=tmax,
                   kind=str(kind or ""), cable_kind=cable_kind, **sc, **filt)


# --------------------------------------------------------------------------- sanm
def _centres(d: Mapping, key: str, where: str, l: int) -> np.ndarray:
    """(3, 2, l) centres from 2*l (shared by the slices) or 6*l (per slice) flat values."""
    raw = _floats(d, key, where, (2 * l, 6 * l))
    if raw.size == 6 * l:
        return raw.reshape(3, 2, l)
    return np.tile(raw.reshape(1, 2, l), (3, 1, 1))


@dataclass(frozen=True, eq=False)
class SanmParams:
    """SANM module parameters (``sanm`` section); symbols in the module docstring."""

    enabled: bool
    eta_m: np.ndarray        # (3,)
    eta_J: np.ndarray        # (3,)
    c_R: float
    s_m: np.ndarray          # (3,)
    s_J: np.ndarray          # (3,)
    m0_max: float
    J0_max: np.ndarray       # (3,)
    m0_min: float
    J0_min: np.ndarray       # (3,)
    Q: np.ndarray            # (3, 2) diagonals of Q_j
    l: int                   # neurons per slice (paper: 5)
    x_centres: np.ndarray    # (3, 2, l)
    x_widths: np.ndarray     # (3, l)
    R_centres: np.ndarray    # (3, 2, l)
    R_widths: np.ndarray     # (3, l)
    gamma_x: np.ndarray      # (3,)
    gamma_R: np.ndarray      # (3,)
    r_x: np.ndarray          # (3,)
    r_R: np.ndarray          # (3,)
    W_x_init: np.ndarray     # (3, l)
    W_R_init: np.ndarray     # (3, l)
    robust: RobustParams

    @classmethod
    def from_dict(cls, d: Mapping, controller: ControllerParams, enabled: bool | None = None) -> "SanmParams":
        """``enabled``: SANM on (the run's controller choice, :class:`Params`); None: the
        section's own ``enabled`` (default true)."""
        w = "sanm"
        if not isinstance(d, Mapping):
            raise ConfigError(f"parameter section '{w}' must be a mapping")
        d = Tracked(d)
        v3 = {}
        for key in ("eta_m", "eta_J", "s_m", "s_J", "gamma_x", "gamma_R", "r_x", "r_R"):
            v3[key] = _floats(d, key, w, (3,), broadcast=3)
            _positive(v3[key], f"{w}.{key}")
        c_R = _scalar(d, "c_R", w)
        _positive(c_R, f"{w}.c_R")
        kR0, kW0 = controller.kR0, controller.kOmega0
        bound = min(kR0 * kW0 / (kW0 ** 2 + kR0), kW0)
        if c_R >= bound:
            raise ConfigError(f"{w}.c_R = {c_R} must be < min(kR0 kOmega0/(kOmega0^2 + kR0), "
                              f"kOmega0) = {bound:g} (paper Eq. (83) cR bound)")
        m0_max = _scalar(d, "m0_max", w)
        J0_max = _floats(d, "J0_max", w, (3,))
        m0_min = _scalar(d, "m0_min", w, 0.1 * controller.m0_ref)
        J0_min = _floats(d, "J0_min", w, (3,), 0.1 * np.asarray(controller.J0_ref), broadcast=3)
        _positive(m0_min, f"{w}.m0_min")
        _positive(J0_min, f"{w}.J0_min")
        if not m0_min <= controller.m0_ref <= m0_max:
            raise ConfigError(f"{w}.m0_max/m0_min must bracket controller.m0_ref: need "
                              f"{m0_min} <= {controller.m0_ref} <= {m0_max}")
        for j in range(3):
            if not J0_min[j] <= controller.J0_ref[j] <= J0_max[j]:
                raise ConfigError(f"{w}.J0_max[{j}]/J0_min[{j}] must bracket controller.J0_ref"
                                  f"[{j}]: need {J0_min[j]} <= {controller.J0_ref[j]} <= "
                                  f"{J0_max[j]}")
        Q = np.empty((3, 2))
        for j in range(3):
            Q[j] = _floats(d, f"Q{j + 1}", w, (2,))
            _positive(Q[j], f"{w}.Q{j + 1}")
        l_raw = _get(d, "rbf_neurons", w)
        if isinstance(l_raw, bool) or not isinstance(l_raw, (int, float, np.integer)) \
                or not float(l_raw).is_integer() or not 1 <= l_raw <= 64:
            raise ConfigError(f"{w}.rbf_neurons must be an integer in 1..64, got {l_raw!r}")
        l = int(l_raw)
        xc = _centres(d, "rbf_x_centres", w, l)
        Rc = _centres(d, "rbf_R_centres", w, l)

        def widths(key: str) -> np.ndarray:
            raw = _floats(d, key, w, (3, 3 * l))
            _positive(raw, f"{w}.{key}")
            return np.repeat(raw[:, None], l, axis=1) if raw.size == 3 else raw.reshape(3, l)

        def winit(key: str) -> np.ndarray:
            raw = _floats(d, key, w, (1, 3 * l), 0.0)
            return np.full((3, l), raw[0]) if raw.size == 1 else raw.reshape(3, l)

        W_x0, W_R0 = winit("W_x_init"), winit("W_R_init")
        own = _bool(d, "enabled", w, True)
        enabled = own if enabled is None else bool(enabled)
        x_widths, R_widths = widths("rbf_x_widths"), widths("rbf_R_widths")
        robust = RobustParams.from_dict(d["robust"] if "robust" in d else None)
        d.check_all_read(w)
        for key, W0, r in (("W_x_init", W_x0, v3["r_x"]), ("W_R_init", W_R0, v3["r_R"])):
            norms = np.linalg.norm(W0, axis=1)
            if np.any(norms > r * (1 + 1e-12)):
                j = int(np.argmax(norms > r))
                raise ConfigError(f"{w}.{key} slice {j} has norm {norms[j]:g} > its weight-ball "
                                  f"radius {r[j]:g}")
        return cls(enabled=enabled, c_R=c_R, m0_max=m0_max, J0_max=readonly(J0_max),
                   m0_min=m0_min, J0_min=readonly(J0_min), Q=readonly(Q), l=int(l), x_centres=readonly(xc),
                   x_widths=readonly(x_widths), R_centres=readonly(Rc),
                   R_widths=readonly(R_widths), W_x_init=readonly(W_x0), W_R_init=readonly(W_R0),
                   robust=robust, **{k: readonly(v) for k, v in v3.items()})


# --------------------------------------------------------------------------- robust
from .robust_adaptation import KINDS as ROBUST_KINDS  # noqa: E402 (one list of the kinds)
_LEAK_KEYS = ("m", "J", "W_x", "W_R")


@dataclass(frozen=True, eq=False)
class RobustParams:
    """``sanm.robust``: the remedy against drift of every adaptive quantity
    (sanm_payload_controller.robust_adaptation). ``sigma`` and ``e_mod`` map m, J, W_x,
    W_R to (3,) per-slice gains and ``delta`` to one gain."""

    kind: str
    integral: bool
    epsilon: float
    sigma: dict
    e_mod: dict
    delta_x0_max: float
    delta_R0_max: float
    delta_xi_max: float

    @property
    def code(self) -> int:
        return ROBUST_KINDS.index(self.kind)

    def leak(self, key: str):
        """The leak gains of ``key`` (m, J, W_x, W_R: (3,); delta: float) that the kind
        uses (sigma's or e_mod's; zeros for none / projection)."""
        src = {"sigma": self.sigma, "e_mod": self.e_mod}.get(self.kind)
        if src is None:
            return 0.0 if key == "delta" else np.zeros(3)
        return src[key]

    @classmethod
    def from_dict(cls, d: Any) -> "RobustParams":
        w = "sanm.robust"
        d = {} if d is None else d
        if not isinstance(d, Mapping):
            raise ConfigError(f"parameter section '{w}' must be a mapping")
        d = Tracked(d)
        kind = _choice(d, "kind", w, ROBUST_KINDS, "none")
        integral = _bool(d, "integral", w, False)
        eps = _scalar(d, "epsilon", w, 0.1)
        if not 0.0 < eps <= 1.0:
            raise ConfigError(f"{w}.epsilon must be in (0, 1], got {eps}")
        gains = {}
        for fam in ("sigma", "e_mod"):
            sub = d[fam] if fam in d else {}
            if not isinstance(sub, Mapping):
                raise ConfigError(f"parameter section '{w}.{fam}' must be a mapping")
            sub = Tracked(sub)
            g = {k: _floats(sub, k, f"{w}.{fam}", (3,), 0.0, broadcast=3) for k in _LEAK_KEYS}
            g["delta"] = _scalar(sub, "delta", f"{w}.{fam}", 0.0)
            for k, v in g.items():
                _positive(v, f"{w}.{fam}.{k}", strict=False)
                if fam == "sigma" and np.any(np.asarray(v) >= 100.0):
                    raise ConfigError(f"{w}.{fam}.{k} must be < 100 1/s (explicit Euler at the "
                                      f"control period), got {np.asarray(v).tolist()}")
            sub.check_all_read(f"{w}.{fam}")
            gains[fam] = {k: (readonly(v) if k != "delta" else v) for k, v in g.items()}
        dmax = {}
        for key, default in (("delta_x0_max", 200.0), ("delta_R0_max", 100.0), ("delta_xi_max", 100.0)):
            dmax[key] = _scalar(d, key, w, default)
            _positive(dmax[key], f"{w}.{key}")
        d.check_all_read(w)
        return cls(kind=kind, integral=integral, epsilon=eps, sigma=gains["sigma"],
                   e_mod=gains["e_mod"], **dmax)


# --------------------------------------------------------------------------- bundle
@dataclass(frozen=True, eq=False)
class Params:
    """Both sections; :meth:`from_dict` takes the whole nested scenario dict. ``kind``: the
    controller these parameters run (``controller.kind``, or ``sanm.enabled``, or the
    default: sanm_common.run_params.controller_choice); ``sanm.enabled`` says the same
    (false for a plug-in: the payload controller then runs sanm_payload_controller.plugins'
    adapter, and the SANM section only sizes its outputs)."""

    controller: ControllerParams
    sanm: SanmParams
    kind: str = "sanm"

    @classmethod
    def from_dict(cls, d: Mapping) -> "Params":
        if isinstance(d, Params):
            return d
        ctrl = ControllerParams.from_dict(section(d, "controller"))
        kind = controller_choice(d).kind
        return cls(controller=ctrl, sanm=SanmParams.from_dict(section(d, "sanm"), ctrl, enabled=kind == "sanm"),
                   kind=kind)

    @classmethod
    def from_file(cls, path) -> "Params":
        return cls.from_dict(load_params_file(path))


def as_params(p: Any) -> Params:
    """Accept a :class:`Params` or the nested dict."""
    return p if isinstance(p, Params) else Params.from_dict(p)


def as_controller_params(p: Any) -> ControllerParams:
    """Accept :class:`ControllerParams`, :class:`Params`, the nested dict or the bare section."""
    if isinstance(p, ControllerParams):
        return p
    if isinstance(p, Params):
        return p.controller
    if isinstance(p, Mapping) and "controller" in p:
        return ControllerParams.from_dict(section(p, "controller"))
    return ControllerParams.from_dict(p)


__all__ = ["ControllerParams", "SanmParams", "RobustParams", "ROBUST_KINDS", "Params", "as_params", "as_controller_params",
           "CABLE_FF_MODES", "ATTITUDE_FF_MODES", "ACCEL_MODES"]
