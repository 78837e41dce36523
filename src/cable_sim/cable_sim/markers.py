"""visualization_msgs/MarkerArray of the plant's bodies, for Foxglove's 3D panel
and RViz (display frame ``world``; every marker is in ``world``, and /tf places
the bodies' own frames: :mod:`cable_sim.tf_frames`).

Markers, one function per kind (ids fixed so each update replaces the last;
each kind its own namespace, so a panel can show or hide it):

=====  ===========  ==============================================================
id     namespace    what
=====  ===========  ==============================================================
0      payload      a flat cylinder of diameter 2 max|rho_i| at x0, R0 (:func:`payload_marker`)
1      cables       one LINE_LIST segment per cable, from its attachment point
                    C_i = x0 + R0 rho_i to its quadrotor x_i = C_i - l_i q_i, each
                    coloured taut or slack (:func:`cable_marker`, :func:`cable_colours`)
2..n+1 quadrotors   spheres at x_i, oriented R_i (:func:`quad_marker`)
n+2    attitude     each quadrotor's body axes b1, b2, b3 (red, green, blue; b3 is
                    its thrust direction) from x_i (:func:`axes_marker`)
n+3    reference    the payload's reference path x0d(t) over the run (:func:`path_marker`)
n+4    trail        the payload's last TRAIL positions, as published (:func:`trail_marker`)
=====  ===========  ==============================================================

Slack: a cable the plant has slack (its hybrid taut/slack state, CableState.taut
false; docs/equations.md §P) is drawn in the slack colour (``slack`` of
:meth:`MarkerWriter.fill`).

Sizes are for display only [m]. :func:`body_markers` builds the message;
:class:`MarkerWriter` refills the fixed-layout bytes of one built once (the
plant node's path: constructing a MarkerArray costs ~0.5 ms).
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from sanm_common import conversions as cv

PAYLOAD_THICKNESS = 0.05     # [m] display
QUAD_DIAMETER = 0.3          # [m] display
CABLE_WIDTH = 0.02           # [m] display
AXIS_LENGTH = 0.25           # [m] display
LINE_WIDTH = 0.015           # [m] display: attitude axes, reference path, trail
TRAIL = 200                  # payload positions in the trail (10 s at the default 20 Hz)
PATH_POINTS = 400            # samples of the reference path
COLOURS = {"payload": (0.2, 0.4, 0.9, 1.0), "taut": (0.1, 0.1, 0.1, 1.0), "slack": (0.95, 0.6, 0.0, 1.0),
           "quad": (0.9, 0.3, 0.1, 1.0), "reference": (0.2, 0.7, 0.3, 0.8), "trail": (0.3, 0.5, 1.0, 0.9)}
AXIS_COLOURS = ((0.9, 0.1, 0.1, 1.0), (0.1, 0.8, 0.1, 1.0), (0.1, 0.3, 1.0, 1.0))


def _marker(kind: int, ns: str, mid: int, header, colour) -> Marker:
    m = Marker(ns=ns, id=mid, type=kind, action=Marker.ADD)
    m.header = header
    m.color.r, m.color.g, m.color.b, m.color.a = colour
    m.pose.orientation.w = 1.0
    return m


def _points(xyz) -> list[Point]:
    return [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in np.asarray(xyz, dtype=float)]


def _rgba(c) -> ColorRGBA:
    return ColorRGBA(r=float(c[0]), g=float(c[1]), b=float(c[2]), a=float(c[3]))


def payload_marker(header, x0, R0, rho) -> Marker:
    p = _marker(Marker.CYLINDER, "payload", 0, header, COLOURS["payload"])
    p.pose = cv.pose(x0, R0)
    d = 2.0 * float(np.max(np.linalg.norm(rho, axis=1)))
    p.scale.x, p.scale.y, p.scale.z = d, d, PAYLOAD_THICKNESS
    return p


def cable_colours(slack) -> list[tuple]:
    """The colour of each cable's two vertices: taut, or slack where ``slack[i]``."""
    return [COLOURS["slack"] if s else COLOURS["taut"] for s in np.asarray(slack, dtype=bool) for _ in (0, 1)]


def cable_marker(header, C, xq, slack) -> Marker:
    """``C`` (n,3) attachment points, ``xq`` (n,3) quadrotors [m]; ``slack`` (n,) bools."""
    c = _marker(Marker.LINE_LIST, "cables", 1, header, COLOURS["taut"])
    c.scale.x = CABLE_WIDTH
    ends = np.empty((2 * len(xq), 3))
    ends[0::2], ends[1::2] = C, xq
    c.points = _points(ends)
    c.colors = [_rgba(col) for col in cable_colours(slack)]
    return c


def quad_marker(header, i: int, x, R) -> Marker:
    """Quadrotor ``i`` (0-based) at ``x`` [m], oriented ``R``."""
    q = _marker(Marker.SPHERE, "quadrotors", 2 + i, header, COLOURS["quad"])
    q.pose = cv.pose(x, R)
    q.scale.x = q.scale.y = QUAD_DIAMETER
    q.scale.z = QUAD_DIAMETER / 3.0
    return q


def axes_points(xq, R) -> np.ndarray:
    """(6n, 3): per quadrotor x_i, x_i + L b1, x_i, x_i + L b2, x_i, x_i + L b3."""
    xq, R = np.asarray(xq, dtype=float), np.asarray(R, dtype=float)
    n = len(xq)
    pts = np.empty((n, 3, 2, 3))
    pts[:, :, 0] = xq[:, None, :]
    pts[:, :, 1] = xq[:, None, :] + AXIS_LENGTH * np.swapaxes(R, 1, 2)     # row j: column j of R_i
    return pts.reshape(6 * n, 3)


def axes_marker(header, xq, R) -> Marker:
    n = len(xq)
    a = _marker(Marker.LINE_LIST, "attitude", 2 + n, header, AXIS_COLOURS[2])
    a.scale.x = LINE_WIDTH
    a.points = _points(axes_points(xq, R))
    a.colors = [_rgba(AXIS_COLOURS[j]) for _ in range(n) for j in range(3) for _ in (0, 1)]
    return a


def path_marker(header, n: int, points) -> Marker:
    """The payload's reference path ``points`` (m,3) [m], m >= 2."""
    p = _marker(Marker.LINE_STRIP, "reference", 3 + n, header, COLOURS["reference"])
    p.scale.x = LINE_WIDTH
    p.points = _points(points)
    return p


def trail_marker(header, n: int, points) -> Marker:
    """The payload's trail ``points`` (TRAIL,3) [m], oldest first."""
    t = _marker(Marker.LINE_STRIP, "trail", 4 + n, header, COLOURS["trail"])
    t.scale.x = LINE_WIDTH
    t.points = _points(points)
    return t


def body_markers(header, x0, R0, rho, xq, R, slack=None, path=None, trail=None) -> MarkerArray:
    """Markers for one state: ``x0`` (3,) [m], ``R0`` (3,3) body->world, ``rho``
    (n,3) [m, payload body], ``xq`` (n,3) [m], ``R`` (n,3,3); ``slack`` (n,) bools
    (default: all taut); ``path`` (m,3) the reference path and ``trail`` (TRAIL,3)
    (default: x0 throughout)."""
    x0, R0 = np.asarray(x0, dtype=float), np.asarray(R0, dtype=float)
    rho, xq, R = np.asarray(rho, dtype=float), np.asarray(xq, dtype=float), np.asarray(R, dtype=float)
    n = len(xq)
    out = MarkerArray()
    out.markers.append(payload_marker(header, x0, R0, rho))
    out.markers.append(cable_marker(header, x0 + rho @ R0.T, xq, np.zeros(n, bool) if slack is None else slack))
    out.markers += [quad_marker(header, i, xq[i], R[i]) for i in range(n)]
    out.markers.append(axes_marker(header, xq, R))
    out.markers.append(path_marker(header, n, np.tile(x0, (2, 1)) if path is None else path))
    out.markers.append(trail_marker(header, n, np.tile(x0, (TRAIL, 1)) if trail is None else trail))
    return out


class MarkerWriter:
    """The /sanm/markers message of n vehicles as a fixed-layout buffer
    (:mod:`sanm_common.wire`): :meth:`fill` writes the stamps, poses, cable points and
    colours, attitude axes and the trail of one state; the reference path and every
    other field stay as :func:`prototype` made them."""

    def __init__(self, out, rho) -> None:
        """``out``: the :class:`sanm_common.wire.Outgoing` made from :func:`prototype`;
        ``rho`` (n,3) [m, payload body]."""
        self.out, self.rho = out, np.asarray(rho, dtype=float)
        n = len(self.rho)
        m = n + 5
        lay = out.layout
        self.f = lay.floats(payload="markers[0].pose", points="markers[1].points[*]",
                            quads="markers[*].pose", axes=f"markers[{n + 2}].points[*]",
                            trail=f"markers[{n + 4}].points[*]")
        self.s = lay.scalars(*[p for j in range(m) for p in (f"markers[{j}].header.stamp.sec",
                                                              f"markers[{j}].header.stamp.nanosec")])
        self.colours = lay.scalars(*[f"markers[1].colors[{k}].{c}" for k in range(2 * n) for c in "rgba"])
        self.m = m
        self.trail: np.ndarray | None = None

    def fill(self, sec: int, nsec: int, x0, quat0, R0, xq, quats, R, slack) -> None:
        """x0 (3,) [m], quat0 (4,) and R0 (3,3) of the payload; xq (n,3) [m], quats (n,4)
        and R (n,3,3) of the quadrotors (quaternions x, y, z, w); slack (n,) bools."""
        n = len(self.rho)
        C = x0 + self.rho @ R0.T                  # attachment points [m, world]
        pts = np.empty((2 * n, 3))
        pts[0::2], pts[1::2] = C, xq
        poses = np.zeros((self.m, 7))
        poses[:, 6] = 1.0                         # identity: every marker but the bodies draws in world
        poses[0, :3], poses[0, 3:] = x0, quat0
        poses[2:2 + n, :3], poses[2:2 + n, 3:] = xq, quats
        if self.trail is None:
            self.trail = np.tile(np.asarray(x0, dtype=float), (TRAIL, 1))
        else:
            self.trail[:-1] = self.trail[1:]
            self.trail[-1] = x0
        self.f.write_flat(self.out.buf, np.concatenate((poses[0], pts.ravel(), poses.ravel(),
                                                        axes_points(xq, R).ravel(), self.trail.ravel())))
        self.s.write(self.out.buf, *((sec, nsec) * self.m))
        self.colours.write(self.out.buf, *(v for c in cable_colours(slack) for v in c))


def reference_path(params: dict, duration: float) -> np.ndarray | None:
    """PATH_POINTS samples of the payload's reference position over ``duration`` s
    (at most 120 s), or None when ``params`` has no reference."""
    from sanm_common.errors import ConfigError
    from sanm_common.reference import Reference
    ref = params.get("reference")
    if not isinstance(ref, dict):
        return None
    try:
        r = Reference.from_dict(ref)
        ts = np.linspace(0.0, min(max(duration, 1e-3), 120.0), PATH_POINTS)
        return np.array([r.evaluate(float(t))["x"] for t in ts])
    except (ConfigError, KeyError, TypeError, ValueError):
        return None


def prototype(rho, path=None) -> MarkerArray:
    """The plant's MarkerArray shape for attachment points ``rho`` (n,3) and the
    reference path ``path`` (m,3) (None: none to show, two points at the origin)."""
    from std_msgs.msg import Header
    rho = np.asarray(rho, dtype=float)
    n = len(rho)
    return body_markers(Header(frame_id="world"), np.zeros(3), np.eye(3), rho, np.zeros((n, 3)),
                        np.tile(np.eye(3), (n, 1, 1)), path=path)
