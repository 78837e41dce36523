"""sanm_bringup.numpy_loop.NumpyLoop.run: how a run ends, and when (the marks a
sweep keeps: docs/status.md, issue 12)."""
from __future__ import annotations

import pytest


def _loop(name, overrides=None, overlays=None):
    from sanm_bringup.numpy_loop import NumpyLoop
    from sanm_bringup.scenarios import DEFAULT_OVERLAYS, scenario_params
    return NumpyLoop(scenario_params(name, overrides or {}, overlays or DEFAULT_OVERLAYS))


def test_a_completed_run_has_no_ending():
    loop = _loop("group_a", {"sanm": {"enabled": True}})
    tr = loop.run(0.25)
    assert loop.ending is None and len(tr["t"]) == 100


def test_the_printed_rates_end_group_a_when_the_loop_breaks():
    """The paper's printed SANM rates break Group A at t ~ 3.7 s (README); the run
    ends there with the reason, not with an exception."""
    loop = _loop("group_a", {"sanm": {"enabled": True}}, ("stable", "paper_printed"))
    tr = loop.run(6.0)
    assert loop.ending is not None and loop.ending.kind in ("non_finite", "rejected", "diverged")
    assert 3.0 < loop.ending.t < 4.5, loop.ending
    assert len(tr["t"]) == pytest.approx(loop.ending.t / loop.dt, abs=1)


def test_a_cable_that_goes_slack_ends_the_run_when_asked():
    """An upward push on the payload of 200 N from t = 0.1 s (Group A's payload weighs
    9.8 N) unloads the cables: with stop_on_slack the run ends at the first negative
    tension, without it the run goes on."""
    push = {"disturbances": {"payload_force": {"type": "step", "value": [0.0, 0.0, 200.0], "t_start": 0.1}}}
    loop = _loop("group_a", push)
    tr = loop.run(0.5, stop_on_slack=True)
    assert loop.ending is not None and loop.ending.kind == "slack", loop.ending
    assert 0.1 <= loop.ending.t < 0.3 and tr["min_T"][-1] < 0.0 and (tr["min_T"][:-1] >= 0.0).all()
    free = _loop("group_a", push)
    free.run(0.3)
    assert free.ending is None or free.ending.kind != "slack"


def test_a_command_link_without_latency_or_loss_is_the_lockstep_loop():
    """CommandLink(delay 0, loss 0) hands the plant each step's own commands: the
    loop is bit-identical to the one without a link; with one step of delay it is not."""
    import numpy as np
    from cable_sim.run_config import initial_condition
    from sanm_bringup.numpy_loop import CommandLink, NumpyLoop
    from sanm_bringup.scenarios import scenario_params
    p = scenario_params("group_b", {"sanm": {"enabled": True}})
    _s, f0, M0 = initial_condition(p)
    plain = NumpyLoop(p)
    plain.run(0.25)
    linked = NumpyLoop(p, link=CommandLink(3, 0, 0.0, 1, f0, M0))
    linked.run(0.25)
    np.testing.assert_array_equal(linked.plant.state_vector, plain.plant.state_vector)
    late = CommandLink(3, 1, 0.2, 1, f0, M0)
    delayed = NumpyLoop(p, link=late)
    delayed.run(0.25)
    assert not np.array_equal(delayed.plant.state_vector, plain.plant.state_vector)
    assert late.sent == 300 and 0 < late.lost < 300


def test_the_radio_link_sits_between_ground_station_and_vehicles():
    """link.* (sanm_common.link) in the ROS-free loop: an ideal link is the loop without one,
    bit for bit; a delay of d periods on the uplink or on the downlink gives the same loop
    once both ends hold real samples (the ground station acts on state k - d with the
    reference of k - d either way); the plant node refuses a link it does not apply yet."""
    import numpy as np
    from cable_sim.run_config import PlantRunConfig
    from sanm_common.errors import ConfigError
    plain = _loop("group_b", {"sanm": {"enabled": True}})
    plain.run(0.5)
    ideal = _loop("group_b", {"sanm": {"enabled": True}, "link": {"downlink": {"latency": 0.0}}})
    ideal.run(0.5)
    np.testing.assert_array_equal(ideal.plant.state_vector, plain.plant.state_vector)
    up = _loop("group_b", {"sanm": {"enabled": False}, "link": {"uplink": {"latency": 0.005}}})
    down = _loop("group_b", {"sanm": {"enabled": False}, "link": {"downlink": {"latency": 0.005}}})
    a, b = up.run(0.5), down.run(0.5)
    assert up.up.age(3, up.k - 1) == 2 and down.down.age(0, down.k - 1) == 2     # 5 ms = 2 periods
    assert not np.array_equal(up.plant.state_vector, plain.plant.state_vector)
    # the true errors are recorded, not the ground station's delayed view
    np.testing.assert_allclose(a["e_x"][1:], b["e_x"][1:], rtol=0, atol=2e-3)
    with pytest.raises(ConfigError, match="does not apply the radio link yet"):
        PlantRunConfig.from_params(down.params)
