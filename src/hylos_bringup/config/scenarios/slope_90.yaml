# The paper's Fig. 12: a 30 deg slope with the robot's yaw theta_s = 90 deg relative to
# the slope (the terrain rises towards azimuth theta_s, the robot heads along +x), under
# the slope-adaptive posture (zero roll, pitch along the slope, half wheelbases shifted
# for equal vertical contact loads), moving slowly along its heading. The loads are
# judged after metrics.settle_time, once the posture has converged.
description: >
  30 deg slope, theta_s = 90 deg, slope-adaptive posture, slow motion along the
  heading (paper Fig. 12).
duration: 10.0
seed: 1
terrain:
  type: slope
  angle: 0.523599         # eta_s = 30 deg
  direction: 1.570796       # theta_s = 90 deg (azimuth of the uphill direction)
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
# Slower posture gains than hylos.yaml's (tuned for the asymmetric ramps): with 10/s
# the loads on the cross slope chattered between diagonal pairs once the roll converged.
parameters:
  posture_controller:
    gains: [2.0, 2.0, 1.0, 0.5, 0.5, 0.5, 0.5]
