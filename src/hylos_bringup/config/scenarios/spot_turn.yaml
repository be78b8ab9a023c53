# Locomotion modes (issue 14, docs/teleop.md): a spot turn to the left on rough ground,
# G held, under nominal posture control and closed-loop trajectory control. The wheels
# first re-steer to the tangents of their circles about G (about 64 deg); the pause after
# the turn lets the closed loop make that time up.
description: >
  Seeded rough ground, spot turn to the left at 0.3 rad/s for 3 s, nominal posture,
  closed loop.
duration: 4.5
seed: 7
terrain:
  type: rough
  amplitude: 0.02
  wavelength: 0.8
start: {x: 0.0, y: 0.0, yaw: 0.0}
trajectory:
  shape: segments
  start_time: 0.5
  controller: closed_loop
  segments:
    - {yaw_rate: 0.3, duration: 3.0}
    - {duration: 1.0}
posture:
  mode: nominal
