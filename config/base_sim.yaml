# Plant, simulation and recording parameters shared by every scenario.
# ROS 2 parameter file: every node takes what it needs from the one set, e.g.
#   ros2 run cable_sim cable_sim_node --ros-args \
#     --params-file config/base_sim.yaml --params-file config/base_controller.yaml \
#     --params-file config/scenarios/group_b.yaml
# Later files override earlier ones. Values marked "paper" are from
# Sec. 5 of the seed paper; "project" values are our choices, justified in
# docs/equations.md (controller side) and docs/scenarios.md (plant side).
/**:
  ros__parameters:
    scenario:
      name: "base"
      description: "defaults shared by all scenarios"
    sim:
      control_rate: 400.0        # [Hz] paper: SANM runs at 400 Hz
      duration: 30.0             # [s] project (paper figures span 30 s)
      max_duration: 3600.0       # [s] the longest run accepted (1.44 M steps at 400 Hz); raise it to go longer
      mode: "lockstep"           # lockstep | realtime
      lockstep_timeout: 10.0     # [s wall] silent-vehicle timeout
      startup_timeout: 120.0     # [s wall] for every node to come up (first start in a fresh clone JIT-compiles)
      resend_period: 0.25        # [s wall] resend state k while nobody answers (discovery)
      start_delay: 0.5           # [s wall] settle after every expected subscriber appeared
      min_state_subscribers: 0   # [-] wait for this many /system_state subscribers before step 0
      wait_for_vehicles: false   # also wait for a subscriber on every /quad<i>/odom (the attitude controllers)
      odometry_decimation: 4     # [steps] /payload/odom every 4 steps (100 Hz); 0 = off (/quad<i>/odom: every step)
      marker_decimation: 20      # [steps] /sanm/markers (Foxglove/RViz MarkerArray) every 20 steps (20 Hz); 0 = off
      clock_decimation: 4        # [steps] /clock every 4 steps (100 Hz; every message carries its sim time); 0 = off
      wrench_decimation: 4       # [steps] /payload/wrench (WrenchStamped view of /payload/wrench_command) every 4 steps; 0 = off
      # [steps, >= 1] /sanm/diagnostics (SANM's weights, activations, slices: read by no node nor by the report)
      # every 10 steps (40 Hz) and at the run's last step (its final values): 15 % of a 30 s bag at every
      # step, 2 % at 10 (docs/equations.md §7, docs/performance.md §9)
      diagnostics_decimation: 10
      status_decimation: 40      # [steps] /run_status every 40 steps (10 Hz) + on state change
      qos_depth: 1000            # [-] KEEP_LAST depth of data topics (recorder never falls off)
      liveliness_lease: 0.8      # [s] a node whose process died is noticed within ~1.5 leases (0 = off)
      exit_on_done: true         # every node ends with the run (the plant's final status or silence)
      # [N], [N m] per vehicle: commands (and cable setpoints |u_i|) beyond these are rejected like
      # NaN ones. Input checks, not an actuator model: well above anything groups A-F command
      # (36 N, 186 N m at Group B's start; bags/demo)
      max_thrust: 200.0
      max_moment: 500.0
      linger: 0.5                # [s wall] keep publishing the final status before exiting
      # [Hz wall] each node's outgoing per-step topics also go to /_live<topic> (hidden) at most this
      # often, the newest each time: what the live view reads by default (live.source) - a viewer of
      # the topics themselves costs the graph one more delivery per message (docs/usage.md §2); 0 = off
      live_tap_rate: 30.0
      realtime:
        arm_timeout: 2.0         # [s wall] real time starts once every vehicle answered step 0, or after this
    plant:
      n: 3                       # project default (Lee 2018 example; paper's conference version)
      g: 9.81                    # [m/s^2]
      m0: 1.0                    # [kg] real payload mass (Group A: = m0' of the paper)
      J0: [0.125, 0.125, 0.16666666666666666]   # [kg m^2] diag, = J0' (paper)
      # attachment points C_i in the payload body frame [m]: radius 1 m at 0, 120, 240 deg
      # (project; closed-loop-findings: 0.5 m let Group C's moment zero a tension)
      rho: [1.0, 0.0, 0.0,  -0.5, 0.8660254037844386, 0.0,  -0.5, -0.8660254037844386, 0.0]
      l: [1.0, 1.0, 1.0]         # [m] cable lengths (project)
      m: [1.0, 1.0, 1.0]         # [kg] quadrotor masses (= m_i', paper)
      J: [0.04, 0.04, 0.08,  0.04, 0.04, 0.08,  0.04, 0.04, 0.08]   # [kg m^2] diag (= J_i', paper)
      physics_dt: 0.0005         # [s] 2 kHz fixed-step physics (project; 5 substeps per control period)
      integrator: "ode3"         # ode3 (Bogacki-Shampine, the paper's Simulink ODE3) | rk4
      # unilateral cables (docs/equations.md §P): taut or slack; a slack cable comes taut in an impact
      cable:
        restitution: 0.0         # [-] e of that impact: 0 inelastic .. 1 elastic (project)
        min_rebound_speed: 0.001 # [m/s] slower rebounds are inelastic; a taut cable another's impact
                                 #   leaves approaching slower than this stays taut (ends bounce sequences)
        max_tension: 200.0       # [N] a tension above this ends the run (twice one vehicle's thrust_range max)
      thrust_range: [0.0, 100.0] # [N] what a vehicle's rotors produce; commands are applied clipped to it
      saturation_time: 0.5       # [s] a commanded thrust outside thrust_range longer than this ends the run
      collision_distance: 0.3    # [m] two vehicles closer than this (centre to centre) end the run
      max_position_error: 3.0    # [m] the payload farther than this from its reference ends the run
                                 #   (diverged; the sweeps' and long runs' stop_err)
      actuator_delay: 0.0        # [s] ESC/motor latency: the rotors apply each command this much later
                                 #   (one value or n; lockstep: whole periods; 0 = off). Not the radio link.
    # the radio link between the ground station (payload + cable controllers) and the vehicles
    # (sanm_common.link; docs/link_study.md). The ideal link below is the loop without one, bit for bit.
    link:
      seed: 1                    # [-] every loss / jitter draw comes from it (deterministic in lockstep)
      uplink:                    # vehicle i's cable state (q_i, omega_i) and motion capture's payload sample
                                 #   (x0, v0, R0, Omega0) -> the ground station: n + 1 endpoints
        latency: 0.0             # [s] fixed one-way latency (one value or one per endpoint)
        jitter: 0.0              # [s] mean extra delay per message, drawn from jitter_dist (>= 0)
        jitter_dist: "uniform"   # uniform (U[0, 2 jitter]) | exponential | normal (|N(0, jitter)|)
        model: "bernoulli"       # loss model: bernoulli (loss) | gilbert_elliott (bursts)
        loss: 0.0                # [-] bernoulli: each message lost with this probability
        p_gb: 0.0                # [-] gilbert_elliott: per message P(good -> bad)
        p_bg: 1.0                # [-] gilbert_elliott: per message P(bad -> good) (mean burst 1 / p_bg)
        loss_good: 0.0           # [-] gilbert_elliott: loss probability in the good state
        loss_bad: 1.0            # [-] gilbert_elliott: loss probability in the bad state
        order: "fifo"            # fifo (never overtakes) | reorder (as due; older arrivals dropped)
      downlink:                  # ground station -> vehicle i: its cable command u_i (n endpoints)
        latency: 0.0
        jitter: 0.0
        jitter_dist: "uniform"
        model: "bernoulli"
        loss: 0.0
        p_gb: 0.0
        p_bg: 1.0
        loss_good: 0.0
        loss_bad: 1.0
        order: "fifo"
    initial:
      mode: "on_reference"       # on_reference | hover (closed-loop-findings point 4)
      x0: [0.0, 0.0, 1.0]        # [m] used by mode hover
    disturbances:
      payload_force: {type: "none"}
      payload_moment: {type: "none"}
      quad_force: {type: "none"}
      quad_moment: {type: "none"}
      phi_x: {type: "none"}
      phi_r: {type: "none"}
    recorder:
      topics: [""]               # [""] = every topic of the graph
      qos_depth: 10000
      discovery_period: 0.1      # [s wall]
      stop_on_done: true
      flush_period: 0.25         # [s wall] chunks go to disk this often: a killed recorder loses at most that
      drain_timeout: 5.0         # [s wall] longest wait after the run's end for every per-step topic to reach the last state
      compress: true             # zstd chunk compression of the .mcap (run/demo --no-compress: false)
      # topics not recorded (re.search, as `ros2 bag record --exclude-regex`; "" = record every
      # topic): the per-vehicle views that repeat an aggregate the bag holds, /quad<i>/odom
      # (/system_state's vehicle i) and /quad<i>/cable_setpoint (/cable_setpoints' row i)
      exclude_regex: "^/quad[0-9]+/(odom|cable_setpoint)$"
