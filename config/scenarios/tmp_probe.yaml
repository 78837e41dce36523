/**:
  ros__parameters:
    scenario:
      name: "tmp_probe"
    controller:
      accel_estimate: "model"
      cable_feedforward: "none"
    sim:
      duration: 5.0
