"""State velocity xi_dot = (rho_dot, phi_dot, e_dot) from the two controllers (sec. 4.4).

The trajectory controller gives the horizontal velocity (x, y) in the yaw-aligned frame
and the yaw rate; the posture controller gives pi_dot = (roll, pitch, z_g, e) rates.
The paper sets v_z = -z_dot, assuming z_s_dot = 0 (sec. 4.1). That does not hold on a
slope, where G must move along the ground: here the horizontal command is lifted onto
the average contact plane and z_g_dot is the velocity of G along the plane normal
(docs/design.md, Conventions: posture), so that z_g, the distance of G from the plane, changes at
exactly z_g_dot.
"""

import math

import numpy as np

MIN_NORMAL_Z = 1e-3


def state_velocity(configuration, plane_normal, linear_xy, yaw_rate, posture_rate
                   ) -> np.ndarray:
    """xi_dot (10,) = (rho_dot (3, yaw-aligned world), phi_dot (3), e_dot (4)).

    plane_normal: unit normal of the average contact plane in base_link; linear_xy:
    (v_x, v_y) in the yaw-aligned horizontal frame; yaw_rate: rad/s; posture_rate (7,):
    (roll_dot, pitch_dot, z_g_dot, e_dot fl..rr).
    """
    normal = np.asarray(plane_normal, dtype=float)
    linear_xy = np.asarray(linear_xy, dtype=float)
    posture_rate = np.asarray(posture_rate, dtype=float)
    if normal.shape != (3,) or linear_xy.shape != (2,) or posture_rate.shape != (7,):
        raise ValueError(f'expected shapes (3,), (2,), (7,), got {normal.shape}, '
                         f'{linear_xy.shape}, {posture_rate.shape}')
    # Python floats: numpy calls on 3-vectors cost more than the arithmetic, every cycle.
    nx, ny, nz = normal.tolist()
    vx, vy = linear_xy.tolist()
    rates = posture_rate.tolist()
    yaw_rate = float(yaw_rate)
    if not all(math.isfinite(v) for v in (nx, ny, nz, vx, vy, yaw_rate, *rates)):
        raise ValueError('state_velocity inputs must be finite')
    norm = math.sqrt(nx * nx + ny * ny + nz * nz)
    if abs(norm - 1.0) > 1e-6:
        raise ValueError(f'plane_normal must be a unit vector, got norm {norm:.6f}')
    nx, ny, nz = nx / norm, ny / norm, nz / norm
    # N = R n, R = Ry(pitch) Rx(roll) (eq. 3, yaw 0).
    cr, sr = math.cos(configuration.roll), math.sin(configuration.roll)
    cp, sp = math.cos(configuration.pitch), math.sin(configuration.pitch)
    wx = cp * nx + sp * sr * ny + sp * cr * nz
    wy = cr * ny - sr * nz
    wz = -sp * nx + cp * sr * ny + cp * cr * nz
    if wz < MIN_NORMAL_Z:
        raise ValueError(f'contact plane too steep to follow: world normal '
                         f'{np.array([wx, wy, wz])}')
    # Lift (v_x, v_y) onto the plane: N . v = 0 with the horizontal part unchanged.
    v_z = -(wx * vx + wy * vy) / wz
    z_g_rate = rates[2]
    return np.array([vx + z_g_rate * wx, vy + z_g_rate * wy, v_z + z_g_rate * wz,
                     rates[0], rates[1], yaw_rate, *rates[3:]])
