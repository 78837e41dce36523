"""cable_sim node in lockstep with a fake command publisher in-process."""
from __future__ import annotations

from sanm_common.ros_params import data_qos  # the run's QoS: these stand in for its members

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
        from sanm_msgs.msg import QuadrotorCommand, SystemState
        qos = data_qos(100)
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


def test_realtime_mode_paced_by_wall_clock_with_an_actuator_delay(ros_graph):
    """Real-time mode: the plant advances with the wall clock whether or not
    commands come, holds each vehicle's latest command, and its rotors apply it
    plant.actuator_delay later (vehicle 2: longer than the run: the initial hold)."""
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
    p["plant"]["actuator_delay"] = [0.0, 5.0, 0.0]
    plant = ros_graph.add(PlantNode, parameter_overrides=overrides(p))
    t0 = time.monotonic()
    assert ros_graph.spin_until(lambda: plant.done, 20.0)
    wall = time.monotonic() - t0
    assert not plant.failed and plant.k == 50
    assert wall > 0.4                      # paced by the wall clock, not by the commands
    np.testing.assert_array_equal(plant.sched.hold.f, 7.0)
    f, _ = plant.sched.applied(time.monotonic())
    from cable_sim.run_config import initial_condition
    f0 = initial_condition(p)[1]
    assert f[0] == f[2] == 7.0 and f[1] == f0[1] != 7.0      # quad2's rotors still apply the initial hold


def test_markers_show_the_bodies_where_the_state_has_them(ros_graph):
    """/sanm/markers (Foxglove/RViz): every sim.marker_decimation steps, the payload,
    one cable line per vehicle from C_i to x_i, one sphere per quadrotor at x_i."""
    from cable_sim.plant_node import PlantNode
    from sanm_msgs.msg import SystemState
    from visualization_msgs.msg import Marker, MarkerArray
    n = 3
    p = plant_params(n, marker_decimation=5)
    p["sim"]["duration"] = 0.05                    # 20 steps
    qos = data_qos(100)
    ros_graph.add(FakeVehicles, n)
    probe = ros_graph.add(Node, "marker_probe")
    got, states = [], {}
    probe.create_subscription(MarkerArray, "/sanm/markers", got.append, qos)
    probe.create_subscription(SystemState, "/system_state", lambda m: states.setdefault(m.step, m), qos)
    p["sim"]["min_state_subscribers"] = 2
    plant = ros_graph.add(PlantNode, parameter_overrides=overrides(p))
    assert ros_graph.spin_until(lambda: plant.done and len(got) >= 5, 20.0), (plant.message, len(got))
    assert len(got) == 5                            # steps 0, 5, 10, 15, 20
    import numpy as np
    from cable_sim.markers import AXIS_LENGTH, COLOURS, TRAIL, reference_path
    ref = reference_path(p, p["sim"]["duration"])       # (None: these parameters have no reference)
    from sanm_common.so3 import quat_to_rot
    trail_seen = []
    for arr in got:
        payload, cables, quads = arr.markers[0], arr.markers[1], arr.markers[2:2 + n]
        axes, path, trail = arr.markers[2 + n:]
        assert payload.type == Marker.CYLINDER and cables.type == Marker.LINE_LIST and len(quads) == n
        assert (axes.type, path.type, trail.type) == (Marker.LINE_LIST, Marker.LINE_STRIP, Marker.LINE_STRIP)
        assert [m.ns for m in arr.markers] == ["payload", "cables"] + ["quadrotors"] * n + [
            "attitude", "reference", "trail"]
        assert all(m.header.frame_id == "world" for m in arr.markers)
        k = int(round((arr.markers[0].header.stamp.sec + 1e-9 * arr.markers[0].header.stamp.nanosec) * 400.0))
        st = states[k]
        for i, q in enumerate(quads):
            want = st.quadrotors[i].position
            assert (q.pose.position.x, q.pose.position.y, q.pose.position.z) == (want.x, want.y, want.z)
            end = cables.points[2 * i + 1]
            assert (end.x, end.y, end.z) == (want.x, want.y, want.z)
            # the body axes from x_i along the columns of R_i (b3: the thrust direction)
            o = st.quadrotors[i].orientation
            R = quat_to_rot(np.array([o.x, o.y, o.z, o.w]))
            seg = np.array([[p.x, p.y, p.z] for p in axes.points[6 * i:6 * i + 6]]).reshape(3, 2, 3)
            x = np.array([want.x, want.y, want.z])
            assert np.allclose(seg[:, 0], x) and np.allclose(seg[:, 1] - x, AXIS_LENGTH * R.T, atol=1e-12)
        # each cable in the taut colour, or the slack one where the plant has it slack
        assert len(cables.colors) == 2 * n
        for i, c in enumerate(st.cables):
            want_colour = COLOURS["taut" if c.taut else "slack"]
            for v in cables.colors[2 * i:2 * i + 2]:
                assert np.allclose((v.r, v.g, v.b, v.a), want_colour), (k, i, c.taut, c.tension)
        assert (payload.pose.position.x, payload.pose.position.z) == (st.payload_pose.position.x,
                                                                      st.payload_pose.position.z)
        # the trail ends at the payload; the reference path is the run's
        assert len(trail.points) == TRAIL
        assert np.array_equal([[q.x, q.y, q.z] for q in path.points], np.zeros((2, 3)) if ref is None else ref)
        last = trail.points[-1]
        assert (last.x, last.y, last.z) == (st.payload_pose.position.x, st.payload_pose.position.y,
                                            st.payload_pose.position.z)
        trail_seen.append([(p.x, p.y, p.z) for p in trail.points])
    # each update moves the trail on by one published position
    for before, after in zip(trail_seen, trail_seen[1:]):
        assert after[:-1] == before[1:]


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
    from cable_sim.plant_node import PlantNode
    from sanm_common import conversions as cv
    from sanm_msgs.msg import SystemState

    class Spy(FakeVehicles):
        def __init__(self, n, **kw):
            super().__init__(n, **kw)
            qos = data_qos(100)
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


def test_tf_places_payload_and_quadrotors_as_their_odometry(ros_graph):
    """/tf (world -> payload, world -> quad<i>) with every /payload/odom, the same poses
    and stamps as the odometry of the same step."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from cable_sim.plant_node import PlantNode
    from nav_msgs.msg import Odometry
    from tf2_msgs.msg import TFMessage
    n = 3
    p = plant_params(n)
    p["sim"]["duration"] = 0.05
    p["sim"]["min_state_subscribers"] = 1         # the fake vehicles
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    ros_graph.add(FakeVehicles, n)
    probe = ros_graph.add(Node, "tf_probe")
    tfs, odoms = [], {}

    def on_odom(topic):
        return lambda m: odoms.setdefault((topic, m.header.stamp.sec, m.header.stamp.nanosec), m)
    probe.create_subscription(TFMessage, "/tf", tfs.append, qos)
    for topic in ["/payload/odom"] + [f"/quad{i}/odom" for i in range(1, n + 1)]:
        probe.create_subscription(Odometry, topic, on_odom(topic), qos)
    plant = ros_graph.add(PlantNode, parameter_overrides=overrides(p))
    steps = int(round(p["sim"]["duration"] * 400))
    dec = int(p["sim"]["odometry_decimation"])
    names = ["/payload/odom"] + [f"/quad{i}/odom" for i in range(1, n + 1)]

    def arrived():
        return plant.done and len(tfs) >= steps // dec + 1 and all(
            (topic, t.header.stamp.sec, t.header.stamp.nanosec) in odoms
            for m in tfs for t, topic in zip(m.transforms, names))
    assert ros_graph.spin_until(arrived, 20.0), (plant.message, len(tfs))
    assert len(tfs) == steps // dec + 1
    for m in tfs:
        assert [t.header.frame_id for t in m.transforms] == ["world"] * (n + 1)
        assert [t.child_frame_id for t in m.transforms] == ["payload"] + [f"quad{i}" for i in range(1, n + 1)]
        for t, topic in zip(m.transforms, ["/payload/odom"] + [f"/quad{i}/odom" for i in range(1, n + 1)]):
            o = odoms[(topic, t.header.stamp.sec, t.header.stamp.nanosec)].pose.pose
            tr, rot = t.transform.translation, t.transform.rotation
            assert (tr.x, tr.y, tr.z) == (o.position.x, o.position.y, o.position.z)
            assert (rot.x, rot.y, rot.z, rot.w) == (o.orientation.x, o.orientation.y, o.orientation.z,
                                                    o.orientation.w)


def test_tf2_msgs_has_ros_jazzys_type_hash():
    """The TFMessage built here (src/tf2_msgs, for the wheels) is ROS 2 Jazzy's: its type
    hash equals that of rosbags' Jazzy typestore, so tools of a full install read /tf."""
    import json
    from pathlib import Path
    from ament_index_python.packages import get_package_share_directory
    from rosbags.typesys import Stores, get_typestore
    desc = json.loads((Path(get_package_share_directory("tf2_msgs")) / "msg" / "TFMessage.json").read_text())
    built = {h["type_name"]: h["hash_string"] for h in desc["type_hashes"]}["tf2_msgs/msg/TFMessage"]
    assert built == get_typestore(Stores.ROS2_JAZZY).hash_rihs01("tf2_msgs/msg/TFMessage")
