# All of the above at once: 1000 random draws (seeded), Group B.
name: monte_carlo
description: "1000 draws over force and moment amplitude, payload mass and inertia, attachment radius and cable length"
base: group_b
controllers: [baseline, sanm]
duration: 30.0
stop_err: 3.0
draws: 1000
seed: 7
axes:
  disturbances.payload_force.scale: {uniform: [0.0, 3.0]}
  disturbances.payload_moment.scale: {uniform: [0.0, 3.0]}
  plant.m0: {uniform: [1.0, 9.0]}
  plant.J0: {uniform: [0.5, 2.0], scale: true}
  team.radius: {uniform: [0.5, 1.5]}
  team.cable_length: {uniform: [0.5, 2.0]}
fixed:                    # Group B has no payload moment: add Group C's, scaled by its axis
  disturbances.payload_moment.type: "paper_group_c"
