# Slack recovery (issue 24, project scenario): Group A's model-matched plant and paper
# circle, and at t = 5 s a short, strong upward gust on the payload: 15 N (1.5 times
# its weight) for 0.2 s. The cables go slack while the payload is lifted and the
# vehicles fly on their own (docs/equations.md §P); when they come taut again an
# impact jerks the system; both controllers must take the payload back and complete
# the 30 s. The report plots every cable's tension and length (slack_recovery_cables.png).
/**:
  ros__parameters:
    scenario:
      name: "slack_recovery"
      description: "Group A + a 15 N, 0.2 s upward gust on the payload at t = 5 s: cables slack, then taut again"
    disturbances:
      payload_force:
        type: "sum"
        components:          # (a mapping of named parts: a ROS 2 parameter file holds no list of mappings)
          up: {type: "step", value: [0.0, 0.0, 15.0], t_start: 5.0}
          down: {type: "step", value: [0.0, 0.0, -15.0], t_start: 5.2}
