# Group E (paper Sec. 5 says only: altitude variations, fixed payload
# attitude, the disturbances of Group B). Project trajectory: figure_eight, its
# formula and parameters in config/base_controller.yaml (reference.figure_eight) and
# src/sanm_common/sanm_common/reference.py; see docs/scenarios.md.
/**:
  ros__parameters:
    scenario:
      name: "group_e"
      description: "figure-eight with a sinusoidal altitude change (project trajectory), fixed attitude"
    reference:
      type: "figure_eight"
    plant:
      m0: 5.0
      J0: [0.688, 0.594, 0.783]
    disturbances:
      payload_force: {type: "paper_group_b"}
      quad_force: {type: "noise", std: [0.3, 0.3, 0.3], bandwidth_hz: 2.0, seed: 11}
      quad_moment: {type: "noise", std: [0.002, 0.002, 0.002], bandwidth_hz: 2.0, seed: 21}
