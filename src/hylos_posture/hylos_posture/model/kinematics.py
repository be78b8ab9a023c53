"""Per-call kinematic data of the rover (pinocchio style: the Geometry stays immutable).

A :class:`Configuration` is what the sensors give (attitude, 12 joint angles, contact
normals); :func:`leg_kinematics` evaluates once everything that the velocity,
inverse-velocity and static models share.
"""

import math
from dataclasses import dataclass, field, replace

import numpy as np
from hylos_description.rotations import rotation_matrix

from .contact import PARALLEL_TOLERANCE, validate_normals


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


def _rolling_and_lateral(yx: float, yy: float, yz: float, nx: float, ny: float,
                         nz: float) -> tuple[tuple, tuple] | None:
    """(t, l) of the contact frame for the wheel axis y and the contact normal n, as float
    triples: t = y x n / |y x n| (the rolling direction), l = n x t; None when y is
    parallel to n (the wheel lies flat)."""
    tx, ty, tz = yy * nz - yz * ny, yz * nx - yx * nz, yx * ny - yy * nx
    size = math.sqrt(tx * tx + ty * ty + tz * tz)
    if size < PARALLEL_TOLERANCE:
        return None
    tx, ty, tz = tx / size, ty / size, tz / size
    return (tx, ty, tz), (ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx)


def leg_kinematics(geometry, configuration: Configuration, exact: bool = True
                   ) -> LegKinematics:
    """Evaluate r_i, a_i, y_i, p_i, R_i and J_theta^i once for a configuration.

    The formulas of :mod:`.leg` (eq. 20-21, the steering and wheel axes) and :mod:`.contact`
    (the rim point, or eq. 8 with exact False; the contact frame), leg by leg in Python
    floats: the configuration is already validated, and this runs several times per
    control cycle, where numpy calls on (4,3) arrays cost more than the arithmetic.
    """
    c = configuration
    l1, l2, radius = geometry.l1, geometry.l2, geometry.wheel_radius
    centres, steering, axes, points, frames, jacobians, flat = [], [], [], [], [], [], []
    for leg, ((hx, hy, hz), a, b, g, (nx, ny, nz)) in enumerate(zip(
            geometry.hips.tolist(), c.alpha.tolist(), c.beta.tolist(), c.gamma.tolist(),
            c.normals.tolist(), strict=True)):
        sab, cab, sg = math.sin(a + b), math.cos(a + b), math.sin(g)
        jzb, jxb = l2 * cab, -l2 * sab
        jza, jxa = jzb + l1 * math.cos(a), jxb - l1 * math.sin(a)
        rx, ry, rz = hx + jza, hy, hz - jxa
        yx, yy, yz = sg * sab, math.cos(g), -sg * cab
        frame = _rolling_and_lateral(yx, yy, yz, nx, ny, nz)
        if frame is None:
            flat.append(leg)
            continue
        (tx, ty, tz), (lx, ly, lz) = frame
        if exact:
            along = nx * yx + ny * yy + nz * yz
            mx, my, mz = nx - along * yx, ny - along * yy, nz - along * yz
            size = math.sqrt(mx * mx + my * my + mz * mz)
            mx, my, mz = mx / size, my / size, mz / size
        else:
            mx, my, mz = nx, ny, nz
        centres.append((rx, ry, rz))
        steering.append((-cab, 0.0, -sab))
        axes.append((yx, yy, yz))
        points.append((rx - radius * mx, ry - radius * my, rz - radius * mz))
        frames.append(((tx, lx, nx), (ty, ly, ny), (tz, lz, nz)))
        jacobians.append(((jxa, jxb), (0.0, 0.0), (jza, jzb)))
    if flat:
        raise ValueError(f'wheel axis parallel to the contact normal (wheel lying flat) on '
                         f'legs {flat}')
    return LegKinematics(
        centres=np.array(centres), steering_axes=np.array(steering), wheel_axes=np.array(axes),
        contact_points=np.array(points), contact_frames=np.array(frames),
        leg_jacobians=np.array(jacobians), exact=exact)


def contact_force_components(configuration: Configuration, forces
                             ) -> tuple[np.ndarray, np.ndarray]:
    """(f . t_i, f . l_i) (4,) each: the forces (4,3) in base_link along each wheel's
    rolling and lateral directions, t_i = y_i x n_i / |y_i x n_i| and l_i = n_i x t_i (the
    contact frame of :func:`leg_kinematics`; the wheel axis y_i depends on the angles
    alone), without the rest of its evaluation: the solver's traction share needs only
    these, every cycle."""
    forces = np.asarray(forces, dtype=float)
    if forces.shape != (4, 3):
        raise ValueError(f'forces must have shape (4, 3), got {forces.shape}')
    c = configuration
    along, lateral, flat = [], [], []
    for leg, (a, b, g, (nx, ny, nz), (fx, fy, fz)) in enumerate(zip(
            c.alpha.tolist(), c.beta.tolist(), c.gamma.tolist(), c.normals.tolist(),
            forces.tolist(), strict=True)):
        sab, cab, sg = math.sin(a + b), math.cos(a + b), math.sin(g)
        frame = _rolling_and_lateral(sg * sab, math.cos(g), -sg * cab, nx, ny, nz)
        if frame is None:
            flat.append(leg)
            continue
        (tx, ty, tz), (lx, ly, lz) = frame
        along.append(fx * tx + fy * ty + fz * tz)
        lateral.append(fx * lx + fy * ly + fz * lz)
    if flat:
        raise ValueError(f'wheel axis parallel to the contact normal (wheel lying flat) on '
                         f'legs {flat}')
    return np.array(along), np.array(lateral)
