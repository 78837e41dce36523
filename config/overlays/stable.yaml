# The SANM configuration of the comparison (issue 20; docs/closed_loop.md §10): layer it
# after the scenario file (every run of the project does, sanm_bringup.scenarios):
#   --params-file config/base_sim.yaml --params-file config/base_controller.yaml \
#   --params-file config/scenarios/group_b.yaml --params-file config/overlays/stable.yaml
# Designed for margins first: at every linearisation point of docs/closed_loop.md (hover,
# Groups A, B, C, Group B at 7.0 / 7.5 / 8.0 s) every oscillatory mode has zeta >= 0.1 and
# no mode a positive real part (the mass / inertia drift modes included), the linearised
# loop tolerates the same downlink delay as the baseline's at every point, and both 600 s
# long runs complete. Among the settings that do, this one has the largest advantage
# (studies/sanm_tuning.py, studies/sanm_tradeoff.py). The configuration before issue 20 is
# config/overlays/stable_v1.yaml; the paper's printed rates: layer paper_printed.yaml last.
# The shared parts (kq, kw, feedforwards, accel estimate) are config/base_controller.yaml's,
# alike for both controllers; nothing here changes the baseline.
/**:
  ros__parameters:
    sanm:
      # x0.16 of the printed horizontal rate: the slices add a stiffness gamma |h(0)|^2 p22 to the
      # horizontal payload-cable mode (zeta 0.147 for the baseline at hover); 800 leaves it at
      # zeta 0.105 (docs/results/sanm_tuning.md). Vertical x0.1 (its stiffness is harmless, its
      # learning slow).
      gamma_x: [800.0, 800.0, 100.0]
      # roll/pitch x0.0033, yaw x0.01: with the Group B inertia 5.5x the reference model the
      # rotational loop runs at ~0.2 of its gains, and a roll/pitch rate of 15 leaves the
      # payload-rate / cable-direction mode of Group B at 7.5 s at zeta 0.070 (sanm_tuning.md,
      # 'gentle'); 5 keeps every mode at zeta >= 0.105
      gamma_R: [5.0, 5.0, 1.0]
      # eta x3 of the printed (the mass rate 1/eta x0.33), with the sigma-modification below
      # holding the frozen-time drift mode negative at every point (docs/closed_loop.md §10)
      eta_m: [0.03, 0.03, 0.03]
      # eta x100 of the printed (the inertia rate x0.01): the Group B attitude has almost no
      # excitation; a faster law only drifts
      eta_J: [1.0, 1.0, 1.0]
      robust:
        kind: "sigma"                  # sigma-modification (robust_adaptation.py, docs/equations.md §3.6)
        sigma:
          m: 1.0                       # [1/s] mass slices towards 1/m0'
          J: 0.05                      # [1/s] inertia slices towards 1/J0'
          W_x: 0.01                    # [1/s] translational weights towards 0
          W_R: 0.01                    # [1/s] rotational weights towards 0
      # eta_m / eta_J, r_x, r_R, c_R, s_m, s_J, m0_max, J0_max, Q: printed / project values kept
