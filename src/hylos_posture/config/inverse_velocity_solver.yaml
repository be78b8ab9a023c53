# Parameters of the inverse_velocity_solver node (generate_parameter_library format, read
# by hylos_common.parameter_spec): declaration, validation and docs/parameters.md come from
# here.
inverse_velocity_solver:
  cmd_vel_timeout:
    type: double
    default_value: 0.5
    description: >-
      stamp age (s) beyond which cmd_vel counts as zero (horizontal motion stops, posture
      control goes on)
    validation:
      bounds<>: [0.0, 10.0]
      gt<>: [0.0]
  posture_rate_timeout:
    type: double
    default_value: 0.1
    description: >-
      stamp age (s) of posture_rate, behind the newest joint_states, beyond which the
      rover stops
    validation:
      bounds<>: [0.0, 10.0]
      gt<>: [0.0]
  cmd_vel_wait:
    type: double
    default_value: 0.5
    description: >-
      longest wait (s, wall clock) for the cmd_vel of the previous step while its source
      is in step; 0: never wait (newest cmd_vel)
    validation:
      bounds<>: [0.0, 5.0]
  sensor_timeout:
    type: double
    default_value: 0.1
    description: age (s, node clock) of the newest joint_states beyond which the rover stops
    validation:
      bounds<>: [0.0, 10.0]
      gt<>: [0.0]
  watchdog_period:
    type: double
    default_value: 0.01
    description: period (s, node clock) of the sensor time-out check
    validation:
      bounds<>: [0.001, 1.0]
  damping:
    type: double
    default_value: 0.01
    description: >-
      largest damping (m) of a leg block of J~ near a singularity (damped least squares)
    validation:
      bounds<>: [0.0, 1.0]
  steering:
    type: string
    default_value: locomotion
    description: >-
      locomotion: the wheels steer for cmd_vel alone, nearest the last command, held below
      hold_speed (posture motion of the legs does not turn them); exact: for the whole
      xi_dot (eq. 32)
    validation:
      one_of<>: [[locomotion, exact]]
  steering_scrub:
    type: double
    default_value: 0.2
    description: >-
      locomotion steering rate limit: the sideways speed at which steering sweeps the
      contact point about a steering axis tilted off the contact normal (wheel radius x
      sin of the tilt), over the wheel's contact speed; 0: no limit
    validation:
      bounds<>: [0.0, 10.0]
  hold_speed:
    type: double
    default_value: 0.01
    description: contact speed (m/s) asked by the steering rule below which the steering is held
    validation:
      bounds<>: [0.0, 1.0]
  exact_model:
    type: bool
    default_value: true
    description: >-
      rim contact point and leg-end rotation terms (docs/design.md, "Contact"); false:
      the printed paper (eq. 8-9), for comparison only
  contact_force_gain:
    # Measured in the sim (docs/nodes.md) the twist mode answers a leg velocity at once,
    # c = 7000-8600 N per m/s (contact damping), then k = 120-160 N/mm. Unfiltered the loop
    # needs K_f c < 1 (measured limit 1e-4..2e-4), too slow for the ramps of `asymmetric`;
    # low-passed with alpha = 0.15 per step, K_f c < 2/alpha - 1 (measured limit
    # 1.4e-3..2e-3). 7e-4 keeps a factor 2 and follows a 5 mm/s terrain twist with 7 N of
    # load error.
    type: double
    default_value: 7.0e-4
    description: K_f of eq. 37 (m/s per N); 0 disables the force correction
    validation:
      bounds<>: [0.0, 0.01]
  contact_force_form:
    type: string
    default_value: twist
    description: >-
      twist: s_n = K_f d d^T (f_n - f_0) on the statically indeterminate load pattern d
      only; per_wheel: the paper's s_n = K_f (f_n - f_0), for comparison
    validation:
      one_of<>: [[twist, per_wheel]]
  contact_force_time_constant:
    type: double
    default_value: 0.057
    description: >-
      low-pass time constant (s, stamp time) of f_n - f_0 before K_f (alpha = 0.15 at
      100 Hz); 0: unfiltered
    validation:
      bounds<>: [0.0, 1.0]
  traction_gain:
    type: double
    default_value: 1.0e-3
    description: >-
      K_t (m/s per N s) of the friction share, s_t = K_t times the integral of the filtered
      f_t - f_n sum f_t / sum f_n (and a fifth of it on the sideways forces, as a toe angle
      while rolling); 0 disables it (needs contact_force_gain > 0)
    validation:
      bounds<>: [0.0, 0.01]
  max_normal_speed:
    type: double
    default_value: 0.02
    description: clip (m/s) of the contact-force correction s_n (and of s_t)
    validation:
      bounds<>: [0.0, 0.2]
  lift_load_fraction:
    type: double
    default_value: 0.25
    description: >-
      share of its static load f_0 below which a wheel counts as lifted and its leg drives
      it into the ground (model.control.lifted_wheels); 0: off (the twist form of eq. 37
      alone: a 0.12 m drop takes 6 s)
    validation:
      bounds<>: [0.0, 0.9]
  lift_speed:
    type: double
    default_value: 0.3
    description: >-
      top speed (m/s) of a lifted wheel towards the ground (s_n of eq. 37), L1 x the leg
      rate limit; the solver scales it with xi_dot to the joint rate limits
    validation:
      bounds<>: [0.0, 2.0]
  lift_delay:
    type: double
    default_value: 0.02
    description: >-
      time (s) a wheel stays below lift_load_fraction before it counts as lifted (contact
      chatter lasts a step)
    validation:
      bounds<>: [0.0, 1.0]
  lift_acceleration:
    type: double
    default_value: 2.0
    description: >-
      ramp (m/s^2) of a lifted wheel's speed towards the ground up to lift_speed, from its
      first unloaded step; for a corner of a twisted stance (its diagonal partner keeps
      its share) from the lift's confirmation
    validation:
      bounds<>: [0.0, 100.0]
      gt<>: [0.0]
  lift_descent:
    type: double
    default_value: 0.3
    description: >-
      top speed (m/s) at which the platform comes down on the other legs while a wheel is
      lifted (z_g_dot of eq. 36, ramped as lift_speed; model.control.lift_descent_speed):
      the lifted wheel meets the ground at lift_speed + lift_descent; 0: the leg alone
    validation:
      bounds<>: [0.0, 1.0]
  lift_descent_depth:
    type: double
    default_value: 0.06
    description: >-
      how far (m) the platform comes down for one lifted wheel, from its clearance when the
      wheel was found (half a 2 r drop: the leg takes the other half)
    validation:
      bounds<>: [0.0, 0.5]
  lift_min_clearance:
    type: double
    default_value: 0.12
    description: >-
      height (m) above the plane of the grounded wheels' contact points below which the
      platform never comes down for a lifted wheel (the 0.06 m platform keeps 0.09 m
      below it)
    validation:
      bounds<>: [0.05, 1.0]
  steer_before_drive:
    type: bool
    default_value: true
    description: >-
      while the measured steering is more than 0.1 rad from the commanded one, the wheels
      do not drive the full command: a change of mode re-steers before the wheels drive,
      as resteering says (hylos_posture.model.locomotion, docs/teleop.md)
  resteering:
    type: string
    default_value: roll
    description: >-
      with steer_before_drive, while the wheels re-steer: roll: each wheel rolls at the
      component of its commanded contact velocity along its current heading (v cos e of
      the commanded rate, the sideways v sin e is left); wait: the horizontal command is
      scaled down, to zero beyond 0.35 rad of steering error
    validation:
      one_of<>: [[roll, wait]]
  cmd_vel_unstamped:
    type: bool
    default_value: false
    read_only: true
    description: >-
      also take plain geometry_msgs/Twist on cmd_vel_unstamped (teleop tools that cannot
      stamp), like a zero-stamped cmd_vel (docs/teleop.md)
  controller_commands:
    type: bool
    default_value: true
    description: >-
      also publish ros2_control style leg_velocity_controller/commands and
      steering_position_controller/commands
