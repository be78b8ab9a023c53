"""Terrains of the simulated world, as pure data (no PyBullet here).

A terrain is either an infinite plane (``flat``, ``slope``) or a regular height grid
(``asymmetric``, ``rough``, ``step``, ``pothole``, a user ``heightmap``, a ``family`` of
terrain_families.py).
Each is built by a function named after it whose keyword arguments are its parameters;
:func:`make_terrain` picks one by name with a parameter dict (what the scenario runner
and the bridge's ``terrain.*`` parameters pass) and :data:`TERRAIN_DEFAULTS` lists every
parameter with its default.

Grid convention (also for user files): ``heights[i, j]`` is the ground height in metres
at x = x0 + j * cell_size, y = y0 + i * cell_size in odom (row i along y, column j
along x); the grid is centred on ``origin`` unless told otherwise.
"""

import inspect
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass(frozen=True, eq=False)
class Terrain:
    """The ground: a plane through the origin with unit ``normal`` or a height grid."""

    name: str
    normal: np.ndarray | None = None
    heights: np.ndarray | None = None
    cell_size: float = 0.0
    x0: float = 0.0
    y0: float = 0.0
    parameters: dict = field(default_factory=dict)

    @property
    def is_plane(self) -> bool:
        return self.heights is None

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of a grid; infinite for a plane."""
        if self.is_plane:
            return (-math.inf, math.inf, -math.inf, math.inf)
        rows, cols = self.heights.shape
        return (self.x0, self.x0 + (cols - 1) * self.cell_size,
                self.y0, self.y0 + (rows - 1) * self.cell_size)

    def height(self, x, y) -> np.ndarray:
        """Ground height at (x, y): exact for a plane, bilinear in a grid cell (the
        simulator splits each cell into two triangles, within a fraction of the cell's
        curvature of this). Outside a grid the border height continues."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if self.is_plane:
            n = self.normal
            return -(n[0] * x + n[1] * y) / n[2]
        rows, cols = self.heights.shape
        u = np.clip((x - self.x0) / self.cell_size, 0.0, cols - 1.0)
        v = np.clip((y - self.y0) / self.cell_size, 0.0, rows - 1.0)
        j = np.minimum(np.floor(u).astype(int), cols - 2)
        i = np.minimum(np.floor(v).astype(int), rows - 2)
        fu, fv = u - j, v - i
        h = self.heights
        return ((1 - fu) * (1 - fv) * h[i, j] + fu * (1 - fv) * h[i, j + 1]
                + (1 - fu) * fv * h[i + 1, j] + fu * fv * h[i + 1, j + 1])


def _grid(heights: np.ndarray, cell_size: float, name: str, parameters: dict,
          x0: float, y0: float) -> Terrain:
    heights = np.asarray(heights, dtype=float)
    if heights.ndim != 2 or min(heights.shape) < 2:
        raise ValueError(f'{name}: heights must be a 2-D grid of at least 2x2, got shape '
                         f'{heights.shape}')
    if not np.all(np.isfinite(heights)):
        raise ValueError(f'{name}: heights must be finite')
    if not (math.isfinite(cell_size) and cell_size > 0.0):
        raise ValueError(f'{name}: cell_size must be positive, got {cell_size!r}')
    heights = heights.copy()
    heights.setflags(write=False)
    return Terrain(name, heights=heights, cell_size=float(cell_size), x0=float(x0),
                   y0=float(y0), parameters=dict(parameters))


def _axes(x_range, y_range, cell_size):
    xs = np.arange(x_range[0], x_range[1] + 0.5 * cell_size, cell_size)
    ys = np.arange(y_range[0], y_range[1] + 0.5 * cell_size, cell_size)
    return xs, ys


def flat() -> Terrain:
    """Level ground at z = 0."""
    return Terrain('flat', normal=np.array([0.0, 0.0, 1.0]))


def slope(angle: float = 0.2, direction: float = 0.0) -> Terrain:
    """A plane through the origin rising at ``angle`` (eta_s, rad) towards the azimuth
    ``direction`` (rad from +x towards +y). A rover at yaw theta sees the paper's
    theta_s = direction - theta (sec. 3.4, Fig. 11)."""
    if not (math.isfinite(angle) and 0.0 <= angle < math.radians(60.0)):
        raise ValueError(f'slope: angle must be in [0, 60 deg), got {angle!r}')
    if not math.isfinite(direction):
        raise ValueError(f'slope: direction must be finite, got {direction!r}')
    normal = np.array([-math.sin(angle) * math.cos(direction),
                       -math.sin(angle) * math.sin(direction), math.cos(angle)])
    return Terrain('slope', normal=normal,
                   parameters={'angle': float(angle), 'direction': float(direction)})


def _cosine_step(s: np.ndarray) -> np.ndarray:
    """0 for s <= 0, 1 for s >= 1, half a cosine in between (slope pi/2 at most)."""
    s = np.clip(s, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * s)


def asymmetric_profile(x, height: float = 0.15, start: float = 0.4,
                       ramp_length: float = 0.6, plateau_length: float = 1.0,
                       bump_height: float = 0.015, bump_length: float = 0.25):
    """Height of the left track along x (see :func:`asymmetric`)."""
    x = np.asarray(x, dtype=float)
    top = start + ramp_length
    down = top + plateau_length
    profile = height * (_cosine_step((x - start) / ramp_length)
                        - _cosine_step((x - down) / ramp_length))
    # Irregular plateau: two bumps of different height and length, so the two left
    # wheels never see the same profile at the same time.
    for centre, scale, length in ((top + 0.3 * plateau_length, 1.0, bump_length),
                                  (top + 0.75 * plateau_length, -0.6, 1.6 * bump_length)):
        s = np.clip((x - centre) / length + 0.5, 0.0, 1.0)
        profile = profile + scale * bump_height * np.sin(np.pi * s) ** 2
    return profile


def asymmetric(height: float = 0.15, start: float = 0.4, ramp_length: float = 0.6,
               plateau_length: float = 1.0, bump_height: float = 0.015,
               bump_length: float = 0.25, edge_y: float = 0.0, edge_width: float = 0.1,
               cell_size: float = 0.04) -> Terrain:
    """Bumps and ramps under the left wheel track only, after the paper's Fig. 15.

    Along x (for a rover at y = 0 heading +x, left track at y = +Ly/2): level until
    ``start``, a half-cosine ramp up to ``height`` over ``ramp_length`` (steepest
    pi/2 * height / ramp_length, 21 deg by default), a plateau of ``plateau_length`` with
    a bump of +``bump_height`` and a dip of -0.6 ``bump_height``, and the same ramp down.
    Across y the raised ground covers y > edge_y + edge_width / 2 and fades out by a
    half cosine to 0 at y < edge_y - edge_width / 2: the right track stays level.

    The plateau is longer than the wheelbase, so with legs locked at the nominal posture
    both left wheels stand on it at once: roll = atan(height / Ly) = 26.6 deg (over 28 deg
    on the bump), above the 25 deg limit and close to the tip-over angle (about
    atan(Ly/2 / z_cm) = 30 deg). A rover that keeps its platform level needs its left legs
    to shorten and its right legs to extend by height / 2 = 0.075 m each (0.083 m on the
    bump). At 0.08 m/s from x = 0 the rover has fully crossed (rear wheels past the end,
    x = 2.6 m) after about 36 s.
    """
    for key, value in (('height', height), ('ramp_length', ramp_length),
                       ('plateau_length', plateau_length), ('edge_width', edge_width),
                       ('bump_length', bump_length), ('cell_size', cell_size)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f'asymmetric: {key} must be positive, got {value!r}')
    if not (math.isfinite(bump_height) and 0.0 <= bump_height < height):
        raise ValueError(f'asymmetric: bump_height must be in [0, height), got {bump_height}')
    parameters = dict(height=height, start=start, ramp_length=ramp_length,
                      plateau_length=plateau_length, bump_height=bump_height,
                      bump_length=bump_length, edge_y=edge_y, edge_width=edge_width,
                      cell_size=cell_size)
    end = start + 2.0 * ramp_length + plateau_length
    xs, ys = _axes((start - 2.0, end + 2.0), (edge_y - 1.6, edge_y + 1.6), cell_size)
    profile = asymmetric_profile(xs, height, start, ramp_length, plateau_length,
                                 bump_height, bump_length)
    lateral = _cosine_step((ys - edge_y) / edge_width + 0.5)
    return _grid(lateral[:, None] * profile[None, :], cell_size, 'asymmetric', parameters,
                 xs[0], ys[0])


def rough(amplitude: float = 0.04, wavelength: float = 0.8, seed: int = 0,
          size: float = 12.0, cell_size: float = 0.04, components: int = 24) -> Terrain:
    """Seeded random ground: ``components`` plane waves of random direction and phase,
    wavelengths spread over [0.7, 1.5] x ``wavelength``, scaled so the peak height is
    ``amplitude``; ``size`` x ``size`` metres centred on the origin, the same for the
    same seed on every machine (numpy's PCG64)."""
    for key, value in (('amplitude', amplitude), ('wavelength', wavelength), ('size', size),
                       ('cell_size', cell_size)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f'rough: {key} must be positive, got {value!r}')
    if wavelength < 4.0 * cell_size:
        raise ValueError(f'rough: wavelength {wavelength} under 4 cells of {cell_size}')
    if int(components) < 1:
        raise ValueError(f'rough: components must be at least 1, got {components}')
    rng = np.random.default_rng(int(seed))
    xs, ys = _axes((-size / 2, size / 2), (-size / 2, size / 2), cell_size)
    gx, gy = np.meshgrid(xs, ys)
    heights = np.zeros_like(gx)
    for _ in range(int(components)):
        k = 2.0 * np.pi / (wavelength * rng.uniform(0.7, 1.5))
        theta = rng.uniform(0.0, 2.0 * np.pi)
        phase = rng.uniform(0.0, 2.0 * np.pi)
        heights += rng.uniform(0.5, 1.0) * np.cos(k * (np.cos(theta) * gx
                                                       + np.sin(theta) * gy) + phase)
    heights *= amplitude / np.max(np.abs(heights))
    parameters = dict(amplitude=amplitude, wavelength=wavelength, seed=int(seed), size=size,
                      cell_size=cell_size, components=int(components))
    return _grid(heights, cell_size, 'rough', parameters, xs[0], ys[0])


TRACKS = ('left', 'right', 'both')


def step(height: float = -0.12, position: float = 0.5, track: str = 'left',
         edge_width: float = 0.02, cell_size: float = 0.02, length: float = 8.0,
         width: float = 4.0) -> Terrain:
    """A step of ``height`` metres (positive up, negative a drop) across x = ``position``.

    Level ground at z = 0 for x < position; beyond it the ground under ``track`` (``left``:
    y > 0, ``right``: y < 0, ``both``) is at ``height``. The edge rises linearly over
    ``edge_width`` from x = position: one cell (the default) is a cliff (the grid's
    triangles make it a wall one cell wide), a longer width a ramp. The side edge at y = 0
    lies half a gauge (Ly/2 = 0.15 m) from either track of a rover driving along y = 0,
    so it is a cliff too. The grid is ``length`` x ``width`` metres centred on
    (position, 0); beyond it the border heights continue.
    """
    for key, value in (('cell_size', cell_size), ('length', length), ('width', width)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f'step: {key} must be positive, got {value!r}')
    if not (math.isfinite(height) and math.isfinite(position)):
        raise ValueError('step: height and position must be finite')
    if track not in TRACKS:
        raise ValueError(f'step: track must be one of {", ".join(TRACKS)}, got {track!r}')
    if not (math.isfinite(edge_width) and edge_width >= cell_size):
        raise ValueError(f'step: edge_width must be at least one cell ({cell_size}), '
                         f'got {edge_width!r}')
    parameters = dict(height=height, position=position, track=track, edge_width=edge_width,
                      cell_size=cell_size, length=length, width=width)
    xs, ys = _axes((position - length / 2, position + length / 2), (-width / 2, width / 2),
                   cell_size)
    # Grid points at or past position + edge_width are at full height: the ramp starts on
    # the last level point, so a one-cell edge is one cell wide wherever position falls.
    along = np.clip((xs - position) / edge_width, 0.0, 1.0)
    across = {'left': ys > 0.0, 'right': ys < 0.0, 'both': np.ones_like(ys, dtype=bool)}
    heights = height * across[track].astype(float)[:, None] * along[None, :]
    return _grid(heights, cell_size, 'step', parameters, xs[0], ys[0])


def pothole(depth: float = 0.06, diameter: float = 0.2, x: float = 0.5, y: float = 0.15,
            cell_size: float = 0.02, size: float = 4.0) -> Terrain:
    """Level ground at z = 0 with a round hole of ``depth`` and ``diameter`` (metres)
    centred on (x, y): flat bottomed, with walls one cell wide. The default lies under the
    left track (y = Ly/2 = 0.15 m). A wheel of radius r reaches the bottom only if the hole
    is longer than its chord at that depth, 2 sqrt(depth (2 r - depth)) (0.12 m for
    depth = r); a shorter hole holds it on the rim. The grid is ``size`` x ``size``
    metres centred on (x, y)."""
    for key, value in (('depth', depth), ('diameter', diameter), ('cell_size', cell_size),
                       ('size', size)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f'pothole: {key} must be positive, got {value!r}')
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError('pothole: x and y must be finite')
    if diameter >= size:
        raise ValueError(f'pothole: diameter {diameter} must be smaller than size {size}')
    parameters = dict(depth=depth, diameter=diameter, x=x, y=y, cell_size=cell_size, size=size)
    xs, ys = _axes((x - size / 2, x + size / 2), (y - size / 2, y + size / 2), cell_size)
    gx, gy = np.meshgrid(xs, ys)
    heights = np.where(np.hypot(gx - x, gy - y) <= diameter / 2.0, -depth, 0.0)
    return _grid(heights, cell_size, 'pothole', parameters, xs[0], ys[0])


def load_heights(path: str | Path, height_scale: float = 1.0) -> np.ndarray:
    """Heights of a ``.npy`` file (metres, any float dtype) or a 16-bit grey PNG
    (height = pixel / 65535 * height_scale)."""
    path = Path(path)
    if path.suffix.lower() == '.npy':
        return np.asarray(np.load(path, allow_pickle=False), dtype=float)
    if path.suffix.lower() == '.png':
        from PIL import Image
        with Image.open(path) as image:
            pixels = np.asarray(image)
        if pixels.ndim != 2 or pixels.dtype not in (np.uint16, np.int32, np.uint8):
            raise ValueError(f'{path}: expected a single-channel 16-bit PNG, got '
                             f'{pixels.dtype} with shape {pixels.shape}')
        full = 255.0 if pixels.dtype == np.uint8 else 65535.0
        return pixels.astype(float) / full * float(height_scale)
    raise ValueError(f'{path}: heightmap must be .npy or .png')


def heightmap(file: str = '', cell_size: float = 0.05, height_scale: float = 1.0,
              origin_x: float = 0.0, origin_y: float = 0.0) -> Terrain:
    """A user heightmap file (see :func:`load_heights`), centred on (origin_x, origin_y)."""
    if not file:
        raise ValueError('heightmap: a file (.npy or .png) is required')
    heights = load_heights(file, height_scale)
    rows, cols = heights.shape if heights.ndim == 2 else (0, 0)
    parameters = dict(file=str(file), cell_size=cell_size, height_scale=height_scale,
                      origin_x=origin_x, origin_y=origin_y)
    return _grid(heights, cell_size, 'heightmap', parameters,
                 origin_x - (cols - 1) * cell_size / 2.0, origin_y - (rows - 1) * cell_size / 2.0)


def family(family: str = 'rough', level: float = 0.5, seed: int = 0, length: float = 3.0,
           cell_size: float = 0.04) -> Terrain:
    """A seeded terrain family at a difficulty level in [0, 1] (terrain_families.py)."""
    from hylos_sim_bridge.terrain_families import family_terrain
    return family_terrain(family, level, seed, length, cell_size)


TERRAINS = {'flat': flat, 'slope': slope, 'asymmetric': asymmetric, 'rough': rough,
            'step': step, 'pothole': pothole, 'heightmap': heightmap, 'family': family}
TERRAIN_DEFAULTS = {name: {key: p.default for key, p in
                           inspect.signature(function).parameters.items()}
                    for name, function in TERRAINS.items()}


def make_terrain(name: str, parameters: dict | None = None) -> Terrain:
    """The terrain ``name`` built with ``parameters`` (missing ones take their default)."""
    if name not in TERRAINS:
        raise ValueError(f'unknown terrain {name!r}; expected one of {", ".join(TERRAINS)}')
    parameters = dict(parameters or {})
    unknown = sorted(set(parameters) - set(TERRAIN_DEFAULTS[name]))
    if unknown:
        raise ValueError(f'terrain {name!r} has no parameter {", ".join(unknown)}; '
                         f'it takes {", ".join(TERRAIN_DEFAULTS[name]) or "none"}')
    return TERRAINS[name](**parameters)
