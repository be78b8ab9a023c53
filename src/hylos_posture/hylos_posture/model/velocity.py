"""Velocity model of the rover: L x_dot + J Theta_dot = v_s (sec. 2.3, eq. 2-13, 22).

x_dot = (rho_dot, phi_dot): rho_dot is the velocity of G in the yaw-aligned world frame,
phi_dot = (roll, pitch, yaw) rates. Theta_dot is per leg (alpha, beta, steer, wheel),
in the order of ``JOINT_NAMES``. v_s = (s_t, s_l, s_n) per leg in its contact frame.

The exact model (default) differs from the printed eq. 9-13 in two ways (docs/design.md,
Conventions): the wheel carried by link 2 turns with it, so its contact point also moves by
-(alpha_dot + beta_dot) y_p x (p_i - r_i), and by gamma_dot a_i x (p_i - r_i) when
steering. ``exact=False`` keeps the paper's model (eq. 8 contact point, eq. 9 leg term,
no steering column) for comparison.
"""

import numpy as np
from hylos_description.rotations import rotation_matrix

from .contact import cross
from .kinematics import Configuration, LegKinematics, leg_kinematics
from .rotations import t_phi


def platform_matrices(kinematics: LegKinematics, roll: float, pitch: float) -> np.ndarray:
    """L_i = [R^T, -skew(p_i) T_phi] of eq. 7 in base_link, (4,3,6)."""
    rotation = rotation_matrix(roll, pitch)
    coupling = t_phi(roll, pitch)
    blocks = np.empty((4, 3, 6))
    blocks[:, :, :3] = rotation.T
    points = kinematics.contact_points
    minus_skew = np.zeros((4, 3, 3))
    minus_skew[:, 0, 1], minus_skew[:, 1, 0] = points[:, 2], -points[:, 2]
    minus_skew[:, 0, 2], minus_skew[:, 2, 0] = -points[:, 1], points[:, 1]
    minus_skew[:, 1, 2], minus_skew[:, 2, 1] = points[:, 0], -points[:, 0]
    blocks[:, :, 3:] = minus_skew @ coupling
    return blocks


def locomotion_matrix(kinematics: LegKinematics, roll: float, pitch: float) -> np.ndarray:
    """L (12,6) of eq. 13: rows R_i^T L_i, per leg in its contact frame (yaw taken 0)."""
    blocks = platform_matrices(kinematics, roll, pitch)
    frames_t = np.transpose(kinematics.contact_frames, (0, 2, 1))
    return np.einsum('lij,ljk->lik', frames_t, blocks).reshape(12, 6)


def leg_joint_columns(kinematics: LegKinematics, geometry, exact: bool = True) -> np.ndarray:
    """Velocity of the wheel's contact point per unit joint rate, base_link, (4,3,4).

    Columns alpha, beta, steer, wheel. Exact: alpha/beta dr/dtheta - y_p x (p - r),
    steer a x (p - r), wheel -r t (= omega y x (p - r) since p - r = -r m).
    """
    lever = kinematics.contact_points - kinematics.centres
    columns = np.zeros((4, 3, 4))
    columns[:, :, :2] = kinematics.leg_jacobians
    if exact:
        # y_p x lever = (lever_z, 0, -lever_x)
        columns[:, 0, :2] -= lever[:, 2:3]
        columns[:, 2, :2] += lever[:, 0:1]
        columns[:, :, 2] = cross(kinematics.steering_axes, lever)
    columns[:, :, 3] = -geometry.wheel_radius * kinematics.tangents
    return columns


def joint_jacobian(kinematics: LegKinematics, geometry, exact: bool = True) -> np.ndarray:
    """J (12,16) of eq. 13, block diagonal: J_i = R_i^T [leg columns] (3x4 per leg).

    The wheel column is exactly (-r, 0, 0) in the contact frame.
    """
    columns = leg_joint_columns(kinematics, geometry, exact)
    frames_t = np.transpose(kinematics.contact_frames, (0, 2, 1))
    blocks = np.einsum('lij,ljk->lik', frames_t, columns)
    jacobian = np.zeros((4, 3, 4, 4))
    legs = np.arange(4)
    jacobian[legs, :, legs, :] = blocks
    return jacobian.reshape(12, 16)


def locomotion_constraint_matrix(kinematics: LegKinematics, geometry, roll: float,
                                 pitch: float, exact: bool = True) -> np.ndarray:
    """A = [L J] (12,22) of eq. 22: A q_dot = 0 is rolling without slip."""
    return np.hstack((locomotion_matrix(kinematics, roll, pitch),
                      joint_jacobian(kinematics, geometry, exact)))


def _rates(value, size: int, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (size,):
        raise ValueError(f'{name} must have shape ({size},), got {array.shape}')
    if not np.all(np.isfinite(array)):
        raise ValueError(f'{name} must be finite')
    return array


def slip_velocity(geometry, configuration: Configuration, x_dot, joint_rates,
                  exact: bool = True) -> np.ndarray:
    """v_s^i = (s_t, s_l, s_n) per leg in its contact frame, (4,3) (eq. 11-13)."""
    x_dot = _rates(x_dot, 6, 'x_dot')
    joint_rates = _rates(joint_rates, 16, 'joint_rates')
    kin = leg_kinematics(geometry, configuration, exact)
    lin = locomotion_matrix(kin, configuration.roll, configuration.pitch)
    jac = joint_jacobian(kin, geometry, exact)
    return (lin @ x_dot + jac @ joint_rates).reshape(4, 3)


def platform_velocity_from_joint_rates(geometry, configuration: Configuration, joint_rates,
                                       phi_dot=None, exact: bool = True
                                       ) -> tuple[np.ndarray, float]:
    """Kinematic odometry (end of sec. 4.4): x_dot from measured joint rates.

    Least squares of L x_dot = -J Theta_dot. With phi_dot given (a gyro), only rho_dot
    is solved. Returns (x_dot (6,), residual): residual is the largest |v_s| component
    left (m/s), a measure of slip or inconsistent sensors.
    """
    joint_rates = _rates(joint_rates, 16, 'joint_rates')
    kin = leg_kinematics(geometry, configuration, exact)
    lin = locomotion_matrix(kin, configuration.roll, configuration.pitch)
    rhs = -joint_jacobian(kin, geometry, exact) @ joint_rates
    if phi_dot is None:
        x_dot = np.linalg.lstsq(lin, rhs, rcond=None)[0]
    else:
        phi_dot = _rates(phi_dot, 3, 'phi_dot')
        rho_dot = np.linalg.lstsq(lin[:, :3], rhs - lin[:, 3:] @ phi_dot, rcond=None)[0]
        x_dot = np.concatenate((rho_dot, phi_dot))
    residual = float(np.max(np.abs(lin @ x_dot - rhs)))
    return x_dot, residual
