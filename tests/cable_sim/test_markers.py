"""The plant's MarkerArray: a slack cable is drawn in its own list (cable_sim.markers)."""
import numpy as np
from rclpy.serialization import deserialize_message
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from cable_sim.markers import MarkerWriter, body_markers, prototype
from sanm_common.cdr import Layout
from sanm_common.so3 import expm_so3, rots_to_quats
from sanm_common.wire import type_name


class _Out:
    """What MarkerWriter needs of a sanm_common.wire.Outgoing: the layout and the buffer."""

    def __init__(self, proto):
        self.layout = Layout.of(type_name(MarkerArray), proto)
        self.buf = self.layout.new_buffer()


def _xyz(p):
    return (p.x, p.y, p.z)


def _points(marker):
    return np.array([[p.x, p.y, p.z] for p in marker.points])


def test_slack_cables_are_drawn_apart_and_the_writer_equals_the_builder():
    rng = np.random.default_rng(1)
    n = 4
    rho = rng.normal(size=(n, 3))
    x0, R0 = rng.normal(size=3), expm_so3(rng.normal(size=3))
    xq, R = rng.normal(size=(n, 3)), np.array([expm_so3(rng.normal(size=3)) for _ in range(n)])
    taut = np.array([True, False, True, False])
    built = body_markers(Header(frame_id="world"), x0, R0, rho, xq, R, taut)
    C = x0 + rho @ R0.T
    assert len(built.markers) == n + 3 and [m.id for m in built.markers] == list(range(n + 3))
    taut_pts, slack_pts = _points(built.markers[1]), _points(built.markers[n + 2])
    for i in range(n):
        drawn, hidden = (taut_pts, slack_pts) if taut[i] else (slack_pts, taut_pts)
        np.testing.assert_array_equal(drawn[2 * i:2 * i + 2], [C[i], xq[i]])
        np.testing.assert_array_equal(hidden[2 * i:2 * i + 2], [C[i], C[i]])
    assert built.markers[n + 2].scale.x < built.markers[1].scale.x
    assert built.markers[n + 2].color.g != built.markers[1].color.g
    # the node's fixed-layout writer gives the same bytes' values
    out = _Out(prototype(rho))
    quats = np.empty((n + 1, 4))
    rots_to_quats(np.concatenate([R0[None], R]), quats)
    MarkerWriter(out, rho).fill(3, 5, x0, quats[0], R0, xq, quats[1:], taut)
    got = deserialize_message(bytes(out.buf), MarkerArray)
    for a, b in zip(got.markers, built.markers):
        np.testing.assert_allclose(_points(a) if a.points else np.zeros(0), _points(b) if b.points else np.zeros(0),
                                   atol=1e-15)
        assert _xyz(a.pose.position) == _xyz(b.pose.position)
        assert a.header.stamp.sec == 3 and a.header.stamp.nanosec == 5
