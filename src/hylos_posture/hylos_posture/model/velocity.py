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

import math

import numpy as np
from hylos_description.rotations import rotation_matrix

from .contact import PARALLEL_TOLERANCE, cross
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
    is solved (:func:`_translation_from_joint_rates`, in closed form). Returns (x_dot (6,),
    residual): residual is the largest |v_s| component left (m/s), a measure of slip or
    inconsistent sensors.
    """
    joint_rates = _rates(joint_rates, 16, 'joint_rates')
    if phi_dot is not None:
        phi_dot = _rates(phi_dot, 3, 'phi_dot')
        return _translation_from_joint_rates(geometry, configuration, joint_rates.tolist(),
                                             phi_dot.tolist(), exact)
    kin = leg_kinematics(geometry, configuration, exact)
    lin = locomotion_matrix(kin, configuration.roll, configuration.pitch)
    rhs = -joint_jacobian(kin, geometry, exact) @ joint_rates
    x_dot = np.linalg.lstsq(lin, rhs, rcond=None)[0]
    residual = float(np.max(np.abs(lin @ x_dot - rhs)))
    return x_dot, residual


def _translation_from_joint_rates(geometry, configuration: Configuration, rates: list,
                                  phi_dot: list, exact: bool) -> tuple[np.ndarray, float]:
    """rho_dot of L x_dot = -J Theta_dot with phi_dot known, in closed form.

    Leg i's rows of L multiply rho_dot by R_i^T R^T (eq. 7, 13), an orthonormal matrix, so
    the normal matrix of the least squares is 4 I and its solution is the mean over the
    legs: R^T rho_dot = -1/4 sum_i (omega x p_i + C_i Theta_dot_i), with omega = T_phi
    phi_dot (eq. 4-5) and C_i the contact point's velocity per joint rate
    (:func:`leg_joint_columns`); the residual is R_i^T (R^T rho_dot + omega x p_i + C_i
    Theta_dot_i) per leg. The same numbers as numpy's lstsq on L to rounding, in Python
    floats: this runs on every joint_states message, where numpy calls on 4x3 arrays cost
    far more than the arithmetic.
    """
    c = configuration
    l1, l2, radius = geometry.l1, geometry.l2, geometry.wheel_radius
    cr, sr = math.cos(c.roll), math.sin(c.roll)
    cp, sp = math.cos(c.pitch), math.sin(c.pitch)
    d_roll, d_pitch, d_yaw = phi_dot
    wx = d_roll - sp * d_yaw
    wy = cr * d_pitch + cp * sr * d_yaw
    wz = -sr * d_pitch + cp * cr * d_yaw
    legs = []
    sum_x = sum_y = sum_z = 0.0
    for i, ((hx, hy, hz), a, b, g, (nx, ny, nz)) in enumerate(zip(
            geometry.hips.tolist(), c.alpha.tolist(), c.beta.tolist(), c.gamma.tolist(),
            c.normals.tolist(), strict=True)):
        sa, ca = math.sin(a), math.cos(a)
        sab, cab = math.sin(a + b), math.cos(a + b)
        sg, cg = math.sin(g), math.cos(g)
        # r_i (eq. 20), y_i (leg.wheel_axes) and dr_i/d(alpha, beta) (eq. 21, true sign).
        jza, jzb = l1 * ca + l2 * cab, l2 * cab
        jxb = -l2 * sab
        jxa = jxb - l1 * sa
        rx, ry, rz = hx + jza, hy, hz - jxa
        yx, yy, yz = sg * sab, cg, -sg * cab
        # Contact frame (contact.contact_frames): t = y x n / |y x n|, l = n x t.
        tx, ty, tz = yy * nz - yz * ny, yz * nx - yx * nz, yx * ny - yy * nx
        size = math.sqrt(tx * tx + ty * ty + tz * tz)
        if size < PARALLEL_TOLERANCE:
            raise ValueError(f'wheel axis parallel to the contact normal (wheel lying flat) '
                             f'on legs {[i]}')
        tx, ty, tz = tx / size, ty / size, tz / size
        if exact:
            # Rim point p = r - r m (contact.contact_points); m is n off y, normalised,
            # and |n - (n . y) y| = |y x n|.
            along = nx * yx + ny * yy + nz * yz
            mx, my, mz = nx - along * yx, ny - along * yy, nz - along * yz
            size = math.sqrt(mx * mx + my * my + mz * mz)
            lx, ly, lz = -radius * mx / size, -radius * my / size, -radius * mz / size
            # Columns alpha, beta: dr/dtheta - y_p x (p - r); steer: a x (p - r).
            jxa, jxb, jza, jzb = jxa - lz, jxb - lz, jza + lx, jzb + lx
            d_steer = rates[4 * i + 2]
            joint_x = jxa * rates[4 * i] + jxb * rates[4 * i + 1] + sab * ly * d_steer
            joint_y = (cab * lz - sab * lx) * d_steer
            joint_z = jza * rates[4 * i] + jzb * rates[4 * i + 1] - cab * ly * d_steer
        else:
            lx, ly, lz = -radius * nx, -radius * ny, -radius * nz   # eq. 8
            joint_x = jxa * rates[4 * i] + jxb * rates[4 * i + 1]
            joint_y = 0.0
            joint_z = jza * rates[4 * i] + jzb * rates[4 * i + 1]
        px, py, pz = rx + lx, ry + ly, rz + lz
        wheel = -radius * rates[4 * i + 3]
        # omega x p_i + C_i Theta_dot_i: the contact point's velocity but for v.
        bx = wy * pz - wz * py + joint_x + wheel * tx
        by = wz * px - wx * pz + joint_y + wheel * ty
        bz = wx * py - wy * px + joint_z + wheel * tz
        sum_x, sum_y, sum_z = sum_x + bx, sum_y + by, sum_z + bz
        legs.append((bx, by, bz, tx, ty, tz, nx, ny, nz))
    vx, vy, vz = -0.25 * sum_x, -0.25 * sum_y, -0.25 * sum_z
    residual = 0.0
    for bx, by, bz, tx, ty, tz, nx, ny, nz in legs:
        ex, ey, ez = vx + bx, vy + by, vz + bz
        lx, ly, lz = ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx
        residual = max(residual, abs(tx * ex + ty * ey + tz * ez),
                       abs(lx * ex + ly * ey + lz * ez), abs(nx * ex + ny * ey + nz * ez))
    # rho_dot = R v, R = Ry(pitch) Rx(roll) (eq. 3, yaw 0).
    x_dot = np.array([cp * vx + sp * sr * vy + sp * cr * vz, cr * vy - sr * vz,
                      -sp * vx + cp * sr * vy + cp * cr * vz, d_roll, d_pitch, d_yaw])
    return x_dot, residual
