"""PNG plots of a run, after the paper's figures (matplotlib, Agg: no display needed).

- ``attitude.png``: roll and pitch against time (Fig. 16), with the desired values;
- ``trajectory.png``: planned and followed path in the horizontal plane (Fig. 18);
- ``steering.png``: the four steering angles against time (Fig. 19);
- ``contact_loads.png``: vertical contact load of each wheel against time.
"""

from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

LEGS = ('fl', 'fr', 'rl', 'rr')


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_attitude(columns: dict, path: Path, title: str) -> Path:
    fig, ax = plt.subplots(figsize=(7, 3.6))
    t = columns['t']
    ax.plot(t, np.degrees(columns['gt_roll']), label='roll')
    ax.plot(t, np.degrees(columns['gt_pitch']), label='pitch')
    ax.plot(t, np.degrees(columns['desired_roll']), 'k--', lw=0.8, label='desired roll')
    if np.any(columns['desired_pitch'] != 0.0):
        ax.plot(t, np.degrees(columns['desired_pitch']), 'k:', lw=0.8, label='desired pitch')
    ax.set(xlabel='time (s)', ylabel='angle (deg)', title=f'{title}: platform attitude')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best', fontsize='small')
    return _save(fig, path)


def plot_trajectory(columns: dict, reference, path: Path, title: str) -> Path:
    fig, ax = plt.subplots(figsize=(7, 4.2))
    ax.plot(reference.x, reference.y, 'k--', label='planned')
    ax.plot(columns['gt_x'], columns['gt_y'], label='followed (ground truth)')
    if np.any(np.isfinite(columns['odom_x'])):
        ax.plot(columns['odom_x'], columns['odom_y'], lw=0.8, alpha=0.7,
                label='kinematic odometry')
    ax.set(xlabel='x (m)', ylabel='y (m)', title=f'{title}: motion trajectory')
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best', fontsize='small')
    return _save(fig, path)


def plot_steering(columns: dict, path: Path, title: str) -> Path:
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for leg in LEGS:
        ax.plot(columns['t'], np.degrees(columns[f'steer_{leg}']), label=leg)
    ax.set(xlabel='time (s)', ylabel='steering angle (deg)',
           title=f'{title}: steering angles')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best', fontsize='small', ncol=4)
    return _save(fig, path)


def plot_loads(columns: dict, path: Path, title: str) -> Path:
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for leg in LEGS:
        ax.plot(columns['t'], columns[f'load_{leg}'], label=leg)
    ax.set(xlabel='time (s)', ylabel='vertical load (N)', title=f'{title}: contact loads')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best', fontsize='small', ncol=4)
    return _save(fig, path)


def write_plots(columns: dict, reference, folder: Path, title: str) -> list[Path]:
    folder = Path(folder)
    return [plot_attitude(columns, folder / 'attitude.png', title),
            plot_trajectory(columns, reference, folder / 'trajectory.png', title),
            plot_steering(columns, folder / 'steering.png', title),
            plot_loads(columns, folder / 'contact_loads.png', title)]
