"""/tf of the plant (tf2_msgs/TFMessage): ``world -> payload`` and ``world -> quad<i>``,
so that standard 3D panels (Foxglove, RViz) place the bodies' frames and anything
drawn in them. The poses are those of /payload/odom and /quad<i>/odom (REP 105:
``world`` is the fixed ENU frame), published with the odometry
(``sim.odometry_decimation``). :class:`TfWriter` refills the fixed-layout bytes of
:func:`prototype` (as :class:`cable_sim.markers.MarkerWriter` does the markers').
"""
from __future__ import annotations

import numpy as np

WORLD = "world"


def frames(n: int) -> list[str]:
    """The child frames, in message order: payload, quad1..quadn."""
    return ["payload"] + [f"quad{i}" for i in range(1, n + 1)]


def prototype(n: int):
    """A TFMessage with one identity transform ``world -> child`` per frame of :func:`frames`."""
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage
    out = TFMessage()
    for child in frames(n):
        t = TransformStamped()
        t.header.frame_id, t.child_frame_id = WORLD, child
        t.transform.rotation.w = 1.0
        out.transforms.append(t)
    return out


class TfWriter:
    """``TfWriter(out, n)`` over the :class:`sanm_common.wire.Outgoing` made from
    :func:`prototype`; :meth:`fill` writes the stamp and the n + 1 poses."""

    def __init__(self, out, n: int) -> None:
        self.out, self.n = out, n
        self.f = out.layout.floats(poses="transforms[*].transform")
        self.s = out.layout.scalars(*[p for j in range(n + 1) for p in (f"transforms[{j}].header.stamp.sec",
                                                                         f"transforms[{j}].header.stamp.nanosec")])

    def fill(self, sec: int, nsec: int, poses: np.ndarray) -> None:
        """``poses`` (n+1, 7): position [m] and quaternion (x, y, z, w) of the payload,
        then of each quadrotor, in the world frame."""
        self.f.write_flat(self.out.buf, poses.ravel())
        self.s.write(self.out.buf, *((sec, nsec) * (self.n + 1)))
