"""The terrain as a triangle mesh for viewers (a visualization_msgs/Marker TRIANGLE_LIST).

A grid's vertices are its own nodes, so every vertex lies exactly on the ground the
simulator has (a large grid keeps every k-th row and column, and its last ones, so the
mesh stays a few hundred kilobytes); a plane is a square grid around a centre.
"""

import math

import numpy as np

from hylos_sim_bridge.terrain import Terrain

MAX_TRIANGLES = 40_000
PLANE_HALF_SIZE = 5.0   # m, half side of the square shown of an infinite plane
PLANE_CELL = 0.25       # m, its grid cells


def _kept(count: int, stride: int) -> np.ndarray:
    return np.unique(np.r_[np.arange(0, count, stride), count - 1])


def terrain_triangles(terrain: Terrain, centre=(0.0, 0.0),
                      max_triangles: int = MAX_TRIANGLES) -> np.ndarray:
    """(n, 3, 3) triangle vertices in the terrain's frame, counter-clockwise seen from
    above (normals up)."""
    if terrain.is_plane:
        # A grid on the plane, not one square: viewers shade and tile cells.
        count = max(min(int(math.sqrt(max_triangles / 2.0)),
                        int(round(2.0 * PLANE_HALF_SIZE / PLANE_CELL))), 1)
        x = float(centre[0]) + np.linspace(-PLANE_HALF_SIZE, PLANE_HALF_SIZE, count + 1)
        y = float(centre[1]) + np.linspace(-PLANE_HALF_SIZE, PLANE_HALF_SIZE, count + 1)
        xx, yy = np.meshgrid(x, y)
        nodes = np.stack((xx, yy, terrain.height(xx, yy)), axis=-1)
    else:
        rows, cols = terrain.heights.shape
        stride = 1
        while 2 * (len(_kept(rows, stride)) - 1) * (len(_kept(cols, stride)) - 1) \
                > max_triangles:
            stride += 1
        i, j = _kept(rows, stride), _kept(cols, stride)
        x = terrain.x0 + j * terrain.cell_size
        y = terrain.y0 + i * terrain.cell_size
        xx, yy = np.meshgrid(x, y)
        nodes = np.stack((xx, yy, terrain.heights[np.ix_(i, j)]), axis=-1)
    a, b = nodes[:-1, :-1], nodes[:-1, 1:]     # (x, y), (x + dx, y)
    c, d = nodes[1:, 1:], nodes[1:, :-1]       # (x + dx, y + dy), (x, y + dy)
    first = np.stack((a, b, c), axis=-2).reshape(-1, 3, 3)
    second = np.stack((a, c, d), axis=-2).reshape(-1, 3, 3)
    return np.concatenate((first, second))


def height_colours(vertices: np.ndarray) -> np.ndarray:
    """(m, 4) RGBA per vertex of the (m, 3) ``vertices``: earth brown low to sand high,
    so that relief reads in a viewer without lighting."""
    z = vertices[:, 2]
    span = float(z.max() - z.min())
    s = (z - z.min()) / span if span > 1e-9 else np.full_like(z, 0.5)
    low, high = np.array([0.36, 0.29, 0.20]), np.array([0.85, 0.78, 0.60])
    rgb = low + s[:, None] * (high - low)
    return np.column_stack((rgb, np.ones(len(z))))
