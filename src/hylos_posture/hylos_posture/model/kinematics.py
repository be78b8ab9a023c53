"""Per-call kinematic data of the rover (pinocchio style: the Geometry stays immutable).

A :class:`Configuration` is what the sensors give (attitude, 12 joint angles, contact
normals); :func:`leg_kinematics` evaluates once everything that the velocity,
inverse-velocity and static models share.
"""

import math
from dataclasses import dataclass, field, replace

import numpy as np
from hylos_description.rotations import rotation_matrix

from .contact import contact_frames, contact_points, validate_normals
from .leg import leg_jacobians, steering_axes, wheel_axes, wheel_centres


def _leg_vector(value, name: str) -> np.ndarray:
    array = np.array(value, dtype=float)
    if array.shape != (4,):
        raise ValueError(f'{name} must have shape (4,), got {array.shape}')
    # A sum is finite exactly when every term is; cheaper than np.isfinite on 4 numbers.
    if not math.isfinite(sum(array.tolist())):
        raise ValueError(f'{name} must be finite, got {array.tolist()}')
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Configuration:
    """Attitude, leg angles, steering angles and contact normals (all in base_link).

    roll, pitch: ROS roll-pitch-yaw angles of base_link (the model works in the
    yaw-aligned frame); alpha, beta, gamma: (4,) per leg fl, fr, rl, rr; normals: (4,3)
    unit contact normals out of the ground, or one (3,) normal for all legs. The
    constructor validates and raises ValueError with a clear message.
    """

    roll: float
    pitch: float
    alpha: np.ndarray
    beta: np.ndarray
    gamma: np.ndarray = field(default_factory=lambda: np.zeros(4))
    normals: np.ndarray | None = None

    def __post_init__(self):
        for name in ('roll', 'pitch'):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f'{name} must be finite, got {value!r}')
            object.__setattr__(self, name, value)
        for name in ('alpha', 'beta', 'gamma'):
            object.__setattr__(self, name, _leg_vector(getattr(self, name), name))
        if self.normals is None:
            # Level ground below a platform at this attitude: the gravity vertical.
            normals = np.tile(rotation_matrix(self.roll, self.pitch).T[:, 2], (4, 1))
        else:
            # Re-normalised so that a normal within the tolerance is exactly unit.
            normals = validate_normals(self.normals, normalise=True)
        normals.setflags(write=False)
        object.__setattr__(self, 'normals', normals)

    @classmethod
    def make(cls, roll=0.0, pitch=0.0, alpha=None, beta=None, gamma=None, normals=None,
             geometry=None) -> 'Configuration':
        """Build a configuration; missing leg angles come from the nominal of geometry."""
        if alpha is None or beta is None:
            if geometry is None:
                raise ValueError('alpha and beta are required unless geometry is given')
            alpha = geometry.alpha_nominal if alpha is None else alpha
            beta = geometry.beta_nominal if beta is None else beta
        gamma = np.zeros(4) if gamma is None else gamma
        return cls(roll, pitch, alpha, beta, gamma, normals)

    @classmethod
    def nominal(cls, geometry, roll=0.0, pitch=0.0, normals=None) -> 'Configuration':
        return cls.make(roll, pitch, geometry.alpha_nominal, geometry.beta_nominal,
                        np.zeros(4), normals)

    def with_gamma(self, gamma) -> 'Configuration':
        return replace(self, gamma=gamma)

    @property
    def rotation(self) -> np.ndarray:
        """R = Ry(pitch) Rx(roll): base_link to the yaw-aligned world frame (eq. 3)."""
        return rotation_matrix(self.roll, self.pitch)


@dataclass(frozen=True, eq=False)
class LegKinematics:
    """Everything per leg that the velocity and static models share, in base_link.

    centres (4,3) r_i; steering_axes (4,3) a_i; wheel_axes (4,3) y_i; contact_points
    (4,3) p_i; contact_frames (4,3,3) R_i = [t_i l_i n_i]; leg_jacobians (4,3,2)
    dr_i/d(alpha, beta); exact: rim contact (True) or eq. 8 (False).
    """

    centres: np.ndarray
    steering_axes: np.ndarray
    wheel_axes: np.ndarray
    contact_points: np.ndarray
    contact_frames: np.ndarray
    leg_jacobians: np.ndarray
    exact: bool = True

    @property
    def normals(self) -> np.ndarray:
        return self.contact_frames[:, :, 2]

    @property
    def tangents(self) -> np.ndarray:
        return self.contact_frames[:, :, 0]

    @property
    def laterals(self) -> np.ndarray:
        return self.contact_frames[:, :, 1]


def leg_kinematics(geometry, configuration: Configuration, exact: bool = True
                   ) -> LegKinematics:
    """Evaluate r_i, a_i, y_i, p_i, R_i and J_theta^i once for a configuration."""
    c = configuration
    centres = wheel_centres(geometry, c.alpha, c.beta)
    axes = wheel_axes(c.alpha, c.beta, c.gamma)
    return LegKinematics(
        centres=centres,
        steering_axes=steering_axes(c.alpha, c.beta),
        wheel_axes=axes,
        contact_points=contact_points(geometry, centres, axes, c.normals, exact=exact),
        contact_frames=contact_frames(axes, c.normals),
        leg_jacobians=leg_jacobians(geometry, c.alpha, c.beta),
        exact=exact,
    )
