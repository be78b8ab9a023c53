# Random rough ground (seeded), a straight line of 4.6 m at 0.08 m/s for 60 s under
# nominal posture control and closed-loop trajectory control.
description: >
  Seeded random rough ground, 60 s straight ahead at 0.08 m/s, nominal posture, closed
  loop.
duration: 60.0
seed: 7
terrain:
  type: rough
  amplitude: 0.04
  wavelength: 0.8
start: {x: 0.0, y: 0.0, yaw: 0.0}
trajectory:
  shape: straight
  length: 4.6
  speed: 0.08
  controller: closed_loop
posture:
  mode: nominal
