# The default campaign (docs/campaigns.md): every terrain family at five levels of
# difficulty, three seeds each, with posture control (nominal) and without (off, pure
# rolling), straight ahead over 1 m at 0.2 m/s, closed-loop trajectory control, in process.
# 180 runs of 7.5 s simulated; `campaign standard --workers 2` on a 2-core machine.
description: >
  Every terrain family at levels 0 to 1, three seeds, nominal posture against none.
families: [rough, steps, potholes, ridges, cross_slope, mixed]
levels: [0.0, 0.25, 0.5, 0.75, 1.0]
seeds: [1, 2, 3]
speeds: [0.2]
posture_modes: [nominal, 'off']
trajectory_controllers: [closed_loop]
path_length: 1.0
transport: inprocess
success:
  goal_tolerance: 0.10      # m, final position against the path's end
  max_unloaded_time: 0.5    # s, longest time any wheel carries no load
