# Locomotion modes (issue 14, docs/teleop.md): straight ahead, an Ackermann-like arc, a
# 45 deg crab and a spot turn back, in one closed-loop path on rough ground under nominal
# posture control; a short pause after each change of mode lets the closed loop make up
# the re-steering time.
description: >
  Seeded rough ground, straight, arc, 45 deg crab, spot turn, nominal posture, closed
  loop.
duration: 13.5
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
    - {vx: 0.05, duration: 2.0}
    - {vx: 0.05, yaw_rate: 0.2, duration: 3.0}
    - {duration: 0.5}
    - {vx: 0.035, vy: 0.035, duration: 3.0}
    - {duration: 0.5}
    - {yaw_rate: -0.3, duration: 3.0}
    - {duration: 1.0}
posture:
  mode: nominal
