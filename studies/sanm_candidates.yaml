# Candidate SANM configurations for studies/sanm_tuning.py (docs/closed_loop.md §10).
# Each maps to the sanm overrides on top of config/base_controller.yaml (SANM on).
stable_v1:                 # config/overlays/stable_v1.yaml (sessions 2-8)
  gamma_x: [2000.0, 2000.0, 1000.0]
  gamma_R: [1050.0, 1050.0, 7.0]
  eta_m: [0.1, 0.1, 0.1]
gentle:                    # the independent prototype's rates (issue 20): printed gamma_x/10, gamma_R/100, eta_m x10, eta_J x100
  gamma_x: [500.0, 500.0, 100.0]
  gamma_R: [15.0, 15.0, 1.0]
  eta_m: [0.1, 0.1, 0.1]
  eta_J: [1.0, 1.0, 1.0]
s800:                      # margins-limited rates, sigma-modification
  gamma_x: [800.0, 800.0, 100.0]
  gamma_R: [5.0, 5.0, 1.0]
  eta_m: [0.1, 0.1, 0.1]
  eta_J: [1.0, 1.0, 1.0]
  robust: {kind: "sigma", sigma: {m: 0.3, J: 0.05, W_x: 0.05, W_R: 0.05}}
e800:                      # the same rates, e-modification
  gamma_x: [800.0, 800.0, 100.0]
  gamma_R: [5.0, 5.0, 1.0]
  eta_m: [0.1, 0.1, 0.1]
  eta_J: [1.0, 1.0, 1.0]
  robust: {kind: "e_mod", e_mod: {m: 300.0, J: 100.0, W_x: 50.0, W_R: 50.0}}
p800:                      # the same rates, projection
  gamma_x: [800.0, 800.0, 100.0]
  gamma_R: [5.0, 5.0, 1.0]
  eta_m: [0.1, 0.1, 0.1]
  eta_J: [1.0, 1.0, 1.0]
  robust: {kind: "projection"}
stable:                    # the shipped default (config/overlays/stable.yaml, issue 20)
  overlay: stable
