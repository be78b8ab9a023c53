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

from .contact import cross
from .kinematics import Configuration, leg_kinematics
from .leg import knee_positions, leg_jacobians, wheel_centres
from .rotations import t_phi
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
    rotation = rotation_matrix(c.roll, c.pitch)
    weight = np.array([0.0, 0.0, -geometry.total_mass * gravity])
    com = centre_of_mass(geometry, c.alpha, c.beta)
    moment = cross(com[None, :], (rotation.T @ weight)[None, :])[0]
    return np.concatenate((-weight, -t_phi(c.roll, c.pitch).T @ moment))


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
                   method: str = 'minimum_norm', gravity: float = GRAVITY
                   ) -> ForceDistribution:
    """Contact forces balancing w (default: the weight) (eq. 15)."""
    c = configuration
    kin = leg_kinematics(geometry, c)
    lin_t = locomotion_matrix(kin, c.roll, c.pitch).T
    w = gravity_wrench(geometry, c, gravity) if wrench is None else np.asarray(wrench, float)
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise ValueError(f'wrench must be 6 finite numbers, got {w!r}')
    if method == 'minimum_norm':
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
