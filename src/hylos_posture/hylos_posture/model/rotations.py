"""Attitude parametrisation of the platform (sec. 2.3.1, eq. 3-5).

R(phi) of eq. 3 and the quaternion conversions are the description's frame conventions
(:mod:`hylos_description.rotations`); omega = T_phi phi_dot gives the platform rotation
rate in base_link (eq. 4-5).
"""

import math

import numpy as np


def t_phi(roll: float, pitch: float) -> np.ndarray:
    """T_phi of eq. 5: omega (base_link) = T_phi @ (roll_dot, pitch_dot, yaw_dot)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    return np.array([[1.0, 0.0, -sp], [0.0, cr, cp * sr], [0.0, -sr, cp * cr]])


def euler_rates(roll: float, pitch: float, omega) -> np.ndarray:
    """phi_dot = T_phi^-1 omega, eq. 4 solved in closed form (det T_phi = cos(pitch)).

    Raises ValueError at cos(pitch) = 0, where the yaw and roll rates are not separable.
    """
    wx, wy, wz = (float(v) for v in omega)
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    if cp == 0.0:
        raise ValueError('T_phi is singular at cos(pitch) = 0')
    yaw_rate = (sr * wy + cr * wz) / cp
    return np.array([wx + sp * yaw_rate, cr * wy - sr * wz, yaw_rate])
