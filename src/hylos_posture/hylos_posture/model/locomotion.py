"""Locomotion modes through the one twist interface (docs/teleop.md): crab, spot turn,
Ackermann-like arcs and their blends are all (vx, vy, yaw rate) for the inverse-velocity
solve (eq. 25-33); what a change of mode needs beyond it is to re-steer before the
wheels drive.

The wheels roll along their heading only: steered ``e`` away from the angle the solve
asks for, a wheel driven at speed v slips sideways at about v sin e. While the steering
moves to a new mode the horizontal command is therefore scaled down with the largest
steering error, to zero beyond ``full`` (the wheels wait) and in full below ``start``
(the slip stays below v sin(start)); the posture part of xi_dot goes on meanwhile.
"""

import numpy as np

# rad: steering error below which the wheels drive at the full command (the lag of a
# steering that tracks a steady or slowly turning command stays well below it) and above
# which they wait.
ALIGNED_STEERING_ERROR = 0.1
MISALIGNED_STEERING_ERROR = 0.35


def steering_alignment(gamma_target: np.ndarray, gamma_measured: np.ndarray,
                       start: float = ALIGNED_STEERING_ERROR,
                       full: float = MISALIGNED_STEERING_ERROR) -> float:
    """The factor in [0, 1] on the horizontal command while the steering (4,) moves from
    ``gamma_measured`` to ``gamma_target``: 1 up to ``start`` rad of error on the worst
    leg, 0 from ``full`` on, linear between."""
    if not 0.0 <= start < full:
        raise ValueError(f'need 0 <= start < full, got {start}, {full}')
    error = float(np.max(np.abs(np.asarray(gamma_target, float)
                                - np.asarray(gamma_measured, float))))
    if not np.isfinite(error):
        return 0.0
    return float(np.clip((full - error) / (full - start), 0.0, 1.0))
