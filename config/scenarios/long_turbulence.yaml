# Long turbulence (issue 20): 600 s of the paper circle with the paper's Group B mismatch
# (m0 = 5 kg, J0 = diag(0.688, 0.594, 0.783) against m0' = 1 kg, J0' = diag(1/8, 1/8, 1/6))
# under stationary Dryden turbulence (MIL-HDBK-1797 low-altitude model, cable_sim.disturbances
# type "dryden"), seeded, on the payload and on every vehicle. docs/scenarios.md, "Long runs".
#   moderate turbulence: W20 = 30 kt = 15.43 m/s (wind at 20 ft), altitude h = 10 ft (the
#   model's lowest; the team flies at ~1 m): sigma_w = 0.1 W20 = 1.543 m/s,
#   sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4 = 3.029 m/s,
#   L_w = h = 3.05 m, L_u = L_v = h / (0.177 + 0.000823 h)^1.2 = 23.05 m; airspeed V = 5 m/s
#   (the mean wind the vehicles hold against).
#   force = gain * gust, gain = rho C_D A V (drag linearised about V): payload C_D A = 0.3 m^2
#   -> 1.838 N s/m (sigma_F = 5.6 N horizontal, 2.8 N vertical); vehicle C_D A = 0.05 m^2
#   -> 0.306 N s/m (sigma_F = 0.93 / 0.47 N). The mean wind's steady drag is left out (the
#   integral terms would take it); only the turbulence is applied.
/**:
  ros__parameters:
    scenario:
      name: "long_turbulence"
      description: "Group B mismatch under moderate Dryden turbulence, paper circle, 600 s"
    sim:
      duration: 600.0
    plant:
      m0: 5.0
      J0: [0.688, 0.594, 0.783]
    disturbances:
      payload_force: {type: "dryden", sigma: [3.029, 3.029, 1.543], length: [23.05, 23.05, 3.05],
                      airspeed: 5.0, gain: [1.838, 1.838, 1.838], seed: 31}
      quad_force: {type: "dryden", sigma: [3.029, 3.029, 1.543], length: [23.05, 23.05, 3.05],
                   airspeed: 5.0, gain: [0.306, 0.306, 0.306], seed: 41}
