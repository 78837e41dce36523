"""sanm_common.topics: the decimated topics' one parser (Decimations)."""
from __future__ import annotations

import pytest

from sanm_common import topics
from sanm_common.config import Tracked
from sanm_common.errors import ConfigError

VIEWS = {"clock_decimation": 4, "odometry_decimation": 4, "marker_decimation": 20, "wrench_decimation": 0}


def test_decimations_from_the_sim_section_and_by_topic():
    d = topics.Decimations.from_sim({**VIEWS, "diagnostics_decimation": 10})
    assert (d.clock, d.odometry, d.marker, d.wrench, d.diagnostics) == (4, 4, 20, 0, 10)
    assert d.by_topic() == {topics.CLOCK: 4, topics.PAYLOAD_ODOM: 4, topics.TF: 4, topics.MARKERS: 20,
                            topics.PAYLOAD_WRENCH: 0, topics.DIAGNOSTICS: 10}
    assert topics.Decimations.from_sim(VIEWS).diagnostics == 1           # its default


def test_decimations_mark_their_keys_read():
    sim = Tracked({**VIEWS, "diagnostics_decimation": 2, "typo_decimation": 3})
    topics.Decimations.from_sim(sim)
    with pytest.raises(ConfigError, match="typo_decimation"):
        sim.check_all_read("sim")


@pytest.mark.parametrize("sim, line", [
    ({**VIEWS, "diagnostics_decimation": 0}, "sim.diagnostics_decimation must be >= 1 [steps]"),
    ({**VIEWS, "marker_decimation": -1}, "sim.marker_decimation must be a non-negative integer, got -1"),
    ({**VIEWS, "clock_decimation": 2.5}, "sim.clock_decimation must be a non-negative integer, got 2.5"),
    ({k: v for k, v in VIEWS.items() if k != "wrench_decimation"}, "missing parameter sim.wrench_decimation"),
])
def test_decimations_name_the_key_that_is_wrong(sim, line):
    with pytest.raises(ConfigError, match=line.replace("[", r"\[").replace("]", r"\]").replace(".", r"\.")):
        topics.Decimations.from_sim(sim)
