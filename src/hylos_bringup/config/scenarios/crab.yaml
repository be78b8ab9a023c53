# Locomotion modes (issue 14, docs/teleop.md): a 90 deg crab to the left on rough ground,
# heading held, under nominal posture control and closed-loop trajectory control. The
# wheels first re-steer from straight ahead to +-90 deg (the wheels wait meanwhile); the
# pause after the crab lets the closed loop make that time up.
description: >
  Seeded rough ground, 90 deg crab to the left at 0.05 m/s for 3 s, heading held,
  nominal posture, closed loop.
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
    - {vy: 0.05, duration: 3.0}
    - {duration: 1.0}
posture:
  mode: nominal
