# stable_v1: the stable SANM configuration of sessions 2-8 (the default overlay until issue 20),
# kept for comparison (docs/closed_loop.md §10). Layer it instead of stable.yaml:
#   --params-file config/overlays/stable_v1.yaml
# Stable configuration for the SANM vs baseline comparison (docs/closed_loop.md §5).
# Layer it after the scenario file:
#   --params-file config/base_sim.yaml --params-file config/base_controller.yaml \
#   --params-file config/scenarios/group_b.yaml --params-file config/overlays/stable.yaml
# "sanm" = the SANM rates the linearisation or the runs show must change; a learning
# rate gets the largest one-significant-digit factor (on the printed value) that lies at
# least 1.4x inside the smallest stability boundary found at the hover / Group A / B / C
# operating points (docs/closed_loop.md §5).
# Every number quoted here is printed by studies/closed_loop.py.
/**:
  ros__parameters:
    # The shared cable parts this overlay used to set (cable_feedforward none, accel_estimate
    # command, kq 200, kw 40; closed_loop.md §4.1-4.4) are config/base_controller.yaml's
    # defaults since session 2 (closed_loop.md §8.6): same values for both controllers.
    sanm:
      # x0.4 on the horizontal slices: they add a stiffness gamma |h(0)|^2 p22 (32.6 printed
      # against kp = 20) to the lightly damped horizontal payload-cable mode; stability
      # boundary x0.59 (hover, Group A); vertical slice unchanged (docs/closed_loop.md §4.5)
      gamma_x: [2000.0, 2000.0, 1000.0]
      # roll/pitch x0.7 (boundary x1.02: the printed slices add a stiffness 3726 against
      # kR0 = 20, a ~61 rad/s mode with zeta ~ 0); yaw x0.07 (boundary x0.10: payload yaw is
      # actuated through the cable directions, the slow path) (docs/closed_loop.md §4.6)
      gamma_R: [1050.0, 1050.0, 7.0]
      # x10: with the printed rate the mass slices drift to m0_max = 6 kg and the loop diverges
      # (Group B at 13.3 s, Group E at 17.4 s); x3 still diverges at 54.4 s in a 60 s Group B
      # run (docs/closed_loop.md §4.7)
      eta_m: [0.1, 0.1, 0.1]
      # eta_J, r_x, r_R, c_R, s_m, s_J, m0_max, J0_max: printed/project values kept
      # (no run or linearisation needs a change, docs/closed_loop.md §4.8)
