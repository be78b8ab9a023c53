"""State velocity xi_dot = (rho_dot, phi_dot, e_dot) from the two controllers (sec. 4.4).

The trajectory controller gives the horizontal velocity (x, y) in the yaw-aligned frame
and the yaw rate; the posture controller gives pi_dot = (roll, pitch, z_g, e) rates.
The paper sets v_z = -z_dot, assuming z_s_dot = 0 (sec. 4.1). That does not hold on a
slope, where G must move along the ground: here the horizontal command is lifted onto
the average contact plane and z_g_dot is the velocity of G along the plane normal
(docs/design.md, Conventions: posture), so that z_g, the distance of G from the plane, changes at
exactly z_g_dot.
"""

import numpy as np
from hylos_description.rotations import rotation_matrix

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
    values = np.concatenate((normal, linear_xy, posture_rate, [float(yaw_rate)]))
    if not np.all(np.isfinite(values)):
        raise ValueError('state_velocity inputs must be finite')
    norm = np.linalg.norm(normal)
    if abs(norm - 1.0) > 1e-6:
        raise ValueError(f'plane_normal must be a unit vector, got norm {norm:.6f}')
    world_normal = rotation_matrix(configuration.roll, configuration.pitch) @ (normal / norm)
    if world_normal[2] < MIN_NORMAL_Z:
        raise ValueError(f'contact plane too steep to follow: world normal {world_normal}')
    # Lift (v_x, v_y) onto the plane: N . v = 0 with the horizontal part unchanged.
    v_z = -(world_normal[0] * linear_xy[0] + world_normal[1] * linear_xy[1]) / world_normal[2]
    rho_dot = np.array([linear_xy[0], linear_xy[1], v_z]) + posture_rate[2] * world_normal
    phi_dot = np.array([posture_rate[0], posture_rate[1], float(yaw_rate)])
    return np.concatenate((rho_dot, phi_dot, posture_rate[3:]))
