"""Force-angle stability measure (Papadopoulos and Rey 1996, 2000) of the support polygon.

For each tipping axis (an edge of the convex support polygon, ordered counter-clockwise
seen against the net force) the angle theta_i between the net force f_r acting at the
centre of mass and the axis normal l_i from the centre of mass to the axis, both
projected perpendicular to the axis, signed positive when f_r passes inside the axis.
The margin is the smallest angle; zero or negative means tipping over that edge.
"""

from dataclasses import dataclass

import numpy as np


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
    angles, measures = [], []
    for start, end in edges:
        axis = points[end] - points[start]
        axis /= np.linalg.norm(axis)
        lever = points[start] - com
        lever -= (lever @ axis) * axis
        pushed = force - (force @ axis) * axis
        lever_unit = lever / np.linalg.norm(lever)
        pushed_norm = np.linalg.norm(pushed)
        if pushed_norm < 1e-12:
            angles.append(0.0)
            measures.append(0.0)
            continue
        pushed_unit = pushed / pushed_norm
        angle = np.arccos(np.clip(lever_unit @ pushed_unit, -1.0, 1.0))
        sign = 1.0 if np.cross(lever_unit, pushed_unit) @ axis >= 0.0 else -1.0
        distance = -lever + (lever @ pushed_unit) * pushed_unit
        angles.append(sign * angle)
        measures.append(sign * angle * np.linalg.norm(distance) * magnitude)
    per_edge = np.array(angles)
    tipping = int(np.argmin(per_edge))
    return ForceAngleStability(float(per_edge[tipping]), per_edge, tipping, edges,
                               float(measures[tipping]))
