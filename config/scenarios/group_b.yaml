# Group B (paper Sec. 5): real payload m0 = 5 kg, J0 = diag(0.688, 0.594, 0.783)
# against the reference model m0' = 1 kg, J0' = diag(1/8, 1/8, 1/6); the printed
# time-varying disturbance force on the payload; quadrotor disturbances on
# every vehicle (the paper applies "all types" without magnitudes: project
# values, docs/scenarios.md).
/**:
  ros__parameters:
    scenario:
      name: "group_b"
      description: "model mismatch + paper Group B payload force"
    plant:
      m0: 5.0
      J0: [0.688, 0.594, 0.783]
    disturbances:
      payload_force: {type: "paper_group_b"}
      quad_force: {type: "noise", std: [0.3, 0.3, 0.3], bandwidth_hz: 2.0, seed: 11}
      quad_moment: {type: "noise", std: [0.002, 0.002, 0.002], bandwidth_hz: 2.0, seed: 21}
