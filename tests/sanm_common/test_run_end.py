"""sanm_common.run_end over real DDS (in one process): the plant's final status
decides how the run ended, also when it arrives after the plant's leaving."""
from __future__ import annotations

from rclpy.node import Node

from sanm_common import liveliness
from sanm_common.ros_params import data_qos
from sanm_common.run_end import RunEnd

LEASE = 0.5


def test_a_final_status_that_comes_after_the_plants_leaving_decides_the_verdict(ros_graph):
    """The plant publishes DONE, lingers, then leaves ("finished"); status and beacon are two
    writers and DDS keeps no order between them: a leaving read first ended a completed run
    FAILED ("cable_sim left: finished", a recorder's bag marked failed)."""
    from sanm_msgs.msg import RunStatus
    plant = ros_graph.add(Node, "cable_sim")
    beacon = liveliness.beacon(plant, LEASE, lambda line: None)
    status = plant.create_publisher(RunStatus, "/run_status", data_qos(10))
    node = ros_graph.add(Node, "watcher")
    end = RunEnd(node, {"liveliness_lease": LEASE, "startup_timeout": 60.0})
    ros_graph.start()
    assert ros_graph.spin_until(lambda: liveliness.PLANT in end.seen and status.get_subscription_count() >= 1, 10.0)
    status.publish(RunStatus(state=RunStatus.STATE_RUNNING))
    beacon.leave("finished")                           # read first ...
    assert ros_graph.spin_until(lambda: end.t_end is not None, 5.0)
    assert end.verdict() == "failed: cable_sim left: finished"    # (so far)
    status.publish(RunStatus(state=RunStatus.STATE_DONE, message="completed 10 steps"))   # ... then the status
    assert ros_graph.spin_until(lambda: end.verdict() == "completed: completed 10 steps", 5.0), end.verdict()
    assert end.exit_code() == 0
