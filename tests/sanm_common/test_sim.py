"""sanm_common.sim: the control period's one definition, read by every stage."""
import pytest

from sanm_common.config import Tracked
from sanm_common.errors import ConfigError
from sanm_common.sim import SimClock


def test_period_is_one_over_the_rate_and_counts_steps():
    c = SimClock.from_params({"sim": {"control_rate": 400}})
    assert c.control_rate == 400.0 and c.dt == 1.0 / 400.0
    assert c.steps(30.0) == 12000 and c.step_at(1.0025) == 401


@pytest.mark.parametrize("sim, msg", [({}, "missing parameter sim.control_rate"),
                                      ({"control_rate": 0}, "sim.control_rate must be > 0"),
                                      ({"control_rate": "fast"}, "sim.control_rate must be a number"),
                                      ({"control_rate": True}, "sim.control_rate must be a number")])
def test_a_bad_rate_is_one_line_naming_it(sim, msg):
    with pytest.raises(ConfigError, match=msg):
        SimClock.from_params({"sim": sim})


def test_no_sim_section_names_it():
    with pytest.raises(ConfigError, match="missing parameter section 'sim'"):
        SimClock.from_params({})


def test_a_tracked_section_records_the_read():
    """The plant's PlantRunConfig refuses keys nobody read: the clock's read counts."""
    sim = Tracked({"control_rate": 200.0})
    SimClock.from_params({"sim": sim})
    sim.check_all_read("sim")


def test_every_stage_takes_the_same_period():
    """The plant, the ROS-free loop and the controllers' nominal dt: one value."""
    from cable_sim.run_config import PlantRunConfig
    from sanm_bringup.analysis.numpy_loop import NumpyLoop
    from sanm_bringup.common.scenarios import scenario_params
    p = scenario_params("group_b")
    dt = SimClock.from_params(p).dt
    assert PlantRunConfig.from_params(p).period == dt
    assert NumpyLoop(p).dt == dt
