# The paper's sec. 4.5, Figs. 15-16: straight ahead at 0.08 m/s, heading 0, over ground
# that rises and falls under the left wheel track only, holding the nominal posture
# (zero roll and pitch, constant ground clearance z_g and half wheelbases e_n / 2).
# The paper measured at most 3 deg of pitch error and 4 deg of roll error.
description: >
  Asymmetric irregular terrain, straight line at 0.08 m/s, nominal posture control
  (paper Figs. 15-16).
duration: 38.0
seed: 1
terrain:
  type: asymmetric        # hylos_sim_bridge.terrain.asymmetric: left-track ramps and bumps
start: {x: 0.0, y: 0.0, yaw: 0.0}
trajectory:
  shape: straight
  length: 2.9             # until the rear wheels have left the raised ground (x = 2.6 m)
  speed: 0.08
  controller: closed_loop
posture:
  mode: nominal
