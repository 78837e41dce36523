# Group B family: the printed payload force times a scale (0 = none, 1 = the paper's)
# against the real payload mass (the controllers' reference model stays m0' = 1 kg).
name: force_x_mass
description: "Group B force amplitude x payload mass (reference model m0' = 1 kg)"
base: group_b
controllers: [baseline, sanm]
duration: 30.0            # [s] simulated per run
stop_err: 3.0             # [m] position error at which a run counts as diverged
axes:
  disturbances.payload_force.scale: {grid: [0.0, 0.5, 1.0, 2.0, 4.0]}   # [-] x the printed force
  plant.m0: {grid: [1.0, 3.0, 5.0, 7.0, 9.0]}                            # [kg]
metrics: [rms_pos_err_m, max_pos_err_m, rms_att_err, max_att_err, rms_cable_dir_err, min_tension_n, final_m0_hat, final_j0_hat, sim_s]
