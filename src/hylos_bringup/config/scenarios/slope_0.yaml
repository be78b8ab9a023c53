# The paper's Fig. 12: a 30 deg slope with the robot's yaw theta_s = 0 deg relative to
# the slope (the terrain rises towards azimuth theta_s, the robot heads along +x), under
# the slope-adaptive posture (zero roll, pitch along the slope, half wheelbases shifted
# for equal vertical contact loads), moving slowly along its heading. The loads are
# judged after metrics.settle_time, once the posture has converged.
description: >
  30 deg slope, theta_s = 0 deg, slope-adaptive posture, slow motion along the
  heading (paper Fig. 12).
duration: 10.0
seed: 1
terrain:
  type: slope
  angle: 0.523599         # eta_s = 30 deg
  direction: 0.0       # theta_s = 0 deg (azimuth of the uphill direction)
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
# the loads on the slope collapsed into a chatter once the posture converged.
parameters:
  # No crab correction and a slow heading loop: the slope posture tilts the steering
  # axes far off the contact normal (38 deg on slope_0, where the legs shift the
  # support under the centre of mass; 30 deg across slope_90's zero roll), so steering
  # a wheel by gamma first moves the platform sideways by about r sin(tilt) gamma
  # (0.037 m/rad) the wrong way. The lateral loop then has a zero at v / 0.037 m (0.8
  # rad/s at 0.03 m/s): at the default gains it swung the wheels from lock to lock and
  # the loads chattered 0 -> 100 N; at 0.3/s on slope_45 the crab towards the path
  # still unbalanced the loads by 12 %. Straight, the rover drifts no more than it is.
  trajectory_controller:
    gains: [1.0, 0.0, 0.3]
  posture_controller:
    gains: [2.0, 2.0, 1.0, 0.5, 0.5, 0.5, 0.5]
