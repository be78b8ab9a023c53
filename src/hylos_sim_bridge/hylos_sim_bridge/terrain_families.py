"""Terrain families: seeded random grounds of a difficulty ``level`` in [0, 1].

Each family is a generator of height grids for a straight crossing along +x from the
origin (the rover's start, heading 0): level 0 is flat ground, level 1 the hardest ground
the rover still crosses under posture control (docs/campaigns.md gives the parameters
against the level and how level 1 was measured). The same (family, level, seed) gives the
same grid on every machine (numpy's PCG64); a seed changes where the features lie, never
how hard they are. Features begin past ``RUN_IN`` so that the rover spawns on level
ground, except the cross slope, which is the ground itself.

The grid is a corridor x in [-1.5, length + 1.5], y in [-1.5, 1.5] (terrain.py's grid
convention). "Left track" is y > 0, where the left wheels roll (y = +Ly/2).
"""

import math

import numpy as np

from hylos_sim_bridge.terrain import (
    TRACKS,
    Terrain,
    _axes,
    _cosine_step,
    _grid,
    pothole,
    step,
)

CELL = 0.04           # m, grid cell of every family
RUN_IN = 0.5          # m of level ground ahead of the origin (front wheels at x = 0.31)
TRACK_EDGE = 0.1      # m over which a smooth one-track feature fades out across y = 0


def _level(level) -> float:
    level = float(level)
    if not (math.isfinite(level) and 0.0 <= level <= 1.0):
        raise ValueError(f'level must be in [0, 1], got {level!r}')
    return level


def _track(y: np.ndarray, track: str) -> np.ndarray:
    """1 under the chosen track, 0 under the other, a half-cosine fade across y = 0."""
    left = _cosine_step(y / TRACK_EDGE + 0.5)
    return {'left': left, 'right': 1.0 - left, 'both': np.ones_like(y)}[track]


def _run_in(x: np.ndarray) -> np.ndarray:
    """0 on the run-in, rising by a half cosine to 1 over the next half metre."""
    return _cosine_step((x - RUN_IN) / 0.5)


def _waves(x, y, amplitude: float, wavelength: float, rng, components: int = 24):
    """Plane waves of random direction and phase, wavelengths in [0.7, 1.5] x
    ``wavelength``, scaled to a peak of ``amplitude`` (terrain.rough's spectrum)."""
    heights = np.zeros_like(x)
    for _ in range(components):
        k = 2.0 * np.pi / (wavelength * rng.uniform(0.7, 1.5))
        theta = rng.uniform(0.0, 2.0 * np.pi)
        phase = rng.uniform(0.0, 2.0 * np.pi)
        heights += rng.uniform(0.5, 1.0) * np.cos(
            k * (np.cos(theta) * x + np.sin(theta) * y) + phase)
    peak = np.max(np.abs(heights))
    return heights * (amplitude / peak) if peak > 0.0 else heights


# --- the families: physical parameters at a level, and the heights they give ------------

def rough_parameters(level: float) -> dict:
    return {'amplitude': 0.05 * level, 'wavelength': 1.0 - 0.4 * level}


def rough_heights(x, y, level, rng, length):
    p = rough_parameters(level)
    return _run_in(x) * _waves(x, y, p['amplitude'], p['wavelength'], rng)


def steps_parameters(level: float) -> dict:
    return {'up_height': 0.03 * level, 'down_height': 0.08 * level, 'count': 2,
            'spacing': 0.9}


def steps_heights(x, y, level, rng, length):
    """Cliffs (terrain.step, one cell wide) across one track or both, each up or down at
    random."""
    p = steps_parameters(level)
    heights = np.zeros_like(x)
    edge = RUN_IN + 0.2 + rng.uniform(0.0, 0.2)
    for _ in range(p['count']):
        up = bool(rng.integers(2))
        track = TRACKS[int(rng.integers(3))]
        height = p['up_height'] if up else -p['down_height']
        if height != 0.0:
            heights += step(height, edge, track, edge_width=CELL, cell_size=CELL,
                            length=2.0 * (length + 2.0), width=4.0).height(x, y)
        edge += p['spacing'] + rng.uniform(0.0, 0.3)
    return heights


def potholes_parameters(level: float) -> dict:
    return {'depth': 0.05 * level, 'diameter': 0.10 + 0.10 * level,
            'density': 0.5 + 1.5 * level}


def potholes_heights(x, y, level, rng, length):
    """Holes (terrain.pothole: flat floor, walls one cell wide), ``density`` per metre of
    path, each centred on a wheel track within 0.1 m."""
    p = potholes_parameters(level)
    radius = p['diameter'] / 2.0
    heights = np.zeros_like(x)
    count = max(1, int(round(p['density'] * (length - RUN_IN - 0.2))))
    for _ in range(count):
        cx = rng.uniform(RUN_IN + 0.2 + radius, length)
        cy = rng.choice((-0.15, 0.15)) + rng.uniform(-0.1, 0.1)
        if p['depth'] > 0.0:
            hole = pothole(p['depth'], p['diameter'], cx, cy, cell_size=CELL, size=1.0)
            heights = np.minimum(heights, hole.height(x, y))
    return heights


def ridges_parameters(level: float) -> dict:
    return {'height': 0.10 * level, 'length': 1.0, 'spacing': 1.4}


def ridges_heights(x, y, level, rng, length):
    """Smooth ridges (sin^2 along x) under one track, the side drawn for each: the paper's
    asymmetric case generalised; steepest pi * height / length."""
    p = ridges_parameters(level)
    heights = np.zeros_like(x)
    start = RUN_IN + rng.uniform(0.0, 0.2)
    while start < length:
        s = np.clip((x - start) / p['length'], 0.0, 1.0)
        track = TRACKS[int(rng.integers(2))]
        heights += p['height'] * np.sin(np.pi * s) ** 2 * _track(y, track)
        start += p['spacing'] + rng.uniform(0.0, 0.3)
    return heights


def cross_slope_parameters(level: float) -> dict:
    return {'angle_deg': 25.0 * level, 'roughness': 0.015 * level, 'wavelength': 0.8}


def cross_slope_heights(x, y, level, rng, length):
    """A plane rising across the path (to the left or the right, drawn), plus roughness
    past the run-in."""
    p = cross_slope_parameters(level)
    side = 1.0 if rng.integers(2) else -1.0
    roughness = _run_in(x) * _waves(x, y, p['roughness'], p['wavelength'], rng)
    return side * math.tan(math.radians(p['angle_deg'])) * y + roughness


def mixed_parameters(level: float) -> dict:
    return {'cross_slope_level': 0.4 * level, 'rough_level': 0.6 * level,
            'obstacle_level': 0.8 * level, 'obstacle': 'steps, potholes or ridges'}


def mixed_heights(x, y, level, rng, length):
    """A gentler cross slope and roughness, with one drawn family of obstacles on top."""
    p = mixed_parameters(level)
    obstacle = ('steps', 'potholes', 'ridges')[int(rng.integers(3))]
    return (cross_slope_heights(x, y, p['cross_slope_level'], rng, length)
            + rough_heights(x, y, p['rough_level'], rng, length)
            + FAMILIES[obstacle][1](x, y, p['obstacle_level'], rng, length))


FAMILIES = {
    'rough': (rough_parameters, rough_heights),
    'steps': (steps_parameters, steps_heights),
    'potholes': (potholes_parameters, potholes_heights),
    'ridges': (ridges_parameters, ridges_heights),
    'cross_slope': (cross_slope_parameters, cross_slope_heights),
    'mixed': (mixed_parameters, mixed_heights),
}


def family_parameters(family: str, level: float) -> dict:
    """The physical parameters of ``family`` at ``level`` (the table of docs/campaigns.md)."""
    if family not in FAMILIES:
        raise ValueError(f'unknown terrain family {family!r}; expected one of '
                         f'{", ".join(FAMILIES)}')
    return FAMILIES[family][0](_level(level))


def family_terrain(family: str = 'rough', level: float = 0.5, seed: int = 0,
                   length: float = 3.0, cell_size: float = CELL) -> Terrain:
    """The grid of ``family`` at ``level`` for a crossing of ``length`` metres along +x."""
    family_parameters(family, level)
    for key, value in (('length', length), ('cell_size', cell_size)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f'family: {key} must be positive, got {value!r}')
    level = _level(level)
    xs, ys = _axes((-1.5, length + 1.5), (-1.5, 1.5), cell_size)
    x, y = np.meshgrid(xs, ys)
    rng = np.random.default_rng(int(seed))
    heights = FAMILIES[family][1](x, y, level, rng, float(length))
    parameters = dict(family=family, level=level, seed=int(seed), length=float(length),
                      cell_size=float(cell_size))
    return _grid(heights, cell_size, 'family', parameters, xs[0], ys[0])
