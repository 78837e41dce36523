# The paper's printed values (seed paper Sec. 5) of every SANM parameter that
# config/overlays/stable.yaml (or stable_v1.yaml) changes, and no bounded-adaptation remedy. Layer it LAST to reproduce the closed-loop
# divergence of SANM as printed (docs/closed_loop.md §3, §4.5-4.7), e.g. on top of the
# stable overlay (then only the SANM rates differ from the stable comparison):
#   ... --params-file config/scenarios/group_a.yaml \
#       --params-file config/overlays/stable.yaml --params-file config/overlays/paper_printed.yaml
# The shared parts (controller.kq, kw, cable_feedforward, accel_estimate; set by the base
# file, by stable.yaml before session 2) are NOT printed in the paper, so this file has no printed value for
# them; the project defaults the study started from are listed, commented, at the end
# (docs/closed_loop.md §2, configuration "P0").
/**:
  ros__parameters:
    sanm:
      gamma_x: [5000.0, 5000.0, 1000.0]   # gamma_x1, gamma_x2, gamma_x3, paper Sec. 5
      gamma_R: [1500.0, 1500.0, 100.0]    # gamma_R1, gamma_R2, gamma_R3, paper Sec. 5
      eta_m: [0.01, 0.01, 0.01]           # eta_m1..3, paper Sec. 5
      eta_J: [0.01, 0.01, 0.01]           # eta_J1..3, paper Sec. 5
      robust:
        kind: "none"                      # the paper's laws have no bounded-adaptation remedy
# Project defaults (not printed in the paper) at the start of the study, "P0" in
# docs/closed_loop.md; uncomment to reproduce the baseline's divergence in Groups B-F too:
#    controller:
#      kq: 100.0
#      kw: 20.0
#      cable_feedforward: "filtered"
#      cable_ff_hz: 5.0
#      cable_ff_zeta: 1.0
#      accel_estimate: "command"
