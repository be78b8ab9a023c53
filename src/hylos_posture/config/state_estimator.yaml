# Parameters of the state_estimator node (generate_parameter_library format, read by
# hylos_common.parameter_spec): declaration, validation and docs/parameters.md come from here.
state_estimator:
  use_contact_forces:
    type: bool
    default_value: true
    description: >-
      wait for the four contact_forces/* of each stamp; false: no force sensors, every
      wheel assumed in contact
  sync_tolerance:
    type: double
    default_value: 0.0
    description: >-
      max stamp difference (s) between joint_states and the imu / contact forces it is
      paired with; 0: the lock-step pipeline's identical stamps
    validation:
      bounds<>: [0.0, 0.1]
  posture_rate_time_constant:
    type: double
    default_value: 0.03
    description: low-pass time constant (s) of the pi_dot estimate (finite differences of pi)
    validation:
      bounds<>: [0.0, 10.0]
  contact_force_threshold:
    type: double
    default_value: 3.0
    description: normal force (N) below which a wheel is flagged out of contact
    validation:
      bounds<>: [0.0, 1000.0]
  max_step:
    type: double
    default_value: 0.5
    description: >-
      a stamp gap (s) above which pi_dot restarts and odometry does not integrate across
    validation:
      bounds<>: [0.0, 10.0]
      gt<>: [0.0]
  initial_pose:
    type: double_array
    default_value: [0.0, 0.0, 0.0]
    description: >-
      pose [x (m), y (m), yaw (rad)] of base_link in odom at the start (a real robot keeps
      0; the scenario runner sets the scenario's start pose); setting it restarts the
      odometry there
    validation:
      fixed_size<>: [3]
      element_bounds<>: [-1000000.0, 1000000.0]
  odom_frame:
    type: string
    default_value: odom
    description: frame of the odometry pose
  base_frame:
    type: string
    default_value: base_link
    description: child frame of the odometry
  publish_tf:
    type: bool
    default_value: true
    description: >-
      publish odom_frame -> base_frame on /tf from the odometry (REP-105; the only
      publisher of that transform)
