"""Random rover states for tests, the benchmark and the model report (seeded numpy Generator)."""

import numpy as np
from hylos_description.rotations import rotation_matrix

from .kinematics import Configuration


def tilted(normal: np.ndarray, rng: np.random.Generator, max_tilt: float) -> np.ndarray:
    """A unit vector within max_tilt (rad) of normal, random direction."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    tilt, turn = rng.uniform(0.0, max_tilt), rng.uniform(-np.pi, np.pi)
    out = np.cos(tilt) * normal + np.sin(tilt) * (np.cos(turn) * u + np.sin(turn) * v)
    return out / np.linalg.norm(out)


def random_configuration(geometry, rng: np.random.Generator, spread: float = 0.35,
                         attitude: float = 0.3, tilt: float = 0.4, steer: float = 1.2
                         ) -> Configuration:
    roll, pitch = rng.uniform(-attitude, attitude, 2)
    alpha = geometry.alpha_nominal + rng.uniform(-spread, spread, 4)
    beta = geometry.beta_nominal + rng.uniform(-spread, spread, 4)
    vertical = rotation_matrix(roll, pitch).T[:, 2]
    normals = np.array([tilted(vertical, rng, tilt) for _ in range(4)])
    return Configuration(roll, pitch, alpha, beta, rng.uniform(-steer, steer, 4), normals)


def random_xi_dot(rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
    return scale * np.concatenate((rng.uniform(-0.15, 0.15, 3), rng.uniform(-0.2, 0.2, 3),
                                   rng.uniform(-0.05, 0.05, 4)))
