# Parameters of the suite's nodes (ROS 2 parameter-file format), given to every node with
# --params-file by the launch files and the scenario runner. The robot itself (geometry,
# masses, limits) is hylos_description's hylos.yaml.
# --- control nodes (hylos_posture.nodes, docs/nodes.md) ---------------------------------
# Time-outs are in stamp time (sim time with use_sim_time). Every value below is the
# node's default, listed so that a scenario can override it in one place.
state_estimator:
  ros__parameters:
    use_contact_forces: true          # pair each joint_states with the 4 contact forces
    sync_tolerance: 0.0               # s; 0 = the lock-step pipeline's identical stamps
    posture_rate_time_constant: 0.03  # s, low-pass of the pi_dot estimate
    contact_force_threshold: 3.0      # N along the normal; below it a wheel is lifted
    max_step: 0.5                     # s; a longer stamp gap restarts pi_dot and odometry
    odom_frame: odom
    base_frame: base_link
posture_controller:
  ros__parameters:
    mode: nominal                     # nominal | slope | commanded | off
    # K_pi (1/s): roll pitch z_g e_fl..e_rr. Roll and pitch at 10/s (bringup, measured
    # on `asymmetric`: 2/s left 1.6 deg of lag error on the ramps, 10/s 0.4 deg; at
    # 0.25 m/s 5.7 deg and 1.1 deg); K dt = 0.1 at 100 Hz keeps the loop well damped.
    gains: [10.0, 10.0, 3.0, 2.0, 2.0, 2.0, 2.0]
    rate_limits: [0.6, 0.6, 0.1, 0.05, 0.05, 0.05, 0.05]  # rad/s, m/s
    slope_threshold: 0.005            # rad of slope-angle change before pi_s is recomputed
    # z_g (m) and half_wheelbase (m, e_n / 2) of the nominal and slope postures default to
    # the nominal leg configuration above (0.26, 0.31); set them here to change them.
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
    hold_speed: 0.0001                # m/s, below it the steering is held
    exact_model: true                 # false: the printed paper (eq. 8-9), to compare
    # K_f of eq. 37 (m/s per N); 0 disables s_n. Measured in the sim (docs/nodes.md) the
    # twist mode answers a leg velocity at once, c = 7000-8600 N per m/s (contact
    # damping), then k = 120-160 N/mm. Unfiltered the loop needs K_f c < 1 (measured
    # limit 1e-4..2e-4), too slow for the ramps of `asymmetric`; low-passed with alpha =
    # 0.15 per step, K_f c < 2/alpha - 1 (measured limit 1.4e-3..2e-3). 7e-4 keeps a
    # factor 2 and follows a 5 mm/s terrain twist with 7 N of load error.
    contact_force_gain: 0.0007
    contact_force_form: twist         # twist (d d^T, default) | per_wheel (the paper's)
    contact_force_time_constant: 0.057  # s, low-pass of f_n - f_0 (alpha = 0.15 at 100 Hz)
    max_normal_speed: 0.02            # m/s, clip of s_n
    controller_commands: true         # also the ros2_control style */commands topics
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
