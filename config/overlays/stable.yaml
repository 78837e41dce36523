# Stable configuration for the SANM vs baseline comparison (docs/closed_loop.md §5).
# Layer it after the scenario file:
#   --params-file config/base_sim.yaml --params-file config/base_controller.yaml \
#   --params-file config/scenarios/group_b.yaml --params-file config/overlays/stable.yaml
# "controller" = parts shared by BOTH controllers (baseline and SANM get the same values);
# "sanm" = the SANM rates the linearisation or the runs show must change; a learning
# rate gets the largest one-significant-digit factor (on the printed value) that lies at
# least 1.4x inside the smallest stability boundary found at the hover / Group A / B / C
# operating points (docs/closed_loop.md §5).
# Every number quoted here is printed by bench/closed_loop_study.py.
/**:
  ros__parameters:
    controller:
      # no omega_id / d(omega_id)/dt feedforward: its filtered S^2 difference of q_id carries
      # the stiff vertical gains (kd_z = 200) into the cable loop; at 5 Hz the loop has real
      # unstable modes (Re s = +38..+45 1/s) and diverges within 2 s in Groups A, B, C; at 2 Hz
      # a quadrotor-attitude mode is unstable at Group B's ~50 deg cable tilt
      # (docs/closed_loop.md §4.1). Paper: not specified.
      cable_feedforward: "none"
      # x0'', Omega0' in a_i = the accelerations the payload controller commands
      # (U_x/m0_bar - g e3, U_R/J0_bar; = the repository default): exact for whatever mass
      # estimate either controller uses; 'filtered' (measured differences) has unstable
      # modes at hover, A and C; 'model' (F_d/m0') is as stable here but divides SANM's force
      # by m0' instead of m0_bar (docs/closed_loop.md §4.4).
      accel_estimate: "command"
      # cable gains (paper: not given), x2 of the project default 100 / 20: the least
      # damping ratio of the baseline loop over hover, Groups A, B, C and the ~50 deg cable
      # tilt of Group B at 7-8 s goes from 0.05 (100/20) to 0.15; kq >= 300 (kw 30) makes a
      # quadrotor-attitude mode unstable at that tilt (docs/closed_loop.md §4.2, §4.3).
      kq: 200.0                            # [1/s^2]
      kw: 40.0                             # [1/s]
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
