"""The locomotion modes' picture of docs/teleop.md (docs/images/locomotion_modes.png):
path and heading on ground truth against the reference, and the measured steering, of
run_scenario results folders.

    python scripts/plot_locomotion_modes.py results/crab/<time> results/spot_turn/<time> \
        results/mixed_modes/<time> docs/images/locomotion_modes.png
"""
import sys
from pathlib import Path

import matplotlib
import numpy as np
from hylos_bringup.analysis import read_timeseries
from hylos_bringup.scenario import load_scenario, reference_trajectory

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (after the headless backend)

folders = [Path(a) for a in sys.argv[1:-1]]
fig, axes = plt.subplots(2, len(folders), figsize=(4.2 * len(folders), 7.0))
for column, folder in enumerate(folders):
    name = folder.parent.name
    c = read_timeseries(folder / 'timeseries.csv')
    ref = reference_trajectory(load_scenario(name))
    top, bottom = axes[0, column], axes[1, column]
    top.plot(ref.x, ref.y, 'k--', lw=1, label='reference')
    top.plot(c['gt_x'], c['gt_y'], 'C0', lw=1.5, label='ground truth')
    step = max(1, len(c['t']) // 12)
    top.quiver(c['gt_x'][::step], c['gt_y'][::step], np.cos(c['gt_yaw'][::step]),
               np.sin(c['gt_yaw'][::step]), color='C3', width=0.006, scale=14,
               label='heading')
    top.set_aspect('equal', adjustable='datalim')
    top.set_title(name)
    top.set_xlabel('x (m)')
    top.set_ylabel('y (m)')
    top.legend(fontsize=7, loc='best')
    for leg in ('fl', 'fr', 'rl', 'rr'):
        bottom.plot(c['t'], np.degrees(c[f'steer_{leg}']), lw=1, label=leg)
    bottom.set_xlabel('t (s)')
    bottom.set_ylabel('steering gamma (deg)')
    bottom.legend(fontsize=7, ncol=4)
    bottom.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(sys.argv[-1], dpi=70)
