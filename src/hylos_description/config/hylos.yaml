# The Hylos rover: geometry, masses, nominal legs and joint limits (ROS 2 parameter-file
# format). The one source of truth for the robot (docs/design.md, "Geometry"): every node
# declares these names read-only with these defaults, the URDF generator and the simulator
# read them, and a --params-file with the same `/**` names describes another robot.
# Lengths in metres, angles in radians, masses in kilograms, rates in rad/s, torques in
# N m. Legs are always listed in the order fl, fr, rl, rr.
/**:
  ros__parameters:
    geometry:
      lx: 0.22            # longitudinal distance between front and rear hips (Lx)
      ly: 0.30            # lateral distance between left and right hips, the gauge (Ly)
      l1: 0.20            # length of link 1, hip to knee (L1)
      l2: 0.20            # length of link 2, knee to wheel centre (L2)
      wheel_radius: 0.06  # wheel radius (r)
      wheel_width: 0.01   # tread width of the disc wheel (narrow: see the slope scenarios)
    mass:
      platform: 8.0       # platform body, centred at G
      link1: 0.3          # each link 1
      link2: 0.3          # each link 2
      wheel: 0.4          # each wheel with its steering and drive motors
    nominal:
      alpha: [0.0, 0.0, 3.141592653589793, 3.141592653589793]
      beta: [-1.5707963267948966, -1.5707963267948966, 1.5707963267948966, 1.5707963267948966]
    limits:
      alpha_min: [-1.2, -1.2, 1.9415926535897932, 1.9415926535897932]
      alpha_max: [1.2, 1.2, 4.341592653589793, 4.341592653589793]
      beta_min: [-2.8, -2.8, 0.35, 0.35]
      beta_max: [-0.35, -0.35, 2.8, 2.8]
      steer_min: -1.75
      steer_max: 1.75
      leg_rate: 1.5       # |alpha_dot|, |beta_dot|
      wheel_rate: 15.0    # |omega|, i.e. 0.9 m/s at the rim
      steer_rate: 4.0     # |gamma_dot|
      leg_effort: 40.0
      wheel_effort: 6.0
      steer_effort: 6.0
