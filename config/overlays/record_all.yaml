# Record every topic of the graph, the per-vehicle views /quad<i>/odom and
# /quad<i>/cable_setpoint too (config/base_sim.yaml's recorder.exclude_regex leaves them
# out: the bag holds each already, in /system_state and /cable_setpoints; docs/usage.md §5).
# Layer it after the others, e.g. `run group_b --overlay stable record_all`,
# `demo --overlay stable record_all`.
/**:
  ros__parameters:
    recorder:
      exclude_regex: ""
