"""Plausibility bounds of the measured inputs (docs/design.md, Safety, issue 11).

A finite but absurd value (a joint rate of 1e300, a gyro reading of 1e300 rad/s) passes
every NaN check and, integrated, poisons the odometry for good. Each input is therefore
checked against what the robot can physically do, from hylos.yaml's limits with a
margin: a sample outside is rejected before it touches any state. The margins are wide
(a servo overshoots its rate limit on an impact, a wheel lands hard): they catch a
broken sensor or driver, never a hard ride.
"""

from dataclasses import dataclass

import numpy as np
from hylos_description.geometry import JOINT_NAMES, Geometry

RATE_MARGIN = 3.0           # measured joint rates up to this many times the limits
ANGLE_MARGIN = 0.5          # rad beyond the alpha, beta and steering limits
GYRO_BOUND = 20.0           # rad/s, about 3 turns a second
FORCE_WEIGHTS = 10.0        # a contact force up to ten times the robot's weight
WHEEL_ANGLE_BOUND = 1e9     # rad: a wheel angle is unbounded, but not astronomic


@dataclass(frozen=True)
class InputBounds:
    """The bounds of :mod:`plausibility` for one robot; each check returns None or the
    reason for rejecting the sample."""

    angle_low: np.ndarray      # (16,) JOINT_NAMES order
    angle_high: np.ndarray
    rate_bound: np.ndarray     # (16,)
    force_bound: float         # N
    reach: float               # m, farthest a wheel centre can be from G

    @classmethod
    def from_geometry(cls, geometry: Geometry) -> 'InputBounds':
        low = np.full((4, 4), -WHEEL_ANGLE_BOUND)
        high = np.full((4, 4), WHEEL_ANGLE_BOUND)
        low[:, 0], high[:, 0] = geometry.alpha_min, geometry.alpha_max
        low[:, 1], high[:, 1] = geometry.beta_min, geometry.beta_max
        low[:, 2], high[:, 2] = geometry.steer_min, geometry.steer_max
        low[:, :3] -= ANGLE_MARGIN
        high[:, :3] += ANGLE_MARGIN
        rates = np.tile([geometry.leg_rate, geometry.leg_rate, geometry.steer_rate,
                         geometry.wheel_rate], 4) * RATE_MARGIN
        weight = geometry.total_mass * 9.81
        reach = float(np.hypot(geometry.lx / 2.0, geometry.ly / 2.0) + geometry.l1
                      + geometry.l2 + geometry.wheel_radius)
        return cls(low.reshape(16), high.reshape(16), rates, FORCE_WEIGHTS * weight, reach)

    def joints(self, position: np.ndarray, velocity: np.ndarray | None = None) -> str | None:
        """16 joint positions (and rates) in JOINT_NAMES order."""
        out = np.flatnonzero((position < self.angle_low) | (position > self.angle_high))
        if out.size:
            return f'{JOINT_NAMES[out[0]]} at {position[out[0]]:.4g} rad, beyond its limits'
        if velocity is not None:
            out = np.flatnonzero(np.abs(velocity) > self.rate_bound)
            if out.size:
                return (f'{JOINT_NAMES[out[0]]} rate {velocity[out[0]]:.4g} rad/s, beyond '
                        f'{RATE_MARGIN:g} x its limit')
        return None

    def imu(self, gyro: np.ndarray) -> str | None:
        if np.max(np.abs(gyro)) > GYRO_BOUND:
            return f'angular velocity {np.max(np.abs(gyro)):.4g} rad/s > {GYRO_BOUND:g}'
        return None

    def force(self, force: np.ndarray) -> str | None:
        if float(np.linalg.norm(force)) > self.force_bound:
            return f'contact force {np.linalg.norm(force):.4g} N > {self.force_bound:.4g}'
        return None

    def posture(self, posture: np.ndarray) -> str | None:
        """pi = (roll, pitch, z_g, e_fl..e_rr): attitude within a quarter turn, clearance
        and half wheelbases within the legs' reach."""
        if np.max(np.abs(posture[:2])) > np.pi / 2.0:
            return f'attitude {posture[:2].round(4).tolist()} beyond +-pi/2'
        if np.max(np.abs(posture[2:])) > self.reach:
            return f'z_g or e beyond the reach of the legs ({self.reach:.3f} m)'
        return None
