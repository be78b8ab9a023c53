# Parameters of the posture_controller node (generate_parameter_library format, read by
# hylos_common.parameter_spec): declaration, validation and docs/parameters.md come from here.
posture_controller:
  mode:
    type: string
    default_value: nominal
    description: >-
      desired posture: nominal (pi_n), slope (pi_s from the contact plane: zero roll, equal
      vertical loads), commanded (the latest posture_setpoint; holds until one arrives),
      off (zero rates: pure rolling)
    validation:
      one_of<>: [[nominal, slope, commanded, 'off']]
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
