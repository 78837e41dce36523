"""sanm_bringup.bags.recording: when is a bag complete at the end of a run
(Completeness) and when may it close (Drain), the recorder's settings, which
topics it takes (TopicChoice) and its gate (Gate); all without ROS."""
from __future__ import annotations

import re

import pytest

from sanm_bringup.bags.recording import Completeness, Drain, Gate, RecorderSettings, TopicChoice
from sanm_common import topics
from sanm_common.errors import ConfigError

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


def test_drain_closes_once_complete_and_quiet_or_at_the_timeout():
    d = Drain(timeout=5.0, quiet=0.3)
    done = [False]
    assert not d.settled(0.0, 10, lambda: done[0])
    assert not d.settled(0.2, 12, lambda: done[0])        # messages still coming
    assert not d.settled(0.6, 12, lambda: done[0])        # quiet 0.4 s but not complete
    done[0] = True
    assert not d.settled(0.4, 13, lambda: done[0])        # a message came: quiet starts again
    assert d.settled(0.8, 13, lambda: done[0])            # quiet 0.4 s and complete
    late = Drain(timeout=5.0)
    assert not late.settled(100.0, 0, lambda: False)
    assert not late.settled(104.9, 0, lambda: False)
    assert late.settled(105.1, 0, lambda: False)          # never complete: the timeout


def test_settings_name_a_missing_or_existing_output(tmp_path):
    with pytest.raises(ConfigError, match="recorder.output"):
        RecorderSettings.from_params({"recorder": {}})
    with pytest.raises(ConfigError, match="exists already"):
        RecorderSettings.from_params({"recorder": {"output": str(tmp_path)}})


def test_settings_compress_by_default_and_refuse_a_compress_that_is_not_a_bool(tmp_path):
    out = {"output": str(tmp_path / "bag")}
    assert RecorderSettings.from_params({"recorder": out}).compress is True
    assert RecorderSettings.from_params({"recorder": {**out, "compress": False}}).compress is False
    with pytest.raises(ConfigError, match="recorder.compress: true or false expected, got 'no'"):
        RecorderSettings.from_params({"recorder": {**out, "compress": "no"}})


def test_settings_expect_the_run_s_topics_but_the_gate(tmp_path):
    s = RecorderSettings.from_params({"recorder": {"output": str(tmp_path / "bag")}, "plant": {"n": 4}})
    assert s.n == 4 and s.gate == topics.SYSTEM_STATE
    assert set(s.expect) == set(topics.graph_topics(4)) - {topics.SYSTEM_STATE}
    bare = RecorderSettings.from_params({"recorder": {"output": str(tmp_path / "b2")}})
    assert bare.n is None and bare.expect == []


def test_settings_exclude_the_regex_s_topics_and_do_not_wait_for_them(tmp_path):
    from sanm_bringup.common.scenarios import scenario_params
    shipped = scenario_params("group_b")["recorder"]["exclude_regex"]
    s = RecorderSettings.from_params({"recorder": {"output": str(tmp_path / "bag"), "exclude_regex": shipped},
                                      "plant": {"n": 3}})
    left = {topics.quad_odom(i) for i in (1, 2, 3)} | {topics.quad_cable_setpoint(i) for i in (1, 2, 3)}
    assert set(s.expect) == set(topics.graph_topics(3)) - {topics.SYSTEM_STATE} - left
    assert not any(s.wanted(t) for t in left) and s.wanted(topics.quad_command(1)) and s.wanted("/cable_setpoints")
    assert not s.wanted("/quad12/odom") and s.wanted("/quad1/odometry")
    every = RecorderSettings.from_params({"recorder": {"output": str(tmp_path / "b2"), "exclude_regex": ""},
                                          "plant": {"n": 3}})
    assert every.exclude is None and set(every.expect) == set(topics.graph_topics(3)) - {topics.SYSTEM_STATE}
    overlay = scenario_params("group_b", overlays=("stable", "record_all"))     # config/overlays/record_all.yaml
    rec = RecorderSettings.from_params({**overlay, "recorder": {**overlay["recorder"], "output": str(tmp_path / "b3")}})
    assert rec.exclude is None and all(rec.wanted(t) for t in left)


def test_settings_wait_only_for_the_topics_they_record(tmp_path):
    only = [topics.SYSTEM_STATE, topics.quad_command(1)]
    s = RecorderSettings.from_params({"recorder": {"output": str(tmp_path / "bag"), "topics": only}, "plant": {"n": 3}})
    assert s.expect == [topics.quad_command(1)]


@pytest.mark.parametrize("bad, line", [("(", "recorder.exclude_regex: not a regular expression"),
                                       (3, "recorder.exclude_regex: a regular expression (a string) expected, got 3"),
                                       ("state", "recorder.exclude_regex 'state' leaves out the gate topic /system_state")])
def test_settings_name_an_exclude_regex_that_is_not_one(tmp_path, bad, line):
    with pytest.raises(ConfigError, match=re.escape(line)):
        RecorderSettings.from_params({"recorder": {"output": str(tmp_path / "bag"), "exclude_regex": bad}})


def _choice(tmp_path, **rec):
    s = RecorderSettings.from_params({"recorder": {"output": str(tmp_path / "bag"), **rec}, "plant": {"n": 3}})
    return TopicChoice(s, known_types={"sanm_msgs/msg/SystemState", "std_msgs/msg/String",
                                       "sanm_msgs/msg/Disturbances"})


def test_topic_choice_takes_the_graph_s_type_and_warns_once_of_a_stranger(tmp_path):
    c = _choice(tmp_path)
    assert c.discovered(topics.DISTURBANCES, ["std_msgs/msg/String"], True) is None     # only the stranger
    assert c.discovered(topics.DISTURBANCES, ["std_msgs/msg/String", "sanm_msgs/msg/Disturbances"],
                        True) == "sanm_msgs/msg/Disturbances"
    assert len(c.warnings) == 1 and "std_msgs/msg/String" in c.warnings[0]
    assert c.discovered("/chatter", ["std_msgs/msg/String"], True) == "std_msgs/msg/String"
    assert c.discovered("/rosout", ["std_msgs/msg/String"], True) is None
    assert c.discovered(topics.ALIVE_PREFIX + "/cable_sim", ["std_msgs/msg/String"], True) is None
    assert c.discovered("/odd", ["pkg/msg/Unknown"], True) is None
    assert c.discovered("/odd", ["pkg/msg/Unknown"], True) is None
    assert sum("unknown type" in w for w in c.warnings) == 1


def test_topic_choice_holds_the_gate_until_it_opens(tmp_path):
    c = _choice(tmp_path)
    assert c.discovered(topics.SYSTEM_STATE, ["sanm_msgs/msg/SystemState"], False) is None
    assert c.discovered(topics.SYSTEM_STATE, ["sanm_msgs/msg/SystemState"], True) == "sanm_msgs/msg/SystemState"
    assert topics.SYSTEM_STATE not in dict(c.named(False))
    assert dict(c.named(True))[topics.SYSTEM_STATE] == "sanm_msgs/msg/SystemState"
    only = _choice(tmp_path, topics=[topics.DISTURBANCES])
    assert [t for t, _ in only.named(True)] == [topics.DISTURBANCES]
    assert only.discovered("/chatter", ["std_msgs/msg/String"], True) is None


def test_gate_opens_when_every_expected_topic_is_connected_and_reminds_meanwhile():
    g = Gate(["/a", "/b"], "/system_state", remind=10.0)
    up = {"/a"}
    assert g.update(0.0, up.__contains__) is None and not g.open
    assert "/b" in g.update(10.5, up.__contains__)        # the reminder names what is missing
    up.add("/b")
    assert "subscribing /system_state" in g.update(11.0, up.__contains__) and g.open
    assert Gate([], "/system_state").open
