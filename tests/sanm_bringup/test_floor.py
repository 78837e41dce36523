"""The floor's stand-ins join by step as the real nodes do (sanm_common.lockstep.StepJoin):
a repeat of the step last answered is answered again, an older step is dropped; the
plant's stand-in does not step again on a repeated command."""
from __future__ import annotations

from rclpy.node import Node


def _params():
    from sanm_bringup.common.scenarios import scenario_params
    return scenario_params("group_a", {})


def test_an_attitude_stand_in_answers_the_plants_resend_of_its_last_step(ros_graph):
    from nav_msgs.msg import Odometry
    from bench.floor import _Out, make_floor
    from sanm_common import prototypes as proto
    from sanm_common import topics
    from sanm_common.ros_params import data_qos
    from sanm_msgs.msg import QuadrotorCommand, VehicleSetpoint

    p = _params()
    dt = 1.0 / float(p["sim"]["control_rate"])
    ros_graph.add(lambda **kw: make_floor("attitude_controller", 1, p, **kw))
    probe = ros_graph.add(Node, "probe")
    # (the run's QoS: a publisher of the default QoS is not connected to a node of the run)
    odom = _Out(probe, Odometry, "/quad1/odom", data_qos(100), proto.odometry("quad1"))
    setpoint = _Out(probe, VehicleSetpoint, "/quad1/cable_setpoint", data_qos(100), proto.vehicle_setpoint(1))
    got = []
    probe.create_subscription(QuadrotorCommand, "/quad1/command", got.append, 100, raw=True)
    ros_graph.start()
    assert ros_graph.spin_until(lambda: odom.pub.get_subscription_count() >= 1
                                and setpoint.pub.get_subscription_count() >= 1
                                and probe.count_publishers("/quad1/command") >= 1, 10.0)
    odom.send(0, dt)
    setpoint.send(0, dt)
    assert ros_graph.spin_until(lambda: len(got) == 1, 10.0)
    odom.send(0, dt)                          # the plant's resend of step 0: answered again
    assert ros_graph.spin_until(lambda: len(got) == 2, 10.0)
    odom.send(1, dt)
    setpoint.send(1, dt)
    assert ros_graph.spin_until(lambda: len(got) == 3, 10.0)
    odom.send(0, dt)                          # older than the last answered: dropped
    assert not ros_graph.spin_until(lambda: len(got) > 3, 0.5)
    assert [c == got[0] for c in got] == [True, True, False]


def test_the_plant_stand_in_does_not_step_again_on_a_repeated_command(ros_graph):
    from bench.floor import make_floor

    plant = ros_graph.add(lambda **kw: make_floor("plant", None, _params(), **kw))
    fired = []
    plant.fire = fired.append
    n = int(_params()["plant"]["n"])
    for j in range(n):
        plant._on(j, 0)
    assert fired == [1]
    plant._on(0, 0)
    assert fired == [1]
