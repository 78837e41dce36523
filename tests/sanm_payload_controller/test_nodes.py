"""In-process integration tests of the three ground-station controller nodes.

Each test puts one controller node (payload_controller, cable_controller or
one attitude_controller in /quad<i>) on the ``ros_graph`` fixture (private
ROS domain, background executor) together with a :class:`Probe`: ordinary
rclpy publishers that feed the node's inputs and ordinary rclpy
subscriptions that record everything it publishes (the nodes themselves
use the raw CDR path of ``sanm_common.wire``, so this also checks that the
two interoperate). Inputs are fed in lockstep: one step's inputs, then wait
for that step's output, then the next step.

The inputs are physically consistent: :func:`loop_trace` runs the ROS-free
closed loop ``sanm_bringup.analysis.numpy_loop.NumpyLoop`` (group_a, SANM enabled)
and keeps every period's plant state as a SystemState plus the outputs of
the loop's own payload / cable / attitude controllers. Those feed the
node's other inputs and are the expected values of its output.

Covered, for each node:

1. valid inputs: exactly one output per step (on every output topic),
   STATUS_OK, step and header stamp of the input, every number finite, the
   key values equal to the ROS-free loop's (F_d; u_i; f_i, M_i). Payload
   controller: /payload/wrench has frame_id "payload" and is F_d in the
   payload frame, /sanm/diagnostics has non-empty weights/activations (every
   sim.diagnostics_decimation steps and the run's last step). Cable controller:
   /quad<i>/cable_setpoint is u_i, step, stamp and status of vehicle i's row of
   /cable_setpoints.
2. NaN in a run-time input (SystemState; Odometry or VehicleSetpoint for the
   attitude controller): a STATUS_HOLD output for that step whose numbers
   are all finite and equal to the last valid output's (before any valid
   step: the documented initial hold, e.g. the reference model's weight
   m0_ref * g for the payload controller), ``node.rejects`` counts it, no
   diagnostics / standard wrench for a held payload step, and the next
   valid step is STATUS_OK again.
3. lockstep idempotency: a repeated input of the last answered step is
   answered again with the identical message(s) and without stepping the
   controller again; an input of an older step is ignored.
4. bad parameters (vehicle_id 0 or n+1 or not an integer, sim.control_rate
   <= 0) raise ConfigError at construction, naming the parameter.
5. payload -> cable: the payload controller's hold before any valid step is
   an input the cable controller accepts (state with NaN only in x0).

No timing assertions: every wait is a ``spin_until`` with a generous
timeout whose result is asserted.
"""
from __future__ import annotations

from sanm_common.ros_params import data_qos  # the run's QoS: these stand in for its members

import copy
import math
from dataclasses import dataclass

import numpy as np
import pytest
from rclpy.node import Node


from sanm_common import conversions as cv
from sanm_common.errors import ConfigError
from sanm_common.ros_params import overrides

SCENARIO = "group_a"
STEPS = 6                # control periods of the ROS-free loop kept as inputs
WAIT = 15.0              # [s wall] generous bound of every wait (never a timing assertion)
QOS = data_qos(100)
RTOL, ATOL = 1e-9, 1e-9  # node vs ROS-free loop (only quaternion / stamp round-off differs)


# --------------------------------------------------------------------------- inputs
@dataclass
class Period:
    """One control period k of the ROS-free loop: its input state and the
    loop's controller outputs at that state."""
    k: int
    state: object        # sanm_msgs/SystemState (rclpy)
    po: dict             # PayloadController output
    co: dict             # CableController output
    f: np.ndarray        # (n,) thrusts [N]
    M: np.ndarray        # (n,3) moments [N m]


def scenario_params() -> dict:
    """The scenario with /payload/wrench and /sanm/diagnostics at full rate (their decimations
    have tests of their own)."""
    from sanm_bringup.common.scenarios import scenario_params as load
    return load(SCENARIO, {"sanm": {"enabled": True}, "sim": {"wrench_decimation": 1, "diagnostics_decimation": 1}})


@pytest.fixture(scope="module")
def params() -> dict:
    return scenario_params()


@pytest.fixture(scope="module")
def trace(params) -> list[Period]:
    return loop_trace(params, STEPS)


def loop_trace(params: dict, steps: int) -> list[Period]:
    """Run NumpyLoop for ``steps`` periods (its ``step()``, keeping what it computes)."""
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    loop = NumpyLoop(params)
    out = []
    for k in range(steps):
        st, po_ = loop.plant.state, loop.plant.outputs()
        state = cv.state_to_msg({"t": k * loop.dt, "step": k, "x0": st.x0, "v0": st.v0, "R0": st.R0,
                                 "W0": st.W0, "q": st.q, "w": st.w, "T": po_["tensions"],
                                 "xq": po_["quad_positions"], "vq": po_["quad_velocities"],
                                 "R": st.R, "W": st.W})
        t, po, co, f, M = loop.control()
        out.append(Period(k, state, copy.deepcopy(po), copy.deepcopy(co), f.copy(), M.copy()))
        loop.plant.step(loop.plant.t, f, M)        # = NumpyLoop.step() after control()
        loop.record(t, po, co)
        loop.k += 1
    return out


def nan_state(state, where: str = "x0"):
    """A copy of a SystemState with one NaN (payload x or cable 1's omega)."""
    m = copy.deepcopy(state)
    if where == "x0":
        m.payload_pose.position.x = math.nan
    else:
        m.cables[0].omega.y = math.nan
    return m


def cable_setpoints_msg(p: Period):
    """/cable_setpoints of period p as the cable controller would publish it."""
    from sanm_msgs.msg import CableSetpoint, CableSetpoints
    co = p.co
    cables = []
    for i in range(len(co["u"])):
        c = CableSetpoint(step=p.k, vehicle_id=i + 1, status=CableSetpoint.STATUS_OK)
        c.header = p.state.header
        for field, key in (("mu_d", "mu_d"), ("mu", "mu"), ("q_d", "q_d"), ("omega_d", "w_d"),
                           ("omega_d_dot", "w_d_dot"), ("u_par", "u_par"), ("u_perp", "u_perp"),
                           ("u", "u"), ("e_q", "e_q"), ("e_omega", "e_w")):
            setattr(c, field, cv.vec(co[key][i]))
        cables.append(c)
    m = CableSetpoints(step=p.k, cables=cables)
    m.header = p.state.header
    return m


def wrench_command_msg(p: Period):
    """/payload/wrench_command of period p as the payload controller would publish it."""
    from sanm_msgs.msg import PayloadWrenchCommand
    po = p.po
    m = PayloadWrenchCommand(step=p.k, status=PayloadWrenchCommand.STATUS_OK, sanm_enabled=True)
    m.header = p.state.header
    m.wrench.force, m.wrench.torque = cv.vec(po["F_d"]), cv.vec(po["M_d"])
    for field, key in (("u_x", "U_x"), ("u_r", "U_R"), ("delta_x0", "delta_x0"), ("delta_r0", "delta_R0"),
                       ("m0_hat", "m0_hat"), ("j0_hat", "J0_hat"), ("phi_x", "phi_x"), ("phi_r", "phi_R"),
                       ("e_x", "e_x"), ("e_v", "e_v"), ("e_r", "e_R"), ("e_omega", "e_W")):
        setattr(m, field, cv.vec(po[key]))
    m.delta_xi = cv.vecs(po["delta_xi"])
    return m


def odom_msg(p: Period, i: int, nan_omega: bool = False):
    """/quad<i+1>/odom of period p as the plant publishes it (pose world, twist body)."""
    from nav_msgs.msg import Odometry
    q = p.state.quadrotors[i]
    m = Odometry(child_frame_id=f"quad{i + 1}")
    m.header = p.state.header
    cv.fill_odometry(m, cv.arr(q.position), cv.rot(q.orientation), cv.arr(q.velocity), cv.arr(q.angular_velocity))
    if nan_omega:
        m.twist.twist.angular.z = math.nan
    return m


def setpoint_msg(p: Period, i: int, nan_u: bool = False):
    """/quad<i+1>/cable_setpoint of period p (sanm_msgs/VehicleSetpoint: vehicle i's u_i)."""
    from sanm_msgs.msg import VehicleSetpoint
    c = cable_setpoints_msg(p).cables[i]
    m = VehicleSetpoint(header=c.header, step=c.step, vehicle_id=c.vehicle_id, u=copy.deepcopy(c.u), status=c.status)
    if nan_u:
        m.u.x = math.nan
    return m


def is_row_of(one, c) -> bool:
    """The per-vehicle setpoint ``one`` (VehicleSetpoint) carries what its row ``c`` of
    /cable_setpoints (CableSetpoint) says the vehicle needs: stamp, step, id, u, status."""
    return (same_stamp(one.header, c.header) and one.header.frame_id == c.header.frame_id
            and (one.step, one.vehicle_id, one.status) == (c.step, c.vehicle_id, c.status) and one.u == c.u)


# --------------------------------------------------------------------------- messages
def numbers(msg, skip=("header", "step", "status")) -> dict[str, float]:
    """Every numeric field of an rclpy message (nested, sequences expanded) by path,
    except headers, step and status at any depth."""
    out: dict[str, float] = {}

    def walk(m, prefix):
        for name in m.get_fields_and_field_types():
            if name in skip:
                continue
            v = getattr(m, name)
            if hasattr(v, "get_fields_and_field_types"):
                walk(v, f"{prefix}{name}.")
            elif isinstance(v, str):
                continue
            elif isinstance(v, (bool, int, float, np.number)):
                out[prefix + name] = float(v)
            else:                                   # list / array.array / numpy array
                for j, e in enumerate(v):
                    if hasattr(e, "get_fields_and_field_types"):
                        walk(e, f"{prefix}{name}[{j}].")
                    else:
                        out[f"{prefix}{name}[{j}]"] = float(e)

    walk(msg, "")
    return out


def assert_finite(msg):
    bad = {k: v for k, v in numbers(msg).items() if not math.isfinite(v)}
    assert not bad, f"non-finite fields in {type(msg).__name__}: {bad}"


def assert_same_numbers(a, b):
    na, nb = numbers(a), numbers(b)
    assert na.keys() == nb.keys()
    diff = {k: (na[k], nb[k]) for k in na if na[k] != nb[k]}
    assert not diff, f"held {type(a).__name__} differs from the last valid one: {diff}"


def same_stamp(a, b) -> bool:
    return (a.stamp.sec, a.stamp.nanosec) == (b.stamp.sec, b.stamp.nanosec)


# --------------------------------------------------------------------------- ROS side
class Probe(Node):
    """Ordinary rclpy publishers (``pubs``: key -> (type, topic)) and recording
    subscriptions (``subs``: key -> (type, topic); messages in ``got[key]``)."""

    def __init__(self, pubs: dict, subs: dict, **kwargs):
        super().__init__("probe", **kwargs)
        self.pub = {k: self.create_publisher(cls, topic, QOS) for k, (cls, topic) in pubs.items()}
        self.got: dict[str, list] = {k: [] for k in subs}
        self.sub = {k: self.create_subscription(cls, topic, lambda m, k=k: self.got[k].append(m), QOS)
                    for k, (cls, topic) in subs.items()}

    def connected(self, readers: int = 1) -> bool:
        return all(p.get_subscription_count() >= readers for p in self.pub.values()) and \
            all(s.get_publisher_count() >= 1 for s in self.sub.values())


class Rig:
    """One controller node + its Probe on ``ros_graph``; ``send`` publishes inputs
    and waits until the output topic ``key`` has grown by ``expect`` messages."""

    def __init__(self, graph, node, probe: Probe, key: str):
        self.graph, self.node, self.probe, self.key = graph, node, probe, key
        # (a node answers once admitted: its beacon heard of no earlier node of its name)
        assert graph.spin_until(lambda: probe.connected() and node.run_end.admitted(), WAIT), \
            "probe and node never matched"

    @property
    def got(self) -> dict[str, list]:
        return self.probe.got

    def send(self, inputs: list[tuple[str, object]], expect: int = 1):
        n0 = len(self.got[self.key])
        for k, msg in inputs:
            self.probe.pub[k].publish(msg)
        ok = self.graph.spin_until(lambda: len(self.got[self.key]) >= n0 + expect, WAIT)
        assert ok, f"no answer on {self.key} to {[k for k, _ in inputs]} (have {len(self.got[self.key])})"
        return self.got[self.key][-1]


def payload_rig(graph, params) -> Rig:
    from geometry_msgs.msg import WrenchStamped
    from sanm_msgs.msg import CableSetpoints, PayloadWrenchCommand, SanmDiagnostics, SystemState
    from sanm_payload_controller.payload_controller_node import PayloadControllerNode
    node = graph.add(PayloadControllerNode, parameter_overrides=overrides(params))
    probe = graph.add(Probe, {"state": (SystemState, "/system_state"), "cables": (CableSetpoints, "/cable_setpoints")},
                      {"cmd": (PayloadWrenchCommand, "/payload/wrench_command"),
                       "diag": (SanmDiagnostics, "/sanm/diagnostics"), "wrench": (WrenchStamped, "/payload/wrench")})
    return Rig(graph, node, probe, "cmd")


def payload_inputs(trace, k: int, state=None) -> list:
    """Step k of the payload controller: the state of k and the cable setpoints of k-1."""
    ins = [("state", trace[k].state if state is None else state)]
    if k > 0:
        ins.append(("cables", cable_setpoints_msg(trace[k - 1])))
    return ins


def cable_rig(graph, params) -> Rig:
    from sanm_msgs.msg import CableSetpoints, PayloadWrenchCommand, SystemState, VehicleSetpoint
    from sanm_payload_controller.cable_controller_node import CableControllerNode
    node = graph.add(CableControllerNode, parameter_overrides=overrides(params))
    n = int(params["plant"]["n"])
    subs = {"all": (CableSetpoints, "/cable_setpoints")}
    subs.update({f"quad{i}": (VehicleSetpoint, f"/quad{i}/cable_setpoint") for i in range(1, n + 1)})
    probe = graph.add(Probe, {"state": (SystemState, "/system_state"),
                              "wrench": (PayloadWrenchCommand, "/payload/wrench_command")}, subs)
    rig = Rig(graph, node, probe, "all")
    rig.n = n
    return rig


def cable_inputs(trace, k: int, state=None) -> list:
    return [("wrench", wrench_command_msg(trace[k])), ("state", trace[k].state if state is None else state)]


VEHICLE = 2              # the attitude controller under test: /quad2 (index 1)


def attitude_rig(graph, params, vid: int = VEHICLE) -> Rig:
    from nav_msgs.msg import Odometry
    from sanm_msgs.msg import QuadrotorCommand, VehicleSetpoint
    from sanm_payload_controller.attitude_controller_node import AttitudeControllerNode
    ns = f"/quad{vid}"
    node = graph.add(AttitudeControllerNode, namespace=ns,
                     parameter_overrides=overrides(params) + overrides({"vehicle_id": vid}))
    probe = graph.add(Probe, {"odom": (Odometry, f"{ns}/odom"), "setpoint": (VehicleSetpoint, f"{ns}/cable_setpoint")},
                      {"cmd": (QuadrotorCommand, f"{ns}/command")})
    return Rig(graph, node, probe, "cmd")


def attitude_inputs(trace, k: int, nan_omega: bool = False, nan_u: bool = False) -> list:
    i = VEHICLE - 1
    return [("setpoint", setpoint_msg(trace[k], i, nan_u)), ("odom", odom_msg(trace[k], i, nan_omega))]


# --------------------------------------------------------------------------- 1. valid inputs
def test_payload_controller_one_ok_output_per_step(ros_graph, params, trace):
    from sanm_msgs.msg import PayloadWrenchCommand
    rig = payload_rig(ros_graph, params)
    for p in trace:
        rig.send(payload_inputs(trace, p.k))
    # the diagnostics / standard wrench of the last step may trail its command
    assert ros_graph.spin_until(lambda: len(rig.got["diag"]) >= STEPS and len(rig.got["wrench"]) >= STEPS, WAIT)
    steps = list(range(STEPS))
    for key in ("cmd", "diag", "wrench"):
        if key != "wrench":
            assert [m.step for m in rig.got[key]] == steps, key
        assert len(rig.got[key]) == STEPS, key
    for p, cmd, diag, w in zip(trace, rig.got["cmd"], rig.got["diag"], rig.got["wrench"]):
        hdr = p.state.header
        assert cmd.status == PayloadWrenchCommand.STATUS_OK
        assert cmd.sanm_enabled is True
        assert same_stamp(cmd.header, hdr) and same_stamp(diag.header, hdr) and same_stamp(w.header, hdr)
        for m in (cmd, diag, w):
            assert_finite(m)
        np.testing.assert_allclose(cv.arr(cmd.wrench.force), p.po["F_d"], rtol=RTOL, atol=ATOL)
        np.testing.assert_allclose(cv.arr(cmd.wrench.torque), p.po["M_d"], rtol=RTOL, atol=ATOL)
        np.testing.assert_allclose(cv.arrs(cmd.delta_xi), p.po["delta_xi"], rtol=RTOL, atol=ATOL)
        # standard wrench: payload frame
        assert w.header.frame_id == "payload"
        R0 = cv.rot(p.state.payload_pose.orientation)
        np.testing.assert_allclose(cv.arr(w.wrench.force), R0.T @ p.po["F_d"], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(cv.arr(w.wrench.torque), p.po["M_d"], rtol=RTOL, atol=ATOL)
        # diagnostics: non-empty weights and activations of l neurons per slice
        l = int(diag.neurons)
        assert l > 0
        for arr_ in (diag.w_x, diag.w_r, diag.h_x, diag.h_r):
            assert len(arr_) == 3 * l
        np.testing.assert_allclose(np.asarray(diag.w_x), np.ravel(p.po["W_x"]), rtol=RTOL, atol=ATOL)
    # the weight is carried: F_d is near the payload weight on the reference at rest
    c = rig.node.ctrl.params.controller
    assert rig.got["cmd"][0].wrench.force.z > 0.5 * c.m0_ref * c.g
    assert rig.node.rejects == 0


def test_cable_controller_one_ok_output_per_step(ros_graph, params, trace):
    from sanm_msgs.msg import CableSetpoint
    rig = cable_rig(ros_graph, params)
    for p in trace:
        rig.send(cable_inputs(trace, p.k))
    keys = [f"quad{i}" for i in range(1, rig.n + 1)]
    assert ros_graph.spin_until(lambda: all(len(rig.got[k]) >= STEPS for k in keys), WAIT)
    steps = list(range(STEPS))
    for key in ["all"] + keys:
        assert [m.step for m in rig.got[key]] == steps, key
    for p, msg in zip(trace, rig.got["all"]):
        assert same_stamp(msg.header, p.state.header)
        assert len(msg.cables) == rig.n
        assert_finite(msg)
        for i, c in enumerate(msg.cables):
            assert c.vehicle_id == i + 1 and c.step == p.k and c.status == CableSetpoint.STATUS_OK
            assert same_stamp(c.header, p.state.header)
            one = rig.got[f"quad{i + 1}"][p.k]
            assert is_row_of(one, c)           # the vehicle's u_i of the same setpoint
        np.testing.assert_allclose(cv.arrs([c.u for c in msg.cables]), p.co["u"], rtol=RTOL, atol=ATOL)
        np.testing.assert_allclose(cv.arrs([c.e_q for c in msg.cables]), p.co["e_q"], rtol=RTOL, atol=ATOL)
        np.testing.assert_allclose(cv.arrs([c.mu_d for c in msg.cables]), p.co["mu_d"], rtol=RTOL, atol=ATOL)
    assert rig.node.rejects == 0


def test_attitude_controller_one_ok_output_per_step(ros_graph, params, trace):
    from sanm_msgs.msg import QuadrotorCommand
    rig = attitude_rig(ros_graph, params)
    for p in trace:
        rig.send(attitude_inputs(trace, p.k))
    cmds = rig.got["cmd"]
    assert [m.step for m in cmds] == list(range(STEPS))
    i = VEHICLE - 1
    for p, c in zip(trace, cmds):
        assert c.status == QuadrotorCommand.STATUS_OK and c.vehicle_id == VEHICLE
        assert same_stamp(c.header, p.state.header)
        assert_finite(c)
        assert c.thrust > 0.0
        np.testing.assert_allclose(c.thrust, p.f[i], rtol=RTOL, atol=ATOL)
        np.testing.assert_allclose(cv.arr(c.moment), p.M[i], rtol=1e-7, atol=1e-9)
    assert rig.node.rejects == 0


def test_payload_controller_standard_wrench_is_decimated(ros_graph, trace):
    """/payload/wrench (a view of /payload/wrench_command for standard tools)
    goes out every sim.wrench_decimation steps only; the command every step."""
    params = scenario_params()
    params["sim"]["wrench_decimation"] = 4
    rig = payload_rig(ros_graph, params)
    for p in trace:
        rig.send(payload_inputs(trace, p.k))
    want = [k for k in range(STEPS) if k % 4 == 0]
    assert ros_graph.spin_until(lambda: len(rig.got["wrench"]) >= len(want) and len(rig.got["diag"]) >= STEPS,
                                WAIT)
    assert [(m.header.stamp.sec, m.header.stamp.nanosec) for m in rig.got["wrench"]] == \
        [(trace[k].state.header.stamp.sec, trace[k].state.header.stamp.nanosec) for k in want]
    assert [m.step for m in rig.got["cmd"]] == list(range(STEPS))


def run_done(stamp):
    """The plant's final status (sanm_msgs/RunStatus DONE) for its last state's ``stamp``."""
    from sanm_msgs.msg import RunStatus
    m = RunStatus(state=RunStatus.STATE_DONE, message="completed")
    m.header.stamp = stamp
    return m


@pytest.mark.parametrize("status_first", [False, True], ids=["state-first", "status-first"])
def test_payload_controller_diagnostics_are_decimated_and_end_on_the_last_step(ros_graph, trace, status_first):
    """/sanm/diagnostics goes out every sim.diagnostics_decimation steps, and for the run's
    last step (that of the plant's final status) whichever of its state and the status
    comes first: the bag ends on the final values, equal to the ROS-free loop's."""
    from sanm_msgs.msg import RunStatus
    params = scenario_params()
    params["sim"]["diagnostics_decimation"] = 4
    rig = payload_rig(ros_graph, params)
    done = rig.probe.create_publisher(RunStatus, "/run_status", data_qos(10))
    assert ros_graph.spin_until(lambda: done.get_subscription_count() >= 1, WAIT)
    last = trace[-1]
    for p in trace:
        if status_first and p is last:
            done.publish(run_done(last.state.header.stamp))
            assert ros_graph.spin_until(lambda: rig.node.run_end.final_stamp is not None, WAIT)
        rig.send(payload_inputs(trace, p.k))
    if not status_first:
        assert ros_graph.spin_until(lambda: len(rig.got["diag"]) >= 2, WAIT)
        assert [m.step for m in rig.got["diag"]] == [0, 4]   # step 5 held back: not a 4th step
        done.publish(run_done(last.state.header.stamp))
    assert ros_graph.spin_until(lambda: len(rig.got["diag"]) >= 3, WAIT)
    assert [m.step for m in rig.got["diag"]] == [0, 4, last.k]
    final = rig.got["diag"][-1]
    assert same_stamp(final.header, last.state.header)
    np.testing.assert_allclose(np.asarray(final.w_x), np.ravel(last.po["W_x"]), rtol=RTOL, atol=ATOL)
    assert [m.step for m in rig.got["cmd"]] == list(range(STEPS))


def test_payload_controller_refuses_a_diagnostics_decimation_of_zero(ros_graph):
    from sanm_payload_controller.payload_controller_node import PayloadControllerNode
    params = scenario_params()
    params["sim"]["diagnostics_decimation"] = 0
    with pytest.raises(ConfigError, match="sim.diagnostics_decimation must be >= 1"):
        ros_graph.add(PayloadControllerNode, parameter_overrides=overrides(params))


# --------------------------------------------------------------------------- 2. NaN input -> HOLD
# steps: 0 bad (nothing valid yet), 1 and 2 valid, 3 bad (hold step 2), 4 valid
BAD = (0, 3)


def test_payload_controller_holds_on_nan_state(ros_graph, params, trace):
    from sanm_msgs.msg import PayloadWrenchCommand as PWC
    rig = payload_rig(ros_graph, params)
    node = rig.node
    c = node.ctrl.params.controller
    weight = c.m0_ref * c.g
    assert weight > 0.0
    out = {}
    for k in range(5):
        state = nan_state(trace[k].state, "x0") if k in BAD else None
        out[k] = rig.send(payload_inputs(trace, k, state))
        assert out[k].step == k and same_stamp(out[k].header, trace[k].state.header)
        assert node.rejects == sum(b <= k for b in BAD)
        assert_finite(out[k])
    # before any valid step: the reference model's weight, nothing else
    assert out[0].status == PWC.STATUS_HOLD
    assert cv.arr(out[0].wrench.force).tolist() == [0.0, 0.0, weight]
    assert cv.arr(out[0].wrench.torque).tolist() == [0.0, 0.0, 0.0]
    assert [out[k].status for k in (1, 2, 4)] == [PWC.STATUS_OK] * 3
    # after valid steps: the last valid command, number for number
    assert out[3].status == PWC.STATUS_HOLD
    assert_same_numbers(out[3], out[2])
    assert out[4].wrench != out[3].wrench     # computed again from step 4's state
    # no diagnostics and no standard wrench for a held step
    assert ros_graph.spin_until(lambda: len(rig.got["diag"]) >= 3 and len(rig.got["wrench"]) >= 3, WAIT)
    assert [m.step for m in rig.got["diag"]] == [1, 2, 4]
    assert [(m.header.stamp.sec, m.header.stamp.nanosec) for m in rig.got["wrench"]] == \
        [(trace[k].state.header.stamp.sec, trace[k].state.header.stamp.nanosec) for k in (1, 2, 4)]
    assert len(rig.got["cmd"]) == 5


def test_cable_controller_holds_on_nan_state(ros_graph, params, trace):
    from sanm_msgs.msg import CableSetpoint
    rig = cable_rig(ros_graph, params)
    node = rig.node
    out = {}
    for k in range(5):
        state = nan_state(trace[k].state, "cable_omega") if k in BAD else None
        out[k] = rig.send(cable_inputs(trace, k, state))
        assert out[k].step == k and same_stamp(out[k].header, trace[k].state.header)
        assert node.rejects == sum(b <= k for b in BAD)
        assert_finite(out[k])
        want = CableSetpoint.STATUS_HOLD if k in BAD else CableSetpoint.STATUS_OK
        assert [c.status for c in out[k].cables] == [want] * rig.n
        assert [c.step for c in out[k].cables] == [k] * rig.n
    # before any valid step: the initial (all-zero) setpoints
    assert set(numbers(out[0], skip=("header", "step", "status", "vehicle_id")).values()) == {0.0}
    assert_same_numbers(out[3], out[2])
    assert numbers(out[4]) != numbers(out[3])
    # the per-vehicle copies carry the same status
    keys = [f"quad{i}" for i in range(1, rig.n + 1)]
    assert ros_graph.spin_until(lambda: all(len(rig.got[k]) >= 5 for k in keys), WAIT)
    for i, key in enumerate(keys):
        assert [m.step for m in rig.got[key]] == list(range(5))
        for k in range(5):
            assert is_row_of(rig.got[key][k], out[k].cables[i])


def test_attitude_controller_holds_on_nan_odometry_and_setpoint(ros_graph, params, trace):
    from sanm_msgs.msg import QuadrotorCommand as QC
    rig = attitude_rig(ros_graph, params)
    node = rig.node
    out = {}
    for k in range(5):
        # step 0: NaN angular velocity in the odometry; step 3: NaN in the cable setpoint's u
        out[k] = rig.send(attitude_inputs(trace, k, nan_omega=(k == 0), nan_u=(k == 3)))
        assert out[k].step == k and same_stamp(out[k].header, trace[k].state.header)
        assert node.rejects == sum(b <= k for b in BAD)
        assert_finite(out[k])
        assert out[k].vehicle_id == VEHICLE
    assert [out[k].status for k in range(5)] == [QC.STATUS_HOLD, QC.STATUS_OK, QC.STATUS_OK,
                                                 QC.STATUS_HOLD, QC.STATUS_OK]
    # before any valid step: zero thrust and moment
    assert out[0].thrust == 0.0 and cv.arr(out[0].moment).tolist() == [0.0, 0.0, 0.0]
    assert_same_numbers(out[3], out[2])
    assert out[2].thrust > 0.0
    assert numbers(out[4]) != numbers(out[3])


# --------------------------------------------------------------------------- 3. idempotency
def _repeat_checks(rig, last_inputs, stale_inputs, next_inputs, keys):
    """After step 2 was answered: repeat its input, then a stale input (step 1)
    and the repeat again, then step 3's inputs. Every output key must get
    exactly [step 2's message, step 2's message, step 3's message]: the
    repeats answered identically without stepping the controller, the stale
    input ignored. Step 3's input goes on the same topic by the same
    publisher after the stale one (delivered and handled in order), so once
    step 3's answer is in, anything the stale input caused is in too."""
    graph, node = rig.graph, rig.node
    before = {k: list(rig.got[k]) for k in keys}
    steps0 = node.ctrl.steps
    rig.send(last_inputs)
    rig.send(stale_inputs + last_inputs)
    assert graph.spin_until(lambda: all(len(rig.got[k]) >= len(before[k]) + 2 for k in keys), WAIT)
    assert node.ctrl.steps == steps0          # answered from the cache
    rig.send(next_inputs)
    assert graph.spin_until(lambda: all(len(rig.got[k]) >= len(before[k]) + 3 for k in keys), WAIT)
    for k in keys:
        new = rig.got[k][len(before[k]):]
        assert len(new) == 3, f"{k}: {len(new)} messages after the repeats, want 3"
        assert new[0] == before[k][-1] and new[1] == before[k][-1], f"{k}: repeat not identical"
        assert new[2] != before[k][-1]
        if hasattr(new[2], "step"):
            assert new[2].step == 3
    assert node.ctrl.steps == steps0 + 1
    assert node.rejects == 0


def test_payload_controller_repeated_state_is_answered_identically(ros_graph, params, trace):
    rig = payload_rig(ros_graph, params)
    for k in range(3):
        rig.send(payload_inputs(trace, k))
    keys = ("cmd", "diag", "wrench")
    assert ros_graph.spin_until(lambda: all(len(rig.got[k]) >= 3 for k in keys), WAIT)
    _repeat_checks(rig, [("state", trace[2].state)], [("state", trace[1].state)],
                   payload_inputs(trace, 3), keys)


def test_cable_controller_repeated_state_is_answered_identically(ros_graph, params, trace):
    rig = cable_rig(ros_graph, params)
    for k in range(3):
        rig.send(cable_inputs(trace, k))
    keys = ["all"] + [f"quad{i}" for i in range(1, rig.n + 1)]
    assert ros_graph.spin_until(lambda: all(len(rig.got[k]) >= 3 for k in keys), WAIT)
    _repeat_checks(rig, [("state", trace[2].state)], [("state", trace[1].state)],
                   cable_inputs(trace, 3), keys)


def test_attitude_controller_repeated_odometry_is_answered_identically(ros_graph, params, trace):
    rig = attitude_rig(ros_graph, params)
    for k in range(3):
        rig.send(attitude_inputs(trace, k))
    i = VEHICLE - 1
    _repeat_checks(rig, [("odom", odom_msg(trace[2], i))], [("odom", odom_msg(trace[1], i))],
                   attitude_inputs(trace, 3), ["cmd"])


# --------------------------------------------------------------------------- 4. bad parameters
def _node_class(name: str):
    from sanm_payload_controller import attitude_controller_node, cable_controller_node, payload_controller_node
    return {"payload": payload_controller_node.PayloadControllerNode,
            "cable": cable_controller_node.CableControllerNode,
            "attitude": attitude_controller_node.AttitudeControllerNode}[name]


@pytest.mark.parametrize("rate", [0.0, -400.0])
@pytest.mark.parametrize("which", ["payload", "cable", "attitude"])
def test_bad_control_rate_is_named(ros_graph, params, which, rate):
    p = copy.deepcopy(params)
    p["sim"]["control_rate"] = rate
    ov = overrides(p) + (overrides({"vehicle_id": 1}) if which == "attitude" else [])
    with pytest.raises(ConfigError, match=r"sim\.control_rate"):
        ros_graph.add(_node_class(which), parameter_overrides=ov)


@pytest.mark.parametrize("vid", [0, -1, "1", True, None])
def test_bad_vehicle_id_is_named(ros_graph, params, vid):
    ov = overrides(params) + ([] if vid is None else overrides({"vehicle_id": vid}))
    with pytest.raises(ConfigError, match="vehicle_id") as exc:
        ros_graph.add(_node_class("attitude"), namespace="/quad1", parameter_overrides=ov)
    assert repr(vid) in str(exc.value)


def test_vehicle_id_above_n_is_named_with_the_given_value(ros_graph, params):
    n = int(params["plant"]["n"])
    ov = overrides(params) + overrides({"vehicle_id": n + 1})
    with pytest.raises(ConfigError, match="vehicle_id") as exc:
        ros_graph.add(_node_class("attitude"), namespace=f"/quad{n + 1}", parameter_overrides=ov)
    # the message must report the parameter as given (1..n), not an internal index
    assert f"got {n + 1}" in str(exc.value) and f"1..{n}" in str(exc.value), str(exc.value)


# --------------------------------------------------------------------------- payload -> cable
def test_cable_controller_accepts_the_payload_controllers_initial_hold(ros_graph, params, trace):
    """A state with NaN only in x0 at step 0: the payload controller holds (the
    reference weight); the cable controller, whose inputs are all valid (the
    state fields it reads and the held command), computes from the held command."""
    from sanm_msgs.msg import CableSetpoint, CableSetpoints, PayloadWrenchCommand, SystemState
    from sanm_payload_controller.cable_controller_node import CableControllerNode
    from sanm_payload_controller.payload_controller_node import PayloadControllerNode
    pn = ros_graph.add(PayloadControllerNode, parameter_overrides=overrides(params))
    cn = ros_graph.add(CableControllerNode, parameter_overrides=overrides(params))
    probe = ros_graph.add(Probe, {"state": (SystemState, "/system_state")},
                          {"cmd": (PayloadWrenchCommand, "/payload/wrench_command"),
                           "all": (CableSetpoints, "/cable_setpoints")})
    assert ros_graph.spin_until(lambda: probe.connected(readers=2) and pn.o_cmd.get_subscription_count() >= 2,
                                WAIT)
    rig = Rig(ros_graph, cn, probe, "all")
    out = rig.send([("state", nan_state(trace[0].state, "x0"))])
    assert ros_graph.spin_until(lambda: len(probe.got["cmd"]) >= 1, WAIT)
    assert probe.got["cmd"][0].status == PayloadWrenchCommand.STATUS_HOLD and pn.rejects == 1
    assert out.step == 0
    assert [c.status for c in out.cables] == [CableSetpoint.STATUS_OK] * len(out.cables), \
        f"cable controller rejected the held command ({cn.rejects} reject)"
    assert_finite(out)


# --------------------------------------------------------------------------- finite but out of bounds
def _scaled_quaternion(q, s: float) -> None:
    q.x, q.y, q.z, q.w = s * q.x, s * q.y, s * q.z, s * q.w


@pytest.mark.parametrize("which", ["payload", "cable"])
def test_controllers_hold_on_a_non_unit_state_quaternion(ros_graph, params, trace, which):
    """A state whose payload quaternion has norm 1.2 is corrupt, not an attitude: HOLD
    with the field named (normalising it would have hidden it)."""
    rig = payload_rig(ros_graph, params) if which == "payload" else cable_rig(ros_graph, params)
    lines = []
    orig = rig.node.get_logger().warning
    rig.node.get_logger().warning = lambda msg, *a, **k: (lines.append(msg), orig(msg, *a, **k))
    state = copy.deepcopy(trace[0].state)
    _scaled_quaternion(state.payload_pose.orientation, 1.2)
    inputs = payload_inputs(trace, 0, state) if which == "payload" else cable_inputs(trace, 0, state)
    out = rig.send(inputs)
    statuses = [c.status for c in out.cables] if which == "cable" else [out.status]
    assert set(statuses) == {1}, statuses                       # STATUS_HOLD
    assert rig.node.rejects == 1
    assert any("payload_pose.orientation has norm 1.2" in ln for ln in lines), lines


def test_attitude_controller_holds_on_non_unit_odometry_and_absurd_setpoint(ros_graph, params, trace):
    """Odometry with a quaternion of norm 0.5, and a cable setpoint |u| of 1e5 N
    beyond sim.max_thrust: both HOLD, each with the field named."""
    from sanm_msgs.msg import QuadrotorCommand as QC
    rig = attitude_rig(ros_graph, params)
    lines = []
    orig = rig.node.get_logger().warning
    rig.node.get_logger().warning = lambda msg, *a, **k: (lines.append(msg), orig(msg, *a, **k))
    i = VEHICLE - 1
    outs = []
    for k in range(3):
        od, sp = odom_msg(trace[k], i), setpoint_msg(trace[k], i)
        if k == 1:
            od.pose.pose.orientation = copy.deepcopy(od.pose.pose.orientation)   # (shared with the trace)
            _scaled_quaternion(od.pose.pose.orientation, 0.5)
        if k == 2:
            sp.u.z = 1e5
        outs.append(rig.send([("setpoint", sp), ("odom", od)]))
    assert [o.status for o in outs] == [QC.STATUS_OK, QC.STATUS_HOLD, QC.STATUS_HOLD]
    assert_same_numbers(outs[1], outs[0]) and assert_same_numbers(outs[2], outs[0])
    assert any("odom pose.pose.orientation has norm 0.5" in ln for ln in lines), lines
    assert any("|u| = 1e+05 N beyond sim.max_thrust" in ln for ln in lines), lines


def test_cable_controller_holds_on_a_wrench_no_team_can_pull(ros_graph, params, trace):
    """A wrench command of 1e5 N, beyond n * sim.max_thrust: HOLD, the field named."""
    rig = cable_rig(ros_graph, params)
    lines = []
    orig = rig.node.get_logger().warning
    rig.node.get_logger().warning = lambda msg, *a, **k: (lines.append(msg), orig(msg, *a, **k))
    wrench = wrench_command_msg(trace[0])
    wrench.wrench.force.z = 1e5
    out = rig.send([("wrench", wrench), ("state", trace[0].state)])
    assert {c.status for c in out.cables} == {1}                  # STATUS_HOLD
    assert rig.node.rejects == 1
    assert any("|F_d| = 1e+05 N beyond n * sim.max_thrust" in ln for ln in lines), lines


def test_attitude_node_writes_the_controllers_command_floats_in_their_documented_order(ros_graph, params):
    """AttitudeController.command fills its floats in attitude_control.COMMAND's order and
    sizes; the node scatters them with its own accessor, which must have the same."""
    import numpy as np
    from sanm_payload_controller.attitude_control import COMMAND
    node = attitude_rig(ros_graph, params).node
    assert [(name, int(np.prod(node.w_cmd.shapes[name]))) for name in node.w_cmd.names] == list(COMMAND)


# --------------------------------------------------------------------------- the ready line
@pytest.mark.parametrize("lease", [0.8, 0.0], ids=["beacon", "no beacon"])
@pytest.mark.parametrize("which", ["payload", "cable", "attitude"])
def test_each_controller_logs_one_ready_line_once_it_joined(ros_graph, params, which, lease):
    """One INFO line naming the node, its vehicle, scenario and controller, once its beacon
    admitted it (sanm_common.ready; not before: a role another holds never logs it), or
    at once without a beacon (sim.liveliness_lease 0); never again."""
    import time
    from sanm_common.liveliness import ADMIT_WAIT
    p = copy.deepcopy(params)
    p["sim"]["liveliness_lease"] = lease
    ov = overrides(p) + (overrides({"vehicle_id": 2}) if which == "attitude" else [])
    t0 = time.monotonic()
    node = ros_graph.add(_node_class(which), parameter_overrides=ov,
                         **({"namespace": "/quad2"} if which == "attitude" else {}))
    lines = []
    orig = node.get_logger().info
    node.get_logger().info = lambda msg, *a, **k: (lines.append((time.monotonic(), msg)), orig(msg, *a, **k))
    assert ros_graph.spin_until(lambda: any(m.startswith("ready: ") for _, m in lines), WAIT), lines
    ros_graph.spin_until(lambda: False, 0.5)
    ready = [(t, m) for t, m in lines if m.startswith("ready: ")]
    name = {"payload": "/payload_controller", "cable": "/cable_controller",
            "attitude": "/quad2/attitude_controller"}[which]
    ctrl = "sanm" if p["sanm"]["enabled"] else "baseline"
    assert [m for _, m in ready] == [f"ready: {name} (vehicle {2 if which == 'attitude' else '-'}, "
                                     f"scenario {p['scenario']['name']}, controller {ctrl})"]
    if lease > 0:      # admitted: ADMIT_WAIT after its hello
        assert ready[0][0] - t0 >= ADMIT_WAIT


# --------------------------------------------------------------------------- compiled == readable
def _feed_bytes(node_cls, params, feeds, module, wire: bool, monkeypatch, kernel=None) -> list:
    """Build ``node_cls`` with ``module.WIRE = wire`` on its own graph, call its subscriptions'
    callbacks with each step's serialized inputs (``feeds``: [[(topic, bytes)] per step]) and
    return, per step, (rejects, answers, every outgoing buffer's bytes). With ``kernel`` (a
    numba dispatcher): the node's steps called it as its warm-up typed it (nothing compiled
    while stepping)."""
    from sanm_bringup.orchestration.graph import InProcessGraph
    monkeypatch.setattr(module, "WIRE", wire)
    out = []
    with InProcessGraph(executor="events") as g:
        node = g.add(node_cls, parameter_overrides=overrides(params))
        assert node.wire is wire
        assert g.spin_here_until(node.run_end.admitted, timeout=WAIT)
        answers = [0]
        inner = node.publish_outputs
        node.publish_outputs = lambda o: (answers.__setitem__(0, answers[0] + 1), inner(o))
        cbs = {s.topic_name: s.callback for s in node.subscriptions}
        bufs = [o for o in vars(node).values() if hasattr(o, "buf") and hasattr(o, "layout")]
        bufs += [o for lst in vars(node).values() if isinstance(lst, list) for o in lst if hasattr(o, "buf")]
        compiled = len(getattr(kernel, "signatures", ()))
        for step in feeds:
            for topic, raw in step:
                cbs[topic](raw)
            out.append((node.rejects, answers[0], [bytes(o.buf) for o in bufs]))
        assert len(getattr(kernel, "signatures", ())) == compiled
    return out


def test_cable_controller_compiled_step_equals_the_readable_one(params, trace, monkeypatch):
    """The cable node's one compiled call on the bytes (CableController.step_wire) writes the
    same bytes into all n + 1 outgoing messages as the readable path (gather, step, scatter),
    step by step, and rejects the same inputs (a NaN cable rate, a non-unit payload
    quaternion, a wrench no team can pull) with the same held outputs."""
    from rclpy.serialization import serialize_message
    from sanm_payload_controller import cable_controller_node as mod
    from sanm_payload_controller.cable_control import _cable_wire
    feeds = []
    for p in trace:
        state, wrench = p.state, wrench_command_msg(p)
        if p.k == 2:
            state = nan_state(state, "omega")
        elif p.k == 3:
            state = copy.deepcopy(state)
            state.payload_pose.orientation.w *= 1.01
        elif p.k == 4:
            wrench.wrench.force.z = 1e5
        feeds.append([("/payload/wrench_command", serialize_message(wrench)),
                      ("/system_state", serialize_message(state))])
    fast = _feed_bytes(mod.CableControllerNode, params, feeds, mod, True, monkeypatch, _cable_wire)
    readable = _feed_bytes(mod.CableControllerNode, params, feeds, mod, False, monkeypatch)
    assert [r[:2] for r in fast] == [(0, 1), (0, 2), (1, 3), (2, 4), (3, 5), (3, 6)]
    assert fast == readable


def test_payload_controller_compiled_step_equals_the_readable_one(params, trace, monkeypatch):
    """The payload node's one compiled call on the bytes (PayloadController.step_wire) writes
    the same bytes into /payload/wrench_command, /sanm/diagnostics and /payload/wrench as the
    readable path (gather, Reference.evaluate, step, scatter), step by step, and rejects the
    same inputs (a NaN payload position, a non-unit payload quaternion, NaN cable errors)
    with the same held outputs."""
    from rclpy.serialization import serialize_message
    from sanm_payload_controller import payload_controller_node as mod
    from sanm_payload_controller.payload_control import _payload_wire
    feeds = []
    for p in trace:
        state = p.state
        if p.k == 2:
            state = nan_state(state, "x0")
        elif p.k == 3:
            state = copy.deepcopy(state)
            state.payload_pose.orientation.w *= 1.01
        step = [("/system_state", serialize_message(state))]
        if p.k > 0:
            cables = cable_setpoints_msg(trace[p.k - 1])
            if p.k == 4:
                cables.cables[1].e_q.y = math.nan
            step.insert(0, ("/cable_setpoints", serialize_message(cables)))
        feeds.append(step)
    fast = _feed_bytes(mod.PayloadControllerNode, params, feeds, mod, True, monkeypatch, _payload_wire)
    readable = _feed_bytes(mod.PayloadControllerNode, params, feeds, mod, False, monkeypatch)
    assert [r[:2] for r in fast] == [(0, 1), (0, 2), (1, 3), (2, 4), (3, 5), (3, 6)]
    assert fast == readable
