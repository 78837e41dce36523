# Ground-station control chain (payload controller + SANM, tension planner,
# cable controllers, quadrotor attitude controllers) and the payload reference.
# ROS 2 parameter file; layer after base_sim.yaml, before a scenario file.
# "paper Sec. 5" = printed in the seed paper; "project" = our choice, justified
# in docs/equations.md (section given). The paper's printed SANM rates are kept
# here on purpose (they diverge in closed loop per the prototype findings); a
# documented stable set belongs in a scenario/override file, chosen by the lead
# from closed-loop evidence.
# The shared cable parts the paper leaves open (kq, kw, cable feedforward, acceleration
# estimate) are the closed-loop study's stable choice (docs/closed_loop.md §4.1-4.4,
# decision of session 2 in §8.6): the baseline is stable in every group with this file
# alone. The printed SANM rates below still diverge; config/overlays/stable.yaml holds the
# stable SANM rates, and every run of the project layers it (sanm_bringup.scenarios).
/**:
  ros__parameters:
    controller:
      # ---- the controller (sanm_common.run_params): baseline (the existing geometric method,
      # Lee 2018 + integral terms) | sanm | a plug-in of the payload wrench stage,
      # package.module:Class or path/to/file.py:Class (docs/plugins.md). "" = not told here:
      # the payload controller runs sanm.
      # Only the payload controller runs it, so `-p controller.kind:=baseline` on the ground
      # station alone is enough; a node told another controller than the payload controller
      # runs makes the plant refuse the run. (sanm.enabled: true|false, its older spelling, works too.)
      kind: ""
      # the cable stage: "" = the built-in tension planner + cable controller, or a plug-in
      # (package.module:Class | path/to/file.py:Class, docs/plugins.md); the payload and the
      # cable controller must agree on it (give it to both, or to every node)
      cable_kind: ""
      g: 9.81                          # [m/s^2] project; must equal plant.g
      # ---- reference model (paper Sec. 5)
      m0_ref: 1.0                      # m0' [kg] paper Sec. 5
      J0_ref: [0.125, 0.125, 0.16666666666666666]   # J0' diag [kg m^2] paper Sec. 5
      m_ref: [1.0, 1.0, 1.0]           # m_i' [kg] paper Sec. 5 (n = 3: project, equations.md §7)
      J_ref: [0.04, 0.04, 0.08]        # J_i' = 1e-2 diag(4,4,8) [kg m^2] paper Sec. 5 (all vehicles)
      # attachment points C_i [m, payload body]: radius 1 m at 0/120/240 deg in the body x-y plane
      rho: [1.0, 0.0, 0.0,  -0.5, 0.8660254037844386, 0.0,  -0.5, -0.8660254037844386, 0.0]  # project, equations.md §7
      l: [1.0, 1.0, 1.0]               # l_i [m] project, equations.md §7 (= plant)
      # ---- payload PD gains (paper Sec. 5)
      kp: [20.0, 20.0, 1000.0]         # [1/s^2] paper Sec. 5
      kd: [10.0, 10.0, 200.0]          # [1/s] paper Sec. 5
      kR0: 20.0                        # [1/s^2] paper Sec. 5
      kOmega0: 10.0                    # [1/s] paper Sec. 5
      # ---- cable gains (paper: not given)
      kq: 200.0                        # [1/s^2] project, equations.md §7, closed_loop.md §4.2-4.3
      kw: 40.0                         # [1/s] project, equations.md §7, closed_loop.md §4.2-4.3 (25: unstable at Group B's cable tilt)
      # ---- quadrotor attitude gains (paper Sec. 5)
      kR: 1.0                          # [N m] paper Sec. 5
      kOmega: 1.0                      # [N m s] paper Sec. 5
      b1d: [1.0, 0.0, 0.0]             # quadrotor heading b_i1d [-, inertial] project, equations.md §7
      # ---- integral compensation (paper Sec. 5)
      cq: 0.01                         # c_q [1/s] paper Sec. 5
      h_x0: 1.0                        # paper Sec. 5
      h_R0: 0.1                        # paper Sec. 5
      h_xi: 0.1                        # paper Sec. 5
      # ---- feedforward / estimation (paper: not specified; equations.md §6F)
      gyro_feedforward: false          # paper Remark 1: phi_R absorbs Omega0 x J0 Omega0
      cable_feedforward: "none"        # none | filtered  (omega_id, d/dt omega_id); closed_loop.md §4.1:
                                       # filtered 5 Hz diverges in A-C, 2 Hz at Group B's cable tilt
      cable_ff_hz: 2.0                 # [Hz] project, equations.md §6F.1 (used by 'filtered' only)
      cable_ff_zeta: 1.0               # [-] project, equations.md §6F.1 (used by 'filtered' only)
      attitude_feedforward: "filtered" # filtered | none  (Omega_ic, d/dt Omega_ic)
      attitude_ff_hz: 20.0             # [Hz] project, equations.md §6F.2 (5 Hz diverged)
      attitude_ff_zeta: 0.8            # [-] project, equations.md §6F.2
      accel_estimate: "command"        # command | model | filtered  (x0'', d/dt Omega0 in a_i)
      accel_filter_hz: 10.0            # [Hz] project, equations.md §6F.3 (used by 'filtered' only)
      accel_filter_zeta: 1.0           # [-] project, equations.md §6F.3
      mu_min: 1.0e-3                   # [N] hold q_id below this ||mu_id|| (equations.md §5, §7)
      u_min: 1.0e-6                    # [N] hold b_i3 below this ||u_i|| (equations.md §6, §7)
      tension_floor: "off"             # off (the paper: mu_id as planned) | project (T_id = -q_i.mu_id kept in [tension_min, tension_max], q_id held below the floor; equations.md §5.1)
      tension_min: 2.5                 # [N] project only: floor T_min (Groups A-F plan >= 3.27 N: untouched)
      tension_max: 40.0                # [N] project only: cap (Groups A-F plan <= 9.2 N: untouched)
    # ---- delay compensation (not in the paper: delay_prediction.py, docs/equations.md §6D)
    ground_station:
      prediction: "none"               # none (the paper: act on the delivered state) | model (predict the present state, nominal model)
      substeps: 2                      # [-] RK4 steps per control period of that prediction
      max_horizon: 0.1                 # [s] longest prediction (uplink age + downlink latency); a longer one stops there
      correction: "force"              # with prediction model: none (the nominal model as is) | force (+ an estimate of the force on the payload it misses) | wrench (force + moment); equations.md §6D
      correction_gain: 0.01            # [-] k_b in (0, 1]: fraction of each new sample's velocity innovation taken up (time constant ~ 2.5 ms / k_b = 0.25 s); 0.015+ loses 25 ms round trip (§6D)
      align: false                     # with prediction model: true = predict from one instant's samples (each cable sample sent with the held payload sample, else its newest older one); false = the newest of each endpoint. Measured to change no ending (equations.md §6D)
    sanm:
      # (enabled: not set here: controller.kind above chooses; sanm.enabled true|false is its older spelling)
      eta_m: [0.01, 0.01, 0.01]        # paper Sec. 5
      eta_J: [0.01, 0.01, 0.01]        # paper Sec. 5
      c_R: 0.1                         # [1/s] paper Sec. 5
      s_m: [0.01, 0.01, 0.1]           # paper Sec. 5
      s_J: [0.01, 0.01, 0.1]           # paper Sec. 5
      m0_max: 6.0                      # [kg] paper Sec. 5
      J0_max: [0.75, 0.75, 0.3333333333333333]   # [kg m^2] paper Sec. 5
      m0_min: 0.1                      # [kg] project floor (0.1 m0'), equations.md §3.3
      J0_min: [0.0125, 0.0125, 0.016666666666666666]   # [kg m^2] project floor (0.1 J0')
      Q1: [0.05, 0.05]                 # diag(1/20, 1/20) paper Sec. 5
      Q2: [0.05, 0.05]                 # paper Sec. 5
      Q3: [1.0, 1.0]                   # paper Sec. 5
      rbf_neurons: 5                   # l, paper Sec. 5
      rbf_x_centres: [-1.0, -0.5, 0.0, 0.5, 1.0,  -1.0, -0.5, 0.0, 0.5, 1.0]  # paper Sec. 5 (input 1, input 2; all slices)
      rbf_x_widths: [1.0, 1.0, 2.0]    # b per slice, paper Sec. 5
      rbf_R_centres: [-1.0, -0.5, 0.0, 0.5, 1.0,  -1.0, -0.5, 0.0, 0.5, 1.0]  # paper Sec. 5
      rbf_R_widths: [1.0, 1.0, 1.0]    # paper Sec. 5
      gamma_x: [5000.0, 5000.0, 1000.0]   # paper Sec. 5 (printed; see header)
      gamma_R: [1500.0, 1500.0, 100.0]    # paper Sec. 5 (printed; see header)
      r_x: [5.0, 5.0, 5.0]             # weight-ball radius, project, equations.md §7
      r_R: [10.0, 10.0, 10.0]          # weight-ball radius, project, equations.md §7
      W_x_init: 0.0                    # paper: weights start at 0
      W_R_init: 0.0                    # paper
      # ---- bounded adaptation (not in the paper: robust_adaptation.py, docs/equations.md §3.6)
      robust:
        kind: "none"                   # none (as printed) | projection | sigma | e_mod
        integral: false                # also bound the integral terms Delta_bar (SANM only)
        epsilon: 0.1                   # [-] projection boundary layer (relative width)
        sigma:                         # leak rates [1/s] of kind sigma, towards the prior
          m: 0.0                       # (3) mass slices, prior 1/m0'
          J: 0.0                       # (3) inertia slices, prior 1/J0'
          W_x: 0.0                     # (3) translational RBF weights, prior 0
          W_R: 0.0                     # (3) rotational RBF weights, prior 0
          delta: 0.0                   # integral terms, prior 0 (with integral: true)
        e_mod:                         # leak per unit learning error of kind e_mod
          m: 0.0                       # [1/s per m/s of E^T P B]
          J: 0.0                       # [1/s per rad/s of e_Omega0 + c_R e_R0]
          W_x: 0.0
          W_R: 0.0
          delta: 0.0
        delta_x0_max: 200.0            # [N] projection ball of Delta_bar_x0
        delta_R0_max: 100.0            # [N m] projection ball of Delta_bar_R0
        delta_xi_max: 100.0            # [N] projection ball of each Delta_bar_xi
    reference:
      type: "paper_circle"             # paper_circle | climbing_circle | figure_eight | smooth_box | hover
      paper_circle:                    # paper Sec. 5 (Groups A-C)
        centre: [-4.0, 0.0]            # [m]
        radius: 4.0                    # [m]
        period: 10.0                   # [s] (pi/5 rad/s)
        height: 1.0                    # [m]
        phase: 0.0                     # [rad]
      climbing_circle:                 # project, Group D (equations.md §8)
        centre: [-4.0, 0.0]
        radius: 4.0
        period: 10.0
        phase: 0.0
        z0: 1.0                        # [m]
        climb: 2.0                     # [m]
        climb_start: 2.0               # [s]
        climb_time: 10.0               # [s]
        yaw: 0.0                       # [rad] fixed payload attitude Rz(yaw)
      figure_eight:                    # project, Group E
        centre: [-4.0, 0.0]
        ax: 4.0                        # [m]
        ay: 2.0                        # [m]
        period: 20.0                   # [s]
        z0: 1.5                        # [m]
        dz: 0.5                        # [m]
        z_phase: 0.0                   # [rad]
        yaw: 0.0
      smooth_box:                      # project, Group F
        corner: [-4.0, 0.0]            # [m] start corner (rest)
        width: 4.0                     # [m] along e1
        depth: 4.0                     # [m] along e2
        edge_time: 4.0                 # [s]
        overlap: 1.0                   # [s] corner rounding
        z0: 1.0
        climb: 1.5
        climb_start: 0.0
        climb_time: 12.0
        yaw: 0.0
      hover:
        position: [0.0, 0.0, 1.0]
        yaw: 0.0
    # ---- controller plug-ins' own parameters (docs/plugins.md): one subsection per plug-in,
    # read by the plug-in alone (what a section holds is the plug-in's business)
    plugins:
      # the example plug-in sanm_payload_controller.examples.pd_wrench:PDWrench (a plain PD +
      # gravity feedforward wrench, not the paper's): F_d = m0' (-kp e_x - kd e_v + x0d'' + g e3),
      # M_d = J0' (-kR e_R - kW e_Omega) with the nominal m0', J0' of controller above
      pd_wrench:
        kp: [20.0, 20.0, 1000.0]       # [1/s^2] per inertial axis (the baseline's kp)
        kd: [10.0, 10.0, 200.0]        # [1/s] per inertial axis (the baseline's kd)
        kR: 20.0                       # [1/s^2] attitude (the baseline's kR0)
        kW: 10.0                       # [1/s] angular rate (the baseline's kOmega0)
