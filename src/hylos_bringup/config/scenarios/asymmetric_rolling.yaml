# The same run as `asymmetric` in the paper's pure rolling mode: posture control off,
# legs held at the nominal posture. The paper saw a lateral tip-over. The run stops one
# simulated second after a tip-over (|roll| or |pitch| over metrics.tip_angle_deg).
description: >
  Asymmetric irregular terrain, straight line at 0.08 m/s, posture control off (pure
  rolling, paper sec. 4.5).
duration: 38.0
seed: 1
terrain:
  type: asymmetric
start: {x: 0.0, y: 0.0, yaw: 0.0}
trajectory:
  shape: straight
  length: 2.9
  speed: 0.08
  controller: closed_loop
posture:
  mode: 'off'
