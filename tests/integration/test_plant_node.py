"""cable_sim node in lockstep with a fake command publisher in-process."""
from __future__ import annotations

import numpy as np
import pytest
from rclpy.node import Node

from sanm_common.ros_params import overrides

from ..conftest import CONFIG


def plant_params(n: int, **sim):
    from sanm_common.config import load_params
    p = load_params([CONFIG / "base_sim.yaml"])
    ang = 2 * np.pi * np.arange(n) / n
    p["plant"].update(n=n, rho=np.ravel(np.c_[np.cos(ang), np.sin(ang), np.zeros(n)]).tolist(),
                      l=[1.0] * n, m=[1.0] * n, J=[0.04, 0.04, 0.08] * n)
    p["initial"]["mode"] = "hover"
    p["sim"].update(duration=1.0, lockstep_timeout=1.0, resend_period=0.1, start_delay=0.0,
                    min_state_subscribers=1, **sim)
    return p


class FakeVehicles(Node):
    """Answers each state with a command from every vehicle except ``silent``."""

    def __init__(self, n, silent=(), stop_after=None, **kw):
        super().__init__("fake_vehicles", **kw)
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sanm_msgs.msg import QuadrotorCommand, SystemState
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.n, self.silent, self.stop_after = n, set(silent), stop_after
        self.pubs = [self.create_publisher(QuadrotorCommand, f"/quad{i + 1}/command", qos) for i in range(n)]
        self.steps = []
        self.Cmd = QuadrotorCommand
        self.create_subscription(SystemState, "/system_state", self.on_state, qos)

    def on_state(self, m):
        self.steps.append(m.step)
        if self.stop_after is not None and m.step >= self.stop_after:
            return
        for i in range(self.n):
            if i + 1 in self.silent:
                continue
            c = self.Cmd(step=m.step, vehicle_id=i + 1)
            c.header = m.header
            c.thrust = 0.0
            self.pubs[i].publish(c)


@pytest.mark.parametrize("n", [3, 6])
def test_lockstep_one_step_per_complete_command_set(ros_graph, n):
    from cable_sim.plant_node import PlantNode
    fake = ros_graph.add(FakeVehicles, n, stop_after=20)
    plant = ros_graph.add(PlantNode, parameter_overrides=overrides(plant_params(n)))
    # the fake answers steps 0..19 only: the plant must stop waiting at step 20
    assert ros_graph.spin_until(lambda: plant.done, 20.0)
    assert plant.k == 20 and plant.failed
    assert "lockstep timeout at step 20" in plant.message
    assert sorted(set(fake.steps)) == list(range(21))    # every step published, none skipped
    assert abs(plant.plant.t - 20 / 400.0) < 1e-12


def test_silent_vehicle_is_named(ros_graph):
    from cable_sim.plant_node import PlantNode
    ros_graph.add(FakeVehicles, 3, silent=(2,))
    plant = ros_graph.add(PlantNode, parameter_overrides=overrides(plant_params(3)))
    assert ros_graph.spin_until(lambda: plant.done, 20.0)
    assert plant.failed and plant.k == 0
    assert plant.message.startswith("lockstep timeout at step 0")
    assert "no command from quad2 within" in plant.message and "quad1" not in plant.message


def test_rejects_nan_and_wrong_id_and_holds(ros_graph):
    from cable_sim.plant_node import PlantNode

    class BadVehicles(FakeVehicles):
        def on_state(self, m):
            for i in range(self.n):
                c = self.Cmd(step=m.step, vehicle_id=i + 1, thrust=5.0)
                if m.step == 3 and i == 0:
                    c.thrust = float("nan")
                if m.step == 4 and i == 1:
                    c.vehicle_id = 3
                self.pubs[i].publish(c)

    ros_graph.add(BadVehicles, 3)
    p = plant_params(3)
    p["sim"]["duration"] = 10 / 400.0
    plant = ros_graph.add(PlantNode, parameter_overrides=overrides(p))
    assert ros_graph.spin_until(lambda: plant.done, 20.0)
    assert not plant.failed and plant.k == 10
    assert plant.sched.hold.rejected == 2
    assert np.all(plant.sched.hold.f == 5.0)       # the held commands were the last valid ones
    assert np.all(np.isfinite(plant.plant.state_vector))


def test_bad_parameter_named_at_startup(ros_graph):
    from cable_sim.plant_node import PlantNode
    from sanm_common.errors import ConfigError
    p = plant_params(3)
    p["plant"]["m0"] = -1.0
    with pytest.raises(ConfigError, match="plant.m0"):
        ros_graph.add(PlantNode, parameter_overrides=overrides(p))


def test_realtime_mode_paced_by_wall_clock_with_latency_and_loss(ros_graph):
    """Real-time mode: the plant advances with the wall clock whether or not
    commands come, holds each vehicle's latest delivered command, and drops /
    delays commands as configured."""
    import time
    from cable_sim.plant_node import PlantNode

    class Thrusters(FakeVehicles):
        def on_state(self, m):
            for i in range(self.n):
                c = self.Cmd(step=m.step, vehicle_id=i + 1, thrust=7.0)
                self.pubs[i].publish(c)

    ros_graph.add(Thrusters, 3)
    p = plant_params(3, mode="realtime", control_rate=100.0)
    p["sim"]["duration"] = 0.5
    p["sim"]["realtime"] = {"latency": [0.0, 0.05, 0.0], "loss": [0.0, 0.0, 0.999999], "seed": 3}
    plant = ros_graph.add(PlantNode, parameter_overrides=overrides(p))
    t0 = time.monotonic()
    assert ros_graph.spin_until(lambda: plant.done, 20.0)
    wall = time.monotonic() - t0
    assert not plant.failed and plant.k == 50
    assert wall > 0.4                      # paced by the wall clock, not by the commands
    assert plant.sched.hold.f[0] == 7.0 and plant.sched.hold.f[1] == 7.0
    from cable_sim.run_config import initial_condition
    f0 = initial_condition(p)[1]
    assert plant.sched.hold.f[2] == f0[2] != 7.0  # every command of vehicle 3 was lost: initial hold


def test_markers_show_the_bodies_where_the_state_has_them(ros_graph):
    """/sanm/markers (Foxglove/RViz): every sim.marker_decimation steps, the payload,
    one cable line per vehicle from C_i to x_i, one sphere per quadrotor at x_i."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from cable_sim.plant_node import PlantNode
    from sanm_msgs.msg import SystemState
    from visualization_msgs.msg import Marker, MarkerArray
    n = 3
    p = plant_params(n, marker_decimation=5)
    p["sim"]["duration"] = 0.05                    # 20 steps
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    ros_graph.add(FakeVehicles, n)
    probe = ros_graph.add(Node, "marker_probe")
    got, states = [], {}
    probe.create_subscription(MarkerArray, "/sanm/markers", got.append, qos)
    probe.create_subscription(SystemState, "/system_state", lambda m: states.setdefault(m.step, m), qos)
    p["sim"]["min_state_subscribers"] = 2
    plant = ros_graph.add(PlantNode, parameter_overrides=overrides(p))
    assert ros_graph.spin_until(lambda: plant.done and len(got) >= 5, 20.0), (plant.message, len(got))
    assert len(got) == 5                            # steps 0, 5, 10, 15, 20
    for arr in got:
        payload, cables, quads, slack = arr.markers[0], arr.markers[1], arr.markers[2:2 + n], arr.markers[2 + n]
        assert payload.type == Marker.CYLINDER and cables.type == Marker.LINE_LIST and len(quads) == n
        assert slack.type == Marker.LINE_LIST and len(arr.markers) == n + 3
        # every cable taut here: the slack list's two ends of each cable coincide (at C_i)
        assert all((a.x, a.y, a.z) == (b.x, b.y, b.z) for a, b in zip(slack.points[0::2], slack.points[1::2]))
        assert all(m.header.frame_id == "world" for m in arr.markers)
        k = int(round((arr.markers[0].header.stamp.sec + 1e-9 * arr.markers[0].header.stamp.nanosec) * 400.0))
        st = states[k]
        for i, q in enumerate(quads):
            want = st.quadrotors[i].position
            assert (q.pose.position.x, q.pose.position.y, q.pose.position.z) == (want.x, want.y, want.z)
            end = cables.points[2 * i + 1]
            assert (end.x, end.y, end.z) == (want.x, want.y, want.z)
        assert (payload.pose.position.x, payload.pose.position.z) == (st.payload_pose.position.x,
                                                                      st.payload_pose.position.z)


def test_realtime_starts_armed_once_every_vehicle_answered_step_0(ros_graph):
    """Real time begins when the chain has answered step 0 (the loop is closed from
    its first tick, as in lockstep), not while the first commands are under way."""
    from cable_sim.plant_node import PlantNode

    class Slow(FakeVehicles):
        def on_state(self, m):
            import time
            if m.step == 0:
                time.sleep(0.2)        # a slow first answer (first messages, JIT, discovery)
            super().on_state(m)

    ros_graph.add(Slow, 3)
    p = plant_params(3, mode="realtime", control_rate=100.0)
    p["sim"]["duration"] = 0.3
    plant = ros_graph.add(PlantNode, parameter_overrides=overrides(p))
    assert ros_graph.spin_until(lambda: plant.done, 20.0)
    assert not plant.failed and plant.k == 30, plant.message
    # the first tick integrated step 0 with step 0's commands: age 0, no open-loop ticks
    assert plant.sched.cmd_age[0] == 0 and len(plant.sched.cmd_age) == 30, plant.sched.cmd_age[:5]


def test_absurd_finite_commands_are_rejected_naming_vehicle_and_field(ros_graph, caplog):
    """1e6 N of thrust on one vehicle for four steps (and an absurd moment on another):
    rejected like NaN, each with a line naming the vehicle and the field, the last
    valid command held, the state finite."""
    from cable_sim.plant_node import PlantNode

    class Absurd(FakeVehicles):
        def on_state(self, m):
            for i in range(self.n):
                c = self.Cmd(step=m.step, vehicle_id=i + 1, thrust=5.0)
                if 3 <= m.step <= 6 and i == 1:
                    c.thrust = 1e6
                if m.step == 5 and i == 2:
                    c.moment.y = -1e4
                self.pubs[i].publish(c)

    ros_graph.add(Absurd, 3)
    p = plant_params(3)
    p["sim"]["duration"] = 10 / 400.0
    plant = ros_graph.add(PlantNode, parameter_overrides=overrides(p))
    lines = []
    orig = plant.get_logger().warning
    plant.get_logger().warning = lambda msg, *a, **k: (lines.append(msg), orig(msg, *a, **k))
    assert ros_graph.spin_until(lambda: plant.done, 20.0)
    assert not plant.failed and plant.k == 10, plant.message
    assert plant.sched.hold.rejected == 5
    assert sum("quad2" in ln and "thrust 1e+06 N beyond sim.max_thrust" in ln for ln in lines) == 4, lines
    assert sum("quad3" in ln and "moment" in ln and "sim.max_moment" in ln for ln in lines) == 1, lines
    assert np.all(plant.sched.hold.f == 5.0) and np.all(np.isfinite(plant.plant.state_vector))


def test_odometry_is_the_readable_conversion_of_the_state(ros_graph):
    """The plant fills /quad<i>/odom through its fixed-layout fast path; each must equal
    sanm_common.conversions.fill_odometry of the same step's /system_state entry."""
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from cable_sim.plant_node import PlantNode
    from sanm_common import conversions as cv
    from sanm_msgs.msg import SystemState

    class Spy(FakeVehicles):
        def __init__(self, n, **kw):
            super().__init__(n, **kw)
            qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
            self.states, self.odoms = {}, {}
            self.create_subscription(SystemState, "/system_state", lambda m: self.states.setdefault(m.step, m), qos)
            for i in range(n):
                self.create_subscription(Odometry, f"/quad{i + 1}/odom",
                                         lambda m, i=i: self.odoms.setdefault((i, cv.to_sec(m.header.stamp)), m), qos)

        def on_state(self, m):
            for i in range(self.n):       # a tumbling thrust so that the twist is not zero
                c = self.Cmd(step=m.step, vehicle_id=i + 1, thrust=8.0 + i)
                c.moment.x = 0.01 * (i + 1)
                self.pubs[i].publish(c)

    spy = ros_graph.add(Spy, 3)
    p = plant_params(3)
    p["sim"]["duration"] = 5 / 400.0
    plant = ros_graph.add(PlantNode, parameter_overrides=overrides(p))
    assert ros_graph.spin_until(lambda: plant.done and len(spy.odoms) >= 3 * 6, 20.0)
    checked = 0
    for (i, t), od in spy.odoms.items():
        st = next(s for s in spy.states.values() if cv.to_sec(s.header.stamp) == t)
        q = st.quadrotors[i]
        want = Odometry()
        cv.fill_odometry(want, cv.arr(q.position), cv.rot(q.orientation), cv.arr(q.velocity),
                         cv.arr(q.angular_velocity))
        for got_v, want_v in ((od.pose.pose.position, want.pose.pose.position),
                              (od.twist.twist.linear, want.twist.twist.linear),
                              (od.twist.twist.angular, want.twist.twist.angular)):
            np.testing.assert_allclose(cv.arr(got_v), cv.arr(want_v), rtol=0, atol=1e-12)
        np.testing.assert_allclose(cv.rot(od.pose.pose.orientation), cv.rot(want.pose.pose.orientation),
                                   rtol=0, atol=1e-12)
        checked += 1
    assert checked >= 18 and np.linalg.norm(cv.arr(od.twist.twist.angular)) > 0
