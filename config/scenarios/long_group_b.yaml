# Long Group B (issue 20): the paper's Group B mismatch (m0 = 5 kg, J0 = diag(0.688, 0.594,
# 0.783) against m0' = 1 kg, J0' = diag(1/8, 1/8, 1/6)) and its payload force family with
# the printed amplitudes, but at fixed frequencies, for 600 s. The printed force
# 15 sin(sin(0.02 t) t) is a chirp whose frequency grows without bound (~2 rad/s at 100 s,
# docs/closed_loop.md §7), which no wind does; here each chirp is replaced by a sinusoid at
# its mean frequency over the paper's 30 s (d/dt of the phase averaged over [0, 30] s):
#   x: 15 sin(w_x t),      w_x = sin(0.6) = 0.5646 rad/s   (phase sin(0.02 t) t at 30 s / 30 s)
#   y: 15 sin(-w_y t),     w_y = cos(1.2) = 0.3624 rad/s   (phase cos(0.04 t + pi) t = -cos(0.04 t) t)
#   z: -25 sin(1.5 t)      (fixed already in the paper)
#   + (1, 5, 1) cos(0.5 t) N, as printed
# The quadrotor force and moment noise of group_b.yaml. docs/scenarios.md.
/**:
  ros__parameters:
    scenario:
      name: "long_group_b"
      description: "Group B mismatch and force family at fixed frequencies, 600 s"
    sim:
      duration: 600.0
    plant:
      m0: 5.0
      J0: [0.688, 0.594, 0.783]
    disturbances:
      payload_force:
        type: "sum"
        components:
          chirp_x: {type: "sinusoid", amplitude: [15.0, 0.0, 0.0], frequency_hz: [0.08986564, 0.0, 0.0]}   # 0.5646 rad/s
          chirp_y: {type: "sinusoid", amplitude: [0.0, -15.0, 0.0], frequency_hz: [0.0, 0.05767103, 0.0]}  # 0.3624 rad/s
          z: {type: "sinusoid", amplitude: [0.0, 0.0, -25.0], frequency_hz: [0.0, 0.0, 0.23873241]}        # 1.5 rad/s
          cos_half: {type: "sinusoid", amplitude: [1.0, 5.0, 1.0], frequency_hz: [0.07957747, 0.07957747, 0.07957747],
                     phase: [1.5707963267948966, 1.5707963267948966, 1.5707963267948966]}                  # cos(0.5 t)
      quad_force: {type: "noise", std: [0.3, 0.3, 0.3], bandwidth_hz: 2.0, seed: 11}
      quad_moment: {type: "noise", std: [0.002, 0.002, 0.002], bandwidth_hz: 2.0, seed: 21}
