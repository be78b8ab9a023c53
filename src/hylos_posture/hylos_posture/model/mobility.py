"""Mobility of the rover (sec. 3.2, eq. 23-24, Fig. 7).

Gruebler's index counts bodies and joints; the real index dim(q) - rank(A) also sees the
geometry: when a steering axis meets the contact point (steering axis on the contact
normal, no caster) its column of J vanishes and, with the wheels unsteered, the wheels
can no longer take up lateral velocity, so some rows of A become dependent and the
mobility rises above 10.
"""

from dataclasses import dataclass

import numpy as np

from .kinematics import Configuration, leg_kinematics
from .posture import leg_angles_for_posture, nominal_posture
from .sampling import random_configuration
from .velocity import locomotion_constraint_matrix


def gruebler_index(legs: int = 4) -> int:
    """m_g = sum of joint freedoms - 6 (joints - bodies + 1) (eq. 23).

    Bodies: ground, platform and per leg link 1, link 2, steering fork, wheel. Joints:
    per leg 4 revolute joints and the rolling contact as a spherical joint (3 dof).
    For Hylos 28 - 6 (20 - 18 + 1) = 10.
    """
    bodies = 2 + 4 * legs
    joints = 5 * legs
    freedoms = 4 * legs + 3 * legs
    return freedoms - 6 * (joints - bodies + 1)


def real_mobility_index(constraint_matrix, relative_tolerance: float = 1e-9) -> int:
    """m_r = dim(q) - rank(A) (eq. 24); the rank counts singular values above
    relative_tolerance times the largest."""
    a = np.asarray(constraint_matrix, dtype=float)
    if a.ndim != 2 or not np.all(np.isfinite(a)):
        raise ValueError(f'constraint matrix must be a finite 2-D array, got {a.shape}')
    singular = np.linalg.svd(a, compute_uv=False)
    rank = int(np.sum(singular > relative_tolerance * singular[0])) if singular.size else 0
    return a.shape[1] - rank


def mobility_of(geometry, configuration: Configuration, exact: bool = True) -> int:
    kin = leg_kinematics(geometry, configuration, exact)
    return real_mobility_index(locomotion_constraint_matrix(
        kin, geometry, configuration.roll, configuration.pitch, exact))


@dataclass(frozen=True, eq=False)
class MobilityCase:
    """A configuration of the kind of Fig. 7, with the index the analysis predicts."""

    name: str
    configuration: Configuration
    expected: int
    collinear_axes: int


def _caster_legs(geometry, legs: tuple[int, ...], caster: float = 0.3) -> Configuration:
    """Flat ground, nominal posture, with link 2 of the given legs tilted by caster (rad)
    so their steering axes leave the contact normal; contacts stay at equal heights."""
    alpha, beta = np.array(geometry.alpha_nominal), np.array(geometry.beta_nominal)
    z = -nominal_posture(geometry)[2] + geometry.wheel_radius
    for leg in legs:
        ab = alpha[leg] + beta[leg] + caster * np.sign(geometry.beta_nominal[leg])
        knee_z = z - geometry.l2 * np.sin(ab)
        alpha[leg] = np.arcsin(knee_z / geometry.l1)
        if geometry.alpha_nominal[leg] > np.pi / 2:
            alpha[leg] = np.pi - alpha[leg]
        beta[leg] = ab - alpha[leg]
    return Configuration(0.0, 0.0, alpha, beta, np.zeros(4), np.tile([0.0, 0.0, 1.0], (4, 1)))


def fig7_cases(geometry) -> list[MobilityCase]:
    """The kinds of case of Fig. 7: general, and steering axes on 4, 3, 2 contact normals
    on flat ground, on uneven ground (one wheel on a step), and steered wheels.

    Expected indices: with gamma = 0 a leg whose steering axis is on its normal moves its
    contact only in the x_p-z_p plane, so the lateral (y_p) row of each such leg must be
    met by the platform twist (v_y, w_z, w_x) and the other legs' steering columns. On
    flat ground v_y and w_x act alike (equal contact heights), leaving 2 platform
    directions: 4 axes on normals gives rank 10 (m = 12); casters on rl and rr add lateral
    columns that duplicate what (v_y, w_z) do at the rear, m = 11; diagonal casters (fl,
    rr) complete the rank, m = 10. A step separates v_y from w_x: m = 11.
    """
    step = nominal_posture(geometry).copy()
    step_legs = leg_angles_for_posture(geometry, step)
    raised_alpha, raised_beta = np.array(step_legs.alpha), np.array(step_legs.beta)
    # Raise the front left wheel 5 cm (a step) keeping link 2 vertical.
    raised_alpha[0] = np.arcsin(0.05 / geometry.l1)
    raised_beta[0] = -np.pi / 2 - raised_alpha[0]
    up = np.tile([0.0, 0.0, 1.0], (4, 1))
    steered = Configuration(0.0, 0.0, geometry.alpha_nominal, geometry.beta_nominal,
                            np.array([0.4, -0.4, -0.4, 0.4]), up)
    general = random_configuration(geometry, np.random.default_rng(7))
    return [
        MobilityCase('general configuration and ground', general, 10, 0),
        MobilityCase('flat, nominal: steering axes on all 4 normals',
                     _caster_legs(geometry, ()), 12, 4),
        MobilityCase('flat: caster on rr (3 axes on normals)', _caster_legs(geometry, (3,)),
                     11, 3),
        MobilityCase('flat: caster on rl, rr (2 axes on normals)',
                     _caster_legs(geometry, (2, 3)), 11, 2),
        MobilityCase('flat: caster on fl, rr (2 axes on normals)',
                     _caster_legs(geometry, (0, 3)), 10, 2),
        MobilityCase('step under fl: 4 steering axes on the normals',
                     Configuration(0.0, 0.0, raised_alpha, raised_beta, np.zeros(4), up), 11, 4),
        MobilityCase('flat, nominal, wheels steered for a turn', steered, 10, 4),
    ]
