"""Quasi-static model: L^T f = w, tau = -J^T f - w_s (sec. 2.4, eq. 14-16).

Sign conventions. Here f_i is the force the ground applies on wheel i (what the
``contact_forces/*`` topics carry), in its contact frame (f_t, f_l, f_n), so a wheel
carrying load has f_n > 0. The paper's f is the force of the wheel on the ground,
-f_i: its eq. 15, -L^T f = w, becomes L^T f_i = w, with w the wrench that balances the
external loads (minus their generalised force; for gravity w = (m g z_0,
-T_phi^T (c x R^T m g_vec))). Eq. 16 reads J^T f_paper = tau + w_s, i.e.
tau = -J^T f_i - w_s, w_s the generalised force of the leg weights on the joints.

Mass: the paper puts all the mass at G; here the whole robot's centre of mass c, from
the link masses and the leg configuration, carries the weight (docs/design.md, Conventions: mass).

Indeterminacy: 12 force components, 6 equations. ``minimum_norm`` takes the least-norm
f = (L^T)^+ w. ``zero_interaction`` (Waldron 1986) asks that no pair of contacts squeeze
or pull each other: (f_i - f_j) . (p_i - p_j) = 0 for the 6 pairs, which with the 6
balance equations fixes f. For point contacts the equiprojective force fields are exactly
the range of L, so both give the same forces (the test checks it); they are kept apart
because they answer different questions (least effort, no internal force).
"""

import itertools
import math
from dataclasses import dataclass

import numpy as np
from hylos_description.rotations import rotation_matrix

from .kinematics import Configuration, LegKinematics, leg_kinematics
from .leg import knee_positions, leg_jacobians, wheel_centres
from .velocity import joint_jacobian, locomotion_matrix

GRAVITY = 9.81
_PAIRS = tuple(itertools.combinations(range(4), 2))


def body_centres(geometry, alpha, beta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass centres of link 1, link 2 and the wheel of each leg in base_link, (4,3) each.

    Links are uniform bars; the wheel with its motors is centred on the wheel centre.
    """
    alpha = np.asarray(alpha, dtype=float)
    knees = knee_positions(geometry, alpha)
    link1 = 0.5 * (geometry.hips + knees)
    wheels = wheel_centres(geometry, alpha, beta)
    link2 = 0.5 * (knees + wheels)
    return link1, link2, wheels


def centre_of_mass(geometry, alpha, beta) -> np.ndarray:
    """Whole-robot centre of mass in base_link (3,) (platform at G plus the legs).

    Sums of :func:`body_centres` written out: each body sits at its hip plus L1 u1 (link 1
    direction) weighted 1/2 (link 1) or 1 (beyond), plus L2 u2 weighted 1/2 (link 2) or 1.
    """
    alpha = np.asarray(alpha, dtype=float)
    ab = alpha + np.asarray(beta, dtype=float)
    m1, m2, mw = geometry.mass_link1, geometry.mass_link2, geometry.mass_wheel
    first = (0.5 * m1 + m2 + mw) * geometry.l1
    second = (0.5 * m2 + mw) * geometry.l2
    com = (m1 + m2 + mw) * geometry.hips.sum(axis=0)
    com[0] += first * math.fsum(np.cos(alpha).tolist()) + second * math.fsum(
        np.cos(ab).tolist())
    com[2] += first * math.fsum(np.sin(alpha).tolist()) + second * math.fsum(
        np.sin(ab).tolist())
    return com / geometry.total_mass


def gravity_wrench(geometry, configuration: Configuration, gravity: float = GRAVITY
                   ) -> np.ndarray:
    """w (6,) balancing the robot's weight, for x = (rho, phi) (eq. 15 sign, see above)."""
    c = configuration
    cr, sr, cp, sp = math.cos(c.roll), math.sin(c.roll), math.cos(c.pitch), math.sin(c.pitch)
    weight = geometry.total_mass * gravity
    x, y, z = centre_of_mass(geometry, c.alpha, c.beta).tolist()
    # The weight in base_link, R^T (0, 0, -m g), its moment c x R^T weight about G, and
    # -T_phi^T of that (eq. 5), as floats.
    gx, gy, gz = weight * sp, -weight * cp * sr, -weight * cp * cr
    mx, my, mz = y * gz - z * gy, z * gx - x * gz, x * gy - y * gx
    return np.array([0.0, 0.0, weight, -mx, -(cr * my - sr * mz),
                     -(-sp * mx + cp * sr * my + cp * cr * mz)])


@dataclass(frozen=True, eq=False)
class ForceDistribution:
    """Contact forces of the ground on the wheels.

    forces (4,3): (f_t, f_l, f_n) in each contact frame; forces_base (4,3) in base_link;
    vertical_loads (4,): components along the world vertical (N); residual: max
    |L^T f - w|; method: how the indeterminacy was lifted.
    """

    forces: np.ndarray
    forces_base: np.ndarray
    vertical_loads: np.ndarray
    residual: float
    method: str

    @property
    def normal_forces(self) -> np.ndarray:
        return self.forces[:, 2]


def contact_forces(geometry, configuration: Configuration, wrench=None,
                   method: str = 'minimum_norm', gravity: float = GRAVITY,
                   kinematics: LegKinematics | None = None) -> ForceDistribution:
    """Contact forces balancing w (default: the weight) (eq. 15). ``kinematics``: the
    configuration's :func:`leg_kinematics` when the caller has it already."""
    c = configuration
    kin = leg_kinematics(geometry, c) if kinematics is None else kinematics
    lin_t = locomotion_matrix(kin, c.roll, c.pitch).T
    w = gravity_wrench(geometry, c, gravity) if wrench is None else np.asarray(wrench, float)
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise ValueError(f'wrench must be 6 finite numbers, got {w!r}')
    if method == 'minimum_norm':
        f = minimum_norm_forces(kin, c.roll, c.pitch, w)
        if f is None:
            f = np.linalg.lstsq(lin_t, w, rcond=None)[0]
    elif method == 'zero_interaction':
        rows = np.zeros((6, 12))
        for row, (i, j) in enumerate(_PAIRS):
            chord = kin.contact_points[i] - kin.contact_points[j]
            rows[row, 3 * i:3 * i + 3] = kin.contact_frames[i].T @ chord
            rows[row, 3 * j:3 * j + 3] = -kin.contact_frames[j].T @ chord
        system = np.vstack((lin_t, rows))
        f = np.linalg.lstsq(system, np.concatenate((w, np.zeros(6))), rcond=None)[0]
    else:
        raise ValueError(f"method must be 'minimum_norm' or 'zero_interaction', got "
                         f'{method!r}')
    forces = f.reshape(4, 3)
    forces_base = np.einsum('lij,lj->li', kin.contact_frames, forces)
    vertical = forces_base @ rotation_matrix(c.roll, c.pitch)[2, :]
    residual = float(np.max(np.abs(lin_t @ f - w)))
    return ForceDistribution(forces, forces_base, vertical, residual, method)


def minimum_norm_forces(kin, roll: float, pitch: float, w: np.ndarray) -> np.ndarray | None:
    """The least-norm f of L^T f = w in closed form (12,), None when the contact points
    are nearly collinear (then the moment equations are degenerate).

    With F_i = R_i f_i in base_link (|F_i| = |f_i|), eq. 15 reads sum F_i = R^T w_rho = F
    and sum p_i x F_i = T_phi^-T w_phi = M. Its least-norm solution is F_i = F/4 +
    mu x (p_i - c), c the centroid of the contact points and mu solving the 3x3 system
    J mu = M - c x F, J = sum (|q_i|^2 I - q_i q_i^T), q_i = p_i - c (Lagrange conditions:
    F_i = lambda + mu x p_i), here by its adjugate instead of an SVD of the 12x6 L.
    """
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    if cp == 0.0:
        return None
    w0, w1, w2, w3, w4, w5 = w.tolist()
    # F = R^T w_rho (eq. 3, yaw 0); M from T_phi^T M = w_phi (eq. 5).
    fx, fy, fz = cp * w0 - sp * w2, sp * sr * w0 + cr * w1 + cp * sr * w2, \
        sp * cr * w0 - sr * w1 + cp * cr * w2
    mx = w3
    rest = (w5 + sp * w3) / cp
    my, mz = cr * w4 + sr * rest, -sr * w4 + cr * rest
    points = kin.contact_points.tolist()
    cx = sum(p[0] for p in points) / 4.0
    cy = sum(p[1] for p in points) / 4.0
    cz = sum(p[2] for p in points) / 4.0
    sxx = sxy = sxz = syy = syz = szz = 0.0
    for x, y, z in points:
        x, y, z = x - cx, y - cy, z - cz
        sxx, sxy, sxz = sxx + x * x, sxy + x * y, sxz + x * z
        syy, syz, szz = syy + y * y, syz + y * z, szz + z * z
    jxx, jyy, jzz, jxy, jxz, jyz = syy + szz, sxx + szz, sxx + syy, -sxy, -sxz, -syz
    # M - c x F: the moment about the centroid.
    bx, by, bz = mx - (cy * fz - cz * fy), my - (cz * fx - cx * fz), mz - (cx * fy - cy * fx)
    ax, ay, az = jyy * jzz - jyz * jyz, jxx * jzz - jxz * jxz, jxx * jyy - jxy * jxy
    axy, axz, ayz = jxz * jyz - jxy * jzz, jxy * jyz - jxz * jyy, jxy * jxz - jxx * jyz
    det = jxx * ax + jxy * axy + jxz * axz
    trace = jxx + jyy + jzz
    # Collinear points make J singular (its smallest eigenvalue is that of the scatter
    # across the line): leave those to the SVD.
    if not det > 1e-9 * trace ** 3:
        return None
    ux = (ax * bx + axy * by + axz * bz) / det
    uy = (axy * bx + ay * by + ayz * bz) / det
    uz = (axz * bx + ayz * by + az * bz) / det
    f = []
    for (x, y, z), frame in zip(points, kin.contact_frames.tolist(), strict=True):
        x, y, z = x - cx, y - cy, z - cz
        gx = 0.25 * fx + (uy * z - uz * y)
        gy = 0.25 * fy + (uz * x - ux * z)
        gz = 0.25 * fz + (ux * y - uy * x)
        # f_i = R_i^T F_i: the rows of R_i^T are the columns t, l, n of R_i.
        f += [frame[0][k] * gx + frame[1][k] * gy + frame[2][k] * gz for k in range(3)]
    return np.array(f)


def leg_weight_forces(geometry, configuration: Configuration, gravity: float = GRAVITY
                      ) -> np.ndarray:
    """w_s (16,): generalised force of the leg weights on the joints (eq. 16)."""
    c = configuration
    g_base = rotation_matrix(c.roll, c.pitch).T @ np.array([0.0, 0.0, -gravity])
    alpha, beta = c.alpha, c.beta
    sa, ca = np.sin(alpha), np.cos(alpha)
    sab, cab = np.sin(alpha + beta), np.cos(alpha + beta)
    l1, l2 = geometry.l1, geometry.l2
    zero = np.zeros(4)
    # d(centre)/d(alpha), d(centre)/d(beta) of link 1, link 2 and the wheel.
    d_link1 = (0.5 * l1 * np.column_stack((-sa, zero, ca)), np.zeros((4, 3)))
    d_link2 = (np.column_stack((-(l1 * sa + 0.5 * l2 * sab), zero, l1 * ca + 0.5 * l2 * cab)),
               0.5 * l2 * np.column_stack((-sab, zero, cab)))
    jac = leg_jacobians(geometry, alpha, beta)
    d_wheel = (jac[:, :, 0], jac[:, :, 1])
    forces = np.zeros((4, 4))
    for column in range(2):
        moved = (geometry.mass_link1 * d_link1[column] + geometry.mass_link2 *
                 d_link2[column] + geometry.mass_wheel * d_wheel[column])
        forces[:, column] = moved @ g_base
    return forces.reshape(16)


def joint_torques(geometry, configuration: Configuration, forces, gravity: float = GRAVITY,
                  exact: bool = True) -> np.ndarray:
    """Joint torques tau (16,) holding the contact forces f_i (4,3): tau = -J^T f - w_s."""
    forces = np.asarray(forces, dtype=float)
    if forces.shape != (4, 3):
        raise ValueError(f'forces must have shape (4, 3), got {forces.shape}')
    kin = leg_kinematics(geometry, configuration, exact)
    jac = joint_jacobian(kin, geometry, exact)
    return -jac.T @ forces.reshape(12) - leg_weight_forces(geometry, configuration, gravity)


def vertical_load_spread(vertical_loads) -> float:
    """(max - min) / mean of the vertical contact loads: 0 for an equal distribution."""
    loads = np.asarray(vertical_loads, dtype=float)
    mean = float(np.mean(loads))
    if mean <= 0.0:
        raise ValueError(f'vertical loads must have a positive mean, got {loads.tolist()}')
    return float((loads.max() - loads.min()) / mean)
