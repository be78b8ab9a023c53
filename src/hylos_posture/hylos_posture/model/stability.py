"""Force-angle stability measure (Papadopoulos and Rey 1996, 2000) of the support polygon.

For each tipping axis (an edge of the convex support polygon, ordered counter-clockwise
seen against the net force) the angle theta_i between the net force f_r acting at the
centre of mass and the axis normal l_i from the centre of mass to the axis, both
projected perpendicular to the axis, signed positive when f_r passes inside the axis.
The margin is the smallest angle; zero or negative means tipping over that edge.
"""

from dataclasses import dataclass

import numpy as np

from .contact import cross


@dataclass(frozen=True, eq=False)
class ForceAngleStability:
    """margin_rad: min theta_i; per_edge (k,): theta_i; tipping_edge: index of the edge
    with the smallest angle; edges (k,2): indices into the input points of each edge;
    measure: theta |d| |f_r| of that edge (N m, Papadopoulos and Rey's beta)."""

    margin_rad: float
    per_edge: np.ndarray
    tipping_edge: int
    edges: np.ndarray
    measure: float


def _hull(points_2d: np.ndarray) -> list[int]:
    """Counter-clockwise convex hull (Andrew's monotone chain) as point indices."""
    order = sorted(range(len(points_2d)), key=lambda i: (points_2d[i, 0], points_2d[i, 1]))

    def cross(o, a, b):
        return ((points_2d[a, 0] - points_2d[o, 0]) * (points_2d[b, 1] - points_2d[o, 1]) -
                (points_2d[a, 1] - points_2d[o, 1]) * (points_2d[b, 0] - points_2d[o, 0]))
    lower, upper = [], []
    for i in order:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], i) <= 1e-15:
            lower.pop()
        lower.append(i)
    for i in reversed(order):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], i) <= 1e-15:
            upper.pop()
        upper.append(i)
    return lower[:-1] + upper[:-1]


def force_angle_margin(support_points, com, net_force) -> ForceAngleStability:
    """Force-angle stability of the support polygon of support_points (k,3), for the net
    force net_force (3,) (gravity plus inertial loads, not the contact forces) acting at
    com (3,); all in one frame (base_link)."""
    points = np.asarray(support_points, dtype=float)
    com = np.asarray(com, dtype=float)
    force = np.asarray(net_force, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 3:
        raise ValueError(f'support_points must have shape (k>=3, 3), got {points.shape}')
    if com.shape != (3,) or force.shape != (3,):
        raise ValueError('com and net_force must have shape (3,)')
    if not (np.all(np.isfinite(points)) and np.all(np.isfinite(com)) and
            np.all(np.isfinite(force))):
        raise ValueError('support points, com and net force must be finite')
    magnitude = np.linalg.norm(force)
    if magnitude < 1e-12:
        raise ValueError('net force is zero: stability undefined')
    up = -force / magnitude
    helper = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    b1 = np.cross(up, helper)
    b1 /= np.linalg.norm(b1)
    b2 = np.cross(up, b1)
    hull = _hull(np.column_stack((points @ b1, points @ b2)))
    if len(hull) < 3:
        raise ValueError('support points are collinear seen along the net force')
    edges = np.array([(hull[k], hull[(k + 1) % len(hull)]) for k in range(len(hull))])
    # All edges at once: axis a, lever l (COM to axis, perpendicular to it) and the force
    # component f_a perpendicular to the axis.
    axes = points[edges[:, 1]] - points[edges[:, 0]]
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    levers = points[edges[:, 0]] - com
    levers -= (levers * axes).sum(axis=1)[:, None] * axes
    pushed = force - (axes @ force)[:, None] * axes
    lever_units = levers / np.linalg.norm(levers, axis=1)[:, None]
    pushed_norms = np.linalg.norm(pushed, axis=1)
    pushed_units = pushed / np.maximum(pushed_norms, 1e-300)[:, None]
    angles = np.arccos(np.clip((lever_units * pushed_units).sum(axis=1), -1.0, 1.0))
    signs = np.where((cross(lever_units, pushed_units) * axes).sum(axis=1) >= 0.0, 1.0,
                     -1.0)
    # Force along the axis: no tipping moment about it, the margin there is zero.
    angles = np.where(pushed_norms < 1e-12, 0.0, signs * angles)
    distances = -levers + (levers * pushed_units).sum(axis=1)[:, None] * pushed_units
    measures = angles * np.linalg.norm(distances, axis=1) * magnitude
    per_edge = angles
    tipping = int(np.argmin(per_edge))
    return ForceAngleStability(float(per_edge[tipping]), per_edge, tipping, edges,
                               float(measures[tipping]))
