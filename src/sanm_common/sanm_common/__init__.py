"""Shared pure-Python pieces of sanm-transport: SO(3)/S² algebra, config
loading, message<->array conversion. Nothing here imports rclpy except
``conversions`` (which needs the message types)."""

import os as _os

# every node is a single-threaded real-time loop: BLAS worker threads (OpenBLAS spins
# them after each call) only burn the cores the other nodes need (measured: a third
# of a core per controller process). A value the user set is kept.
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_v, "1")

# DDS discovery stays on this host unless the user opens it (docs/deployment.md):
# a run's graph is not announced to the network by default
_os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

