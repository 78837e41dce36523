"""sanm_bringup.analysis.numpy_loop.NumpyLoop.run: how a run ends, and when (the marks a
sweep keeps: docs/status.md, issue 12)."""
from __future__ import annotations

import pytest


def _loop(name, overrides=None, overlays=None):
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import DEFAULT_OVERLAYS, scenario_params
    return NumpyLoop(scenario_params(name, overrides or {}, overlays or DEFAULT_OVERLAYS))


def test_a_completed_run_has_no_ending():
    loop = _loop("group_a", {"sanm": {"enabled": True}})
    tr = loop.run(0.25)
    assert loop.ending is None and len(tr["t"]) == 100


def test_the_printed_rates_end_group_a_when_the_loop_breaks():
    """The paper's printed SANM rates break Group A (docs/results.md): from t = 2.2 s their moments
    pass sim.max_moment, the plant holds each vehicle's last valid command (as the plant
    node does), and at t ~ 2.5 s a tension passes plant.cable.max_tension; the run ends
    there with the reason, not with an exception."""
    loop = _loop("group_a", {"sanm": {"enabled": True}}, ("stable", "paper_printed"))
    tr = loop.run(6.0)
    from sanm_bringup.analysis.numpy_loop import ENDINGS
    assert loop.ending is not None and loop.ending.kind in ENDINGS
    assert 2.2 < loop.ending.t < 3.0, loop.ending
    assert loop.hold.rejected > 0
    assert len(tr["t"]) == pytest.approx(loop.ending.t / loop.dt, abs=1)


def test_a_cable_that_goes_slack_does_not_end_the_run():
    """An upward push on the payload of 200 N from t = 0.1 s (Group A's payload weighs
    9.8 N) unloads the cables: they go slack (the hybrid plant), no tension is ever
    negative, and the run ends only when a limit of the run is passed (here the vehicles'
    thrust, clipped at 0, cannot catch a payload flying up at 190 m/s^2), never for slack."""
    import numpy as np
    from sanm_bringup.analysis.numpy_loop import ENDINGS
    push = {"disturbances": {"payload_force": {"type": "step", "value": [0.0, 0.0, 200.0], "t_start": 0.1}}}
    loop = _loop("group_a", push)
    tr = loop.run(1.0)
    assert "slack" not in ENDINGS
    assert loop.ending is None or loop.ending.kind in ENDINGS
    slack = ~tr["taut"].all(axis=1)
    assert slack.any() and not slack[tr["t"] + loop.dt < 0.1].any()     # (t: the period's start)
    assert (tr["min_T"] >= 0.0).all() and (tr["tension"] >= 0.0).all()
    assert (tr["tension"][~tr["taut"]] == 0.0).all() and (tr["length"] <= 1.0 + 1e-9).all()
    assert (tr["length"][~tr["taut"]] < 0.99).any()
    s = loop.cable_summary()
    assert s["slack_episodes"] >= 3 and s["slack_time"] > 0.0
    assert np.isclose(tr["length"][tr["taut"]], 1.0).all()


@pytest.mark.parametrize("plant,kind,t_max", [
    ({"collision_distance": 2.0}, "collision", 0.003),          # the vehicles hover 1.73 m apart
    ({"cable": {"max_tension": 3.0}}, "max_tension", 0.003),      # Group A hangs 3.3 N on each cable
    ({"thrust_range": [0.0, 10.0], "saturation_time": 0.1}, "saturation", 0.11),   # it needs 13.2 N
])
def test_each_limit_of_the_run_ends_it_with_its_kind(plant, kind, t_max):
    loop = _loop("group_a", {"plant": plant})
    loop.run(0.5)
    assert loop.ending is not None and loop.ending.kind == kind, loop.ending
    assert loop.ending.t <= t_max and "plant." in loop.ending.detail
    assert _loop("group_a").run(0.25) is not None


def test_an_actuator_delay_delays_what_the_rotors_apply_by_whole_periods():
    """plant.actuator_delay in the ROS-free loop: zero is the loop without one, bit for
    bit; 5 ms (2 periods) makes the rotors apply each held command two steps late."""
    import numpy as np
    plain = _loop("group_b", {"sanm": {"enabled": True}})
    plain.run(0.25)
    zero = _loop("group_b", {"sanm": {"enabled": True}, "plant": {"actuator_delay": 0.0}})
    zero.run(0.25)
    assert zero.actuator is None
    np.testing.assert_array_equal(zero.plant.state_vector, plain.plant.state_vector)
    late = _loop("group_b", {"sanm": {"enabled": True}, "plant": {"actuator_delay": 0.005}})
    held = []
    for _ in range(6):
        late.step()
        held.append((late.hold.f.copy(), late.applied_f.copy()))
    for k in range(2, 6):
        np.testing.assert_array_equal(held[k][1], held[k - 2][0])
    assert not np.array_equal(late.plant.state_vector, _loop("group_b", {"sanm": {"enabled": True}}).plant.state_vector)


def test_the_radio_link_sits_between_ground_station_and_vehicles():
    """link.* (sanm_common.link) in the ROS-free loop: an ideal link is the loop without one,
    bit for bit; a delay of d periods on the uplink or on the downlink gives the same loop
    once both ends hold real samples (the ground station acts on state k - d with the
    reference of k - d either way)."""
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
    PlantRunConfig.from_params(down.params)            # the graph applies it too (test_link_graph)
    with pytest.raises(ConfigError, match="link.downlink.loss must be in"):
        _loop("group_b", {"link": {"downlink": {"loss": 1.5}}})


def test_the_plant_holds_the_last_valid_command_as_the_plant_node_does():
    """A command beyond sim.max_moment (the printed rates' from t = 2.2 s) is rejected and
    counted, and the vehicle's last valid command is what the plant integrates (CommandHold)."""
    import numpy as np
    loop = _loop("group_a", {"sanm": {"enabled": True}}, ("stable", "paper_printed"))
    lines = []
    loop.hold.warn = lines.append
    applied = []
    while loop.checked_step(3.0) is None and not lines:
        applied.append(loop.applied_f.copy())
    applied.append(loop.applied_f.copy())
    assert lines and loop.cable_summary()["rejected_commands"] == loop.hold.rejected == len(lines)
    k = loop.k - 1                                           # the step whose commands were rejected
    for line in lines:                                       # "rejected command for quad<i> at step k: ..."
        i = int(line.split("quad")[1].split()[0]) - 1
        assert f"at step {k}:" in line and "sim.max_moment" in line
        assert applied[-1][i] == applied[-2][i]              # held: the step before's thrust
    free = _loop("group_a")
    free.run(0.05)
    assert free.hold.rejected == 0
