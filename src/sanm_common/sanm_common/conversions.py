"""sanm_msgs / geometry_msgs <-> numpy arrays.

The nodes call these and nothing else to cross the message boundary, so
units and frames stay those documented in the .msg files. Readers
(``arr``, ``rot``, ``state_from_msg``...) and the in-place fillers
(``set_*``, ``fill_state``) take rclpy messages and the rosbags message
objects of :mod:`sanm_common.wire` alike (same field names).
State dict keys
state dict keys (see :func:`state_from_msg`):
  t [s], step, x0 (3,) [m, ENU], v0 (3,) [m/s, ENU], R0 (3,3) body->ENU,
  W0 (3,) [rad/s, payload body], q (n,3) [-, ENU], w (n,3) [rad/s, ENU],
  T (n,) [N], xq (n,3) [m, ENU], vq (n,3) [m/s, ENU], R (n,3,3), W (n,3) [rad/s, body];
  optional (to a message; defaults: taut, 0, 0): taut (n,) bool, length (n,) d_i [m],
  impulse (n,) [N s] (CableState).
"""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3

from sanm_msgs.msg import CableState, QuadrotorState, SystemState

from .so3 import quat_to_rot, rot_to_quat


def stamp(t: float) -> Time:
    """Simulation time [s] -> builtin_interfaces/Time (exact for k*dt grids to 1 ns)."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def to_sec(tm: Time) -> float:
    return tm.sec + tm.nanosec * 1e-9


def vec(v) -> Vector3:
    x, y, z = np.asarray(v, dtype=float).tolist()
    return Vector3(x=x, y=y, z=z)


def point(v) -> Point:
    return Point(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def quat(R: np.ndarray) -> Quaternion:
    q = rot_to_quat(R)
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def arr(v) -> np.ndarray:
    """Vector3 / Point -> (3,)."""
    return np.array([v.x, v.y, v.z])


def arrs(vs) -> np.ndarray:
    """Sequence of Vector3 -> (n,3)."""
    return np.array([[v.x, v.y, v.z] for v in vs], dtype=float).reshape(-1, 3)


def vecs(a: np.ndarray) -> list[Vector3]:
    """(n,3) -> list of Vector3 (one tolist() instead of 3n float() calls)."""
    return [Vector3(x=x, y=y, z=z) for x, y, z in np.asarray(a, dtype=float).tolist()]


def rot(q: Quaternion) -> np.ndarray:
    return quat_to_rot(np.array([q.x, q.y, q.z, q.w]))


def pose(x, R) -> Pose:
    return Pose(position=point(x), orientation=quat(R))


def fill_odometry(m, x, R, v, W) -> None:
    """Fill a nav_msgs/Odometry in place as the plant publishes it (REP 103/105):
    pose in the world frame (x [m, ENU], R body->ENU), twist in the body frame
    (linear R^T v [m/s, body] from the ENU velocity v, angular W [rad/s, body])."""
    set_vec(m.pose.pose.position, x)
    set_quat(m.pose.pose.orientation, R)
    set_vec(m.twist.twist.linear, np.asarray(R).T @ np.asarray(v, dtype=float))
    set_vec(m.twist.twist.angular, W)


def set_stamp(tm, t: float) -> None:
    """Fill a builtin_interfaces/Time in place from simulation time [s]."""
    ns = int(round(t * 1e9))
    tm.sec, tm.nanosec = ns // 1_000_000_000, ns % 1_000_000_000


def copy_stamp(dst, src) -> None:
    """Copy a Time (sec, nanosec) in place."""
    dst.sec, dst.nanosec = src.sec, src.nanosec


def set_vec(v, a) -> None:
    """Fill a Vector3 / Point in place from (3,)."""
    v.x, v.y, v.z = np.asarray(a, dtype=float).tolist()


def set_vecs(vs, a) -> None:
    """Fill a sequence of n Vector3 in place from (n,3)."""
    for v, (x, y, z) in zip(vs, np.asarray(a, dtype=float).tolist()):
        v.x, v.y, v.z = x, y, z


def set_quat(q, R: np.ndarray) -> None:
    """Fill a Quaternion in place from a rotation matrix."""
    q.x, q.y, q.z, q.w = rot_to_quat(R).tolist()


def state_prototype(n: int) -> SystemState:
    """An rclpy SystemState with n cables and n quadrotors (vehicle ids 1..n, as on every other topic)."""
    return SystemState(cables=[CableState() for _ in range(n)],
                       quadrotors=[QuadrotorState(vehicle_id=i + 1) for i in range(n)])


def fill_state(m, s: dict, frame_id: str = "world"):
    """Fill a SystemState with n cables/quadrotors in place from a plant
    state dict (see module docstring for keys); returns ``m``."""
    set_stamp(m.header.stamp, s["t"])
    m.header.frame_id = frame_id
    m.step = int(s["step"])
    set_vec(m.payload_pose.position, s["x0"])
    set_quat(m.payload_pose.orientation, s["R0"])
    set_vec(m.payload_twist.linear, s["v0"])
    set_vec(m.payload_twist.angular, s["W0"])
    T = np.asarray(s["T"], dtype=float)
    n = len(T)
    taut = np.asarray(s.get("taut", np.ones(n, dtype=bool)), dtype=bool).tolist()
    length = np.asarray(s.get("length", np.zeros(n)), dtype=float).tolist()
    impulse = np.asarray(s.get("impulse", np.zeros(n)), dtype=float).tolist()
    for c, q, w, Ti, ti, di, pi in zip(m.cables, np.asarray(s["q"]).tolist(), np.asarray(s["w"]).tolist(),
                                       T.tolist(), taut, length, impulse):
        (c.q.x, c.q.y, c.q.z), (c.omega.x, c.omega.y, c.omega.z), c.tension = q, w, Ti
        c.taut, c.length, c.impulse = ti, di, pi
    for i, qd in enumerate(m.quadrotors):
        set_vec(qd.position, s["xq"][i])
        set_vec(qd.velocity, s["vq"][i])
        set_quat(qd.orientation, s["R"][i])
        set_vec(qd.angular_velocity, s["W"][i])
    m.min_tension = float(np.min(T)) if len(T) else 0.0
    m.slack = not all(taut)
    return m


def state_to_msg(s: dict, frame_id: str = "world") -> SystemState:
    """Plant state dict -> a new rclpy SystemState (see module docstring for keys)."""
    return fill_state(state_prototype(len(s["q"])), s, frame_id)


def state_from_msg(m: SystemState, quadrotors: bool = True) -> dict:
    """SystemState -> state dict (see module docstring); ``quadrotors=False``
    skips xq, vq, R, W (the payload and cable controllers do not use them)."""
    s = {
        "t": to_sec(m.header.stamp),
        "step": int(m.step),
        "x0": arr(m.payload_pose.position),
        "R0": rot(m.payload_pose.orientation),
        "v0": arr(m.payload_twist.linear),
        "W0": arr(m.payload_twist.angular),
        "q": arrs([c.q for c in m.cables]),
        "w": arrs([c.omega for c in m.cables]),
        "T": np.array([c.tension for c in m.cables]),
        "taut": np.array([bool(c.taut) for c in m.cables]),
        "length": np.array([c.length for c in m.cables]),
        "impulse": np.array([c.impulse for c in m.cables]),
    }
    if quadrotors:
        s["xq"] = arrs([qd.position for qd in m.quadrotors])
        s["vq"] = arrs([qd.velocity for qd in m.quadrotors])
        s["R"] = np.array([rot(qd.orientation) for qd in m.quadrotors]).reshape(-1, 3, 3)
        s["W"] = arrs([qd.angular_velocity for qd in m.quadrotors])
    return s


def all_finite(*arrays) -> bool:
    return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)
