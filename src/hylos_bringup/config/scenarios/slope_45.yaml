# The paper's Fig. 12: a 30 deg slope with the robot's yaw theta_s = 45 deg relative to
# the slope (the terrain rises towards azimuth theta_s, the robot heads along +x), under
# the slope-adaptive posture (zero roll, pitch along the slope, half wheelbases shifted
# for equal vertical contact loads), moving slowly along its heading. The loads are
# judged after metrics.settle_time, once the posture has converged.
description: >
  30 deg slope, theta_s = 45 deg, slope-adaptive posture, slow motion along the
  heading (paper Fig. 12).
duration: 10.0
seed: 1
terrain:
  type: slope
  angle: 0.523599         # eta_s = 30 deg
  direction: 0.785398       # theta_s = 45 deg (azimuth of the uphill direction)
start: {x: 0.0, y: 0.0, yaw: 0.0}
trajectory:
  shape: straight
  length: 0.15
  speed: 0.03
  start_time: 4.0
  controller: closed_loop
posture:
  mode: slope
metrics:
  settle_time: 5.0
# Slower posture gains and roll rate than hylos.yaml's (tuned for the asymmetric ramps):
# the 20.7 deg roll correction at 0.6 rad/s made the wheels slip from the first step.
parameters:
  posture_controller:
    gains: [2.0, 2.0, 1.0, 0.5, 0.5, 0.5, 0.5]
    rate_limits: [0.1, 0.1, 0.02, 0.05, 0.05, 0.05, 0.05]
