"""Wheel-ground contact of the disc wheels (sec. 2.2, 2.3.3; docs/design.md, Conventions: contact).

The wheel is a disc: the contact is the rim point p_i = r_i - r m_i, where m_i is the
contact normal n_i projected on the wheel plane and normalised. When the wheel stands
upright on the ground (n_i perpendicular to y_i) this is the paper's eq. 8,
p_i = r_i - r n_i, which is kept only to compare (``exact=False``).
"""

import math

import numpy as np

NORMAL_TOLERANCE = 1e-6
PARALLEL_TOLERANCE = 1e-9


def validate_normals(normals, normalise: bool = False) -> np.ndarray:
    """Contact normals as a (4,3) float array; one (3,) normal is used for all legs.

    Raises ValueError for a wrong shape, NaN or infinity, or a norm off 1 by more than
    1e-6. With normalise, the returned rows are scaled to unit norm exactly.
    """
    array = np.asarray(normals, dtype=float)
    # Python floats: this runs in every control cycle and numpy calls on 12 numbers
    # cost more than the arithmetic; one normal for all legs is checked once.
    if array.shape == (3,):
        rows = [array.tolist()]
    elif array.shape == (4, 3):
        rows = array.tolist()
    else:
        raise ValueError(f'normals must have shape (4, 3) or (3,), got {array.shape}')
    norms = [math.sqrt(x * x + y * y + z * z) for x, y, z in rows]
    if not math.isfinite(sum(norms)):
        raise ValueError(f'normals must be finite, got {rows}')
    if any(abs(norm - 1.0) > NORMAL_TOLERANCE for norm in norms):
        raise ValueError(f'normals must be unit vectors, got norms {norms}')
    if normalise:
        rows = [(x / norm, y / norm, z / norm) for (x, y, z), norm in zip(rows, norms,
                                                                           strict=True)]
    return np.array(rows * 4 if len(rows) == 1 else rows)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (k,3) arrays (cheaper than np.cross at this size)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def wheel_plane_normals(wheel_axes, normals) -> np.ndarray:
    """m_i: n_i projected on the wheel plane (perpendicular to y_i), normalised, (4,3)."""
    wheel_axes = np.asarray(wheel_axes, dtype=float)
    normals = np.asarray(normals, dtype=float)
    along = (normals * wheel_axes).sum(axis=-1)
    projected = normals - along[..., None] * wheel_axes
    norms = np.sqrt((projected * projected).sum(axis=-1))
    if norms.min() < PARALLEL_TOLERANCE:
        legs = np.flatnonzero(norms < PARALLEL_TOLERANCE).tolist()
        raise ValueError(f'wheel axis parallel to the contact normal (wheel lying flat) on '
                         f'legs {legs}')
    return projected / norms[:, None]


def contact_points(geometry, centres, wheel_axes, normals, exact: bool = True) -> np.ndarray:
    """Contact points p_i in base_link, (4,3).

    exact=True: the rim point p_i = r_i - r m_i of the disc wheel. exact=False: eq. 8,
    p_i = r_i - r n_i (right only for an upright wheel).
    """
    centres = np.asarray(centres, dtype=float)
    if centres.shape != (4, 3):
        raise ValueError(f'centres must have shape (4, 3), got {centres.shape}')
    normals = validate_normals(normals)
    if not exact:
        return centres - geometry.wheel_radius * normals
    return centres - geometry.wheel_radius * wheel_plane_normals(wheel_axes, normals)


def contact_frames(wheel_axes, normals) -> np.ndarray:
    """R_i = [t_i l_i n_i] (columns), (4,3,3) (sec. 2.2, 2.3.3).

    t_i = (y_i x n_i)/|y_i x n_i| is the rolling direction, l_i = n_i x t_i the lateral.
    """
    wheel_axes = np.asarray(wheel_axes, dtype=float)
    normals = validate_normals(normals)
    if wheel_axes.shape != (4, 3):
        raise ValueError(f'wheel_axes must have shape (4, 3), got {wheel_axes.shape}')
    tangents = cross(wheel_axes, normals)
    norms = np.sqrt(np.einsum('ij,ij->i', tangents, tangents))
    if np.any(norms < PARALLEL_TOLERANCE):
        legs = np.flatnonzero(norms < PARALLEL_TOLERANCE).tolist()
        raise ValueError(f'wheel axis parallel to the contact normal on legs {legs}')
    tangents /= norms[:, None]
    laterals = cross(normals, tangents)
    return np.stack((tangents, laterals, normals), axis=2)
