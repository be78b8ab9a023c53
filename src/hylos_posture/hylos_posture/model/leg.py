"""Kinematics of one Hylos wheel-leg (sec. 3.1, eq. 20-21; docs/design.md, Conventions: legs).

alpha is the angle of link 1 from +x_p towards +z_p (a right-handed rotation about
-y_p) and alpha + beta that of link 2, so link 2 rotates about the platform with angular
velocity -(alpha_dot + beta_dot) y_p. The steering axis runs along link 2 through the
wheel centre, pointing up: a_i = -(cos(a+b), 0, sin(a+b)).

These functions run in every control cycle: they build (4,3) arrays column by column
instead of calling np.cross and np.column_stack, which cost more than the arithmetic.
"""

import math

import numpy as np

Y_P = np.array([0.0, 1.0, 0.0])


def _angles(alpha, beta) -> tuple[np.ndarray, np.ndarray]:
    alpha = np.asarray(alpha, dtype=float)
    beta = np.asarray(beta, dtype=float)
    if alpha.shape != (4,) or beta.shape != (4,):
        raise ValueError(f'alpha and beta must have shape (4,), got {alpha.shape}, '
                         f'{beta.shape}')
    # A sum is finite exactly when every term is.
    if not math.isfinite(sum(alpha.tolist()) + sum(beta.tolist())):
        raise ValueError('alpha and beta must be finite')
    return alpha, beta


def _vectors(x, z, y=0.0) -> np.ndarray:
    out = np.empty((4, 3))
    out[:, 0], out[:, 1], out[:, 2] = x, y, z
    return out


def wheel_centres(geometry, alpha, beta) -> np.ndarray:
    """r_i of eq. 20 in base_link, (4,3): h_i + (L1 ca + L2 cab, 0, L1 sa + L2 sab)."""
    alpha, beta = _angles(alpha, beta)
    ab = alpha + beta
    return geometry.hips + _vectors(geometry.l1 * np.cos(alpha) + geometry.l2 * np.cos(ab),
                                    geometry.l1 * np.sin(alpha) + geometry.l2 * np.sin(ab))


def knee_positions(geometry, alpha) -> np.ndarray:
    """Knee (link 1 / link 2 joint) positions in base_link, (4,3)."""
    alpha = np.asarray(alpha, dtype=float)
    return geometry.hips + geometry.l1 * _vectors(np.cos(alpha), np.sin(alpha))


def leg_jacobians(geometry, alpha, beta) -> np.ndarray:
    """J_theta^i = dr_i/d(alpha_i, beta_i), (4,3,2) (eq. 21).

    The printed eq. 21 has the x-row with the wrong sign for eq. 20; this is the true
    derivative: x-row = (-(L1 sa + L2 sab), -L2 sab), z-row = (L1 ca + L2 cab, L2 cab).
    """
    alpha, beta = _angles(alpha, beta)
    ab = alpha + beta
    sab, cab = np.sin(ab), np.cos(ab)
    jac = np.zeros((4, 3, 2))
    jac[:, 0, 1] = -geometry.l2 * sab
    jac[:, 0, 0] = jac[:, 0, 1] - geometry.l1 * np.sin(alpha)
    jac[:, 2, 1] = geometry.l2 * cab
    jac[:, 2, 0] = jac[:, 2, 1] + geometry.l1 * np.cos(alpha)
    return jac


def steering_axes(alpha, beta) -> np.ndarray:
    """Upward unit steering axes a_i = -(cos(a+b), 0, sin(a+b)), (4,3)."""
    alpha, beta = _angles(alpha, beta)
    ab = alpha + beta
    return _vectors(-np.cos(ab), -np.sin(ab))


def wheel_axes(alpha, beta, gamma) -> np.ndarray:
    """Wheel spin axes y_i = cos(g) y_p + sin(g) (a_i x y_p), (4,3).

    This is y_p rotated about a_i by gamma (right-handed, a_i is perpendicular to y_p):
    gamma > 0 turns the wheel heading y_i x a_i to the left. a_i x y_p = (sab, 0, -cab).
    """
    alpha, beta = _angles(alpha, beta)
    gamma = np.asarray(gamma, dtype=float)
    if gamma.shape != (4,) or not math.isfinite(sum(gamma.tolist())):
        raise ValueError(f'gamma must be 4 finite angles, got {gamma!r}')
    ab = alpha + beta
    sg = np.sin(gamma)
    return _vectors(sg * np.sin(ab), -sg * np.cos(ab), np.cos(gamma))


def wheel_headings(alpha, beta, gamma) -> np.ndarray:
    """Rolling direction of each wheel for omega > 0 on level ground: y_i x a_i, (4,3)."""
    return np.cross(wheel_axes(alpha, beta, gamma), steering_axes(alpha, beta))
