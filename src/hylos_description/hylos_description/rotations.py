"""Attitude conventions of base_link (docs/design.md, "Frames"; the paper's eq. 3).

R = Rz(yaw) Ry(pitch) Rx(roll) maps base_link vectors to odom, i.e. ROS's roll-pitch-yaw;
quaternions are (x, y, z, w) as geometry_msgs orders them. One copy for the model, the
nodes and the simulator. The arguments are scalars, so the trigonometry is math's: these
run several times per control cycle, where numpy on single numbers costs several times
the arithmetic.
"""

import math

import numpy as np


def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix: skew(a) @ b == cross(a, b)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotation_matrix(roll: float, pitch: float, yaw: float = 0.0) -> np.ndarray:
    """R(phi) of eq. 3 for phi = (roll, pitch, yaw)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([
        [cy * cp, -sy * cr + cy * sp * sr, sy * sr + cy * sp * cr],
        [sy * cp, cy * cr + sy * sp * sr, -cy * sr + sy * sp * cr],
        [-sp, cp * sr, cp * cr],
    ])


def rpy_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) of a rotation matrix, inverse of :func:`rotation_matrix`."""
    matrix = np.asarray(matrix, dtype=float)
    if matrix.shape != (3, 3):
        raise ValueError(f'rotation matrix must be 3x3, got {matrix.shape}')
    pitch = np.arcsin(np.clip(-matrix[2, 0], -1.0, 1.0))
    roll = np.arctan2(matrix[2, 1], matrix[2, 2])
    yaw = np.arctan2(matrix[1, 0], matrix[0, 0])
    return np.array([roll, pitch, yaw])


def quaternion_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of R(roll, pitch, yaw), as geometry_msgs orders it."""
    cr, sr = math.cos(roll / 2.0), math.sin(roll / 2.0)
    cp, sp = math.cos(pitch / 2.0), math.sin(pitch / 2.0)
    cy, sy = math.cos(yaw / 2.0), math.sin(yaw / 2.0)
    return np.array([
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ])


def rpy_from_quaternion(quaternion: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) of a quaternion (x, y, z, w); raises ValueError if not unit."""
    q = np.asarray(quaternion, dtype=float)
    values = q.tolist()
    if q.shape != (4,) or not all(math.isfinite(v) for v in values):
        raise ValueError(f'quaternion must be 4 finite numbers, got {values}')
    x, y, z, w = values
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if abs(norm - 1.0) > 1e-3:
        raise ValueError(f'quaternion must have unit norm, got norm {norm:.6f}')
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(min(max(2.0 * (w * y - z * x), -1.0), 1.0))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.array([roll, pitch, yaw])
