# Geometry: the attachment circle's radius and the cable length (plant and controllers alike), Group B.
name: radius_x_length
description: "attachment radius x cable length, Group B"
base: group_b
controllers: [baseline, sanm]
duration: 30.0
stop_err: 3.0
axes:
  team.radius: {grid: [0.25, 0.5, 1.0, 1.5, 2.0]}        # [m]
  team.cable_length: {grid: [0.5, 1.0, 2.0, 3.0]}        # [m]
