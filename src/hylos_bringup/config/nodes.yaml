# Parameters of the suite's nodes (ROS 2 parameter-file format), given to every node with
# --params-file by the launch files and the scenario runner. The robot itself (geometry,
# masses, limits) is hylos_description's hylos.yaml.
# --- control nodes (hylos_posture.nodes, docs/nodes.md) ---------------------------------
# Time-outs are in stamp time (sim time with use_sim_time). Every value below is the
# node's default, from its spec (src/hylos_posture/config/<node>.yaml,
# src/hylos_sim_bridge/config/sim_bridge.yaml; tables in docs/parameters.md), listed so
# that a deployment can change it in one place; test/test_parameters.py checks that it is.
state_estimator:
  ros__parameters:
    use_contact_forces: true          # pair each joint_states with the 4 contact forces
    sync_tolerance: 0.0               # s; 0 = the lock-step pipeline's identical stamps
    posture_rate_time_constant: 0.03  # s, low-pass of the pi_dot estimate
    contact_force_threshold: 3.0      # N along the normal; below it a wheel is lifted
    max_step: 0.5                     # s; a longer stamp gap restarts pi_dot and odometry
    initial_pose: [0.0, 0.0, 0.0]     # x, y (m), yaw (rad) of odom's start; runner: the start
    odom_frame: odom
    base_frame: base_link
    publish_tf: true                  # odom -> base_link on /tf (REP-105)
posture_controller:
  ros__parameters:
    mode: nominal                     # nominal | slope | stability | commanded | off
    gains: [10.0, 10.0, 3.0, 2.0, 2.0, 2.0, 2.0]  # K_pi (1/s): roll pitch z_g e_fl..e_rr
    rate_limits: [0.6, 0.6, 0.1, 0.05, 0.05, 0.05, 0.05]  # rad/s, m/s
    slope_threshold: 0.005            # rad of slope-angle change before pi_s is recomputed
    # stability mode (docs/model.md): lowest z_g (m), roll/pitch range about the plane
    # (rad), joint-limit margin (rad), mu, ground-normal change before a new search, its
    # low-pass time constant (s)
    stability_min_clearance: 0.2
    stability_max_tilt: 0.5
    stability_joint_margin: 0.1
    friction_coefficient: 0.8
    stability_threshold: 0.01
    stability_time_constant: 1.0
    # z_g (m) and half_wheelbase (m, e_n / 2) of the nominal and slope postures: 0 (the
    # default) takes those of the nominal legs of hylos.yaml (0.26, 0.31).
trajectory_controller:
  ros__parameters:
    mode: closed_loop                 # open_loop (the paper's) | closed_loop
    gains: [1.0, 2.0, 2.0]            # 1/s on along-track, cross-track, heading errors
    max_linear_speed: 0.5             # m/s
    max_yaw_rate: 1.0                 # rad/s
    constant_velocity: [0.0, 0.0, 0.0]  # vx, vy (m/s), yaw rate (rad/s) without a path
    path_speed: 0.1                   # m/s, times a path whose pose stamps are all zero
    path_yaw_rate: 0.3                # rad/s, idem for its turns
    odom_frame: odom
inverse_velocity_solver:
  ros__parameters:
    cmd_vel_timeout: 0.5              # s; older cmd_vel: horizontal motion stops
    cmd_vel_wait: 0.5                 # wall s, longest wait for the previous step's cmd_vel
    posture_rate_timeout: 0.1         # s behind the newest joint_states: full stop
    sensor_timeout: 0.1               # s of node clock without joint_states: full stop
    watchdog_period: 0.01             # s, sensor time-out check
    damping: 0.01                     # m, max damping of a singular leg block of J~
    # The wheels steer for cmd_vel alone (locomotion), held below hold_speed of the
    # contact speed it asks for: steered for the posture rates too (exact), a roll
    # correction at the start of a slope run turned them by 1.7 rad; 1 cm/s is above the
    # trajectory loop's standstill corrections.
    steering: locomotion              # locomotion | exact
    # On a tilted steering axis (38 deg off the normal in slope_45's posture) steering
    # sweeps the contact sideways by r sin(tilt) per rad: a 0.008 rad step in one control
    # step scrubbed the wheel at 3 cm/s and threw its load 5 -> 53 N. The steering rate
    # is held so that this sweep stays below 0.2 of the contact speed.
    steering_scrub: 0.2
    hold_speed: 0.01                  # m/s
    exact_model: true                 # false: the printed paper (eq. 8-9), to compare
    contact_force_gain: 0.0007        # K_f of eq. 37 (m/s per N), tuned: see its spec
    contact_force_form: twist         # twist (d d^T, default) | per_wheel (the paper's)
    contact_force_time_constant: 0.057  # s, low-pass of f_n - f_0 (alpha = 0.15 at 100 Hz)
    max_normal_speed: 0.02            # m/s, clip of s_n (and s_t)
    # A wheel whose load falls below this share of f_0 is lifted: its leg pushes it to the
    # ground at lift_speed (model.control.lifted_wheel_correction), 0.3 m/s = L1 x the
    # 1.5 rad/s leg rate limit, the fastest a nominal leg extends, while the platform
    # comes down on the other legs at lift_descent (model.control.lift_descent_speed) by
    # lift_descent_depth at most: the wheel meets the ground at 0.6 m/s.
    lift_load_fraction: 0.25          # 0: off
    lift_speed: 0.3                   # m/s
    lift_delay: 0.02                  # s below the share before a wheel counts as lifted
    lift_acceleration: 2.0            # m/s^2, ramp of the lifted wheel's speed
    lift_descent: 0.3                 # m/s
    lift_descent_depth: 0.06          # m, half a 2 r drop
    lift_min_clearance: 0.12          # m above the grounded wheels' contact points
    # K_t (m/s per N s): traction shared in proportion to the normal loads, s_t the
    # integral of the filtered share error (model.control.traction_correction). On slope_0
    # the rear wheels otherwise kept twice the front ones' traction, 12 % more vertical
    # load.
    traction_gain: 0.001
    controller_commands: true         # also the ros2_control style */commands topics
    steer_before_drive: true          # re-steer before driving when the mode changes
    resteering: roll                  # meanwhile roll along the headings (v cos e) | wait
    cmd_vel_unstamped: false          # also plain Twist on cmd_vel_unstamped (teleop)
sim_bridge:
  # Node-specific entries win over `-p name:=value` (rcl applies `-p` as `/**`), so the
  # per-run choices (mode, terrain.*, start.*, seed, gui) are left to their code defaults
  # (lockstep, flat, origin, 0, false) for `-p` to set; override the values below with
  # `-p sim_bridge:name:=value` or a later --params-file.
  ros__parameters:
    physics_rate: 400.0               # Hz; a whole multiple of control_rate
    control_rate: 100.0               # Hz, sensors and commands
    physics_cfm: 0.0001               # ground compliance (docs/sim.md); 0 = rigid
    step_timeout: 1.0                 # wall s, lockstep wait for the command of a step
    startup_timeout: 60.0             # wall s, lockstep hold of t_0 for a first command
    command_timeout: 0.5              # sim s, realtime: older commands stop legs and wheels
    diagnostics_period: 1.0           # sim s
    friction:
      lateral: 1.0                    # Coulomb coefficient, wheel on ground
      rolling: 0.0
      spinning: 0.0
    noise:                            # standard deviations; all 0 = exact readings
      attitude: 0.0                   # rad, inclinometer roll and pitch
      gyro: 0.0                       # rad/s
      accel: 0.0                      # m/s^2
      encoder_resolution: 0.0         # rad, 0 = no quantisation
      joint_velocity: 0.0             # rad/s
      contact_force: 0.0              # N
