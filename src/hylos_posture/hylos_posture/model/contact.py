"""Wheel-ground contact of the disc wheels (sec. 2.2, 2.3.3; DESIGN.md sec. 3 Contact).

The wheel is a disc: the contact is the rim point p_i = r_i - r m_i, where m_i is the
contact normal n_i projected on the wheel plane and normalised. When the wheel stands
upright on the ground (n_i perpendicular to y_i) this is the paper's eq. 8,
p_i = r_i - r n_i, which is kept only to compare (``exact=False``).
"""

import numpy as np

NORMAL_TOLERANCE = 1e-6
PARALLEL_TOLERANCE = 1e-9


def validate_normals(normals) -> np.ndarray:
    """Contact normals as a (4,3) float array; one (3,) normal is used for all legs.

    Raises ValueError for a wrong shape, NaN or infinity, or a norm off 1 by more than
    1e-6.
    """
    array = np.asarray(normals, dtype=float)
    if array.shape == (3,):
        array = np.tile(array, (4, 1))
    if array.shape != (4, 3):
        raise ValueError(f'normals must have shape (4, 3) or (3,), got {array.shape}')
    if not np.all(np.isfinite(array)):
        raise ValueError(f'normals must be finite, got {array.tolist()}')
    norms = np.sqrt(np.einsum('ij,ij->i', array, array))
    if np.any(np.abs(norms - 1.0) > NORMAL_TOLERANCE):
        raise ValueError(f'normals must be unit vectors, got norms {norms.tolist()}')
    return array


def wheel_plane_normals(wheel_axes, normals) -> np.ndarray:
    """m_i: n_i projected on the wheel plane (perpendicular to y_i), normalised, (4,3)."""
    wheel_axes = np.asarray(wheel_axes, dtype=float)
    normals = np.asarray(normals, dtype=float)
    projected = normals - np.einsum('ij,ij->i', normals, wheel_axes)[:, None] * wheel_axes
    norms = np.sqrt(np.einsum('ij,ij->i', projected, projected))
    if np.any(norms < PARALLEL_TOLERANCE):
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
    tangents = np.cross(wheel_axes, normals)
    norms = np.sqrt(np.einsum('ij,ij->i', tangents, tangents))
    if np.any(norms < PARALLEL_TOLERANCE):
        legs = np.flatnonzero(norms < PARALLEL_TOLERANCE).tolist()
        raise ValueError(f'wheel axis parallel to the contact normal on legs {legs}')
    tangents /= norms[:, None]
    laterals = np.cross(normals, tangents)
    return np.stack((tangents, laterals, normals), axis=2)
