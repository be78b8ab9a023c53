"""Control laws of the posture loop (sec. 4.4, eq. 36-37)."""

import numpy as np

from .statics import contact_forces


def _vector(value, size: int, name: str) -> np.ndarray:
    array = np.broadcast_to(np.asarray(value, dtype=float), (size,)).copy() \
        if np.ndim(value) == 0 else np.asarray(value, dtype=float)
    if array.shape != (size,):
        raise ValueError(f'{name} must have shape ({size},), got {array.shape}')
    if not np.all(np.isfinite(array)):
        raise ValueError(f'{name} must be finite')
    return array


def posture_rate(pi_d, pi, gains, rate_limits) -> np.ndarray:
    """pi_dot = K_pi (pi_d - pi) (eq. 36), K_pi diagonal, clipped per coordinate."""
    pi_d, pi = _vector(pi_d, 7, 'pi_d'), _vector(pi, 7, 'pi')
    gains, rate_limits = _vector(gains, 7, 'gains'), _vector(rate_limits, 7, 'rate_limits')
    if np.any(gains < 0.0) or np.any(rate_limits < 0.0):
        raise ValueError('gains and rate_limits must be non-negative')
    return np.clip(gains * (pi_d - pi), -rate_limits, rate_limits)


def reference_normal_forces(geometry, configuration, method: str = 'minimum_norm'
                            ) -> np.ndarray:
    """f_0 (4,): the normal contact forces of the force balance (eq. 15) for the weight."""
    return contact_forces(geometry, configuration, method=method).normal_forces


def contact_force_correction(f_n, f_0, k_f) -> np.ndarray:
    """s_n = K_f (f_n - f_0) (eq. 37), m/s; K_f a scalar, (4,) diagonal or (4,4).

    f_n is the measured normal force of the ground on the wheel. An overloaded wheel
    (f_n > f_0) gets s_n > 0, a velocity of its contact point out of the ground, which
    the inverse velocity solver turns into leg motion that unloads it.
    """
    f_n, f_0 = _vector(f_n, 4, 'f_n'), _vector(f_0, 4, 'f_0')
    gain = np.asarray(k_f, dtype=float)
    if not np.all(np.isfinite(gain)):
        raise ValueError('k_f must be finite')
    if gain.ndim == 2:
        if gain.shape != (4, 4):
            raise ValueError(f'k_f matrix must be 4x4, got {gain.shape}')
        return gain @ (f_n - f_0)
    gain = _vector(gain, 4, 'k_f')
    if np.any(gain < 0.0):
        raise ValueError('k_f must be non-negative')
    return gain * (f_n - f_0)
