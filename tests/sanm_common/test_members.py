"""sanm_common.members: a wait for the graph names who is missing by role and
vehicle, and a discovery problem as such."""
from __future__ import annotations

from sanm_common import members

ENV = {"ROS_DOMAIN_ID": "7", "ROS_DISCOVERY_SERVER": "10.0.0.9:11811"}


def test_roles_by_name_and_vehicle():
    assert members.role("/quad2/attitude_controller") == "quad2's attitude controller (/quad2/attitude_controller)"
    assert members.role("recorder") == "the recorder (/recorder)"
    assert members.role("/someone") == "/someone"


def test_the_plants_start_up_line_names_the_missing_vehicle():
    """Was: 'graph incomplete after 120 s: 2 of 3 subscribers of /system_state', quad2 not named."""
    line = members.graph_incomplete(120.0, 2, ["/cable_controller", "/payload_controller"], 3, [2],
                                    ["/quad2/attitude_controller", "/recorder"], peers=4, env=ENV)
    assert line.startswith("graph incomplete after 120.0 s: 2 of 3 subscribers of /system_state "
                           "(/cable_controller, /payload_controller); nobody on /quad2/odom; never joined: "
                           "quad2's attitude controller (/quad2/attitude_controller), the recorder (/recorder)")
    assert "ROS_DOMAIN_ID=7" in line and "ROS_DISCOVERY_SERVER=10.0.0.9:11811" in line


def test_nobody_found_is_a_discovery_problem():
    line = members.graph_incomplete(15.0, 0, [], 3, [], ["/payload_controller"], peers=0, env=ENV)
    assert "no other process found on this ROS domain: a discovery problem (this side: ROS_DOMAIN_ID=7" in line
    assert members.no_plant(120.0, 0, ENV).startswith(
        "no plant (/cable_sim) within 120 s: no other process found on this ROS domain: a discovery problem")
    assert "not started, or not discoverable" in members.no_plant(120.0, 3, ENV)
