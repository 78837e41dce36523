"""The ``ros2`` verbs of the shim for a ROS 2 without ros2cli (``ros2 topic|node|bag``):
:mod:`.ros2_verbs` on rclpy, :mod:`.ros2_format` what they print. Imports
:mod:`sanm_bringup.bags` (``ros2 bag`` is ``bag``) and :mod:`sanm_bringup.common`."""
