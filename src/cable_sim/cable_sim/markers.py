"""visualization_msgs/MarkerArray of the plant's bodies, for Foxglove's 3D panel
and RViz (display frame ``world``; no tf needed: every marker is in ``world``).

Markers (namespace ``sanm``, ids fixed so each update replaces the last):
* id 0: the payload, a flat cylinder of diameter 2 max|rho_i| at x0, R0;
* id 1: the n cables, one LINE_LIST from each attachment point
  C_i = x0 + R0 rho_i to its quadrotor x_i = C_i - l_i q_i [m, world ENU];
* ids 2..n+1: the quadrotors, spheres at x_i, oriented R_i;
* id n+2: the slack cables, a thinner LINE_LIST in another colour (a cable is drawn in
  id 1 while taut and in id n+2 while slack; in the other list its two points coincide
  at C_i, so both lists keep their fixed size).
Sizes are for display only [m]. :func:`body_markers` builds the message;
:class:`MarkerWriter` refills the fixed-layout bytes of one built once (the
plant node's path: constructing a MarkerArray costs ~0.5 ms).
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from sanm_common import conversions as cv

PAYLOAD_THICKNESS = 0.05     # [m] display
QUAD_DIAMETER = 0.3          # [m] display
CABLE_WIDTH = 0.02           # [m] display
SLACK_CABLE_WIDTH = 0.008    # [m] display
_COLOURS = {"payload": (0.2, 0.4, 0.9, 1.0), "cable": (0.1, 0.1, 0.1, 1.0), "quad": (0.9, 0.3, 0.1, 1.0),
            "slack": (1.0, 0.75, 0.0, 1.0)}


def _cable_points(C, xq, taut):
    """(taut list, slack list), each (2n,3) [m]: cable i's two ends in the list of its mode,
    both at C_i in the other."""
    n = len(C)
    a = np.empty((2 * n, 3))
    b = np.empty((2 * n, 3))
    a[0::2] = b[0::2] = C
    t = np.asarray(taut, dtype=bool)[:, None]
    a[1::2] = np.where(t, xq, C)
    b[1::2] = np.where(t, C, xq)
    return a, b


def _marker(kind: int, mid: int, header, colour) -> Marker:
    m = Marker(ns="sanm", id=mid, type=kind, action=Marker.ADD)
    m.header = header
    m.color.r, m.color.g, m.color.b, m.color.a = colour
    m.pose.orientation.w = 1.0
    return m


def body_markers(header, x0, R0, rho, xq, R, taut=None) -> MarkerArray:
    """Markers for one state: ``x0`` (3,) [m], ``R0`` (3,3) body->world, ``rho``
    (n,3) [m, payload body], ``xq`` (n,3) [m], ``R`` (n,3,3), ``taut`` (n,) bool
    (default: every cable taut)."""
    x0, R0 = np.asarray(x0, dtype=float), np.asarray(R0, dtype=float)
    rho, xq = np.asarray(rho, dtype=float), np.asarray(xq, dtype=float)
    taut = np.ones(len(xq), dtype=bool) if taut is None else taut
    taut_pts, slack_pts = _cable_points(x0 + rho @ R0.T, xq, taut)
    out = MarkerArray()
    p = _marker(Marker.CYLINDER, 0, header, _COLOURS["payload"])
    p.pose = cv.pose(x0, R0)
    d = 2.0 * float(np.max(np.linalg.norm(rho, axis=1)))
    p.scale.x, p.scale.y, p.scale.z = d, d, PAYLOAD_THICKNESS
    out.markers.append(p)
    c = _marker(Marker.LINE_LIST, 1, header, _COLOURS["cable"])
    c.scale.x = CABLE_WIDTH
    c.points = [Point(x=float(a[0]), y=float(a[1]), z=float(a[2])) for a in taut_pts]
    out.markers.append(c)
    for i in range(len(xq)):
        q = _marker(Marker.SPHERE, 2 + i, header, _COLOURS["quad"])
        q.pose = cv.pose(xq[i], R[i])
        q.scale.x = q.scale.y = QUAD_DIAMETER
        q.scale.z = QUAD_DIAMETER / 3.0
        out.markers.append(q)
    c = _marker(Marker.LINE_LIST, 2 + len(xq), header, _COLOURS["slack"])
    c.scale.x = SLACK_CABLE_WIDTH
    c.points = [Point(x=float(a[0]), y=float(a[1]), z=float(a[2])) for a in slack_pts]
    out.markers.append(c)
    return out


class MarkerWriter:
    """The /sanm/markers message of n vehicles as a fixed-layout buffer
    (:mod:`sanm_common.wire`): :meth:`fill` writes the stamps, poses and cable
    points of one state; every other field stays as :func:`body_markers` made it."""

    def __init__(self, out, rho) -> None:
        """``out``: the :class:`sanm_common.wire.Outgoing` made from :func:`prototype`;
        ``rho`` (n,3) [m, payload body]."""
        self.out, self.rho = out, np.asarray(rho, dtype=float)
        n = len(self.rho)
        m = n + 3
        lay = out.layout
        self.f = lay.floats(payload="markers[0].pose", points="markers[1].points[*]",
                            quads="markers[*].pose", slack=f"markers[{n + 2}].points[*]")
        self._quads = slice(2, n + 2)
        self.s = lay.scalars(*[p for j in range(m) for p in (f"markers[{j}].header.stamp.sec",
                                                              f"markers[{j}].header.stamp.nanosec")])
        self.m = m

    def fill(self, sec: int, nsec: int, x0, quat0, R0, xq, quats, taut) -> None:
        """x0 (3,) [m], quat0 (4,) and R0 (3,3) of the payload; xq (n,3) [m] and
        quats (n,4) of the quadrotors (quaternions x, y, z, w); taut (n,) bool."""
        n = len(self.rho)
        taut_pts, slack_pts = _cable_points(x0 + self.rho @ R0.T, xq, taut)
        poses = np.zeros((self.m, 7))
        poses[0, :3], poses[0, 3:] = x0, quat0
        poses[1, 6] = poses[n + 2, 6] = 1.0
        poses[self._quads, :3], poses[self._quads, 3:] = xq, quats
        self.f.write_flat(self.out.buf, np.concatenate((poses[0], taut_pts.ravel(), poses.ravel(),
                                                        slack_pts.ravel())))
        self.s.write(self.out.buf, *((sec, nsec) * self.m))


def prototype(rho) -> MarkerArray:
    """The plant's MarkerArray shape for attachment points ``rho`` (n,3)."""
    from std_msgs.msg import Header
    rho = np.asarray(rho, dtype=float)
    n = len(rho)
    return body_markers(Header(frame_id="world"), np.zeros(3), np.eye(3), rho, np.zeros((n, 3)),
                        np.tile(np.eye(3), (n, 1, 1)))
