# The paper's Figs. 17-19: a curved path over irregular ground under posture control.
# An S-curve (one period of a sine of 0.3 m amplitude over 2.4 m, the heading following
# the tangent) at 0.09 m/s over seeded rough ground. The paper drove it open loop and saw
# the followed path drift from the planned one (Fig. 18); `closed_loop` (the default
# here) adds feedback on the kinematic odometry. Run `--trajectory open_loop` for the
# paper's controller.
description: >
  S-curve over rough ground at 0.09 m/s with nominal posture control (paper Figs. 17-19).
duration: 34.0
seed: 3
terrain:
  type: rough
  amplitude: 0.03
  wavelength: 0.9
start: {x: 0.0, y: 0.0, yaw: 0.0}
trajectory:
  shape: s_curve
  length: 2.4
  amplitude: 0.3
  speed: 0.09
  controller: closed_loop
posture:
  mode: nominal
