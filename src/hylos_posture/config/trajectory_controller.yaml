# Parameters of the trajectory_controller node (generate_parameter_library format, read by
# hylos_common.parameter_spec): declaration, validation and docs/parameters.md come from here.
trajectory_controller:
  mode:
    type: string
    default_value: closed_loop
    description: >-
      open_loop: the paper's, the derivative of the reference (never reads odom);
      closed_loop: feed-forward plus feedback on odom
    validation:
      one_of<>: [[open_loop, closed_loop]]
  gains:
    type: double_array
    default_value: [1.0, 2.0, 2.0]
    description: closed-loop gains (1/s) on the along-track, cross-track and heading errors
    validation:
      fixed_size<>: [3]
      element_bounds<>: [0.0, 50.0]
  max_linear_speed:
    type: double
    default_value: 0.5
    description: limit of |(vx, vy)| (m/s, scaled together)
    validation:
      bounds<>: [0.0, 5.0]
      gt<>: [0.0]
  max_yaw_rate:
    type: double
    default_value: 1.0
    description: limit of |yaw rate| (rad/s)
    validation:
      bounds<>: [0.0, 10.0]
      gt<>: [0.0]
  constant_velocity:
    type: double_array
    default_value: [0.0, 0.0, 0.0]
    description: cmd_vel (vx, vy m/s, yaw rate rad/s) published while no path is loaded
    validation:
      fixed_size<>: [3]
      element_bounds<>: [-10.0, 10.0]
  path_speed:
    type: double
    default_value: 0.1
    description: speed (m/s) that times a path whose pose stamps are all zero
    validation:
      bounds<>: [0.0, 5.0]
      gt<>: [0.0]
  path_yaw_rate:
    type: double
    default_value: 0.3
    description: yaw rate (rad/s) that times the turns of such a path
    validation:
      bounds<>: [0.0, 10.0]
      gt<>: [0.0]
  odom_frame:
    type: string
    default_value: odom
    description: frame the reference path must be given in (or empty)
