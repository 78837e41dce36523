"""The plant node's per-step messages filled in one compiled call: /system_state, each
/quad<i>/odom and /disturbances (floats and stamps), plus the work arrays the decimated
views read (rotations, quaternions, the source vector). The readable twin is
:meth:`cable_sim.step_messages.StepMessages.fill_readable` (numpy gathers and
``sanm_common.cdr`` accessors); tests/cable_sim/test_step_messages.py holds the two
byte for byte.

Every float goes out from one source vector ``src = [y | T | xq | vq | quaternions of
R0, R_1..n | body velocities of payload, 1..n | T_min | d | impulses]`` (step_messages'
layout) by index arrays made once; the integer leaves (stamps, step, flags) by the
layouts' plans (sanm_common.cdr.Scalars.int_plan, sanm_common.wire_kernels.put_ints).
Units as in the messages: [m], [m/s], [rad/s] (odometry twists in the child's body
frame), [N], [N s].
"""
from __future__ import annotations

import numpy as np

from sanm_common.so3 import rot_to_quat_of
from sanm_common.wire_kernels import plan_fits, put_ints

from ._jit import njit


@njit
def fill_step(plant, ints, work, state_msg, odom_msgs, dist_msg) -> bool:
    """One step's messages. ``plant`` (y, R_ix, vq, T, xq, tmin, d, imp, dist): y the flat
    state (cable_sim.state), R_ix (9n,) the elements of R_1..n in it, vq (n,3) [m/s] the
    quadrotors' velocities, T (n,) [N] tensions, xq (n,3) [m] positions, tmin [N] the
    step's least tension, d (n,) [m] cable lengths, imp (n,) [N s] impulses, dist the
    /disturbances floats in their order; ``ints`` (4 + n,) int64: sec, nanosec, step,
    slack, taut_1..n. ``work`` (rots, quats, vb, src), written: rots (n+1,3,3) R0, R_i;
    quats (n+1,4) [x, y, z, w]; vb (n+1,3) body velocities; src the source vector. The
    messages (sanm_common.wire_kernels.Scatter tuples): /system_state ``state_msg``
    (out[at[k]] = src[src_ix[k]]; its plan's leaves sec, nanosec, step, slack, taut_i),
    the n odometries ``odom_msgs`` (out[i][at[i, k]] = src[src_ix[i, k]]; sec, nanosec)
    and /disturbances ``dist_msg`` (out[at[k]] = dist[src_ix[k]]; sec, nanosec, step).
    False (nothing written) when a plan does not fit its bytes."""
    y, R_ix, vq, T, xq, tmin, d, imp, dist = plant
    rots, quats, vb, src = work
    state_out, state_src, state_at, state_u8, state_plan = state_msg
    odom_out, odom_src, odom_at, odom_u8, odom_plan = odom_msgs
    dist_out, dist_src, dist_at, dist_u8, dist_plan = dist_msg
    n = T.shape[0]
    if not (plan_fits(state_u8, state_plan) and plan_fits(dist_u8, dist_plan)):
        return False
    for i in range(n):
        if not plan_fits(odom_u8[i], odom_plan):
            return False
    S = y.shape[0]
    vel = np.empty((n + 1, 3))
    for r in range(3):
        vel[0, r] = y[3 + r]
        for c in range(3):
            rots[0, r, c] = y[6 + 3 * r + c]
    for i in range(n):
        for r in range(3):
            vel[1 + i, r] = vq[i, r]
            for c in range(3):
                rots[1 + i, r, c] = y[R_ix[9 * i + 3 * r + c]]
    for i in range(n + 1):
        quats[i, 0], quats[i, 1], quats[i, 2], quats[i, 3] = rot_to_quat_of(rots[i])
        for c in range(3):          # R^T v: the twist of nav_msgs/Odometry is in the child frame
            vb[i, c] = rots[i, 0, c] * vel[i, 0] + rots[i, 1, c] * vel[i, 1] + rots[i, 2, c] * vel[i, 2]
    src[:S] = y
    p = S
    src[p:p + n] = T
    p += n
    for i in range(n):
        for r in range(3):
            src[p + 3 * i + r] = xq[i, r]
            src[p + 3 * n + 3 * i + r] = vel[1 + i, r]
    p += 6 * n
    for i in range(n + 1):
        for c in range(4):
            src[p + 4 * i + c] = quats[i, c]
    p += 4 * (n + 1)
    for i in range(n + 1):
        for c in range(3):
            src[p + 3 * i + c] = vb[i, c]
    p += 3 * (n + 1)
    src[p] = tmin
    p += 1
    src[p:p + n] = d
    src[p + n:p + 2 * n] = imp
    for k in range(state_at.shape[0]):
        state_out[state_at[k]] = src[state_src[k]]
    put_ints(state_u8, state_plan, ints)
    for i in range(n):
        o = odom_out[i]
        for k in range(odom_at.shape[1]):
            o[odom_at[i, k]] = src[odom_src[i, k]]
        put_ints(odom_u8[i], odom_plan, ints)
    for k in range(dist_at.shape[0]):
        dist_out[dist_at[k]] = dist[dist_src[k]]
    put_ints(dist_u8, dist_plan, ints)
    return True
