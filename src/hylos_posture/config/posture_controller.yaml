# Parameters of the posture_controller node (generate_parameter_library format, read by
# hylos_common.parameter_spec): declaration, validation and docs/parameters.md come from here.
posture_controller:
  mode:
    type: string
    default_value: nominal
    description: >-
      desired posture: nominal (pi_n), slope (pi_s from the contact plane: zero roll, equal
      vertical loads), stability (the largest force-angle margin on the contact plane
      within the stability_* bounds), commanded (the latest posture_setpoint; holds until
      one arrives), off (zero rates: pure rolling)
    validation:
      one_of<>: [[nominal, slope, stability, commanded, 'off']]
  gains:
    # Roll and pitch at 10/s, measured on `asymmetric`: 2/s left 1.6 deg of lag error on
    # the ramps, 10/s 0.4 deg (at 0.25 m/s 5.7 deg and 1.1 deg); K dt = 0.1 at 100 Hz
    # keeps the loop well damped, and above 50/s it is unstable.
    type: double_array
    default_value: [10.0, 10.0, 3.0, 2.0, 2.0, 2.0, 2.0]
    description: K_pi (1/s) per coordinate roll, pitch, z_g, e_fl, e_fr, e_rl, e_rr (eq. 36)
    validation:
      fixed_size<>: [7]
      element_bounds<>: [0.0, 50.0]
  rate_limits:
    type: double_array
    default_value: [0.6, 0.6, 0.1, 0.05, 0.05, 0.05, 0.05]
    description: max |pi_dot| per coordinate (rad/s for roll, pitch; m/s for z_g, e_i)
    validation:
      fixed_size<>: [7]
      element_bounds<>: [1.0e-6, 10.0]
  z_g:
    type: double
    default_value: 0.0
    description: >-
      desired ground clearance (m) of the nominal and slope postures; 0: that of the
      nominal legs of hylos.yaml (0.26 m)
    validation:
      bounds<>: [0.0, 1.0]
  half_wheelbase:
    type: double
    default_value: 0.0
    description: >-
      desired half wheelbase e_n / 2 (m) of the nominal and slope postures; 0: that of
      the nominal legs of hylos.yaml (0.31 m)
    validation:
      bounds<>: [0.0, 1.0]
  slope_threshold:
    type: double
    default_value: 0.005
    description: >-
      change of the slope angles (rad) that triggers a new pi_s (its secant search costs
      several ms)
    validation:
      bounds<>: [0.0, 0.1]
  stability_min_clearance:
    type: double
    default_value: 0.20
    description: >-
      stability mode: the lowest z_g (m) it may choose; the platform (0.06 m high) keeps
      0.17 m above the contact plane (rough ground of the campaigns reaches 0.04 m)
    validation:
      bounds<>: [0.05, 1.0]
  stability_max_tilt:
    type: double
    default_value: 0.5
    description: >-
      stability mode: roll and pitch range (rad) searched about the platform parallel to
      the contact plane (0.5: beyond level on a 25 deg cross slope)
    validation:
      bounds<>: [0.0, 1.0]
  stability_joint_margin:
    type: double
    default_value: 0.1
    description: >-
      stability mode: distance (rad) its legs keep from every joint limit, room for the
      contact-force correction
    validation:
      bounds<>: [0.0, 0.5]
  friction_coefficient:
    type: double
    default_value: 0.8
    description: >-
      stability mode: mu, the largest |tangential| / normal static contact force a wheel
      may need (the simulator's ground: 1.0)
    validation:
      bounds<>: [0.05, 2.0]
  stability_threshold:
    type: double
    default_value: 0.01
    description: >-
      change of the world ground normal (components) that triggers a new stability posture
      (its grid search costs 7 ms warm-started, 25 ms cold)
    validation:
      bounds<>: [0.0, 0.2]
  stability_time_constant:
    type: double
    default_value: 1.0
    description: >-
      stability mode: low-pass time constant (s) of the ground normal it plans on: the
      slope of the ground, not the contact plane's tilt while a wheel crosses an edge
    validation:
      bounds<>: [0.0, 30.0]
