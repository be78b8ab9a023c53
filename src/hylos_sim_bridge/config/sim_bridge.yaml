# Parameters of the sim_bridge node (generate_parameter_library format, read by
# hylos_common.parameter_spec): declaration, validation and docs/parameters.md come from here.
# Start-up parameters are read-only; the four time-outs can change at run time. The
# terrain (terrain.type and one terrain.<key> per terrain parameter, unset by default: each
# terrain keeps its own) is declared from hylos_sim_bridge.terrain, its one list of
# terrains; the robot from hylos.yaml's /**.
sim_bridge:
  mode:
    type: string
    default_value: lockstep
    description: lockstep (wait for the command of each step) or realtime (wall-clock pace)
    read_only: true
    validation:
      one_of<>: [[lockstep, realtime]]
  physics_rate:
    type: double
    default_value: 400.0
    description: physics steps per simulated second (Hz); a whole multiple of control_rate
    read_only: true
    validation:
      bounds<>: [240.0, 5000.0]
  control_rate:
    type: double
    default_value: 100.0
    description: sensor and command rate (Hz)
    read_only: true
    validation:
      bounds<>: [1.0, 1000.0]
  physics_cfm:
    type: double
    default_value: 1.0e-4
    description: >-
      constraint force mixing of the world: ground compliance (1e-4: about 0.23 mm of
      wheel sinkage at rest; 0: rigid)
    read_only: true
    validation:
      bounds<>: [0.0, 0.01]
  start_time:
    type: double
    default_value: 0.0
    description: simulated time (s) of the first step t_0
    read_only: true
    validation:
      bounds<>: [0.0, 1000000.0]
  step_timeout:
    type: double
    default_value: 1.0
    description: 'lockstep: wall seconds to wait for the command of a step (run time)'
    validation:
      bounds<>: [0.01, 60.0]
  startup_timeout:
    type: double
    default_value: 60.0
    description: 'wall seconds to hold t_0 for a first command (run time), both modes'
    validation:
      bounds<>: [0.1, 3600.0]
  startup_observers:
    type: int
    default_value: 0
    description: >-
      also hold t_0 until ground_truth/odom has this many matched subscriptions (the
      scenario runner sets 2: its recorder and its tip-over watch), so no run starts
      before it is heard
    read_only: true
    validation:
      bounds<>: [0, 16]
  command_timeout:
    type: double
    default_value: 0.5
    description: >-
      realtime: simulated seconds after which a command is stale and the legs and wheels
      stop (run time)
    validation:
      bounds<>: [0.01, 60.0]
  diagnostics_period:
    type: double
    default_value: 1.0
    description: simulated seconds between diagnostics (run time)
    validation:
      bounds<>: [0.01, 60.0]
  friction:
    lateral:
      type: double
      default_value: 1.0
      description: wheel-ground Coulomb friction coefficient
      read_only: true
      validation:
        bounds<>: [0.0, 5.0]
    rolling:
      type: double
      default_value: 0.0
      description: rolling friction coefficient (Bullet's), m
      read_only: true
      validation:
        bounds<>: [0.0, 1.0]
    spinning:
      type: double
      default_value: 0.0
      description: spinning friction coefficient (Bullet's), m
      read_only: true
      validation:
        bounds<>: [0.0, 1.0]
  start:
    x:
      type: double
      default_value: 0.0
      description: spawn x in odom, m
      read_only: true
      validation:
        bounds<>: [-1000.0, 1000.0]
    y:
      type: double
      default_value: 0.0
      description: spawn y in odom, m
      read_only: true
      validation:
        bounds<>: [-1000.0, 1000.0]
    yaw:
      type: double
      default_value: 0.0
      description: spawn yaw in odom, rad
      read_only: true
      validation:
        bounds<>: [-10.0, 10.0]
  seed:
    type: int
    default_value: 0
    description: seed of the sensor noise
    read_only: true
    validation:
      bounds<>: [0, 2147483647]
  noise:
    attitude:
      type: double
      default_value: 0.0
      description: inclinometer roll and pitch noise (std), rad
      read_only: true
      validation:
        bounds<>: [0.0, 1.0]
    gyro:
      type: double
      default_value: 0.0
      description: gyro noise (std), rad/s
      read_only: true
      validation:
        bounds<>: [0.0, 10.0]
    accel:
      type: double
      default_value: 0.0
      description: accelerometer noise (std), m/s^2
      read_only: true
      validation:
        bounds<>: [0.0, 100.0]
    encoder_resolution:
      type: double
      default_value: 0.0
      description: encoder quantisation step (0 = off), rad
      read_only: true
      validation:
        bounds<>: [0.0, 1.0]
    joint_velocity:
      type: double
      default_value: 0.0
      description: joint velocity noise (std), rad/s
      read_only: true
      validation:
        bounds<>: [0.0, 10.0]
    contact_force:
      type: double
      default_value: 0.0
      description: contact force noise (std) per component, N
      read_only: true
      validation:
        bounds<>: [0.0, 100.0]
  imu_yaw_known:
    type: bool
    default_value: false
    description: publish the true yaw in imu (else yaw 0 and a huge yaw variance)
    read_only: true
  gui:
    type: bool
    default_value: false
    description: open the PyBullet GUI (needs a display)
    read_only: true
  odom_frame:
    type: string
    default_value: odom
    description: world frame id of ground_truth/odom
    read_only: true
  base_frame:
    type: string
    default_value: base_link
    description: platform frame id
    read_only: true
  publish_link_tf:
    type: bool
    default_value: true
    description: >-
      publish the URDF link tree on /tf from the joint values; false where
      robot_state_publisher does it from robot_description and joint_states
    read_only: true
