"""Locomotion modes through the one twist interface (docs/teleop.md): crab, spot turn,
Ackermann-like arcs and their blends are all (vx, vy, yaw rate) for the inverse-velocity
solve (eq. 25-33); what a change of mode needs beyond it is to re-steer before the
wheels drive.

The wheels roll along their heading only: steered ``e`` away from the angle the solve
asks for, a wheel driven at its full rate slips sideways at about v sin e (v its
commanded contact speed). While the steering moves to a new mode the wheels therefore
either

- **roll** (:func:`rolling_wheel_rates`): each wheel at the component of its commanded
  contact velocity V along its current heading, (t . V) / r at the measured angle (eq. 31
  with gamma held): v cos e of the commanded rate, no faster. The contact then moves by
  the part of V along the heading, never against V, and what the wheel leaves of V is
  the sideways v |sin e| alone. A wheel that swings over 90 deg to a reversed root (from
  the crab into the spot turn) first rolls the other way, as V's component along its
  heading says, rather than standing, which would leave it the whole v. Wheels that
  share one heading (a crab from straight ahead: all of them turn together) roll as one
  rigid body, without slip, at the projection of the commanded twist on that heading; or
- **wait** (:func:`steering_alignment`): the horizontal command is scaled down with the
  largest steering error, to zero beyond ``full`` and in full below ``start`` (the slip
  stays below v sin(start)).

The posture part of xi_dot goes on meanwhile.
"""

import math

import numpy as np

# rad: steering error below which the wheels drive at the full command (the lag of a
# steering that tracks a steady or slowly turning command stays well below it) and above
# which they wait.
ALIGNED_STEERING_ERROR = 0.1
MISALIGNED_STEERING_ERROR = 0.35


def steering_error(gamma_target: np.ndarray, gamma_measured: np.ndarray) -> float:
    """The largest |gamma_target - gamma_measured| over the legs (rad); inf if not finite."""
    target = np.asarray(gamma_target, float).tolist()
    measured = np.asarray(gamma_measured, float).tolist()
    if len(target) != len(measured):
        raise ValueError(f'{len(target)} target angles against {len(measured)} measured')
    # One sum is finite exactly when every term is (NaN and inf propagate).
    if not math.isfinite(sum(target) + sum(measured)):
        return float('inf')
    return max(abs(t - m) for t, m in zip(target, measured, strict=True))


def steering_alignment(gamma_target: np.ndarray, gamma_measured: np.ndarray,
                       start: float = ALIGNED_STEERING_ERROR,
                       full: float = MISALIGNED_STEERING_ERROR) -> float:
    """The factor in [0, 1] on the horizontal command while the steering (4,) moves from
    ``gamma_measured`` to ``gamma_target``: 1 up to ``start`` rad of error on the worst
    leg, 0 from ``full`` on, linear between."""
    if not 0.0 <= start < full:
        raise ValueError(f'need 0 <= start < full, got {start}, {full}')
    error = steering_error(gamma_target, gamma_measured)
    return float(np.clip((full - error) / (full - start), 0.0, 1.0))


def rolling_wheel_rates(rolling: np.ndarray, target: np.ndarray) -> np.ndarray:
    """omega (4,) of the wheels while they re-steer: ``rolling``, each wheel's rate along
    its current heading (the solve at the measured angles: (t_i . V_i) / r, V_i the
    commanded contact velocity), no faster than ``target`` (the rate at the commanded
    angles)."""
    limit = np.abs(np.asarray(target, float))
    return np.clip(np.asarray(rolling, float), -limit, limit)
