# Time to failure (issue 20): how long each method keeps the payload under Group B's force
# family at fixed frequencies (config/scenarios/long_group_b.yaml, 600 s), the amplitude
# times a scale, SANM with and without its remedy (config/overlays/no_remedy.yaml: the
# shipped rates, sanm.robust.kind none). A run that completes has a time to failure of at
# least its length; one that ends early fails at its ending's time: a run of length L
# fails where that time is < L (sweep report: the table and time_to_failure.png).
name: time_to_failure
description: "long_group_b force amplitude x time to failure (600 s), SANM with and without the remedy"
base: long_group_b
controllers: [baseline, sanm, "sanm:stable+no_remedy"]
duration: 600.0           # [s] the longest run asked about
stop_err: 3.0             # [m] position error at which a run counts as diverged (as every sweep)
axes:
  disturbances.payload_force.scale: {grid: [1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 2.0]}   # [-] x long_group_b's force
metrics: [rms_pos_err_m, max_pos_err_m, rms_att_err, min_tension_n, final_m0_hat, final_j0_hat, sim_s]
