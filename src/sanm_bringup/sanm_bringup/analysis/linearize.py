"""Linearised-loop stability check of the 400 Hz closed loop (docs/closed_loop.md).

What is linearised
------------------
The *one-control-period closed-loop map*

    z_{k+1} = Phi_k(z_k)

of the whole loop as :mod:`sanm_bringup.numpy_loop` runs it (lockstep: state k
-> payload controller -> tension planner + cable controllers -> attitude
controllers -> plant integrated over one period with the commands held), with
the reference (and the disturbances) evaluated at t_k = k dt. The state z is
the plant state *and every internal state of every controller*:

* plant (tangent coordinates, 12 + 10 n): x0, v0 [m, m/s, inertial];
  R0 = R0* Exp(r0) [rad, body]; Omega0 [rad/s, body]; per cable the direction
  q_i = Exp(B_i dq_i) q_i* (dq_i in R^2, B_i an orthonormal basis of the
  tangent plane at q_i*) and the rate omega_i (its two components in B_i; the
  component along q_i* follows from omega_i . q_i = 0); per quadrotor
  R_i = R_i* Exp(r_i) [rad, body], Omega_i [rad/s, body];
* payload controller: m0_bar (3), J0_bar (3), W_x (3 l), W_R (3 l),
  Delta_bar_x0 (3), Delta_bar_R0 (3), Delta_bar_xi (3 n);
* the cable errors (e_q, e_omega) of the previous period that the payload
  controller reads (3 n + 3 n; the lockstep one-period memory);
* cable controller: q_id of the previous period, the cable-feedforward
  filter (2 x 3 n), v0 / Omega0 of the previous period, the acceleration
  filters (4 x 3);
* attitude controllers: R_ic of the previous period (tangent, 3), the
  Omega_ic filter (2 x 3), per vehicle.

The Jacobian J_k = dPhi_k/dz at an operating point z*_k is taken by central
finite differences with the step ``h = 1e-6`` in every coordinate (units as
above; all coordinates are O(1e-3 .. 10) at the operating points used, the
truncation error is O(h^2) ~ 1e-12 and the round-off O(eps |Phi| / h) ~ 1e-9).
Input and output are expressed in the same chart (centred on z*_k), so the
eigenvalues are those of the frozen-time variational map of the trajectory
at step k. For a fixed point (hover) this is exact; on the moving circle the
chart changes by O(dt |rates|) ~ 1e-3 rad per step, far below the
eigenvalue distances that matter here.

Operating points (:func:`operating_point`): the loop is started the
project's way (``initial.mode = on_reference``, or ``hover``) and run
``t_op`` seconds with the configuration under test; the state it reaches is
a point of the actual closed-loop trajectory (for hover: an equilibrium,
checked by the fixed-point residual).

Eigenvalues z of J_k are mapped to continuous time by s = ln(z)/dt.
Coordinates that no other coordinate reads and that nothing drives (e.g. the
filter states of a feedforward that is switched off) are removed before the
eigen-decomposition (:data:`LinearResult.inactive`). Modes with
|s| < ``s_slow`` (default 0.01 1/s: a time constant of more than 100 s, so
they cannot grow by more than e^0.3 = 1.35 within a 30 s run) are reported
separately as *slow* (count and largest Re s): they are integrators nothing
drives at this point (the RBF weight directions orthogonal to h(E), J0_bar
while the rotational drive U_R is zero), the slowest of the paper's integral
terms (their printed gains are small) and slow drifts of the adaptive
estimates.
``rho`` is the spectral radius of the other (*fast*) modes, ``max_re`` their
largest Re s [1/s]; rho < 1 <=> max_re < 0. ``rho_loop`` leaves out, in
addition, the modes that live mostly (participation > 1/2) in the adaptive-law
estimates m0_bar, J0_bar: at a point where the law is driven (chi != 0) its
own linearisation is z = 1 - dt chi m_bar / eta, a frozen-time picture of the
estimate still moving, not of the loop (docs/closed_loop.md §4.7).

Also here: :class:`StudyLoop`, the numpy closed loop with one addition
(``payload=`` is handed to the cable controller, needed by
``controller.accel_estimate = 'command'``; NumpyLoop does not do that yet)
and a lean trace, and :func:`run_summary` for 30 s runs.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from cable_sim.state import PlantState, offsets
from sanm_common.so3 import expm_so3, so3_log
from sanm_bringup.analysis.numpy_loop import NumpyLoop
from sanm_payload_controller.attitude_control import MEMORY as _ATTITUDE_MEMORY
from sanm_payload_controller.cable_control import memory_dtype as _cable_memory
from sanm_payload_controller.payload_control import memory_dtype as _payload_memory

from .jacobian import FD_STEP, S_SLOW, Mode, disconnected, jacobian, modes_of  # noqa: F401 (re-exported)


# ============================================================================ SO(3) / S^2 charts
def tangent_basis(q: np.ndarray) -> np.ndarray:
    """(3,2) orthonormal basis of the plane normal to the unit vector q: columns a, b with
    a the unit projection of e1 (e2 if q ~ e1), b = q x a."""
    e = np.array([1.0, 0.0, 0.0]) if abs(q[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    a = e - (e @ q) * q
    a /= np.linalg.norm(a)
    return np.column_stack([a, np.cross(q, a)])


# ============================================================================ the loop under study
class StudyLoop(NumpyLoop):
    """:class:`NumpyLoop` with a lean trace (``record=False`` steps record nothing:
    used by the finite differences) and the smallest desired tension per period."""

    def __init__(self, params: dict):
        super().__init__(params)
        self.min_mu_d: list = []
        self.slack_t: float | None = None

    def advance(self, record: bool = True) -> None:
        t, po, co, f, M = self.control()
        self.plant.step(self.plant.t, f, M)
        if record:
            self.record(t, po, co)
            self.min_mu_d.append(float(np.min(co["mu_d_norm"])))
            if self.slack_t is None and not self.outputs["taut"].all():      # (a cable slack now)
                self.slack_t = t
        self.k += 1

    def step(self) -> None:  # NumpyLoop API
        self.advance(True)


# ============================================================================ snapshots
#: memory fields that are flags, carried from the base snapshot, not perturbed
CARRIED = ("has_prev",)
#: memory fields that are rotations (3 coordinates: so3_log of base^T R), the rest are vectors
ROTATIONS = ("Rc_prev",)


def _linearised(dtype: np.dtype) -> tuple:
    """The fields of a kernel's memory record (its state()) that the study linearises: every
    one but the :data:`CARRIED` flags, read from the dtype so that a new controller state
    is in the study without being listed here (tests/sanm_bringup/test_linearize.py)."""
    return tuple(f for f in dtype.names if f not in CARRIED)


#: the payload controller's memory (PayloadController.state()), every field linearised
_PC_ATTRS = _linearised(_payload_memory(1, 1))
#: the cable controller's memory (CableController.state()) that is linearised
_CC_ATTRS = _linearised(_cable_memory(1))
#: each attitude controller's memory (AttitudeController.state())
_AC_ATTRS = _linearised(_ATTITUDE_MEMORY)
#: human-readable group of each controller attribute (eigenvector participation)
GROUP_OF = {
    "m_bar": "SANM m0_bar", "J_bar": "SANM J0_bar", "W_x": "SANM W_x", "W_R": "SANM W_R",
    "delta_x0": "integral D_x0", "delta_R0": "integral D_R0", "delta_xi": "integral D_xi",
    "e_q_prev": "cable-error memory", "e_w_prev": "cable-error memory",
    "qd_prev": "q_d previous", "wf": "cable ff filter", "wfd": "cable ff filter",
    "v0_prev": "v0/W0 previous", "W0_prev": "v0/W0 previous",
    "af": "accel filter", "afd": "accel filter", "Wdf": "accel filter", "Wdfd": "accel filter",
    "Rc_prev": "R_ic previous", "Wc_f": "attitude ff filter", "Wc_fd": "attitude ff filter",
}
#: the commands in flight on a delayed downlink (Chart coordinates "link.u<i>.q<j>")
GROUP_OF_LINK = "downlink"


def _downlink(L: StudyLoop) -> tuple | None:
    """The downlink's memory (sanm_common.link.Channel): (held u per vehicle, the queue
    per vehicle as [(due, t_sent, seq, u)]), copied; None over an ideal link. Only a
    downlink delay is linearised: an uplink delay gives the same loop (the ground station
    acts on state k - d with the reference of k - d, docs/closed_loop.md §9)."""
    if L.up is not None and (np.any(L.link_spec.uplink.jitter) or np.any(L.link_spec.uplink.latency)
                             or np.any(L.link_spec.uplink.mean_loss())):
        raise ValueError("linearize: put the delay on the downlink (link.downlink.latency)")
    if L.down is None:
        return None
    d = L.down
    if np.any(d.spec.jitter) or np.any(d.spec.mean_loss()):
        raise ValueError("linearize: a pure downlink delay only (no jitter, no loss)")
    held = [None if h is None else (h[0], np.array(h[1])) for h in d.held]
    queue = [[(e[0], e[1], e[2], np.array(e[3])) for e in q] for q in d._queue]
    return held, queue


@dataclass
class Snapshot:
    y: np.ndarray
    k: int
    pc: dict
    cc: dict
    ac: list
    cable_errors: tuple | None
    down: tuple | None = None       # _downlink(L)

    @classmethod
    def take(cls, L: StudyLoop) -> "Snapshot":
        return cls(L.plant.state_vector, L.k, L.pc.state(), L.cc.state(), [c.state() for c in L.ac],
                   None if L.cable_errors is None else tuple(np.array(e) for e in L.cable_errors),
                   _downlink(L))

    def put(self, L: StudyLoop) -> None:
        L.plant.reset(PlantState.unpack(self.y, L.n), self.k * L.dt)
        L.k = self.k
        L.pc.set_state(self.pc)
        L.cc.set_state(self.cc)
        for c, d in zip(L.ac, self.ac):
            c.set_state(d)
        L.cable_errors = None if self.cable_errors is None else tuple(e.copy() for e in self.cable_errors)
        if self.down is not None:
            from collections import deque
            held, queue = self.down
            L.down.held = [None if h is None else (h[0], h[1].copy()) for h in held]
            L.down._queue = [deque((e[0], e[1], e[2], e[3].copy()) for e in q) for q in queue]


class Chart:
    """Local coordinates z of the closed-loop state centred on a base snapshot (module doc).

    ``encode(snap) -> z`` and ``decode(z) -> snap`` are inverse to each other near the
    base; ``names[j]`` / ``groups[j]`` label coordinate j."""

    def __init__(self, L: StudyLoop, base: Snapshot):
        if base.cable_errors is None:
            raise ValueError("operating point must be after the first control period")
        self.n = n = L.n
        self.base = base
        self.off = offsets(n)
        st = PlantState.unpack(base.y, n)
        self.st = st
        self.B = [tangent_basis(st.q[i]) for i in range(n)]
        names, groups = [], []

        def add(prefix, group, labels):
            for lab in labels:
                names.append(f"{prefix}.{lab}")
                groups.append(group)
        xyz = ("x", "y", "z")
        add("x0", "payload position", xyz)
        add("v0", "payload velocity", xyz)
        add("R0", "payload attitude", xyz)
        add("W0", "payload rate", xyz)
        for i in range(n):
            add(f"q{i+1}", "cable direction", ("a", "b"))
            add(f"w{i+1}", "cable rate", ("a", "b"))
            add(f"R{i+1}", "quad attitude", xyz)
            add(f"W{i+1}", "quad rate", xyz)
        self.n_plant = len(names)
        for a in _PC_ATTRS:
            sz = base.pc[a].size
            add(a, GROUP_OF[a], [str(j) for j in range(sz)])
        for a, sz in (("e_q_prev", 3 * n), ("e_w_prev", 3 * n)):
            add(a, GROUP_OF[a], [str(j) for j in range(sz)])
        for a in _CC_ATTRS:
            add(a, GROUP_OF[a], [str(j) for j in range(base.cc[a].size)])
        for i in range(n):
            for a in _AC_ATTRS:
                sz = 3 if a in ROTATIONS else base.ac[i][a].size
                add(f"ac{i+1}.{a}", GROUP_OF[a], xyz if sz == 3 else [str(j) for j in range(sz)])
        if base.down is not None:           # the commands in flight on the downlink (a pure lag)
            held, queue = base.down
            for i in range(n):
                if held[i] is not None:
                    add(f"link.u{i+1}.held", "downlink", xyz)
                for j in range(len(queue[i])):
                    add(f"link.u{i+1}.q{j}", "downlink", xyz)
        self.names, self.groups = names, groups
        self.size = len(names)

    # ---------------------------------------------------------------- plant part
    def _enc_plant(self, y: np.ndarray) -> list:
        st, b = PlantState.unpack(y, self.n), self.st
        out = [st.x0 - b.x0, st.v0 - b.v0, so3_log(b.R0.T @ st.R0), st.W0 - b.W0]
        for i in range(self.n):
            B = self.B[i]
            c = np.cross(b.q[i], st.q[i])
            s = np.linalg.norm(c)
            rv = c * (math.atan2(s, b.q[i] @ st.q[i]) / s) if s > 1e-300 else np.zeros(3)
            out += [B.T @ rv, B.T @ (st.w[i] - b.w[i]), so3_log(b.R[i].T @ st.R[i]),
                    st.W[i] - b.W[i]]
        return out

    def _dec_plant(self, z: np.ndarray) -> np.ndarray:
        b, n = self.st, self.n
        x0, v0 = b.x0 + z[0:3], b.v0 + z[3:6]
        R0 = b.R0 @ expm_so3(z[6:9])
        W0 = b.W0 + z[9:12]
        q = np.empty((n, 3))
        w = np.empty((n, 3))
        R = np.empty((n, 3, 3))
        W = np.empty((n, 3))
        p = 12
        for i in range(n):
            B = self.B[i]
            q[i] = expm_so3(B @ z[p:p + 2]) @ b.q[i]
            wt = B @ (B.T @ b.w[i] + z[p + 2:p + 4])
            w[i] = wt - (wt @ q[i]) / (b.q[i] @ q[i]) * b.q[i]
            R[i] = b.R[i] @ expm_so3(z[p + 4:p + 7])
            W[i] = b.W[i] + z[p + 7:p + 10]
            p += 10
        return PlantState(x0, v0, R0, W0, q, w, R, W).pack()

    # ---------------------------------------------------------------- all
    def encode(self, s: Snapshot) -> np.ndarray:
        b = self.base
        parts = self._enc_plant(s.y)
        parts += [(s.pc[a] - b.pc[a]).ravel() for a in _PC_ATTRS]
        parts += [(s.cable_errors[j] - b.cable_errors[j]).ravel() for j in (0, 1)]
        parts += [(s.cc[a] - b.cc[a]).ravel() for a in _CC_ATTRS]
        for d, db in zip(s.ac, b.ac):
            parts += [so3_log(db[a].T @ d[a]) if a in ROTATIONS else (d[a] - db[a]).ravel()
                      for a in _AC_ATTRS]
        if b.down is not None:
            for i in range(self.n):
                if b.down[0][i] is not None:
                    parts.append(s.down[0][i][1] - b.down[0][i][1])
                if len(s.down[1][i]) != len(b.down[1][i]):
                    raise ValueError("the downlink's queue changed length: not a pure delay")
                parts += [e[3] - eb[3] for e, eb in zip(s.down[1][i], b.down[1][i])]
        return np.concatenate([np.ravel(p) for p in parts])

    def decode(self, z: np.ndarray) -> Snapshot:
        b = self.base
        y = self._dec_plant(z)
        p = self.n_plant
        pc = {}
        for a in _PC_ATTRS:
            sz = b.pc[a].size
            pc[a] = b.pc[a] + z[p:p + sz].reshape(b.pc[a].shape)
            p += sz
        ce = []
        for j in (0, 1):
            e = b.cable_errors[j]
            ce.append(e + z[p:p + e.size].reshape(e.shape))
            p += e.size
        cc = {a: b.cc[a] for a in CARRIED if a in b.cc}
        for a in _CC_ATTRS:
            sz = b.cc[a].size
            cc[a] = b.cc[a] + z[p:p + sz].reshape(b.cc[a].shape)
            p += sz
        ac = []
        for db in b.ac:
            d = {a: db[a] for a in CARRIED if a in db}
            for a in _AC_ATTRS:
                if a in ROTATIONS:
                    d[a] = db[a] @ expm_so3(z[p:p + 3])
                    p += 3
                else:
                    d[a] = db[a] + z[p:p + db[a].size].reshape(db[a].shape)
                    p += db[a].size
            ac.append(d)
        down = None
        if b.down is not None:
            held, queue = [], []
            for i in range(self.n):
                h = b.down[0][i]
                if h is not None:
                    h = (h[0], h[1] + z[p:p + 3])
                    p += 3
                held.append(h)
                q = []
                for e in b.down[1][i]:
                    q.append((e[0], e[1], e[2], e[3] + z[p:p + 3]))
                    p += 3
                queue.append(q)
            down = (held, queue)
        return Snapshot(y, b.k, pc, cc, ac, tuple(ce), down)


# ============================================================================ linearisation
@dataclass
class LinearResult:
    J: np.ndarray                 # full Jacobian (size x size)
    names: list
    groups: list
    active: np.ndarray            # indices kept for the eigen-decomposition
    inactive: list                # names of the removed (disconnected) coordinates
    eig: np.ndarray               # eigenvalues of J[active][:, active]
    n_slow: int                   # how many modes have |s| < s_slow
    slow_max_re: float            # their largest Re s [1/s]
    rho: float                    # spectral radius of the fast modes
    max_re: float                 # their largest Re s = ln(rho)/dt [1/s]
    modes: list                   # the dominant fast modes, |z| descending
    dt: float
    t_op: float
    residual: float               # ||Phi(z*) - z*|| in the chart (0 at a fixed point)
    notes: list = field(default_factory=list)
    #: spectral radius of the fast modes whose participation in the adaptive-law states
    #: (SANM m0_bar, J0_bar) is below one half: the loop without the frozen-time drift of
    #: the estimates (module doc; docs/closed_loop.md §4.7)
    rho_loop: float = float("nan")

    def s_of(self, z):
        return np.log(z.astype(complex)) / self.dt


def linearize(L: StudyLoop, h: float = FD_STEP, s_slow: float = S_SLOW,
              n_modes: int = 6) -> LinearResult:
    """Jacobian of the one-period map of loop ``L`` at its current state (after >= 1 step),
    its eigenvalues and the dominant modes. ``L`` is left at its current state."""
    base = Snapshot.take(L)
    # every controller's memory is its state() (the kernels' memory records): nothing is frozen
    notes = bound_notes(L)
    ch = Chart(L, base)

    def phi(z):
        ch.decode(z).put(L)
        L.advance(record=False)
        return ch.encode(Snapshot.take(L))

    z0 = np.zeros(ch.size)
    f0 = phi(z0)
    J = jacobian(phi, z0, h)
    base.put(L)
    active, inactive = disconnected(J)
    m = modes_of(J[np.ix_(active, active)], L.dt, [ch.names[j] for j in active],
                 [ch.groups[j] for j in active], s_slow, n_modes, exclude=("SANM m0_bar", "SANM J0_bar"))
    return LinearResult(J, ch.names, ch.groups, active, [ch.names[j] for j in inactive], m.eig, m.n_slow,
                        m.slow_max_re, m.rho, m.max_re, m.modes, L.dt, base.k * L.dt,
                        float(np.linalg.norm(f0)), notes, m.rho_without)


def bound_notes(L: StudyLoop, rtol: float = 1e-6) -> list:
    """Where the one-period map is not smooth at the current state: an adaptive estimate on
    its bound (m0_max / m0_min, J0_max / J0_min: the switching law changes case there), an
    RBF weight vector on its ball ||W|| = r (projection). Finite differences across such a
    point are meaningless (the bench reports these notes with every linearisation)."""
    s = L.pc.params.sanm
    out = []
    if not s.enabled:
        return out
    est = L.pc.state()
    for j in range(3):
        m, J = est["m_bar"][j], est["J_bar"][j]
        if abs(m - s.m0_max) <= rtol * s.m0_max or abs(m - s.m0_min) <= rtol * s.m0_min:
            out.append(f"m0_bar[{j}] = {m:.4g} on its bound")
        if abs(J - s.J0_max[j]) <= rtol * s.J0_max[j] or abs(J - s.J0_min[j]) <= rtol * s.J0_min[j]:
            out.append(f"J0_bar[{j}] = {J:.4g} on its bound")
        for name, W, r in (("W_x", est["W_x"][j], s.r_x[j]), ("W_R", est["W_R"][j], s.r_R[j])):
            if np.linalg.norm(W) >= r * (1 - rtol):
                out.append(f"||{name}[{j}]|| on the ball radius {r:g}")
    return out


def operating_point(params: dict, t_op: float) -> StudyLoop:
    """The loop of ``params`` run from its configured start to t_op [s] (>= one period):
    a point of the actual closed-loop trajectory (module doc). Raises if the run fails."""
    L = StudyLoop(params)
    steps = max(1, int(round(t_op / L.dt)))
    for _ in range(steps):
        L.advance(record=False)
    return L


# ============================================================================ runs
def run_summary(params: dict, duration: float, stop_err: float = 2.0, t_from: float = 0.0
                ) -> dict:
    """Run the loop ``duration`` [s]; stop when ||e_x|| > stop_err [m], the plant state
    becomes non-finite or a controller rejects its input. Returns
    rms_ex, max_ex [m], rms_eR [-] (over the steps run), min_T [N] (true tension, every
    physics step), min_mu_d [N] (desired tension norm), slack_t [s] (the first period
    at whose end a cable is slack, or None), m0_hat (3,), J0_hat (3,) (last), diverged_at [s] or None;
    min_T_from, min_mu_d_from: the same minima over t >= t_from [s] only."""
    L = StudyLoop(params)
    steps = int(round(duration / L.dt))
    div = None
    for _ in range(steps):
        try:
            L.advance(True)
        except Exception:                         # PlantDiverged, InputRejected
            div = L.k * L.dt
            break
        if not np.isfinite(L.trace.e_x[-1]).all() or np.linalg.norm(L.trace.e_x[-1]) > stop_err:
            div = L.k * L.dt
            break
    tr = L.trace.arrays()
    ex = np.linalg.norm(tr["e_x"], axis=1) if len(tr["t"]) else np.array([np.nan])
    eR = np.linalg.norm(tr["e_R"], axis=1) if len(tr["t"]) else np.array([np.nan])
    sel = np.asarray(tr["t"]) >= t_from if len(tr["t"]) else np.zeros(0, bool)
    mT = np.asarray(tr["min_T"])[sel] if len(tr["min_T"]) else np.zeros(0)
    mmu = np.asarray(L.min_mu_d)[sel] if L.min_mu_d else np.zeros(0)
    return {"rms_ex": float(np.sqrt(np.mean(ex ** 2))), "max_ex": float(np.max(ex)),
            "min_T_from": float(np.min(mT)) if mT.size else float("nan"),
            "min_mu_d_from": float(np.min(mmu)) if mmu.size else float("nan"),
            "rms_eR": float(np.sqrt(np.mean(eR ** 2))),
            "min_T": float(np.min(tr["min_T"])) if len(tr["min_T"]) else float("nan"),
            "min_mu_d": float(np.min(L.min_mu_d)) if L.min_mu_d else float("nan"),
            "slack_t": L.slack_t,
            "m0_hat": tr["m0_hat"][-1] if len(tr["t"]) else np.full(3, np.nan),
            "J0_hat": tr["J0_hat"][-1] if len(tr["t"]) else np.full(3, np.nan),
            "diverged_at": div}


def merge(*dicts: dict) -> dict:
    """Deep merge of override dicts (later wins), for scenario_params overrides."""
    from sanm_common.config import _deep_merge
    out: dict = {}
    for d in dicts:
        _deep_merge(out, copy.deepcopy(d))
    return out


def at_state(params: dict, source: StudyLoop) -> StudyLoop:
    """A loop with ``params`` put in the state (plant + every controller state + k) of
    ``source``: evaluates another parameter set (e.g. other SANM rates) at the same
    operating point. Shapes must agree (same n and RBF size)."""
    L = StudyLoop(params)
    Snapshot.take(source).put(L)
    return L
