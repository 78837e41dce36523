"""Delay compensation at the ground station (sanm_payload_controller.delay_prediction).

(a) the nominal model's derivative equals cable_sim's plant with equal parameters, the
    quadrotor attitudes set so that f_i R_i e3 = u_i and no disturbances;
(b) the compiled kernel equals its numpy twin;
(c) accuracy against a cable_sim Plant (Group B's parameter files, the plant's
    parameters set to the nominal ones): the prediction from a state h periods old
    lands far closer to the true present state than the stale state;
(d) the sign test: the same check fails for a predictor that integrates backward in
    time, and for one that applies the commands a period early or late;
(e) prediction ``none``, a zero horizon, no command yet: the input itself, bit for bit;
(f) bad configuration -> ConfigError (one line, naming the key); non-finite -> InputRejected;
(g) the model-error estimate (``ground_station.correction``): the bias enters the payload
    equation as the plant's Dx0 / DR0; driven by a Plant with a constant force (and moment)
    the nominal model misses, or a heavier payload, the estimate converges to the missing
    force and the prediction error drops far below the uncorrected one; the same check
    fails with the innovation's sign flipped; correction ``none`` keeps the estimate zero.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from cable_sim import dynamics
from cable_sim.disturbances import Disturbances
from cable_sim.params import PlantParams
from cable_sim.plant import Plant
from cable_sim.run_config import initial_condition
from sanm_bringup.common.scenarios import scenario_params
from sanm_common import records
from sanm_common.config import load_params_file
from sanm_common.errors import ConfigError, InputRejected
from sanm_common.sim import SimClock
from sanm_common.so3 import expm_so3
from sanm_payload_controller import delay_prediction as dp
from sanm_payload_controller.delay_prediction import (DEFAULTS, STATE_KEYS, NominalModel,
                                                      StatePredictor, predict_numpy,
                                                      reduced_derivative)

from spc_testkit import CONFIG


# --------------------------------------------------------------------------- helpers
def nominal_params() -> dict:
    """Group B's run parameters (base_sim + base_controller + group_b) with the plant's
    parameters set to the controllers' nominal ones and no disturbances."""
    p = scenario_params("group_b", overlays=())
    c = p["controller"]
    p["plant"].update(m0=c["m0_ref"], J0=list(c["J0_ref"]), m=list(c["m_ref"]), l=list(c["l"]),
                      rho=list(c["rho"]), g=c["g"])
    p["disturbances"] = {k: {"type": "none"} for k in p["disturbances"]}
    return p


def random_state(rng, n: int) -> dict:
    q = rng.normal(size=(n, 3)) + [0.0, 0.0, -2.0]          # roughly hanging cables
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w = rng.normal(size=(n, 3))
    w -= np.sum(w * q, axis=1, keepdims=True) * q
    return {"x0": rng.normal(size=3), "v0": rng.normal(size=3), "R0": expm_so3(rng.normal(size=3)),
            "W0": rng.normal(size=3), "q": q, "w": w}


def align(b3: np.ndarray) -> np.ndarray:
    """A rotation whose third column is the unit vector b3."""
    b1 = np.cross([0.3, 1.0, 0.2], b3)
    b1 /= np.linalg.norm(b1)
    return np.column_stack([b1, np.cross(b3, b1), b3])


def as_dict(st) -> dict:
    return {k: np.array(getattr(st, k)) for k in STATE_KEYS}


def state_error(a: dict, b: dict) -> float:
    """Sum over x0 [m], v0 [m/s], R0 [-], W0 [rad/s], q [-], w [rad/s] of |a - b|."""
    return float(sum(np.linalg.norm(np.asarray(a[k]) - np.asarray(b[k])) for k in STATE_KEYS))


@pytest.fixture(scope="module")
def params():
    return nominal_params()


@pytest.fixture(scope="module")
def model(params):
    return NominalModel.from_controller(params)


def predictor(params, **gs) -> StatePredictor:
    sec = {"prediction": "model", "substeps": 2, "max_horizon": 0.1, "correction": "none", **gs}
    return StatePredictor.from_params({**params, "ground_station": sec})


# --------------------------------------------------------------------------- (a) vs the plant
def test_reduced_derivative_equals_the_plant_with_equal_parameters(params, model):
    pp = PlantParams.from_dict(params["plant"])
    n = pp.n
    assert np.allclose(pp.J0, np.diag(model.J0)) and np.allclose(pp.m, model.m)
    assert np.allclose(pp.rho, model.rho) and np.allclose(pp.l, model.l) and pp.g == model.g
    rng = np.random.default_rng(3)
    dy = np.empty(dp.state_size(n))
    work = records.record(dp.work_dtype(n))
    for _ in range(20):
        s = random_state(rng, n)
        u = rng.normal(scale=3.0, size=(n, 3)) + [0.0, 0.0, 15.0]
        f = np.linalg.norm(u, axis=1)
        R = np.array([align(u[i] / f[i]) for i in range(n)])    # f_i R_i e3 = u_i
        W = rng.normal(size=(n, 3))          # (the quadrotor rates do not enter the cables)
        y = np.concatenate([dp.pack(s), R.reshape(-1), W.reshape(-1)])
        plant = dynamics.accelerations(y, f, rng.normal(size=(n, 3)), None, pp)
        ours = reduced_derivative(s, u, model)
        for got, want in ((ours["v0"], plant["x0_ddot"]), (ours["W0"], plant["W0_dot"]),
                          (ours["w"], plant["w_dot"]), (ours["tension"], plant["tensions"]),
                          (dp.pack(ours), plant["dy"][:dp.state_size(n)])):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
        dp.derivative_kernel(dp.pack(s), u, model.constants(), work, dy)
        np.testing.assert_allclose(dy, plant["dy"][:dp.state_size(n)], rtol=0, atol=1e-9)
        # the model-error estimate enters as the plant's payload force / moment
        D = Disturbances.zeros(n)._replace(payload_force=rng.normal(scale=5.0, size=3),
                                           payload_moment=rng.normal(scale=0.5, size=3))
        bias = np.concatenate([D.payload_force, D.payload_moment])
        plant = dynamics.accelerations(y, f, rng.normal(size=(n, 3)), D, pp)
        ours = reduced_derivative(s, u, model, bias)
        np.testing.assert_allclose(dp.pack(ours), plant["dy"][:dp.state_size(n)], rtol=0, atol=1e-9)
        np.testing.assert_allclose(ours["tension"], plant["tensions"], rtol=0, atol=1e-9)
        c = model.constants()
        c["Fb"], c["Mb"] = D.payload_force, D.payload_moment
        dp.derivative_kernel(dp.pack(s), u, c, work, dy)
        np.testing.assert_allclose(dy, plant["dy"][:dp.state_size(n)], rtol=0, atol=1e-9)


def test_the_hanging_equilibrium_is_one(model):
    """Payload at rest, cables vertical (q_i = -e3), each vehicle carrying its own weight
    and its share of the payload's: nothing moves, T_i = m0 g / n."""
    n = model.n
    s = {"x0": np.zeros(3), "v0": np.zeros(3), "R0": np.eye(3), "W0": np.zeros(3),
         "q": np.tile([0.0, 0.0, -1.0], (n, 1)), "w": np.zeros((n, 3))}
    # vertical cables under the attachment points: sum rho_i = 0 needed for no moment
    assert np.allclose(model.rho.sum(axis=0), 0.0)
    u = np.outer(model.m * model.g + model.m0 * model.g / n, [0.0, 0.0, 1.0])
    d = reduced_derivative(s, u, model)
    for k in STATE_KEYS:
        np.testing.assert_allclose(d[k], 0.0, atol=1e-12)
    np.testing.assert_allclose(d["tension"], model.m0 * model.g / n, rtol=1e-12)


# --------------------------------------------------------------------------- (b) kernel = twin
def test_compiled_kernel_equals_the_numpy_twin(params, model):
    n = model.n
    rng = np.random.default_rng(7)
    pr = predictor(params, max_horizon=0.05, substeps=3)
    for k in range(-100, 30):            # wraps the ring several times
        pr.record_command(k, rng.normal(size=(n, 3)) + [0.0, 0.0, 14.0])
    assert 0.05 / pr.dt + 3 <= pr.commands.shape[0] <= 0.05 / pr.dt + 5     # the horizon + 4
    dy = np.empty(dp.state_size(n))
    work = records.record(dp.work_dtype(n))
    for _ in range(5):
        s = random_state(rng, n)
        u = pr.commands[rng.integers(pr.commands.shape[0])]
        dp.derivative_kernel(dp.pack(s), u, model.constants(), work, dy)
        np.testing.assert_allclose(dy, dp.pack(reduced_derivative(s, u, model)), rtol=0, atol=1e-12)
        # lockstep (on the grid) and real time (off the grid), with a downlink delay
        for t_s, t_t, d in ((25 * pr.dt, 32 * pr.dt, 2), (24.37 * pr.dt, 31.81 * pr.dt, 1),
                            (20 * pr.dt, 45 * pr.dt, 3)):
            h, rows = pr.schedule(t_s, t_t, d)
            got = pr.predict(s, t_s, t_t, d)
            want = predict_numpy(s, h, rows, pr.commands, model)
            for k in STATE_KEYS:
                np.testing.assert_allclose(got[k], want[k], rtol=0, atol=1e-12, err_msg=k)


def test_compiled_kernel_equals_the_numpy_twin_with_a_bias(params, model):
    n = model.n
    rng = np.random.default_rng(8)
    pr = predictor(params, correction="wrench", max_horizon=0.05)
    for k in range(0, 30):
        pr.record_command(k, rng.normal(size=(n, 3)) + [0.0, 0.0, 14.0])
    Fb, Mb = pr._bias_view                       # (set by hand: no new sample below)
    Fb[...], Mb[...] = [3.0, -2.0, -40.0], [0.3, -0.1, 0.2]
    bias = pr.bias
    dy = np.empty(dp.state_size(n))
    work = records.record(dp.work_dtype(n))
    s = random_state(rng, n)
    u = pr.commands[3]
    dp.derivative_kernel(dp.pack(s), u, pr._constants, work, dy)
    np.testing.assert_allclose(dy, dp.pack(reduced_derivative(s, u, model, bias)), rtol=0, atol=1e-12)
    assert not np.allclose(dy, dp.pack(reduced_derivative(s, u, model)), atol=1e-3)
    for t_s, t_t, d in ((25 * pr.dt, 32 * pr.dt, 2), (24.37 * pr.dt, 31.81 * pr.dt, 1)):
        h, rows = pr.schedule(t_s, t_t, d)
        got = pr.predict(s, t_s, t_t, d)
        want = predict_numpy(s, h, rows, pr.commands, model, bias)
        for k in STATE_KEYS:
            np.testing.assert_allclose(got[k], want[k], rtol=0, atol=1e-12, err_msg=k)
    np.testing.assert_array_equal(pr.bias, bias)   # the first sample, then an older one: no update


def test_schedule_covers_the_horizon_with_the_commands_in_force(params):
    pr = predictor(params, substeps=2, max_horizon=0.05)
    dt = pr.dt
    for k in range(0, 40):
        pr.record_command(k, np.full((3, 3), float(k)))
    # lockstep: 4 periods old, 2 periods downlink -> 6 periods, 2 steps each
    h, rows = pr.schedule(30 * dt, 36 * dt, 2)
    np.testing.assert_allclose(h, dt / 2, rtol=1e-12)
    assert h.size == 12
    # interval j = 30..35 applies the command of step j - 2 = 28..33
    np.testing.assert_array_equal(pr.commands[rows][:, 0, 0], np.repeat(np.arange(28, 34), 2))
    # off the grid: pieces at the grid points, ceil(substeps x piece) steps each, the right
    # total: [30.25, 31) 2 steps, [31, 32) 2, [32, 33) 2, [33, 33.5) 1
    h, rows = pr.schedule(30.25 * dt, 33.5 * dt, 0)
    assert math.isclose(h.sum(), 3.25 * dt, rel_tol=1e-12)
    np.testing.assert_allclose(h, np.array([0.375, 0.375, 0.5, 0.5, 0.5, 0.5, 0.5]) * dt, rtol=1e-12)
    np.testing.assert_array_equal(pr.commands[rows][:, 0, 0], [30, 30, 31, 31, 32, 32, 33])
    # commands not sent yet hold the newest (39); a gap holds the one before it
    h, rows = pr.schedule(38 * dt, 42 * dt, 0)
    np.testing.assert_array_equal(pr.commands[rows][::2, 0, 0], [38, 39, 39, 39])
    pr.record_command(45, np.full((3, 3), 45.0))
    h, rows = pr.schedule(40 * dt, 46 * dt, 0)
    np.testing.assert_array_equal(pr.commands[rows][::2, 0, 0], [39, 39, 39, 39, 39, 45])
    # beyond max_horizon: predict only that far
    h, rows = pr.schedule(0.0, 1.0, 0)
    assert math.isclose(h.sum(), 0.05, rel_tol=1e-12)


def test_command_history_is_bounded(params):
    pr = predictor(params, max_horizon=0.1)
    cap = pr.commands.shape[0]
    assert 0.1 / pr.dt + 3 <= cap <= 0.1 / pr.dt + 5                  # the horizon + 4
    for k in range(5000):
        pr.record_command(k, np.full((3, 3), float(k)))
    assert pr.commands.shape[0] == cap and pr._steps.shape == (cap,)
    assert sorted(pr._steps.tolist()) == list(range(5000 - cap, 5000))


# --------------------------------------------------------------------------- (c) accuracy
class NominalRun:
    """A cable_sim Plant (Group B's files, nominal parameters, no disturbances) driven
    with commands that change every period; each vehicle's thrust vector is made
    exactly its command (attitude set to it, rates zero, zero moments: the nominal
    model's assumption), the command of step c applied over [(c + d) dt, (c + d + 1) dt)."""

    def __init__(self, params: dict, delay_down: int, periods: int):
        self.dt = SimClock.from_params(params).dt
        st0, f0, _ = initial_condition(params)          # on the moving reference (~2.5 m/s)
        plant = Plant.from_config(params, state=st0, control_period=self.dt)
        self.n = n = plant.params.n
        self.u0 = f0[:, None] * st0.R[:, :, 2]           # the start's trim thrust vectors
        self.d = delay_down
        self.states = []
        for j in range(periods + 1):
            self.states.append(as_dict(plant.state))
            if j == periods:
                break
            u = self.command(j - delay_down)
            f = np.linalg.norm(u, axis=1)
            st = plant.state
            st.R = np.array([align(u[i] / f[i]) for i in range(n)])
            st.W = np.zeros((n, 3))
            plant.reset(st, plant.t)
            plant.step(plant.t, f, np.zeros((n, 3)))

    def command(self, k: int) -> np.ndarray:
        """u_i of step k [N, I]: the trim plus ~2 N that changes every period."""
        ph = np.arange(self.n)[:, None]
        return self.u0 + 2.0 * np.hstack([np.sin(0.7 * k + ph), np.cos(1.3 * k + 2 * ph),
                                          0.5 * np.sin(0.9 * k + ph)])


@pytest.fixture(scope="module", params=[0, 2], ids=["down0", "down2"])
def run(request, params):
    return NominalRun(params, delay_down=request.param, periods=40)


def errors(pr: StatePredictor, run: NominalRun, k: int, age: int, delay_down=None):
    """(prediction error, stale error) at step k of a ground station acting on the state
    ``age`` periods old, having sent the commands of every step before k; the truth is the
    plant's state at k + d, when the command of step k arrives."""
    d = run.d if delay_down is None else delay_down
    pr.reset()
    for c in range(k - age - run.d - 2, k):
        pr.record_command(c, run.command(c))
    sample = run.states[k - age]
    truth = run.states[k + run.d]
    pred = pr.predict(sample, (k - age) * run.dt, (k + run.d) * run.dt, d)
    return state_error(pred, truth), state_error(sample, truth)


def check_accuracy(pr: StatePredictor, run: NominalRun, age: int = 4, delay_down=None) -> float:
    """The accuracy check: prediction error / stale error < 0.1 (issue 23 item 4);
    returns the ratio."""
    e_pred, e_stale = errors(pr, run, 30, age, delay_down)
    ratio = e_pred / e_stale
    assert ratio < 0.1, f"prediction error {e_pred:.3g} vs stale {e_stale:.3g} (ratio {ratio:.3g})"
    return ratio


@pytest.mark.parametrize("age", [1, 4, 8])
def test_prediction_lands_on_the_true_present_state(params, run, age):
    pr = predictor(params)
    ratio = check_accuracy(pr, run, age)
    # equal parameters, perfect attitude: only the integrators differ (plant ode3 at 2 kHz,
    # predictor RK4 at 800 Hz), so the prediction is exact to far better than 0.1
    e_pred, e_stale = errors(pr, run, 30, age)
    assert e_stale > 1e-3 and e_pred < 1e-8, (e_pred, e_stale)
    assert ratio < 1e-6


def test_the_stale_state_fails_the_check(params, run):
    with pytest.raises(AssertionError, match="ratio 1"):
        check_accuracy(predictor(params, prediction="none"), run)


# --------------------------------------------------------------------------- (d) the sign test
def test_predicting_backward_in_time_fails_the_accuracy_check(params, run, monkeypatch):
    """The sign test: the predictor with the sign of time flipped (every RK4 step h -> -h,
    i.e. integrated from t_sample towards t_sample - (t_target - t_sample)) fails the very
    check the real one passes - so that check fails if the implementation ever integrates
    with the wrong sign."""
    pr = predictor(params)
    check_accuracy(pr, run)                                  # forward: passes
    schedule = StatePredictor.schedule

    def backward(self, *args, **kw):
        h, rows = schedule(self, *args, **kw)
        return -h, rows

    monkeypatch.setattr(StatePredictor, "schedule", backward)
    with pytest.raises(AssertionError, match="ratio"):
        check_accuracy(pr, run)
    e_pred, e_stale = errors(pr, run, 30, 4)
    assert e_pred > e_stale                                  # worse than not predicting at all


def test_commands_a_period_early_or_late_are_much_worse(params, run):
    """Which command applies when matters: the nominal downlink delay off by one period."""
    pr = predictor(params)
    right, _ = errors(pr, run, 30, 4)
    for d in {max(run.d - 1, 0), run.d + 1} - {run.d}:
        wrong, _ = errors(pr, run, 30, 4, delay_down=d)
        assert wrong > 1e3 * right, (d, right, wrong)


# --------------------------------------------------------------------------- (e) no-ops
def test_none_and_zero_horizon_return_the_input_bit_for_bit(params, model):
    rng = np.random.default_rng(11)
    s = random_state(rng, model.n)
    s["R"] = np.tile(np.eye(3), (model.n, 1, 1))           # (not the predictor's: passed through)
    before = {k: np.array(v) for k, v in s.items()}
    off = predictor(params, prediction="none")
    off.record_command(0, np.ones((3, 3)))
    assert off.predict(s, 0.0, 0.05, 2) is s
    on = predictor(params)
    assert on.predict(s, 0.0, 0.05, 2) is s                 # nothing sent yet
    on.record_command(0, np.ones((3, 3)))
    assert on.predict(s, 0.01, 0.01, 2) is s                # zero horizon
    assert on.predict(s, 0.02, 0.01, 0) is s                # the sample is newer than the target
    assert predictor(params, max_horizon=0.0).predict(s, 0.0, 0.05, 0) is s
    out = on.predict(s, 0.0, 0.01, 0)
    assert out is not s and out["R"] is s["R"] and set(out) == set(s)
    assert not np.array_equal(out["x0"], s["x0"])
    for k, v in before.items():                             # the input is never modified
        assert np.array_equal(s[k], v)


def test_shipped_config_is_off_and_equals_the_defaults(params):
    sec = load_params_file(CONFIG)["ground_station"]
    assert sec == DEFAULTS
    pr = StatePredictor.from_params(scenario_params("group_b"))
    assert not pr.enabled and pr.params.prediction == "none"
    absent = {k: v for k, v in params.items() if k != "ground_station"}
    assert StatePredictor.from_params(absent).params == pr.params


# --------------------------------------------------------------------------- (f) errors
@pytest.mark.parametrize("section, key", [
    ({"prediction": "modle"}, "ground_station.prediction"),
    ({"correction": "forse"}, "ground_station.correction"),
    ({"correction_gain": 0.0}, "ground_station.correction_gain"),
    ({"correction_gain": 1.5}, "ground_station.correction_gain"),
    ({"correction_gain": "x"}, "ground_station.correction_gain"),
    ({"align": "yes"}, "ground_station.align"),
    ({"align": 1}, "ground_station.align"),
    ({"prediction": True}, "ground_station.prediction"),
    ({"substeps": 0}, "ground_station.substeps"),
    ({"substeps": 1.5}, "ground_station.substeps"),
    ({"substeps": "2"}, "ground_station.substeps"),
    ({"max_horizon": -0.01}, "ground_station.max_horizon"),
    ({"max_horizon": float("nan")}, "ground_station.max_horizon"),
    ({"max_horizon": "abc"}, "ground_station.max_horizon"),
    ({"substep": 2}, "ground_station.substep"),
    (["model"], "ground_station"),
])
def test_bad_config_is_one_line_naming_the_key(params, section, key):
    with pytest.raises(ConfigError) as exc:
        StatePredictor.from_params({**params, "ground_station": section})
    msg = str(exc.value)
    assert key in msg and "\n" not in msg, msg


def test_bad_controller_section_names_its_key(params):
    bad = {**params, "controller": {**params["controller"], "m0_ref": -1.0}}
    with pytest.raises(ConfigError, match="controller.m0_ref"):
        StatePredictor.from_params(bad)


def test_non_finite_input_and_result_are_rejected(params, model):
    rng = np.random.default_rng(5)
    pr = predictor(params)
    s = random_state(rng, model.n)
    with pytest.raises(InputRejected, match="not finite"):
        pr.record_command(0, np.full((3, 3), np.nan))
    pr.record_command(0, np.ones((3, 3)))
    with pytest.raises(InputRejected, match="older"):
        pr.record_command(-1, np.ones((3, 3)))
    with pytest.raises(InputRejected, match="shape"):
        pr.record_command(1, np.ones((2, 3)))
    bad = {**s, "v0": np.array([0.0, np.nan, 0.0])}
    with pytest.raises(InputRejected, match="state.v0"):
        pr.predict(bad, 0.0, 0.01, 0)
    with pytest.raises(InputRejected, match="state.q"):
        pr.predict({**s, "q": np.ones((2, 3))}, 0.0, 0.01, 0)
    with pytest.raises(InputRejected, match="t_target"):
        pr.predict(s, 0.0, float("inf"), 0)
    with pytest.raises(InputRejected, match="delay_down"):
        pr.predict(s, 0.0, 0.01, -1)
    pr.record_command(1, np.full((3, 3), 1e300))              # overflows the model
    with pytest.raises(InputRejected, match="predicted state is not finite"):
        pr.predict(s, 0.0, 0.01, 0)


# --------------------------------------------------------------------------- (g) model-error estimate
class DisturbedRun(NominalRun):
    """:class:`NominalRun` with the plant differing from the nominal model: a constant
    payload force / moment (the plant's Dx0, DR0) and/or a heavier payload."""

    def __init__(self, params: dict, delay_down: int, periods: int, force=None, moment=None,
                 m0=None):
        p = {**params, "plant": dict(params["plant"]), "disturbances": dict(params["disturbances"])}
        if force is not None:
            p["disturbances"]["payload_force"] = {"type": "constant", "value": list(force)}
        if moment is not None:
            p["disturbances"]["payload_moment"] = {"type": "constant", "value": list(moment)}
        if m0 is not None:
            p["plant"]["m0"] = m0
        super().__init__(p, delay_down, periods)


def closed_run(pr: StatePredictor, run: NominalRun, age: int, start: int = 0):
    """A ground station on the delayed samples of ``run``: at every step k it predicts from
    the sample of k - age to k + d (as NumpyLoop.control) and records the command of step k.
    Returns [(k, prediction error, stale error, bias)] from step ``start`` on."""
    out = []
    pr.reset()
    for k in range(len(run.states) - run.d):
        ks = max(k - age, 0)
        sample, truth = run.states[ks], run.states[k + run.d]
        pred = pr.predict(sample, ks * run.dt, (k + run.d) * run.dt, run.d)
        pr.record_command(k, run.command(k))
        if k >= start:
            out.append((k, state_error(pred, truth), state_error(sample, truth), pr.bias))
    return out


F_TRUE = np.array([2.0, -1.5, -4.0])            # [N, I]: what the nominal model misses
M_TRUE = np.array([0.15, -0.1, 0.05])           # [N m, B0]


@pytest.fixture(scope="module", params=[0, 2], ids=["down0", "down2"])
def forced_run(request, params):
    return DisturbedRun(params, delay_down=request.param, periods=80, force=F_TRUE)


def check_convergence(pr: StatePredictor, run: NominalRun, want: np.ndarray, age: int = 4,
                      tol: float = 1e-3):
    """The convergence check: after 40 samples the estimate equals ``want`` (6,) to ``tol``
    and the prediction error is < 1e-3 of the uncorrected predictor's. Returns the two
    errors (last 20 steps, summed)."""
    try:
        rows = closed_run(pr, run, age, start=60)
    except InputRejected as exc:        # a runaway estimate makes the prediction blow up
        raise AssertionError(f"estimate ran away: {exc}") from None
    bias = rows[-1][3]
    assert np.all(np.isfinite(bias)) and np.allclose(bias, want, rtol=0, atol=tol), \
        f"estimate {np.round(bias, 4)} vs {want}"
    off = StatePredictor(pr.model, pr.dt, "model", pr.params.substeps, pr.params.max_horizon, "none")
    e_corr = sum(r[1] for r in rows)
    e_none = sum(r[1] for r in closed_run(off, run, age, start=60))
    assert e_corr < 1e-3 * e_none, (e_corr, e_none)
    return e_corr, e_none


def corrected(params, **gs) -> StatePredictor:
    return predictor(params, **{"correction": "force", "correction_gain": 0.5, **gs})


@pytest.mark.parametrize("gain", [0.5, 1.0])
def test_the_estimate_converges_to_a_constant_force_the_model_misses(params, forced_run, gain):
    pr = corrected(params, correction_gain=gain)
    e_corr, e_none = check_convergence(pr, forced_run, np.concatenate([F_TRUE, np.zeros(3)]))
    assert pr.updates > 60                       # every new sample taken up
    # the uncorrected prediction is no better than a few mm/cm off over 6 periods here
    assert e_none / 20 > 1e-3


def test_wrench_estimates_a_constant_moment_too(params):
    run = DisturbedRun(params, delay_down=2, periods=80, force=F_TRUE, moment=M_TRUE)
    e_wrench, _ = check_convergence(corrected(params, correction="wrench"), run,
                                    np.concatenate([F_TRUE, M_TRUE]))
    # force only: F_b still close, M_b zero, the prediction far worse (the moment missed)
    rows = closed_run(corrected(params, correction="force"), run, 4, start=60)
    bias = rows[-1][3]
    assert np.allclose(bias[:3], F_TRUE, atol=0.01) and np.array_equal(bias[3:], np.zeros(3))
    assert sum(r[1] for r in rows) > 1e6 * e_wrench


def test_a_heavier_payload_is_taken_up_as_its_missing_weight(params):
    """True m0 = 1.5 kg against m0' = 1 kg: what the model misses is -(m0 - m0')(g e3 +
    x0_ddot), mostly the extra weight; the estimate follows it and the prediction is far
    better than the uncorrected one (not exact: the missing force varies with x0_ddot)."""
    run = DisturbedRun(params, delay_down=2, periods=80, m0=1.5)
    pr = corrected(params, correction_gain=1.0)
    rows = closed_run(pr, run, 4, start=40)
    Fz = np.array([r[3][2] for r in rows])
    dm, g = 0.5, params["plant"]["g"]
    assert abs(np.mean(Fz) + dm * g) < 0.05 * dm * g, np.mean(Fz)
    off = corrected(params, correction="none")
    e_corr = sum(r[1] for r in rows)
    e_none = sum(r[1] for r in closed_run(off, run, 4, start=40))
    assert e_corr < 0.1 * e_none, (e_corr, e_none)


def test_a_flipped_innovation_sign_fails_the_convergence_check(params, forced_run, monkeypatch):
    """The sign test of the estimate: with the innovation's sign flipped (predicted minus
    measured) the estimate runs away from the missing force and the check fails."""
    want = np.concatenate([F_TRUE, np.zeros(3)])
    check_convergence(corrected(params), forced_run, want)             # right sign: passes
    innovation = StatePredictor.innovation
    monkeypatch.setattr(StatePredictor, "innovation", lambda self, a, b: -innovation(self, a, b))
    with pytest.raises(AssertionError, match="estimate"):
        check_convergence(corrected(params), forced_run, want)


def test_correction_none_keeps_the_estimate_zero_and_the_predictions(params, forced_run):
    off = corrected(params, correction="none")
    rows = closed_run(off, forced_run, 4)
    assert all(np.array_equal(r[3], np.zeros(6)) for r in rows) and off.updates == 0
    # and its predictions are the kernel's with the nominal constants (no bias), bit for bit
    pr = predictor(params)
    pr.record_command(0, forced_run.command(0))
    s = forced_run.states[3]
    got = pr.predict(s, 3 * pr.dt, 9 * pr.dt, 2)
    h, rows_ = pr.schedule(3 * pr.dt, 9 * pr.dt, 2)
    y = dp.pack(s)
    dp.predict_kernel(y, h, rows_, pr.commands, NominalModel.from_controller(params).constants(),
                      records.record(dp.work_dtype(pr.n)))
    assert np.array_equal(dp.pack(got), y)


def test_the_estimate_waits_for_a_new_sample_and_skips_what_it_cannot_check(params, forced_run):
    pr = corrected(params)
    run = forced_run
    for k in range(6):
        pr.record_command(k, run.command(k))
    pr.predict(run.states[2], 2 * run.dt, (6 + run.d) * run.dt, run.d)     # first: the reference
    assert pr.updates == 0 and np.array_equal(pr.bias, np.zeros(6))
    pr.predict(run.states[2], 2 * run.dt, (6 + run.d) * run.dt, run.d)     # the same sample again
    pr.predict(run.states[1], 1 * run.dt, (6 + run.d) * run.dt, run.d)     # an older one
    assert pr.updates == 0
    pr.predict(run.states[3], 3 * run.dt, (6 + run.d) * run.dt, run.d)     # a new one
    assert pr.updates == 1 and not np.array_equal(pr.bias, np.zeros(6))
    b = pr.bias
    # an interval longer than max_horizon: only the new reference
    for k in range(6, 60):
        pr.record_command(k, run.command(k))
    pr.predict(run.states[50], 50 * run.dt, (60 + run.d) * run.dt, run.d)
    assert pr.updates == 1 and np.array_equal(pr.bias, b)
    pr.reset()
    assert pr.updates == 0 and np.array_equal(pr.bias, np.zeros(6))
