"""The live view: the running graph over the Foxglove WebSocket protocol (the ROS-free
server :mod:`.live_view`, its relay :mod:`.live_relay`, the node :mod:`.live_view_node`).
Imports :mod:`sanm_bringup.bags` (the bag's timeline: ``recording.stamp_reader``)."""
