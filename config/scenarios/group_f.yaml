# Group F (paper Sec. 5 says only: altitude variations, fixed payload
# attitude, the disturbances of Group B). Project trajectory: smooth_box, its
# formula and parameters in config/base_controller.yaml (reference.smooth_box) and
# src/sanm_common/sanm_common/reference.py; see docs/scenarios.md.
/**:
  ros__parameters:
    scenario:
      name: "group_f"
      description: "smooth-cornered box with a 1.5 m climb (project trajectory), fixed attitude"
    reference:
      type: "smooth_box"
    plant:
      m0: 5.0
      J0: [0.688, 0.594, 0.783]
    disturbances:
      payload_force: {type: "paper_group_b"}
      quad_force: {type: "noise", std: [0.3, 0.3, 0.3], bandwidth_hz: 2.0, seed: 11}
      quad_moment: {type: "noise", std: [0.002, 0.002, 0.002], bandwidth_hz: 2.0, seed: 21}
