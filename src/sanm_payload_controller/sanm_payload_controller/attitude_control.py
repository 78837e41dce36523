"""Quadrotor geometric attitude control {f_i, M_i} (paper Sec. 3.7; Lee 2010/2011).

    b_i3  = u_i / ||u_i||                                          [-, inertial]   (Eq. (50))
    R_ic  = [ -[b_i3]x^2 b_i1d / ||.||,  [b_i3]x b_i1d / ||.||,  b_i3 ]               (Eq. (51))
    Omega_ic = (R_ic^T R_ic')^vee                  [rad/s, R_ic body]   (Eq. (52) Omega_ic)
    e_Ri  = 1/2 (R_ic^T R_i - R_i^T R_ic)^vee,  e_Omegai = Omega_i - R_i^T R_ic Omega_ic
                                                                                   (Eq. (53))
    f_i   = u_i . R_i e3                                            [N]            (Eq. (54))
    M_i   = -kR e_Ri - kOmega e_Omegai + Omega_i x J_i Omega_i
            - J_i ([Omega_i]x R_i^T R_ic Omega_ic - R_i^T R_ic Omega_ic')   [N m, quad body]
                                                                                   (Eq. (55))

(Printed equation numbers; only Omega_ic has a LaTeX label: docs/equations.md.)

Omega_ic, Omega_ic' (``controller.attitude_feedforward``): ``'filtered'``
(default) takes the SO(3) log-map difference log(R_ic,prev^T R_ic)^vee/dt
(the average body rate of R_ic over the last period) through the
exact-discretised 2nd-order low-pass of ``filters.py`` (``attitude_ff_hz``,
``attitude_ff_zeta``): the filter state is Omega_ic, its derivative
Omega_ic'. An analytic Omega_ic would need u_i' and u_i'', i.e. the time
derivatives of the whole payload/cable chain - not available. ``'none'``:
Omega_ic = Omega_ic' = 0.

Degenerate inputs (documented safe fallbacks, never NaN):

* ||u_i|| < ``controller.u_min``: b_i3 is held at the previous command's
  third axis (the vehicle's current R_i e3 before any command); f_i = u_i . R_i e3 ~ 0.
  Flagged ``b3_hold``.
* b_i3 parallel to b_i1d (||b_i3 x b_i1d|| < 1e-6): the heading falls back
  to the previous command's first axis, then R_i e1, then e1, then e2 -
  the first that is not parallel to b_i3. Flagged ``heading_fallback``.
"""
from __future__ import annotations

import math
from enum import IntEnum
from typing import Mapping

import numpy as np

from sanm_common.errors import ConfigError, InputRejected
from sanm_common.so3 import quat_to_rot_to, rot_to_quat_of

from . import _inputs as _in
from sanm_common import records as _rec
from ._jit import njit
from ._kernel import KernelController
from ._vec import attitude_error_to, check_finite, check_rotation
from .filters import LowPassCoefficients, lowpass_step, so3_rate
from .params import ControllerParams, as_controller_params

#: ||b3 x b1d|| below which the heading direction is treated as undefined
HEADING_EPS = 1e-6


@njit
def commanded_attitude_to(u, b1d, u_min, R_i, Rc_prev, has_prev, R_c):
    """R_ic from b_i3 = u/||u|| and the heading b_i1d, written into R_c (3,3).

    u (3,) [N, inertial]; b1d (3,) unit; u_min [N]; R_i (3,3) current attitude;
    Rc_prev (3,3) previous command (valid when has_prev).
    returns (b3_held, heading_fallback) flags."""
    nu = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    b3 = np.empty(3)
    b3_held = nu < u_min
    if not b3_held:
        for r in range(3):
            b3[r] = u[r] / nu
    else:
        for r in range(3):
            b3[r] = Rc_prev[r, 2] if has_prev else R_i[r, 2]
    # heading candidates in order of preference
    fallback = False
    c = np.empty(3)
    h0 = h1 = h2 = 0.0
    nc = 1.0
    for k in range(5):
        if k == 0:
            h0, h1, h2 = b1d[0], b1d[1], b1d[2]
        elif k == 1:
            if not has_prev:
                continue
            h0, h1, h2 = Rc_prev[0, 0], Rc_prev[1, 0], Rc_prev[2, 0]
        elif k == 2:
            h0, h1, h2 = R_i[0, 0], R_i[1, 0], R_i[2, 0]
        elif k == 3:
            h0, h1, h2 = 1.0, 0.0, 0.0
        else:
            h0, h1, h2 = 0.0, 1.0, 0.0
        c[0] = b3[1] * h2 - b3[2] * h1               # b3 x b1d
        c[1] = b3[2] * h0 - b3[0] * h2
        c[2] = b3[0] * h1 - b3[1] * h0
        nc = math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2])
        if nc >= HEADING_EPS:
            break
        fallback = True
    for r in range(3):
        c[r] /= nc
    # b1c = -[b3]x^2 b1d/||.|| = (b3 x b1d)/||.|| x b3 = b2c x b3
    R_c[0, 0] = c[1] * b3[2] - c[2] * b3[1]
    R_c[1, 0] = c[2] * b3[0] - c[0] * b3[2]
    R_c[2, 0] = c[0] * b3[1] - c[1] * b3[0]
    for r in range(3):
        R_c[r, 1] = c[r]
        R_c[r, 2] = b3[r]
    return b3_held, fallback


@njit
def attitude_moment_to(R, W, R_c, W_c, W_c_dot, J, kR, kW, e_R, e_W, M):
    """e_Ri, e_Omegai and M_i (Sec. 3.7, Eqs. (53), (55)), written in place.

    R (3,3), W = Omega_i (3,) [rad/s, body]; R_c (3,3); W_c, W_c_dot (3,) Omega_ic [rad/s],
    Omega_ic' [rad/s^2] in the R_c frame; J (3,) diagonal J_i [kg m^2]; kR [N m], kW [N m s].
    e_R [-], e_W [rad/s], M [N m] : (3,) quadrotor body"""
    attitude_error_to(R, R_c, e_R)
    Wc_b = np.empty(3)                            # R^T R_c Omega_c
    Wcd_b = np.empty(3)                           # R^T R_c Omega_c'
    for j in range(3):
        s1 = 0.0
        s2 = 0.0
        for k in range(3):
            rk = R[0, j] * R_c[0, k] + R[1, j] * R_c[1, k] + R[2, j] * R_c[2, k]
            s1 += rk * W_c[k]
            s2 += rk * W_c_dot[k]
        Wc_b[j] = s1
        Wcd_b[j] = s2
        e_W[j] = W[j] - s1
    h0, h1, h2 = J[0] * W[0], J[1] * W[1], J[2] * W[2]
    g0 = W[1] * h2 - W[2] * h1                   # Omega x J Omega
    g1 = W[2] * h0 - W[0] * h2
    g2 = W[0] * h1 - W[1] * h0
    x0 = W[1] * Wc_b[2] - W[2] * Wc_b[1] - Wcd_b[0]   # [Omega]x R^T R_c Omega_c - R^T R_c Omega_c'
    x1 = W[2] * Wc_b[0] - W[0] * Wc_b[2] - Wcd_b[1]
    x2 = W[0] * Wc_b[1] - W[1] * Wc_b[0] - Wcd_b[2]
    M[0] = -kR * e_R[0] - kW * e_W[0] + g0 - J[0] * x0
    M[1] = -kR * e_R[1] - kW * e_W[1] + g1 - J[1] * x1
    M[2] = -kR * e_R[2] - kW * e_W[2] + g2 - J[2] * x2


# ============================================================================ kernel contract
#: the kernel's inputs, in the order that numbers them in its status codes (1 + position).
#: Three arrays, so they are the kernel's own named arguments rather than a NamedTuple:
#: numba types a NamedTuple on its slow path (~0.45 us a call more than three arrays,
#: docs/performance.md section 7), a fifth of this small kernel's call
AttitudeArg = IntEnum("AttitudeArg", ("R", "W", "u"))
INPUT_NAMES = ("R_i", "W_i", "u_i")

def constants_record(c: ControllerParams, J: np.ndarray) -> np.ndarray:
    """What stays fixed over a run for one vehicle, generated from the parameters
    (sanm_common.records.record_of): every numeric field of ``controller`` under its own
    name (kR [N m], kOmega [N m s], b1d the desired heading [-, inertial], u_min [N], ...),
    then the derived ones: ``J`` this vehicle's J_i (principal) [kg m^2], ``ff_on``
    (attitude_feedforward == 'filtered'), Ad, Bd the low-pass at the current dt."""
    return _rec.record_of(_rec.params_fields(c) + [
        ("J", J), ("ff_on", c.attitude_feedforward == "filtered"), ("Ad", np.zeros((2, 2))), ("Bd", np.zeros(2))])


MEMORY = np.dtype([("has_prev", "i8"),
                   ("Rc_prev", "f8", (3, 3)),                   # R_ic of the last period
                   ("Wc_f", "f8", (3,)), ("Wc_fd", "f8", (3,))])  # feedforward filter (y, y')
OUTPUTS = np.dtype([("f", "f8"), ("M", "f8", (3,)), ("R_c", "f8", (3, 3)), ("W_c", "f8", (3,)),
                    ("W_c_dot", "f8", (3,)), ("e_R", "f8", (3,)), ("e_W", "f8", (3,)),
                    ("b3_hold", "f8"), ("heading_fallback", "f8")])


@njit
def _attitude_step(dt, R, W, u, constants, memory, outputs):
    """One period [dt s] for one vehicle: R (3,3) R_i body -> inertial, W (3,) Omega_i
    [rad/s, body], u (3,) u_i [N, inertial]; the rest records of constants_record / MEMORY /
    OUTPUTS. Returns 0, or a status code (AttitudeArg) with nothing written."""
    A = AttitudeArg
    st = check_rotation(R, A.R) or check_finite(W, A.W) or check_finite(u, A.u)
    if st != 0:
        return st
    c, m, o = constants[0], memory[0], outputs[0]
    R_c, W_c, W_cd = o.R_c, o.W_c, o.W_c_dot
    held, fb = commanded_attitude_to(u, c.b1d, c.u_min, R, m.Rc_prev, m.has_prev, R_c)
    if c.ff_on:
        raw = so3_rate(m.Rc_prev, R_c, dt) if m.has_prev else np.zeros(3)
        lowpass_step(c.Ad, c.Bd, m.Wc_f, m.Wc_fd, raw)
        W_c[:] = m.Wc_f
        W_cd[:] = m.Wc_fd
    else:
        W_c[:] = 0.0
        W_cd[:] = 0.0
    attitude_moment_to(R, W, R_c, W_c, W_cd, c.J, c.kR, c.kOmega, o.e_R, o.e_W, o.M)
    # f = u . R e3
    o.f = u[0] * R[0, 2] + u[1] * R[1, 2] + u[2] * R[2, 2]
    o.b3_hold = 1.0 if held else 0.0
    o.heading_fallback = 1.0 if fb else 0.0
    for r in range(3):
        for k in range(3):
            m.Rc_prev[r, k] = R_c[r, k]
    m.has_prev = 1
    return 0



# ============================================================================ the node's step
#: the command floats of one step, in sanm_msgs/QuadrotorCommand's order (thrust, moment,
#: attitude_command, omega_command, e_r, e_omega): f [N], M (3,) [N m, body], q_c (4,)
#: R_ic as [x, y, z, w], W_c (3,) [rad/s], e_R (3,) [-], e_W (3,) [rad/s, body]
COMMAND = (("f", 1), ("M", 3), ("q_c", 4), ("W_c", 3), ("e_R", 3), ("e_W", 3))
COMMAND_SIZE = sum(k for _, k in COMMAND)
#: where each of them starts in the command's floats (compile-time constants of the kernel)
_AT_F, _AT_M, _AT_QC, _AT_WC, _AT_ER, _AT_EW = (sum(k for _, k in COMMAND[:j]) for j in range(len(COMMAND)))
#: status codes of the node's input policy, checked before anything else (negative: they
#: are not an input's ``10 * (index + 1) + reason``)
Q_NOT_UNIT, U_BEYOND_MAX = -1, -2
#: who is named in a reject: the quaternion, the cable setpoint, the thrust bound
LABELS = ("q_i", "u_i", "max_thrust")


@njit
def _command_step(dt, q, W, u, quat_tol, max_thrust, cmd, constants, memory, outputs):
    """The attitude node's whole step in one call (the fast path of
    :meth:`AttitudeController.command`; its readable twin is quat_to_rot -> update ->
    rot_to_quat, tests/sanm_payload_controller/test_ctrl_attitude_control.py).

    q (4,) R_i as a quaternion [x, y, z, w] (unit to quat_tol), W (3,) Omega_i [rad/s,
    body], u (3,) u_i [N, inertial] (||u|| <= max_thrust [N]); writes the COMMAND floats
    into cmd (COMMAND_SIZE,). Returns 0, Q_NOT_UNIT, U_BEYOND_MAX or _attitude_step's
    status, with nothing written unless 0."""
    nq = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not abs(nq - 1.0) <= quat_tol:              # (NaN fails too)
        return Q_NOT_UNIT
    if math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) > max_thrust:
        return U_BEYOND_MAX
    R = np.empty((3, 3))
    quat_to_rot_to(q, R)
    st = _attitude_step(dt, R, W, u, constants, memory, outputs)
    if st != 0:
        return st
    o = outputs[0]
    cmd[_AT_F] = o.f
    x, y, z, w = rot_to_quat_of(o.R_c)
    cmd[_AT_QC], cmd[_AT_QC + 1], cmd[_AT_QC + 2], cmd[_AT_QC + 3] = x, y, z, w
    for k in range(3):
        cmd[_AT_M + k] = o.M[k]
        cmd[_AT_WC + k] = o.W_c[k]
        cmd[_AT_ER + k] = o.e_R[k]
        cmd[_AT_EW + k] = o.e_W[k]
    return 0


@njit
def _command_wire(dt, odom, odom_at, setpoint, setpoint_at, command, command_at, quat_tol, max_thrust,
                  constants, memory, outputs):
    """:func:`_command_step` on the messages' bytes (the attitude node's step from its two
    inputs to its command, :meth:`AttitudeController.command_wire`).

    odom, setpoint, command: the float64 views of the three CDR buffers (element m at byte
    4 + 8m, sanm_common.wire.Incoming.view); odom_at (7,) the elements of q_i [x, y, z, w]
    then Omega_i [rad/s, body] in odom, setpoint_at (3,) those of u_i [N, inertial],
    command_at (COMMAND_SIZE,) those of the command's floats in COMMAND order. Returns
    _command_step's status; the command is written only on 0."""
    q = np.empty(4)
    W = np.empty(3)
    u = np.empty(3)
    cmd = np.empty(COMMAND_SIZE)
    for k in range(4):
        q[k] = odom[odom_at[k]]
    for k in range(3):
        W[k] = odom[odom_at[4 + k]]
        u[k] = setpoint[setpoint_at[k]]
    st = _command_step(dt, q, W, u, quat_tol, max_thrust, cmd, constants, memory, outputs)
    if st == 0:
        for k in range(COMMAND_SIZE):
            command[command_at[k]] = cmd[k]
    return st


class AttitudeController(KernelController):
    """Geometric attitude controller of quadrotor ``vehicle_id`` (paper Sec. 3.7).

    ``AttitudeController(params, vehicle_id)``; params: ControllerParams, Params or
    the nested dict (uses J_ref[vehicle_id], kR, kOmega, b1d, attitude filter settings).

    ``update(t, dt, R_i, W_i, u_i) -> dict``
        R_i (3,3) body -> inertial; W_i (3,) Omega_i [rad/s, body]; u_i (3,) [N, inertial]
        returns f (float) [N], M (3,) [N m, body], R_c (3,3) R_ic, W_c (3,) Omega_ic
        [rad/s], W_c_dot (3,) Omega_ic' [rad/s^2] (R_ic frame), e_R (3,) [-],
        e_W (3,) [rad/s] (body), b3_hold (bool), heading_fallback (bool).

    Raises InputRejected (state untouched) for NaN/inf, wrong shapes, non-rotation R_i.
    """

    def __init__(self, params: ControllerParams | Mapping, vehicle_id: int) -> None:
        c = as_controller_params(params)
        if isinstance(vehicle_id, bool) or not isinstance(vehicle_id, (int, np.integer)) \
                or not 0 <= vehicle_id < c.n:
            raise ConfigError(f"vehicle_id must be an integer in 0..{c.n - 1}, got {vehicle_id!r}")
        self.params = c
        self.vehicle_id = int(vehicle_id)
        self.J = np.ascontiguousarray(c.J_ref[self.vehicle_id])
        self._lp = LowPassCoefficients(c.attitude_ff_hz, c.attitude_ff_zeta)
        self.constants = constants_record(c, self.J)
        self._coef_of = None          # the Ad object the constants hold
        self._out_dtype = OUTPUTS
        self.reset()

    def reset(self) -> None:
        """Forget the previous R_ic and the feedforward filter."""
        self.memory = _rec.record(MEMORY)
        self.memory["Rc_prev"] = np.eye(3)
        self.steps = 0



    def warm_up(self) -> None:
        """Compile / load the kernels the ROS-free loop (update) and the node (command_wire)
        call, with two dummy steps each, then :meth:`reset`."""
        for k in range(2):
            self.update(k * 0.0025, 0.0025, np.eye(3), np.zeros(3), np.array([0.0, 0.0, 10.0]))
            # (read-only inputs and indices, as views of received bytes are: numba types them apart)
            odom, sp, at7, at3, at_c = (_in.readonly(np.array(a, dtype=d)) for a, d in (
                ([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], np.float64), ([0.0, 0.0, 10.0], np.float64),
                (range(7), np.intp), (range(3), np.intp), (range(COMMAND_SIZE), np.intp)))
            self.command_wire(k * 0.0025, 0.0025, odom, at7, sp, at3, np.zeros(COMMAND_SIZE), at_c, 1e-6, 100.0)
        self.reset()

    def update(self, t: float, dt: float, R_i, W_i, u_i) -> dict:
        """One control period (see the class docstring); returns the output dict."""
        self.step(t, dt, R_i, W_i, u_i)
        out = self.output_views()
        out["f"] = float(out["f"])
        out["b3_hold"], out["heading_fallback"] = bool(out["b3_hold"]), bool(out["heading_fallback"])
        return out

    def step(self, t: float, dt: float, R_i, W_i, u_i) -> None:
        """:meth:`update` without building the output dict: the outputs are in
        ``self.outputs`` (a record of OUTPUTS), flat in ``self.packed`` (:meth:`packed_index`)."""
        _in.scalar(t, "t")
        dt = _in.scalar(dt, "dt", positive=True)
        R = _in.array(R_i, (3, 3), "R_i")
        W = _in.array(W_i, (3,), "W_i")
        u = _in.array(u_i, (3,), "u_i")
        self._filter_at(dt)
        self._run(_attitude_step, (dt, R, W, u), INPUT_NAMES)

    def _filter_at(self, dt: float) -> None:
        Ad, Bd = self._lp.get(dt)
        if Ad is not self._coef_of:                   # dt changed
            self.constants["Ad"], self.constants["Bd"] = Ad, Bd
            self._coef_of = Ad

    def command(self, t: float, dt: float, q_i, W_i, u_i, cmd: np.ndarray,
                quat_tol: float, max_thrust: float = math.inf, labels: tuple = LABELS) -> None:
        """The attitude node's step, one compiled call: the attitude as a quaternion
        q_i (4,) [x, y, z, w], required unit to ``quat_tol``, and ||u_i|| <= ``max_thrust``
        [N] (the node's input policy), then :meth:`step`; the command's floats go into
        ``cmd`` (COMMAND_SIZE,) in COMMAND order. Raises InputRejected (state untouched)
        as :meth:`step` does, or naming ``labels`` (quaternion, setpoint, bound)."""
        _in.scalar(t, "t")
        dt = _in.scalar(dt, "dt", positive=True)
        q = _in.array(q_i, (4,), labels[0])
        W = _in.array(W_i, (3,), "W_i")
        u = _in.array(u_i, (3,), labels[1])
        self._filter_at(dt)
        self._run(_command_step, (dt, q, W, u, quat_tol, max_thrust, cmd), INPUT_NAMES,
                  lambda st, names: _command_reject(st, names, q, u, quat_tol, max_thrust, labels))

    def command_wire(self, t: float, dt: float, odom, odom_at, setpoint, setpoint_at, command, command_at,
                     quat_tol: float, max_thrust: float = math.inf, labels: tuple = LABELS) -> None:
        """:meth:`command` on the messages' bytes, one compiled call (:func:`_command_wire`,
        which documents the arguments): q_i and Omega_i are read from the odometry's float64
        view, u_i from the setpoint's, and the command's floats are written into
        ``command``, the float64 view of the outgoing buffer. The same checks and rejects
        as :meth:`command` (nothing written on a reject)."""
        _in.scalar(t, "t")
        dt = _in.scalar(dt, "dt", positive=True)
        if odom_at.shape != (7,) or setpoint_at.shape != (3,) or command_at.shape != (COMMAND_SIZE,):
            raise ValueError(f"command_wire: index shapes {odom_at.shape}, {setpoint_at.shape}, "
                             f"{command_at.shape}; expected (7,), (3,), ({COMMAND_SIZE},)")
        self._filter_at(dt)
        self._run(_command_wire, (dt, odom, odom_at, setpoint, setpoint_at, command, command_at, quat_tol,
                                  max_thrust), INPUT_NAMES,
                  lambda st, names: _command_reject(st, names, odom[odom_at[:4]], setpoint[setpoint_at],
                                                    quat_tol, max_thrust, labels))


def _command_reject(st: int, names: tuple, q, u, quat_tol: float, max_thrust: float,
                    labels: tuple) -> InputRejected:
    if st == Q_NOT_UNIT:
        return _in.not_unit_quaternion(q, labels[0], quat_tol)
    if st == U_BEYOND_MAX:
        return InputRejected(f"{labels[1]} |u| = {float(np.sqrt(np.dot(u, u))):.4g} N beyond "
                             f"{labels[2]} {max_thrust:g} N")
    return _in.reject(st, names)
