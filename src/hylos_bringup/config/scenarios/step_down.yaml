# A drop of 2 r = 0.12 m under the left track, a cliff (one 0.02 m cell), crossed at
# 0.12 m/s by both left wheels (issue 8). The front-left wheel leaves the edge at
# x_G = 0.45 - 0.31 = 0.14 m, the rear-left one at x_G = 0.76 m. A lifted wheel must be
# found from its contact force and pushed back to the ground by its leg (eq. 37).
description: >
  Straight line at 0.12 m/s over a 0.12 m cliff down under the left track, nominal
  posture control.
duration: 11.0
seed: 1
terrain:
  type: step
  height: -0.12
  position: 0.45
  track: left
  edge_width: 0.02
start: {x: 0.0, y: 0.0, yaw: 0.0}
trajectory:
  shape: straight
  length: 1.0             # until the rear-left wheel has dropped and settled (x_G = 0.76 m)
  speed: 0.12
  controller: closed_loop
posture:
  mode: nominal
parameters:
  inverse_velocity_solver:
    lift_load_fraction: 0.25    # the lifted-wheel response (the default), which the claim needs
