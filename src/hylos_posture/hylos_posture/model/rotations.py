"""Attitude parametrisation of the platform (sec. 2.3.1, eq. 3-5).

R(phi) of eq. 3 and the quaternion conversions are the description's frame conventions
(:mod:`hylos_description.rotations`); omega = T_phi phi_dot gives the platform rotation
rate in base_link (eq. 4-5).
"""

import numpy as np


def t_phi(roll: float, pitch: float) -> np.ndarray:
    """T_phi of eq. 5: omega (base_link) = T_phi @ (roll_dot, pitch_dot, yaw_dot)."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    return np.array([[1.0, 0.0, -sp], [0.0, cr, cp * sr], [0.0, -sr, cp * cr]])
