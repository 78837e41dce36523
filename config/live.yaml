# The live view's parameters (ros2 run sanm_bringup live_view; `run --live` and
# `demo --live` pass this file, then --live-host/--live-port). Every value is
# the node's default too (tests/sanm_bringup/test_live_view.py holds them equal).
/**:
  ros__parameters:
    live:
      host: "127.0.0.1"          # loopback only; 0.0.0.0 to serve other machines
      port: 8765                 # Foxglove's default; 0: any free port
      backlog: 512               # [messages] data queued per client before its oldest is dropped
      sndbuf: 0                  # [bytes] a client socket's send buffer (0: the kernel's)
      discovery_period: 0.5      # [s wall] how often new graph topics are looked for
      topics: [""]               # serve only these (empty: every topic)
      source: "taps"             # taps: each topic's /_live copy (sim.live_tap_rate a wall second) | topics: every message
      max_rate: 0.0              # [Hz wall] per topic, the newest each time (0: every message)
      nice: 10                   # the live view process's niceness (0..19): the control loop gets the CPU first
