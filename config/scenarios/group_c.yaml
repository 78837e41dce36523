# Group C (paper Sec. 5): Group B's plant; the printed disturbance moment
# Delta_R0 = (10 sin(t - 5), 0, 0) N m along b01 from t = 5 s; quadrotor
# disturbances as in Group B.
/**:
  ros__parameters:
    scenario:
      name: "group_c"
      description: "model mismatch + paper Group C payload moment from t = 5 s"
    plant:
      m0: 5.0
      J0: [0.688, 0.594, 0.783]
    disturbances:
      payload_moment: {type: "paper_group_c"}
      quad_force: {type: "noise", std: [0.3, 0.3, 0.3], bandwidth_hz: 2.0, seed: 11}
      quad_moment: {type: "noise", std: [0.002, 0.002, 0.002], bandwidth_hz: 2.0, seed: 21}
