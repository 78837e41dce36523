"""attitude_control.py (Sec. 3.7): convergence on a lone rigid body, R_ic, degenerate input,
the readable reference, the node's one-call step (command)."""
import copy

import numpy as np
import pytest

from sanm_common.errors import ConfigError, InputRejected
from sanm_common.so3 import (attitude_error, expm_so3, hat, project_so3, quat_to_rot, quat_to_rot_to, rot_to_quat,
                             rots_to_quats, vee)
from sanm_payload_controller import AttitudeController
from sanm_payload_controller.attitude_control import COMMAND_SIZE

from spc_testkit import base_params, random_rotation

DT = 0.0025


def _rigid_body_run(params, R, W, u, T, substeps=5):
    """400 Hz ZOH control of J W' = M - W x J W, R' = R [W]x (RK4 substeps)."""
    ac = AttitudeController(params, 0)
    J = np.diag(ac.J)
    Jinv = np.linalg.inv(J)

    def f(R, W, M):
        return R @ hat(W), Jinv @ (M - np.cross(W, J @ W))

    errs = []
    h = DT / substeps
    for k in range(int(round(T / DT))):
        out = ac.update(k * DT, DT, R, W, u)
        errs.append(np.linalg.norm(out["e_R"]))
        M = out["M"]
        for _ in range(substeps):
            k1 = f(R, W, M)
            k2 = f(R + h / 2 * k1[0], W + h / 2 * k1[1], M)
            k3 = f(R + h / 2 * k2[0], W + h / 2 * k2[1], M)
            k4 = f(R + h * k3[0], W + h * k3[1], M)
            R = project_so3(R + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]))
            W = W + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return np.array(errs), out


@pytest.mark.parametrize("gains,T,rate", [((1.0, 1.0), 22.0, 0.9),      # paper Sec. 5: slow pole ~ -1.04
                                          ((20.0, 4.0), 6.0, 4.5)])     # faster set: pole ~ -5.3
def test_lone_rigid_body_90deg_converges_exponentially(gains, T, rate):
    d = base_params()
    d["controller"]["kR"], d["controller"]["kOmega"] = gains
    R0 = expm_so3(np.pi / 2 * np.array([1.0, 1.0, 0.0]) / np.sqrt(2))   # 90 deg from R_c = I
    errs, out = _rigid_body_run(d, R0, np.zeros(3), np.array([0.0, 0.0, 20.0]), T)
    assert errs[0] == pytest.approx(1.0, rel=1e-12)                     # ||e_R|| = sin 90 deg
    assert errs[-1] < 1e-6
    np.testing.assert_allclose(out["R_c"], np.eye(3), atol=1e-15)
    # exponential decay: after the first 2 s the error shrinks at least like exp(-rate t)
    t = np.arange(errs.size) * DT
    k2 = int(2.0 / DT)
    win = int(1.0 / DT)
    for k in range(k2, errs.size - win, win):
        assert errs[k + win] <= errs[k] * np.exp(-rate * 1.0), t[k]


def test_commanded_attitude_geometry_and_thrust():
    d = base_params()
    ac = AttitudeController(d, 2)
    rng = np.random.default_rng(5)
    for _ in range(50):
        u = rng.normal(size=3) + [0, 0, 5]
        R = random_rotation(rng)
        out = ac.update(0.0, DT, R, rng.normal(size=3), u)
        Rc = out["R_c"]
        np.testing.assert_allclose(Rc.T @ Rc, np.eye(3), atol=1e-14)
        assert np.linalg.det(Rc) == pytest.approx(1.0, abs=1e-14)
        np.testing.assert_allclose(Rc[:, 2], u / np.linalg.norm(u), atol=1e-15)
        b1d = np.array([1.0, 0, 0])
        b1 = b1d - (b1d @ Rc[:, 2]) * Rc[:, 2]
        np.testing.assert_allclose(Rc[:, 0], b1 / np.linalg.norm(b1), atol=1e-14)
        assert out["f"] == pytest.approx(u @ R[:, 2], rel=1e-14)


def test_moment_matches_formula():
    d = base_params()
    d["controller"]["kR"], d["controller"]["kOmega"] = 2.0, 0.7
    ac = AttitudeController(d, 1)
    J = np.diag(ac.J)
    rng = np.random.default_rng(6)
    for k in range(30):
        u = rng.normal(size=3) + [0, 0, 8]
        R, W = random_rotation(rng), rng.normal(size=3)
        out = ac.update(k * DT, DT, R, W, u)
        Rc, Wc, Wcd = out["R_c"], out["W_c"], out["W_c_dot"]
        eR = attitude_error(R, Rc)
        eW = W - R.T @ Rc @ Wc
        M = -2.0 * eR - 0.7 * eW + np.cross(W, J @ W) - J @ (hat(W) @ R.T @ Rc @ Wc - R.T @ Rc @ Wcd)
        np.testing.assert_allclose(out["M"], M, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(out["e_R"], eR, atol=1e-15)
        np.testing.assert_allclose(out["e_W"], eW, atol=1e-13)


def test_feedforward_estimates_constant_rotation_rate():
    """u precessing on a cone at rate Om about e3: Omega_c -> R_c^T (Om e3) after the filter settles."""
    d = base_params()
    ac = AttitudeController(d, 0)
    Om, tilt = 0.8, 0.3
    for k in range(int(3.0 / DT)):
        t = k * DT
        u = np.array([np.sin(tilt) * np.cos(Om * t), np.sin(tilt) * np.sin(Om * t), np.cos(tilt)])
        out = ac.update(t, DT, np.eye(3), np.zeros(3), 10 * u)
    # true body rate of R_c: finite difference of the analytic R_c(t)
    ac2 = AttitudeController(d, 0)
    Rs = []
    for tt in (t - 1e-4, t + 1e-4):
        u = np.array([np.sin(tilt) * np.cos(Om * tt), np.sin(tilt) * np.sin(Om * tt), np.cos(tilt)])
        Rs.append(ac2.update(0, DT, np.eye(3), np.zeros(3), u)["R_c"])
        ac2.reset()
    S = out["R_c"].T @ (Rs[1] - Rs[0]) / 2e-4
    true = np.array([S[2, 1], S[0, 2], S[1, 0]])
    np.testing.assert_allclose(out["W_c"], true, atol=0.02 * np.linalg.norm(true) + 1e-6)


def test_degenerate_inputs_never_nan():
    d = base_params()
    ac = AttitudeController(d, 0)
    R = expm_so3([0.1, -0.2, 0.05])
    out = ac.update(0, DT, R, np.zeros(3), np.zeros(3))               # ||u|| = 0 at first call
    assert out["b3_hold"] and np.allclose(out["R_c"][:, 2], R[:, 2]) and out["f"] == 0.0
    assert all(np.all(np.isfinite(np.asarray(v))) for v in out.values())
    out1 = ac.update(DT, DT, R, np.zeros(3), [0.0, 0.0, 10.0])
    out2 = ac.update(2 * DT, DT, R, np.zeros(3), [0.0, 0.0, 0.0])    # hold previous b3
    assert out2["b3_hold"] and np.allclose(out2["R_c"][:, 2], out1["R_c"][:, 2])
    out3 = ac.update(3 * DT, DT, R, np.zeros(3), [5.0, 0.0, 0.0])    # b3 parallel to b1d = e1
    assert out3["heading_fallback"] and not out3["b3_hold"]
    np.testing.assert_allclose(out3["R_c"].T @ out3["R_c"], np.eye(3), atol=1e-14)
    assert all(np.all(np.isfinite(np.asarray(v))) for v in (out2 | out3).values())


def test_rejects_and_config_errors():
    d = base_params()
    ac = AttitudeController(d, 0)
    ac.update(0, DT, np.eye(3), np.zeros(3), [0, 0, 10.0])
    before = copy.deepcopy(ac.__dict__)
    with pytest.raises(InputRejected, match="u_i is not finite"):
        ac.update(DT, DT, np.eye(3), np.zeros(3), [0, np.nan, 10.0])
    with pytest.raises(InputRejected, match="R_i is not a rotation"):
        ac.update(DT, DT, 1.1 * np.eye(3), np.zeros(3), [0, 0, 10.0])
    for k, v in before.items():
        if isinstance(v, np.ndarray):
            assert np.array_equal(v, ac.__dict__[k]), k
    with pytest.raises(ConfigError, match="vehicle_id"):
        AttitudeController(d, 3)


# --------------------------------------------------------------------------- readable reference
def expected_run(c, vid, inputs, dt=DT):
    """Vector-form numpy of Sec. 3.7 over a sequence of periods, written from the
    equations and independent of the kernels: R_ic from the projection of b_1d,
    Omega_ic, Omega_ic' from the SO(3) log (scipy's Rotation) of consecutive R_ic
    through the 2nd-order low-pass discretised by scipy (cont2discrete, ZOH)."""
    from scipy.signal import cont2discrete
    from scipy.spatial.transform import Rotation

    wn = 2 * np.pi * c.attitude_ff_hz
    A = np.array([[0.0, 1.0], [-wn * wn, -2 * c.attitude_ff_zeta * wn]])
    Ad, Bd, *_ = cont2discrete((A, np.array([[0.0], [wn * wn]]), np.eye(2), np.zeros((2, 1))), dt, "zoh")
    J = np.diag(c.J_ref[vid])
    x = np.zeros((2, 3))                     # filter state (Omega_ic, Omega_ic') per axis
    Rc_prev, out = None, []
    for R, W, u in inputs:
        b3 = u / np.linalg.norm(u)
        b1 = -hat(b3) @ hat(b3) @ c.b1d      # b_1d projected on the plane normal to b_3
        b1 = b1 / np.linalg.norm(b1)
        Rc = np.column_stack([b1, np.cross(b3, b1), b3])
        raw = np.zeros(3) if Rc_prev is None else Rotation.from_matrix(Rc_prev.T @ Rc).as_rotvec() / dt
        x = Ad @ x + Bd @ raw[None, :]
        Wc, Wcd = x[0], x[1]
        e_R = 0.5 * vee(Rc.T @ R - R.T @ Rc)
        e_W = W - R.T @ Rc @ Wc
        M = (-c.kR * e_R - c.kOmega * e_W + np.cross(W, J @ W)
             - J @ (hat(W) @ R.T @ Rc @ Wc - R.T @ Rc @ Wcd))
        out.append(dict(f=u @ R[:, 2], M=M, R_c=Rc, W_c=Wc, W_c_dot=Wcd, e_R=e_R, e_W=e_W))
        Rc_prev = Rc
    return out


def test_kernels_equal_the_readable_reference():
    """30 periods of a smoothly turning command (the feedforward filter active)."""
    rng = np.random.default_rng(9)
    d = base_params()
    d["controller"]["kR"], d["controller"]["kOmega"] = 2.0, 0.7
    ac = AttitudeController(d, 1)
    c = ac.params
    assert c.attitude_feedforward == "filtered"
    axis = rng.normal(size=3)
    inputs = [(random_rotation(rng), rng.normal(size=3),
               expm_so3(0.02 * k * axis) @ np.array([1.0, 0.5, 12.0])) for k in range(30)]
    want = expected_run(c, 1, inputs)
    for k, ((R, W, u), w) in enumerate(zip(inputs, want)):
        got = ac.update(k * DT, DT, R, W, u)
        for key, v in w.items():
            np.testing.assert_allclose(got[key], v, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(v).max()),
                                       err_msg=f"{key} at period {k}")


# --------------------------------------------------------------------------- the node's step
def _command_inputs(rng, k_max=30):
    axis = rng.normal(size=3)
    return [(rot_to_quat(random_rotation(rng)), rng.normal(size=3),
             expm_so3(0.02 * k * axis) @ np.array([1.0, 0.5, 12.0])) for k in range(k_max)]


def test_command_is_quat_to_rot_then_update_then_rot_to_quat():
    """command() (one compiled call) against its readable twin: the numpy quaternion
    conversions around update(), each period of a turning command; and bit for bit
    against the compiled pieces the node called before (quat_to_rot_to, step,
    rots_to_quats), which the demo's numbers come from."""
    rng = np.random.default_rng(4)
    d = base_params()
    fused, pieces, readable = (AttitudeController(d, 2) for _ in range(3))
    cmd, R, qc = np.zeros(COMMAND_SIZE), np.empty((3, 3)), np.empty((1, 4))
    for k, (q, W, u) in enumerate(_command_inputs(rng)):
        fused.command(k * DT, DT, q, W, u, cmd, 1e-6, 200.0)
        quat_to_rot_to(q, R)
        pieces.step(k * DT, DT, R, W, u)
        out = pieces.output_views()
        rots_to_quats(out["R_c"][None], qc)
        old = np.concatenate([np.atleast_1d(out["f"]), out["M"], qc[0], out["W_c"], out["e_R"], out["e_W"]])
        assert np.array_equal(cmd, old), k
        r = readable.update(k * DT, DT, quat_to_rot(q), W, u)
        want = np.concatenate([[r["f"]], r["M"], rot_to_quat(r["R_c"]), r["W_c"], r["e_R"], r["e_W"]])
        np.testing.assert_allclose(cmd, want, rtol=1e-12, atol=1e-12, err_msg=f"period {k}")


@pytest.mark.parametrize("q,u,match", [
    ([0.0, 0.0, 0.0, 0.5], [0.0, 0.0, 10.0], "odom q has norm 0.5, not 1 \\(tolerance 1e-06\\)"),
    ([0.0, 0.0, np.nan, 1.0], [0.0, 0.0, 10.0], "odom q has norm nan"),
    ([0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1e5], "setpoint \\|u\\| = 1e\\+05 N beyond bound 200 N"),
    ([0.0, 0.0, 0.0, 1.0], [0.0, np.inf, 10.0], "setpoint \\|u\\| = inf N beyond bound"),
    ([0.0, 0.0, 0.0, 1.0], [0.0, np.nan, 10.0], "u_i is not finite"),
    ([0.0, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 10.0], "odom q must have shape \\(4,\\)"),
])
def test_command_rejects_leave_everything_untouched(q, u, match):
    ac = AttitudeController(base_params(), 0)
    cmd = np.zeros(COMMAND_SIZE)
    ac.command(0.0, DT, np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3), np.array([0.0, 0.0, 10.0]), cmd, 1e-6, 200.0)
    before, cmd0 = copy.deepcopy(ac.__dict__), cmd.copy()
    with pytest.raises(InputRejected, match=match):
        ac.command(DT, DT, np.array(q), np.zeros(3), np.array(u), cmd, 1e-6, 200.0,
                   ("odom q", "setpoint", "bound"))
    assert np.array_equal(cmd, cmd0)
    for k, v in before.items():
        if isinstance(v, np.ndarray):
            assert np.array_equal(v, ac.__dict__[k]), k


# ------------------------------------------------------------- the node's step on the wire
def _wire(vid=3):
    """Odometry, VehicleSetpoint and QuadrotorCommand buffers of the node's shapes, their
    float accessors (as the node makes them) and the command's float view and indices."""
    from nav_msgs.msg import Odometry
    from sanm_common import prototypes as proto
    from sanm_common.cdr import Layout
    from sanm_common.wire import type_name
    from sanm_msgs.msg import QuadrotorCommand, VehicleSetpoint
    lo = Layout.of(type_name(Odometry), proto.odometry(f"quad{vid}"))
    ls = Layout.of(type_name(VehicleSetpoint), proto.vehicle_setpoint(vid))
    lc = Layout.of(type_name(QuadrotorCommand), proto.command(vid))
    fo = lo.floats(quat="pose.pose.orientation", W="twist.twist.angular")
    fs = ls.floats(u="u")
    fc = lc.floats(f="thrust", M="moment", q_c="attitude_command", W_c="omega_command", e_R="e_r",
                   e_W="e_omega")
    return lo, ls, lc, fo, fs, fc


def _received(layout, floats, **values) -> bytes:
    buf = layout.new_buffer()
    floats.write(buf, **values)
    return bytes(buf)                               # (read-only views, as received)


def test_command_wire_is_command_on_the_messages_bytes():
    """command_wire() (gather from the inputs' bytes, the step, scatter into the
    command's buffer) writes, bit for bit, the bytes that command() + the command's
    write_flat wrote, each period of a turning command."""
    lo, ls, lc, fo, fs, fc = _wire()
    rng = np.random.default_rng(5)
    d = base_params()
    wire, arrays = AttitudeController(d, 2), AttitudeController(d, 2)
    buf_w, buf_a, cmd = lc.new_buffer(), lc.new_buffer(), np.zeros(COMMAND_SIZE)
    view_w = fc.view(buf_w)
    for k, (q, W, u) in enumerate(_command_inputs(rng)):
        odom, sp = _received(lo, fo, quat=q, W=W), _received(ls, fs, u=u)
        wire.command_wire(k * DT, DT, fo.view(odom), fo.index, fs.view(sp), fs.index, view_w, fc.index, 1e-6, 200.0)
        arrays.command(k * DT, DT, q, W, u, cmd, 1e-6, 200.0)
        fc.write_flat(buf_a, cmd)
        assert bytes(buf_w) == bytes(buf_a), k
    assert not np.array_equal(fc.read_flat(bytes(buf_w)), np.zeros(COMMAND_SIZE))


@pytest.mark.parametrize("q,u,match", [
    ([0.0, 0.0, 0.0, 0.5], [0.0, 0.0, 10.0], "odom q has norm 0.5, not 1 \\(tolerance 1e-06\\)"),
    ([0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1e5], "setpoint \\|u\\| = 1e\\+05 N beyond bound 200 N"),
    ([0.0, 0.0, 0.0, 1.0], [0.0, np.nan, 10.0], "u_i is not finite"),
])
def test_command_wire_rejects_leave_everything_untouched(q, u, match):
    lo, ls, lc, fo, fs, fc = _wire()
    ac = AttitudeController(base_params(), 2)
    buf = lc.new_buffer()
    ok = _received(lo, fo, quat=[0.0, 0.0, 0.0, 1.0], W=np.zeros(3)), _received(ls, fs, u=[0.0, 0.0, 10.0])
    ac.command_wire(0.0, DT, fo.view(ok[0]), fo.index, fs.view(ok[1]), fs.index, fc.view(buf), fc.index, 1e-6, 200.0)
    before, buf0 = copy.deepcopy(ac.__dict__), bytes(buf)
    odom, sp = _received(lo, fo, quat=q, W=np.zeros(3)), _received(ls, fs, u=u)
    with pytest.raises(InputRejected, match=match):
        ac.command_wire(DT, DT, fo.view(odom), fo.index, fs.view(sp), fs.index, fc.view(buf), fc.index, 1e-6, 200.0,
                        ("odom q", "setpoint", "bound"))
    assert bytes(buf) == buf0
    for k, v in before.items():
        if isinstance(v, np.ndarray):
            assert np.array_equal(v, ac.__dict__[k]), k


def test_command_wire_refuses_indices_of_another_shape():
    lo, ls, lc, fo, fs, fc = _wire()
    ac = AttitudeController(base_params(), 2)
    odom, sp = _received(lo, fo, quat=[0.0, 0.0, 0.0, 1.0], W=np.zeros(3)), _received(ls, fs, u=[0.0, 0.0, 10.0])
    with pytest.raises(ValueError, match="index shapes"):
        ac.command_wire(0.0, DT, fo.view(odom), fo.index[:4], fs.view(sp), fs.index, fc.view(lc.new_buffer()),
                        fc.index, 1e-6, 200.0)
