"""The ROS-free loop's control periods in one compiled call (issue 25 item 1).

:meth:`sanm_bringup.analysis.numpy_loop.NumpyLoop.run` takes this path when it covers
the run (:func:`fallback_reason` is ``""``, ``NumpyLoop.path == "compiled"``), else
its readable Python loop, which stays the definition: tests/sanm_bringup/
test_loop_kernel.py holds the two equal (every trace array, the ending, the plant's and
the controllers' states). One call of :func:`run_periods` steps a block of control
periods (up to the plant's disturbance schedule's block, 100 periods) and writes each
period's trace row into preallocated arrays; per period, in NumpyLoop.step's order:

* the state the ground station sees (ideal uplink: the plant's flat state) and the
  reference at t = k dt (sanm_common.reference.reference_to),
* the payload, cable and n attitude controllers' fused kernels on their own records
  (the controller objects' constants and memory: their state is the run's),
* the command hold (cable_sim.period_kernel.hold_commands: CommandHold's check),
* the plant's period when every cable is taut (cable_sim.period_kernel.taut_period:
  Plant.step's all-taut path and Plant.outputs' evaluation, the disturbances from the
  plant's own schedule table),
* the trace row (NumpyLoop.record), the divergence bound and the run's limits
  (cable_sim.period_kernel.limit_hit: LimitMonitor.check).

It returns to Python (:class:`Status`) for what it does not do itself, each time with
nothing of the part it hands over done: a period that starts with a slack cable, or
whose reference refuses (the whole period in Python); a period in which a cable's mode
changes or the state stops being finite (its plant step and the rest in Python: the
hybrid event location); a controller's reject, the run's end (diverged or a limit; the
lines are Python's) and a rejected command when someone listens to the hold's warnings.

Not covered at all (NumpyLoop.run's Python loop, :func:`fallback_reason` says which): a
radio link that is not ideal (its channels' queues and draws are Python objects), the
ground station's prediction, an actuator delay, controller, plant, command-hold or
limit-monitor classes other than the shipped ones (plug-ins), a limit monitor with a
position bound, a NumpyLoop subclass that changes a period (:data:`PERIOD_METHODS`), a
reference without a compiled twin, numba disabled. After a run the loop's objects hold
the run's state (plant, hold, limits, controllers' memory and step counts, k, the cable
errors, ``errors`` and ``applied_f``); the controllers' ``outputs`` are those of the last
period Python took, if any.

Units and frames as in NumpyLoop: t [s], dt [s] the control period, e_x [m, inertial],
e_R [-, payload body], tensions [N], thrusts [N].
"""
from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np

from cable_sim.limits import LimitMonitor
from cable_sim.period_kernel import HoldArrays, hold_commands, limit_hit, taut_period
from cable_sim.plant import Plant
from cable_sim.scheduler import CommandHold, _ignore
from cable_sim.state import OR0, OV0, OW0, OX0, vehicle_offsets
from sanm_common import records
from sanm_common.jit import COMPILED
from sanm_common.reference import reference_to
from sanm_payload_controller import _inputs, attitude_control, cable_control, payload_control
from sanm_payload_controller.attitude_control import AttitudeController, _attitude_step
from sanm_payload_controller.cable_control import CableController, CableInputs, _cable_step
from sanm_payload_controller.payload_control import PayloadController, PayloadInputs, _payload_step

from ._jit import njit
from .numpy_loop import Ending, NumpyLoop, Trace


class Status(IntEnum):
    """Why :func:`run_periods` returned (``io[IO_STATUS]``), with io[IO_K] the next period to
    run (k: the period it stopped in)."""
    DONE = 0        # every period of the block ran (io[IO_K] = k1)
    WHOLE = 1       # period k = io[IO_K] not started: a cable is slack, or the reference refused
    PLANT = 2       # period k = io[IO_K]: its controllers and hold ran, its plant step did not
                    # (a cable event, a non-finite state)
    REJECTED = 3    # a controller rejected its input in period k = io[IO_K] (io[IO_WHICH]: 0 payload,
                    # 1 cable, 2 + i attitude i; io[IO_CODE] its status)
    DIVERGED = 4    # period k = io[IO_K] - 1 ran; ||e_x|| passed stop_err
    LIMIT = 5       # period k = io[IO_K] - 1 ran; a limit of the run was passed
    HELD = 6        # period k = io[IO_K] - 1 ran; a command was rejected and the hold's warnings are listened to


#: the slots of the int64 ``io`` array
IO_STATUS, IO_K, IO_WHICH, IO_CODE, IO_HAS_CABLE, IO_REJECTED, IO_BASE, IO_ROWS = range(8)
IO_SIZE = 8

#: the run's constants (units: [s], [N], [N m], [m])
LOOP_FIELDS = ("dt", "h", "nsub", "stop_err", "max_thrust", "max_moment", "thrust_range", "accel_command",
               "stop_on_reject")


class Controllers(NamedTuple):
    """The controllers' records (their own constants and memory; outputs: the loop's), the
    cable errors of the last period (the payload controller's next input) and the kernel
    calls that succeeded (``counts`` (2 + n,): payload, cable, then each vehicle)."""
    pay_c: np.ndarray
    pay_m: np.ndarray
    pay_o: np.ndarray
    cab_c: np.ndarray
    cab_m: np.ndarray
    cab_o: np.ndarray
    att_c: tuple            # n records (one per vehicle)
    att_m: tuple
    att_o: np.ndarray
    e_q_prev: np.ndarray    # (n, 3) [-]
    e_w_prev: np.ndarray    # (n, 3) [rad/s]
    counts: np.ndarray


class TraceArrays(NamedTuple):
    """NumpyLoop's trace (:class:`~sanm_bringup.analysis.numpy_loop.Trace`'s fields) as
    preallocated arrays, one row per period."""
    t: np.ndarray           # (N,) [s]
    e_x: np.ndarray         # (N, 3) [m]
    e_R: np.ndarray         # (N, 3) [-]
    e_q: np.ndarray         # (N, n) ||e_qi|| [-]
    min_T: np.ndarray       # (N,) [N]
    m0_hat: np.ndarray      # (N, 3) [kg]
    J0_hat: np.ndarray      # (N, 3) [kg m^2]
    taut: np.ndarray        # (N, n) bool
    length: np.ndarray      # (N, n) [m]
    tension: np.ndarray     # (N, n) [N]

    @classmethod
    def empty(cls, rows: int, n: int) -> "TraceArrays":
        v3, vn = (rows, 3), (rows, n)
        return cls(np.empty(rows), np.empty(v3), np.empty(v3), np.empty(vn), np.empty(rows), np.empty(v3),
                   np.empty(v3), np.empty(vn, dtype=bool), np.empty(vn), np.empty(vn))

    def put(self, r: int, row: dict) -> None:
        """Row ``r`` from a one-row trace's lists (a period the Python loop took)."""
        for name, a in zip(self._fields, self):
            a[r] = row[name][0]


class Disturbances(NamedTuple):
    """The plant's disturbance table of a block (Plant.period_tables): period j's rows at
    (j - first) * stride (stride 0: one zero table)."""
    table: np.ndarray
    first: int
    stride: int


@njit
def _state_to(y, n, x0, v0, R0, W0, q, w):
    """The payload's and cables' state of the flat state y (cable_sim.state) into the arrays."""
    oq, ow, _, _, _, _ = vehicle_offsets(n)
    for j in range(3):
        x0[j] = y[OX0 + j]
        v0[j] = y[OV0 + j]
        W0[j] = y[OW0 + j]
        for r in range(3):
            R0[j, r] = y[OR0 + 3 * j + r]
    for i in range(n):
        for j in range(3):
            q[i, j] = y[oq + 3 * i + j]
            w[i, j] = y[ow + 3 * i + j]


@njit
def _record_to(trace, r, t, po, co, tmin, p):
    """NumpyLoop.record of the period just integrated into row r of ``trace``."""
    n = co.e_q.shape[0]
    T = p.deriv[0].tension
    trace.t[r] = t
    for j in range(3):
        trace.e_x[r, j] = po.e_x[j]
        trace.e_R[r, j] = po.e_R[j]
        trace.m0_hat[r, j] = po.m0_hat[j]
        trace.J0_hat[r, j] = po.J0_hat[j]
    for i in range(n):
        e = co.e_q[i]
        trace.e_q[r, i] = np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        trace.taut[r, i] = True
        trace.length[r, i] = p.l[i]
        trace.tension[r, i] = T[i]
        tmin = min(tmin, T[i])
    trace.min_T[r] = tmin


@njit
def _controllers(c, ctl, inputs, f_new, M_new, io):
    """The payload, cable and attitude controllers of a period (NumpyLoop.control over an
    ideal link): their commands into f_new (n,) [N], M_new (n, 3) [N m]. Returns
    False (io says which rejected) or True. ``inputs``: the state arrays (x0, v0, R0, W0,
    q, w, the reference's P, R, W, W_dot, the flat state y)."""
    x0, v0, R0, W0, q, w, P, Rd, Wd, Wdd, y = inputs
    n = q.shape[0]
    dt = c.dt
    pin = PayloadInputs(x0, v0, R0, W0, q, P[0], P[1], P[2], Rd, Wd, Wdd, ctl.e_q_prev, ctl.e_w_prev,
                        io[IO_HAS_CABLE] != 0)
    st = _payload_step(dt, pin, ctl.pay_c, ctl.pay_m, ctl.pay_o)
    if st != 0:
        io[IO_WHICH], io[IO_CODE] = 0, st
        return False
    ctl.counts[0] += 1
    po = ctl.pay_o[0]
    Fd, Md, dxi = po.F_d.copy(), po.M_d.copy(), po.delta_xi.copy()
    if c.accel_command:
        Ux, UR, mh, Jh = po.U_x.copy(), po.U_R.copy(), po.m0_hat.copy(), po.J0_hat.copy()
    else:                                        # (the kernel reads them in 'command' mode only)
        Ux = UR = mh = Jh = np.ones(3)
    st = _cable_step(dt, CableInputs(v0, R0, W0, q, w, Fd, Md, dxi, Ux, UR, mh, Jh), ctl.cab_c, ctl.cab_m,
                     ctl.cab_o)
    if st != 0:
        io[IO_WHICH], io[IO_CODE] = 1, st
        return False
    ctl.counts[1] += 1
    co = ctl.cab_o[0]
    ctl.e_q_prev[:, :] = co.e_q
    ctl.e_w_prev[:, :] = co.e_w
    io[IO_HAS_CABLE] = 1
    _, _, oR, oW, _, _ = vehicle_offsets(n)
    Ri = np.empty((3, 3))
    Wi = np.empty(3)
    for i in range(n):
        for j in range(3):
            Wi[j] = y[oW + 3 * i + j]
            for r in range(3):
                Ri[j, r] = y[oR + 9 * i + 3 * j + r]
        st = _attitude_step(dt, Ri, Wi, co.u[i].copy(), ctl.att_c[i], ctl.att_m[i], ctl.att_o)
        if st != 0:
            io[IO_WHICH], io[IO_CODE] = 2 + i, st
            return False
        ctl.counts[2 + i] += 1
        ao = ctl.att_o[0]
        f_new[i] = ao.f
        for j in range(3):
            M_new[i, j] = ao.M[j]
    return True


@njit
def run_periods(k1, cfg, limits, plant, dist, ref, ctl, hold, out_of_range, trace, io):
    """Control periods io[IO_K] .. k1 - 1 of NumpyLoop.run (module docstring), in place:
    ``cfg`` a record of LOOP_FIELDS, ``limits`` of cable_sim.period_kernel.limit_hit's,
    ``plant`` the plant's arrays (cable_sim.period_kernel.PlantArrays), ``dist`` its
    disturbance table (Disturbances), ``ref`` the reference's record
    (Reference.kernel_constants), ``ctl`` Controllers, ``hold`` the command hold's arrays
    (HoldArrays), ``out_of_range`` (n,) the saturation clocks [s], ``trace`` TraceArrays
    (row k - io[IO_BASE]). Returns with io[IO_STATUS] a :class:`Status` at period
    io[IO_K]; io[IO_ROWS] the trace rows written, io[IO_REJECTED] the commands rejected
    added, io[IO_HAS_CABLE] whether the cable errors hold a period's."""
    c = cfg[0]
    n = hold.f.shape[0]
    y = plant.z
    x0, v0, W0 = np.empty(3), np.empty(3), np.empty(3)
    R0 = np.empty((3, 3))
    q, w = np.empty((n, 3)), np.empty((n, 3))
    P, Rd, Wd, Wdd = np.empty((5, 3)), np.empty((3, 3)), np.empty(3), np.empty(3)
    inputs = (x0, v0, R0, W0, q, w, P, Rd, Wd, Wdd, y)
    rows = c.nsub * plant.constants[0].tab_b.shape[0]
    for k in range(io[IO_K], k1):
        io[IO_K] = k
        for i in range(n):
            hold.flags[i] = 0
            if plant.taut[i] == 0:
                io[IO_STATUS] = Status.WHOLE
                return
        t = k * c.dt
        _state_to(y, n, x0, v0, R0, W0, q, w)
        if reference_to(t, ref, P, Rd, Wd, Wdd) != 0:
            io[IO_STATUS] = Status.WHOLE
            return
        if not _controllers(c, ctl, inputs, hold.f_in, hold.M_in, io):
            io[IO_STATUS] = Status.REJECTED
            return
        io[IO_REJECTED] += hold_commands(k, c.max_thrust, c.max_moment, hold)
        f_held, M_held = hold.f.copy(), hold.M.copy()
        a = (k - dist.first) * dist.stride
        if taut_period(f_held, M_held, dist.table[a:a + rows + 1], c.h, c.nsub, c.thrust_range, plant) != 0:
            io[IO_STATUS] = Status.PLANT
            return
        r = k - io[IO_BASE]
        _record_to(trace, r, t, ctl.pay_o[0], ctl.cab_o[0], plant.state[0].tmin_step, plant)
        io[IO_ROWS] = r + 1
        io[IO_K] = k + 1                         # (period k is done)
        e = trace.e_x[r]
        if not np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) <= c.stop_err:
            io[IO_STATUS] = Status.DIVERGED
            return
        if limit_hit(plant.xq, plant.deriv[0].tension, f_held, c.dt, limits, out_of_range) != 0:
            io[IO_STATUS] = Status.LIMIT
            return
        if c.stop_on_reject and hold.flags.any():
            io[IO_STATUS] = Status.HELD
            return
    io[IO_K] = k1
    io[IO_STATUS] = Status.DONE


# ============================================================================ the Python side
#: the NumpyLoop methods whose work the compiled path does itself (a subclass that changes
#: one of them runs the Python loop)
PERIOD_METHODS = ("step", "control", "record", "checked_step", "ground_station_view", "vehicle_commands",
                  "state_dict", "_integrate", "_checked", "_ending_after")


def fallback_reason(loop) -> str:
    """Why ``loop`` (a NumpyLoop) runs its Python loop rather than this compiled path, or
    "" when this path covers it (module docstring)."""
    if not COMPILED:
        return "numba disabled (NUMBA_DISABLE_JIT)"
    if loop.up is not None or loop.down is not None:
        return "a radio link that is not ideal (link.*)"
    if loop.predictor is not None:
        return "the ground station's prediction (ground_station.prediction)"
    if loop.actuator is not None:
        return "an actuator delay (plant.actuator_delay)"
    kinds = ((loop.pc, PayloadController), (loop.cc, CableController), (loop.plant, Plant),
             (loop.hold, CommandHold), (loop.limits, LimitMonitor), *((a, AttitudeController) for a in loop.ac))
    for obj, cls in kinds:
        if type(obj) is not cls:
            return f"a {type(obj).__name__} for the shipped {cls.__name__}"
    for name in PERIOD_METHODS:
        if getattr(type(loop), name) is not getattr(NumpyLoop, name):
            return f"{type(loop).__name__}, which overrides NumpyLoop.{name}"
    if loop.limits.reference is not None:
        return "a position bound in the limit monitor (LimitMonitor.reference)"
    if loop.ref.kernel_constants() is None:
        return f"the reference {type(loop.ref).__name__}, which has no compiled twin"
    return ""


def loop_record(loop, stop_err: float) -> np.ndarray:
    """The run's constants (LOOP_FIELDS) of ``loop``."""
    p = loop.plant
    return records.record_of([
        ("dt", loop.dt), ("h", p.params.physics_dt), ("nsub", p._nsub), ("stop_err", float(stop_err)),
        ("max_thrust", loop.hold.max_thrust), ("max_moment", loop.hold.max_moment),
        ("thrust_range", np.array(p.params.thrust_range, dtype=float)),
        ("accel_command", loop.cc._accel_command), ("stop_on_reject", loop.hold.warn is not _ignore)])


def limits_record(loop) -> np.ndarray:
    return loop.limits.kernel_record()


class CompiledRun:
    """One NumpyLoop.run on this path: the records it keeps between blocks, the hand-overs
    to the Python loop and the trace (``arrays``). The loop's objects are the state: after
    each block the plant's scalars, the hold's count, the controllers' step counts and the
    loop's k and cable errors are written back, so a period the Python loop takes (or a
    later NumpyLoop.step) goes on from the same state."""

    def __init__(self, loop, steps: int, stop_err: float):
        self.loop, self.stop_err = loop, float(stop_err)
        n = loop.n
        self.cfg, self.limits = loop_record(loop, stop_err), limits_record(loop)
        self.ref = loop.ref.kernel_constants()
        self.trace = TraceArrays.empty(steps, n)
        self.io = np.zeros(IO_SIZE, dtype=np.int64)
        self.io[IO_BASE] = loop.k
        self.k_end = loop.k + steps
        self.pay_o = records.record(loop.pc._out_dtype)
        self.cab_o = records.record(loop.cc._out_dtype)
        self.att_o = records.record(loop.ac[0]._out_dtype)
        self.e_q, self.e_w = np.zeros((n, 3)), np.zeros((n, 3))
        self.counts = np.zeros(2 + n, dtype=np.int64)
        self.flags = np.zeros(n, dtype=np.int64)
        self.f_in, self.M_in = np.zeros(n), np.zeros((n, 3))
        loop.cc._filter_at(loop.dt)
        for a in loop.ac:
            a._filter_at(loop.dt)

    # ------------------------------------------------------------------ state in and out
    def _cable_errors_in(self) -> None:
        ce = self.loop.cable_errors
        self.io[IO_HAS_CABLE] = ce is not None
        if ce is not None:
            self.e_q[:], self.e_w[:] = ce

    def _write_back(self, p, k0: int) -> None:
        """The loop's objects after a block that started at period ``k0`` (class docstring)."""
        loop, io = self.loop, self.io
        loop.plant.end_periods(p)
        if io[IO_K] > k0:                        # compiled periods ran: the last one's errors, command
            r = int(io[IO_ROWS]) - 1
            loop.errors = (self.trace.e_x[r].copy(), self.trace.e_R[r].copy())
            loop.applied_f = loop.hold.f.copy()
        loop.hold.rejected += int(io[IO_REJECTED])
        io[IO_REJECTED] = 0
        for obj, c in zip((loop.pc, loop.cc, *loop.ac), self.counts):
            obj.steps += int(c)
        self.counts[:] = 0
        loop.k = int(io[IO_K])
        if io[IO_HAS_CABLE]:
            loop.cable_errors = (self.e_q.copy(), self.e_w.copy())

    def _controllers(self) -> Controllers:
        loop = self.loop
        return Controllers(loop.pc.constants, loop.pc.memory, self.pay_o, loop.cc.constants, loop.cc.memory,
                           self.cab_o, tuple(a.constants for a in loop.ac), tuple(a.memory for a in loop.ac),
                           self.att_o, self.e_q, self.e_w, self.counts)

    # ------------------------------------------------------------------ the run
    def run(self):
        """The periods up to the run's end; returns the Ending (or None). The trace's rows
        end in ``loop.trace_done`` (NumpyLoop.trace_arrays), ``loop.trace`` empty."""
        loop, io = self.loop, self.io
        if loop.trace.t:                         # the rows before, in order
            loop.trace_done.append(loop.trace.arrays())
        ending = None
        while ending is None and loop.k < self.k_end:
            p = loop.plant.period_arrays()
            if p is None:
                ending = self._python_period(loop.checked_step)
                continue
            table, first, stride, last = loop.plant.period_tables(loop.k)
            self._cable_errors_in()
            io[IO_K] = loop.k
            hold = HoldArrays(loop.hold.f, loop.hold.M, loop.hold.step, self.f_in, self.M_in, self.flags)
            run_periods(min(self.k_end, last), self.cfg, self.limits, p, Disturbances(table, first, stride),
                        self.ref, self._controllers(), hold, loop.limits._out_of_range, self.trace, io)
            self._write_back(p, loop.k)
            ending = self._after(Status(int(io[IO_STATUS])))
        loop.trace = Trace()
        loop.trace_done.append(self.arrays())
        return ending

    def _after(self, status: Status):
        """What the Python loop does after the block returned with ``status``."""
        loop, io = self.loop, self.io
        ran = status in (Status.DIVERGED, Status.LIMIT, Status.HELD)      # (period k ran)
        k = int(io[IO_K]) - ran
        t = k * loop.dt
        if ran or status == Status.PLANT:
            self._warn_held(k)
        if status == Status.DONE:
            return None
        if status == Status.WHOLE:
            return self._python_period(loop.checked_step)
        if status == Status.PLANT:
            po, co = records.views(self.pay_o), records.views(self.cab_o)
            loop.errors = (po["e_x"], po["e_R"])
            return self._python_period(lambda: loop._checked(lambda: loop._integrate(t, po, co), self.stop_err))
        if status == Status.REJECTED:
            which = int(io[IO_WHICH])
            names = (payload_control.INPUT_NAMES, cable_control.INPUT_NAMES)[which] if which < 2 \
                else attitude_control.INPUT_NAMES
            return Ending("rejected", t, str(_inputs.reject(int(io[IO_CODE]), names)))
        if status == Status.HELD:
            return None
        p = loop.plant
        outputs = {"quad_positions": p._xq, "tensions": p._deriv["tension"][0]}
        return loop._ending_after(t, self.trace.e_x[k - int(io[IO_BASE])], outputs, loop.hold.f.copy(),
                                  self.stop_err)

    def _warn_held(self, k: int) -> None:
        """The hold's lines of the commands rejected in period k (CommandHold.accept's)."""
        hold = self.loop.hold
        if not self.cfg["stop_on_reject"][0]:
            return
        for i in np.flatnonzero(self.flags):
            m = {"vehicle_id": i + 1, "thrust": self.f_in[i], "moment": self.M_in[i], "step": k}
            hold.warn(hold.rejected_line(i, m, hold.reason(i, m)))

    def _python_period(self, period):
        """One period of the Python loop (``period()`` returns its Ending or None), its
        trace row moved into the arrays."""
        loop = self.loop
        r = loop.k - int(self.io[IO_BASE])
        loop.python_periods += 1
        loop.trace = Trace()
        ending = period()
        if loop.trace.t:
            self.trace.put(r, loop.trace.__dict__)
            self.io[IO_ROWS] = r + 1
        return ending

    def arrays(self) -> dict:
        """The trace's arrays of the periods run (NumpyLoop.Trace.arrays)."""
        rows = int(self.io[IO_ROWS])
        return {name: a[:rows] for name, a in zip(TraceArrays._fields, self.trace)}
