"""The plant's markers without ROS graph (cable_sim.markers): each kind where the state
puts it, the slack colour per cable, and the fixed-layout writer equal to the message
built from scratch."""
from __future__ import annotations

import numpy as np
from std_msgs.msg import Header

from cable_sim import markers as mk
from sanm_common.so3 import rot_to_quat


def _state(n=3, seed=0):
    rng = np.random.default_rng(seed)
    rho = rng.normal(size=(n, 3)) * 0.3
    x0 = rng.normal(size=3)
    R0 = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    R0 *= np.sign(np.linalg.det(R0))
    xq = x0 + rng.normal(size=(n, 3))
    R = np.array([np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(n)])
    R *= np.sign(np.linalg.det(R))[:, None, None]
    return rho, x0, R0, xq, R


def test_slack_colour_per_cable():
    rho, x0, R0, xq, R = _state()
    arr = mk.body_markers(Header(frame_id="world"), x0, R0, rho, xq, R, slack=[True, False, True])
    cols = [(c.r, c.g, c.b, c.a) for c in arr.markers[1].colors]
    want = [mk.COLOURS[k] for k in ("slack", "slack", "taut", "taut", "slack", "slack")]
    assert np.allclose(cols, want)


def test_axes_are_the_body_axes_from_each_quadrotor():
    rho, x0, R0, xq, R = _state()
    pts = mk.axes_points(xq, R).reshape(3, 3, 2, 3)
    for i in range(3):
        for j in range(3):
            assert np.allclose(pts[i, j, 0], xq[i])
            assert np.allclose(pts[i, j, 1] - xq[i], mk.AXIS_LENGTH * R[i][:, j])


def test_writer_fills_what_body_markers_builds():
    """MarkerWriter's bytes after a fill decode to body_markers of the same state (trail: the
    first fill repeats x0; the reference path stays the prototype's)."""
    from visualization_msgs.msg import MarkerArray
    from sanm_common.typestore import typestore
    from sanm_common.wire import Outgoing

    class Pub:           # stands in for a node: Outgoing only needs create_publisher
        def create_publisher(self, *a):
            return type("P", (), {"publish": lambda self, b: None})()

    rho, x0, R0, xq, R = _state()
    path = np.linspace([0, 0, 1], [1, 2, 3], 7)
    out = Outgoing(Pub(), MarkerArray, "/sanm/markers", 10, mk.prototype(rho, path))
    w = mk.MarkerWriter(out, rho)
    quats = np.array([rot_to_quat(r) for r in R])
    slack = np.array([False, True, False])
    w.fill(3, 250, x0, rot_to_quat(R0), R0, xq, quats, R, slack)
    ts = typestore()
    got = ts.deserialize_cdr(bytes(out.buf), "visualization_msgs/msg/MarkerArray")
    hdr = Header(frame_id="world")
    hdr.stamp.sec, hdr.stamp.nanosec = 3, 250
    want = mk.body_markers(hdr, x0, R0, rho, xq, R, slack=slack, path=path)
    from rclpy.serialization import serialize_message
    want = ts.deserialize_cdr(serialize_message(want), "visualization_msgs/msg/MarkerArray")
    assert len(got.markers) == len(want.markers) == 3 + 5
    for g, m in zip(got.markers, want.markers):
        assert (g.ns, g.id, g.type) == (m.ns, m.id, m.type)
        assert (g.header.stamp.sec, g.header.stamp.nanosec) == (3, 250)
        gp, mp = g.pose, m.pose
        assert np.allclose([gp.position.x, gp.position.y, gp.position.z], [mp.position.x, mp.position.y, mp.position.z])
        assert np.allclose(np.abs([gp.orientation.x, gp.orientation.y, gp.orientation.z, gp.orientation.w]),
                           np.abs([mp.orientation.x, mp.orientation.y, mp.orientation.z, mp.orientation.w]))
        assert np.allclose([[p.x, p.y, p.z] for p in g.points], [[p.x, p.y, p.z] for p in m.points])
        assert np.allclose([[c.r, c.g, c.b, c.a] for c in g.colors], [[c.r, c.g, c.b, c.a] for c in m.colors])
    # the next fill moves the trail on by one position
    w.fill(3, 300, x0 + 1.0, rot_to_quat(R0), R0, xq, quats, R, slack)
    trail = ts.deserialize_cdr(bytes(out.buf), "visualization_msgs/msg/MarkerArray").markers[-1].points
    assert np.allclose([trail[-2].x, trail[-2].y, trail[-2].z], x0)
    assert np.allclose([trail[-1].x, trail[-1].y, trail[-1].z], x0 + 1.0)
