"""The closed loop without ROS and what is computed from it: the ROS-free loop
(:mod:`.numpy_loop`, held equal to the node graph), linearisation and stability
(:mod:`.jacobian`, :mod:`.linearize`, :mod:`.margins`), tracking metrics
(:mod:`.metrics`). No rclpy; imports only :mod:`sanm_bringup.common`."""
