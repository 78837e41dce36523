# Group C family: the printed payload moment (10 N m from t = 5 s) times a scale against
# the real payload inertia as a multiple of Group C's J0 = diag(0.688, 0.594, 0.783).
name: moment_x_inertia
description: "Group C moment amplitude x payload inertia (x Group C's J0)"
base: group_c
controllers: [baseline, sanm]
duration: 30.0
stop_err: 3.0
axes:
  disturbances.payload_moment.scale: {grid: [0.0, 0.5, 1.0, 2.0, 4.0]}  # [-] x the printed moment
  plant.J0: {grid: [0.25, 0.5, 1.0, 2.0, 4.0], scale: true}             # [-] x J0
