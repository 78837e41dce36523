"""The shape of every per-step message of the graph: one prototype per topic.

A node's :class:`sanm_common.wire.Outgoing` buffer is made from these once
(sequences of n elements, constant fields such as frame ids and vehicle ids
set), and the bare-bytes copy of the graph (bench/floor.py)
publishes the same shapes, so both carry the same payload sizes. Every
float64[] is non-empty (:mod:`sanm_common.cdr`: an empty one has no portable
layout).
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Vector3, WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from sanm_msgs.msg import (CableSetpoint, CableSetpoints, CableState, Disturbances, PayloadWrenchCommand,
                           QuadrotorCommand, QuadrotorState, SanmDiagnostics, SystemState, VehicleSetpoint)

WORLD = "world"       # header.frame_id of the graph's messages: the inertial ENU frame
PAYLOAD = "payload"   # the payload body frame (/payload/wrench, child of /payload/odom)


def _framed(m, frame_id: str = WORLD):
    """``m`` with header.frame_id set (every stamped message of the graph has one)."""
    m.header.frame_id = frame_id
    return m


def clock() -> Clock:
    return Clock()


def system_state(n: int) -> SystemState:
    return _framed(SystemState(cables=[CableState() for _ in range(n)],
                               quadrotors=[QuadrotorState(vehicle_id=i + 1) for i in range(n)]))


def disturbances(n: int) -> Disturbances:
    return _framed(Disturbances(quad_force=[Vector3() for _ in range(n)],
                                quad_moment=[Vector3() for _ in range(n)]))


def odometry(child_frame_id: str) -> Odometry:
    """/payload/odom (child ``payload``) or /quad<i>/odom (child ``quad<i>``)."""
    return _framed(Odometry(child_frame_id=child_frame_id))


def wrench_command(n: int, sanm_enabled: bool) -> PayloadWrenchCommand:
    return _framed(PayloadWrenchCommand(delta_xi=[Vector3() for _ in range(n)],
                                        sanm_enabled=bool(sanm_enabled)))


def diagnostics(l: int, r_x=(0.0, 0.0, 0.0), r_r=(0.0, 0.0, 0.0)) -> SanmDiagnostics:
    """l neurons per slice: w_x, w_r, h_x, h_r hold 3 l values (row-major (3, l))."""
    z = [0.0] * (3 * l)
    return _framed(SanmDiagnostics(w_x=z, w_r=z, h_x=z, h_r=z, neurons=int(l),
                                   r_x=np.asarray(r_x, dtype=float), r_r=np.asarray(r_r, dtype=float)))


def payload_wrench() -> WrenchStamped:
    return _framed(WrenchStamped(), PAYLOAD)


def cable_setpoint(vehicle_id: int) -> CableSetpoint:
    return _framed(CableSetpoint(vehicle_id=int(vehicle_id)))


def cable_setpoints(n: int) -> CableSetpoints:
    return _framed(CableSetpoints(cables=[cable_setpoint(i + 1) for i in range(n)]))


def vehicle_setpoint(vehicle_id: int) -> VehicleSetpoint:
    """/quad<i>/cable_setpoint: the downlink's u_i (the cable controller's other outputs
    are on /cable_setpoints alone)."""
    return _framed(VehicleSetpoint(vehicle_id=int(vehicle_id)))


def command(vehicle_id: int) -> QuadrotorCommand:
    return _framed(QuadrotorCommand(vehicle_id=int(vehicle_id)))
