"""sanm_bringup: running the graph, recording it, and what is computed without ROS.

The user-facing package: its top level holds only the entry points users type
(``python -m sanm_bringup.run|demo|sweep|long_runs|soak|team_scenarios|bag_cli``,
thin modules delegating to their room; ``ros2 run sanm_bringup <exe>``: setup.py).
The code lives in rooms, each one role, each importing only rooms below it
(docs/architecture.md, "The floors"; tests/sanm_bringup/test_rooms.py):

    orchestration   domain, layouts, graph, inprocess, container, live_process, run, demo, soak, smoke
    sweeps          sweep_def, sweep, sweep_report, long_runs
    live            live_relay, live_view, live_view_node
    verbs           ros2_format, ros2_verbs
    bags            fast_bag, recording, bag_session, recorder_node, bagio, reindex, report, bag_cli
    analysis        numpy_loop, jacobian, linearize, margins, metrics
    common          cli, scenarios, team_scenarios

The transport floor (floor.py) and the DDS ring (dds_ring.py) are benchmark
machinery: bench/.
"""

import os as _os

# every node is a single-threaded real-time loop: BLAS worker threads (OpenBLAS spins
# them after each call) only burn the cores the other nodes need (measured: a third
# of a core per controller process). A value the user set is kept.
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_v, "1")

