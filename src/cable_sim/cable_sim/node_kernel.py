"""The plant node's lockstep step in one compiled call: the n commands' bytes in, the
step's messages' buffers out.

:func:`node_step` is, for a period whose cables are all taut at its start and stay so
(the common case), what the node's readable path does with the same inputs:

1. each vehicle's QuadrotorCommand floats gathered from its bytes (thrust, moment:
   ``sanm_common.wire.Incoming.view``) and offered to the hold
   (:func:`cable_sim.period_kernel.hold_commands`, the twin of
   :meth:`cable_sim.scheduler.CommandHold.accept`);
2. the plant's period with the held commands and its outputs' evaluation
   (:func:`cable_sim.period_kernel.taut_period`, the twin of :meth:`Plant.step` +
   :meth:`Plant.outputs_view`);
3. /system_state, the /quad<i>/odom and /disturbances filled
   (:func:`cable_sim.message_kernel.fill_step`, the twin of
   :meth:`cable_sim.step_messages.StepMessages.fill_readable`);
4. the run's limits (:func:`cable_sim.period_kernel.within_limits`, the twin of
   :meth:`cable_sim.limits.LimitMonitor.readable_check`).

What it leaves to the readable code, by its result: a period with a cable event or a
non-finite state (:data:`EVENT`, :data:`NON_FINITE`: the hold took the commands, the
plant is untouched: Plant.step takes the period), a limit passed (:data:`LIMIT`: the
period and its messages are done, the saturation clocks untouched: the readable check
names it), a message whose bytes the plans do not fit (:data:`NO_FIT`: the period is
done, nothing written: the readable fill writes them), and every line (a rejected
command's warning: ``io[IO_REJECTED]`` of them, flagged in the hold's ``flags``).
tests/cable_sim/test_plant_node_wire.py holds this path byte for byte to the readable
one. Units: f [N], M [N m, body], times [s], positions [m, inertial ENU].
"""
from __future__ import annotations

import numpy as np

from ._jit import njit
from .message_kernel import fill_step
from .period_kernel import (DONE, EVENT, NON_FINITE, HoldArrays, PlantArrays, hold_commands, taut_period,
                            within_limits)
from .state import OV0, OX0

#: :func:`node_step`'s results beyond period_kernel's DONE, EVENT, NON_FINITE
LIMIT, NO_FIT = 3, 4
#: ``io`` (int64) slots: the commands rejected in the step
IO_REJECTED = 0

__all__ = ["node_step", "DONE", "EVENT", "NON_FINITE", "LIMIT", "NO_FIT", "IO_REJECTED"]


@njit
def node_step(commands, hold, period, messages, limits, io) -> int:
    """One lockstep step of the plant node (module docstring).

    ``commands`` (views, at, k, max_thrust, max_moment): views the n commands' float64
    views (UniTuple), at (n, 4) int64 the thrust's and the moment's elements in each, k
    the step they answer (the messages are of step k + 1, the period's end); ``hold`` (cable_sim.period_kernel.HoldArrays) the command hold's arrays;
    ``period`` (p, tab, h, nsub, thrust_range): p the plant's PlantArrays, tab the
    period's disturbance table (its stage rows and its end), h [s], nsub;
    ``messages`` (ints, R_ix, d, imp, dist, work, state_msg, odom_msgs, dist_msg): ints
    (4 + n,) with sec, nanosec of the period's end (and step, slack, taut written here),
    d (n,) the cable lengths and imp (n,) zero impulses of an all-taut plant, dist the
    /disturbances floats of the period's end, then message_kernel.fill_step's work and
    Scatter tuples; ``limits`` (dt, record, out_of_range, bound, ref_c, max_err): as
    period_kernel.within_limits takes them (t and x0 are the plant's after the period);
    ``io`` (1,) int64 out."""
    views, at, k, max_thrust, max_moment = commands
    hold = HoldArrays(*hold)             # (plain tuples in: numba types a NamedTuple argument slowly)
    n = hold.f.shape[0]
    for i in range(n):
        v = views[i]
        hold.f_in[i] = v[at[i, 0]]
        for r in range(3):
            hold.M_in[i, r] = v[at[i, 1 + r]]
    io[IO_REJECTED] = hold_commands(k, max_thrust, max_moment, hold)
    f_held = hold.f.copy()
    p, tab, h, nsub, thrust_range = period
    p = PlantArrays(*p)
    code = taut_period(f_held, hold.M.copy(), tab, h, nsub, thrust_range, p)
    if code != DONE:
        return code
    ints, R_ix, d, imp, dist, work, state_msg, odom_msgs, dist_msg = messages
    T = p.deriv[0].tension
    tnow = np.inf
    for i in range(n):
        tnow = min(tnow, T[i])
    s = p.state[0]
    ints[2] = k + 1
    ints[3] = 0                                   # not slack: every cable taut
    for i in range(n):
        ints[4 + i] = 1
    S = p.z.shape[0] - 6 * n                      # the flat state's length (cable_sim.state)
    y = p.z[:S]
    if not fill_step((y, R_ix, p.vq, T, p.xq, min(s.tmin_step, tnow), d, imp, dist), ints, work,
                     state_msg, odom_msgs, dist_msg):
        return NO_FIT
    dt, rec, out_of_range, bound, ref_c, max_err = limits
    if not within_limits(p.xq, T, f_held, dt, rec, out_of_range, bound, s.t, y[OX0:OV0], ref_c, max_err):
        return LIMIT
    return DONE
