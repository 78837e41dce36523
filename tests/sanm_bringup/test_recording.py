"""sanm_bringup.recording.Completeness: when is a bag complete at the end of a run."""
from __future__ import annotations

from sanm_bringup.recording import Completeness

MS = 1_000_000


def _c():
    c = Completeness(["/system_state", "/cable_setpoints", "/quad1/command"], "/system_state")
    c.last.update({"/system_state": 500 * MS, "/cable_setpoints": 250 * MS})
    return c


def test_complete_when_every_recorded_per_step_topic_reached_the_last_state():
    c = _c()
    c.last["/cable_setpoints"] = 500 * MS
    recorded = ["/system_state", "/cable_setpoints", "/clock"]        # /quad1/command never published
    assert c.shortfall(500 * MS, recorded) == {}
    assert c.verdict(500 * MS, recorded) == "complete"


def test_the_short_topics_and_where_they_end():
    c = _c()
    recorded = ["/system_state", "/cable_setpoints", "/quad1/command"]
    assert c.shortfall(500 * MS, recorded) == {"/cable_setpoints": 250 * MS, "/quad1/command": None}
    assert c.verdict(500 * MS, recorded) == ("incomplete: the last state is at 0.5000 s; "
                                             "/cable_setpoints ends at 0.2500 s, /quad1/command ends at nothing")


def test_a_topic_whose_publisher_is_gone_is_not_waited_for_but_is_reported():
    c = _c()
    recorded = ["/system_state", "/cable_setpoints"]
    assert c.shortfall(500 * MS, recorded, alive=lambda t: t != "/cable_setpoints") == {}
    assert c.verdict(500 * MS, recorded).startswith("incomplete")


def test_without_a_final_status_the_last_recorded_state_is_the_end():
    c = _c()
    assert c.end(None) == 500 * MS
    assert c.shortfall(None, ["/cable_setpoints"]) == {"/cable_setpoints": 250 * MS}
    assert Completeness(["/a"], "/system_state").shortfall(None, ["/a"]) == {}     # nothing known yet
