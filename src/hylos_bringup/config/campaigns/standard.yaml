# The default campaign (docs/campaigns.md): every terrain family at five levels of
# difficulty, three seeds each, with posture control (nominal, and stability: the largest
# force-angle margin) and without (off, pure rolling), straight ahead over 1 m at 0.2 m/s,
# closed-loop trajectory control, in process. 270 runs of 7.5 s simulated;
# `campaign standard --workers 2` on a 2-core machine.
description: >
  Every terrain family at levels 0 to 1, three seeds, the nominal and the stability
  posture against none.
families: [rough, steps, potholes, ridges, cross_slope, mixed]
levels: [0.0, 0.25, 0.5, 0.75, 1.0]
seeds: [1, 2, 3]
speeds: [0.2]
posture_modes: [nominal, stability, 'off']
trajectory_controllers: [closed_loop]
path_length: 1.0
# Judged from 1.5 s on (metrics.settle_time): every run starts from the nominal posture,
# which the stability mode leaves within about 1 s (the motion starts at 1 s).
settle_time: 1.5
transport: inprocess
success:
  goal_tolerance: 0.10      # m, final position against the path's end
  max_unloaded_time: 0.5    # s, longest time any wheel carries no load
