"""Force-angle stability measure (Papadopoulos and Rey 2000), local to the nodes until the
model library offers ``model.stability.force_angle_margin`` with the same signature."""

from dataclasses import dataclass

import numpy as np

# Support polygon order around the rover, counter-clockwise seen from above.
_AROUND = (0, 2, 3, 1)   # fl, rl, rr, fr


@dataclass(frozen=True)
class ForceAngleStability:
    """margin_rad: smallest signed angle between the net force and the tipping-axis
    normals (<= 0: tipping); per_edge (k,); tipping_edge: index of the smallest."""

    margin_rad: float
    per_edge: np.ndarray
    tipping_edge: int


def force_angle_margin(support_points, com, net_force, legs=None) -> ForceAngleStability:
    """Signed force angle of ``net_force`` at ``com`` about each edge of the support
    polygon (points in base_link, in leg order; ``legs`` their leg indices)."""
    points = np.asarray(support_points, dtype=float)
    legs = list(range(len(points))) if legs is None else list(legs)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 3 or len(legs) != len(points):
        raise ValueError(f'need at least 3 support points (k,3), got {points.shape}')
    order = [legs.index(leg) for leg in _AROUND if leg in legs]
    ring = points[order]
    force = np.asarray(net_force, dtype=float)
    axes = np.roll(ring, -1, axis=0) - ring
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    # Components normal to each tipping axis: of the COM-to-axis vector and of the force.
    arm = ring - np.asarray(com, dtype=float)
    normal = arm - np.einsum('ij,ij->i', arm, axes)[:, None] * axes
    along = force - (axes @ force)[:, None] * axes
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    along /= np.linalg.norm(along, axis=1)[:, None]
    sign = np.where(np.einsum('ij,ij->i', np.cross(normal, along), axes) >= 0.0, 1.0, -1.0)
    angles = sign * np.arccos(np.clip(np.einsum('ij,ij->i', normal, along), -1.0, 1.0))
    edge = int(np.argmin(angles))
    return ForceAngleStability(float(angles[edge]), angles, edge)
