"""Smoke node: answers every RunStatus on ``ping`` with one on ``pong``.

The smallest real node of the project; ``make demo`` used it before the
graph existed, and tests use it for a node in another process
(``python -m sanm_bringup.orchestration.smoke``). Not a user's executable: it is
not installed for ``ros2 run`` (setup.py; tests/harness/test_ros2_run.py).
"""
from __future__ import annotations

from sanm_common.ros_spin import run
from rclpy.node import Node

from sanm_msgs.msg import RunStatus


class SmokeNode(Node):
    def __init__(self, **kwargs):
        super().__init__("sanm_smoke", **kwargs)
        self.pub = self.create_publisher(RunStatus, "pong", 10)
        self.create_subscription(RunStatus, "ping", self._on_ping, 10)

    def _on_ping(self, msg: RunStatus) -> None:
        msg.message = "pong:" + msg.message
        self.pub.publish(msg)


def main(args=None) -> int:
    return run(SmokeNode, "smoke")


if __name__ == "__main__":
    import sys
    sys.exit(main())
