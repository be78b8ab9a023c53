"""Inverse velocity model of Hylos (sec. 3.3-3.5, eq. 25-33).

Given the state velocity xi_dot = (rho_dot, phi_dot, e_dot) (10,), find the reduced
command u = (alpha_dot, beta_dot, omega) per leg (12,) and the steering angles gamma
(4,) such that every wheel rolls without slip.

- u solves the longitudinal and normal rows t_i . v_s = 0, n_i . v_s = s_n (eq. 25)
  and the half-wheelbase rows e_dot = J_e u (eq. 27-28): L~ xi_dot + J~ u = 0 (eq. 30),
  u = -(J~^-1 L~) xi_dot (eq. 31). After a row permutation J~ is block diagonal with one
  3x3 block per leg (rows t_i, n_i, e_i against alpha_dot, beta_dot, omega), and omega
  appears only in the t_i row, so each block reduces to a 2x2 solve for the leg rates
  and omega = (t_i . V_i) / r. Near a singular block the 2x2 solve is damped least
  squares (Nakamura's variable damping).
- gamma_i solves the lateral row l_i . v_s = 0 (eq. 26, 32). With s_n = 0 it reduces to
  y_i . V_i = 0, V_i the contact-point velocity without the spin term; with
  y_i = cos g e1 + sin g e2 (e1 = y_p, e2 = a_i x y_p) it gives
  tan g = -(e1 . V)/(e2 . V). Of the two roots (g, g + pi) the one in the steering range
  nearest the current gamma is taken; the wheel rate flips with it through t_i. The
  printed mu_i of eq. 33 is not used (DESIGN.md sec. 3).
- The rim contact point and t_i depend on gamma, so (u, gamma) is iterated to a fixed
  point: solve u given gamma, then gamma given u, until gamma stops moving.

Deviation from the printed eq. 29-30: the e-block of L~ is -I_4, not +I_4, because the
printed J_e carries the same sign error as eq. 21; with the true derivative,
e_dot = J_e u.
"""

import math
from dataclasses import dataclass

import numpy as np

from .kinematics import Configuration, LegKinematics
from .rotations import rotation_matrix, t_phi
from .velocity import joint_jacobian, locomotion_matrix

_LEG_ROWS = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
_LEG_COLUMNS = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def s_x() -> np.ndarray:
    """S_x (8,12): selects the t_i and n_i rows of each leg (eq. 25)."""
    return np.kron(np.eye(4), _LEG_ROWS)


def s_u() -> np.ndarray:
    """S_u (12,16): drops the steering rate of each leg (eq. 25)."""
    return np.kron(np.eye(4), _LEG_COLUMNS)


def s_gamma() -> np.ndarray:
    """S_gamma (4,12): selects the lateral row l_i of each leg (eq. 26)."""
    return np.kron(np.eye(4), np.array([[0.0, 1.0, 0.0]]))


def wheelbase_jacobian(kinematics: LegKinematics) -> np.ndarray:
    """J_e (4,12) of eq. 27-28: e_dot_i = x_p . dr_i/dt = J_e^i u_i (sign corrected)."""
    jacobian = np.zeros((4, 12))
    for leg in range(4):
        jacobian[leg, 3 * leg:3 * leg + 2] = kinematics.leg_jacobians[leg, 0, :]
    return jacobian


def reduced_matrices(kinematics: LegKinematics, geometry, roll: float, pitch: float,
                     exact: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(L~ (12,10), J~ (12,12)) of eq. 29-30, dense, for reference and analysis."""
    select_x, select_u = s_x(), s_u()
    reduced_l = np.zeros((12, 10))
    reduced_l[:8, :6] = select_x @ locomotion_matrix(kinematics, roll, pitch)
    reduced_l[8:, 6:] = -np.eye(4)
    reduced_j = np.vstack((select_x @ joint_jacobian(kinematics, geometry, exact)
                           @ select_u.T, wheelbase_jacobian(kinematics)))
    return reduced_l, reduced_j


@dataclass(frozen=True, eq=False)
class InverseVelocitySolution:
    """Result of :func:`solve_inverse_velocity`.

    u (12,): (alpha_dot, beta_dot, omega) per leg; gamma (4,): steering angles;
    joint_rates (16,): u spread on the 16 joints with zero steering rate; residual: the
    largest |v_s| component left with the returned gamma (m/s, against the commanded
    s_n); condition_number of J~; success; reason; scale (<= 1): the factor applied to
    xi_dot to respect the rate limits; iterations of the gamma fixed point.
    """

    u: np.ndarray
    gamma: np.ndarray
    joint_rates: np.ndarray
    residual: float
    condition_number: float
    success: bool
    reason: str
    scale: float = 1.0
    iterations: int = 0


def joint_rates_from_u(u: np.ndarray, steer_rates=None) -> np.ndarray:
    """Spread u (12,) on the 16 joints (alpha, beta, steer, wheel per leg)."""
    rates = np.zeros((4, 4))
    rates[:, [0, 1, 3]] = np.asarray(u, dtype=float).reshape(4, 3)
    if steer_rates is not None:
        rates[:, 2] = steer_rates
    return rates.reshape(16)


def _failure(configuration: Configuration, reason: str) -> InverseVelocitySolution:
    return InverseVelocitySolution(np.zeros(12), np.array(configuration.gamma),
                                   np.zeros(16), math.inf, math.inf, False, reason, 0.0)


class _Legs:
    """The gamma-independent part of the four leg problems, as (4,) component arrays."""

    def __init__(self, geometry, c: Configuration, xi_dot: np.ndarray, normal_slip,
                 exact: bool):
        self.exact = exact
        self.radius = geometry.wheel_radius
        rotation = rotation_matrix(c.roll, c.pitch)
        self.v = rotation.T @ xi_dot[:3]
        self.w = t_phi(c.roll, c.pitch) @ xi_dot[3:6]
        self.e_dot = xi_dot[6:]
        self.s_n = normal_slip
        alpha, beta = c.alpha, c.beta
        sa, ca = np.sin(alpha), np.cos(alpha)
        ab = alpha + beta
        self.sab, self.cab = np.sin(ab), np.cos(ab)
        l1, l2 = geometry.l1, geometry.l2
        self.rx = geometry.hips[:, 0] + l1 * ca + l2 * self.cab
        self.ry = geometry.hips[:, 1]
        self.rz = l1 * sa + l2 * self.sab
        # dr/dalpha, dr/dbeta (x and z; the y components are zero).
        self.dax, self.daz = -(l1 * sa + l2 * self.sab), l1 * ca + l2 * self.cab
        self.dbx, self.dbz = -l2 * self.sab, l2 * self.cab
        self.nx, self.ny, self.nz = c.normals[:, 0], c.normals[:, 1], c.normals[:, 2]
        # n in the steering basis (e1 = y_p, e2 = a x y_p = (sab, 0, -cab), a).
        self.n1 = self.ny
        self.n2 = self.nx * self.sab - self.nz * self.cab
        self.n3 = -(self.nx * self.cab + self.nz * self.sab)
        self.low, self.high = geometry.steer_min, geometry.steer_max

    def evaluate(self, gamma: np.ndarray, damping: float, threshold: float) -> dict:
        """Leg rates and contact-point velocity V (without spin) for given gamma."""
        cg, sg = np.cos(gamma), np.sin(gamma)
        sab, cab = self.sab, self.cab
        # heading h = y x a = sin g e1 - cos g e2; n . h; |y x n| = hypot(n . h, n . a).
        nh = sg * self.n1 - cg * self.n2
        dn = np.sqrt(nh * nh + self.n3 * self.n3)
        hx, hy, hz = -cg * sab, sg, cg * cab
        ax, az = -cab, -sab
        if np.any(dn < 1e-9):
            raise FloatingPointError('wheel axis parallel to the contact normal')
        # m (wheel-plane normal) and t = y x m, both from the (h, a) basis of the plane.
        mx, my, mz = (nh * hx + self.n3 * ax) / dn, nh * hy / dn, (nh * hz + self.n3 * az) / dn
        tx, ty, tz = (self.n3 * hx - nh * ax) / dn, self.n3 * hy / dn, \
            (self.n3 * hz - nh * az) / dn
        rad = self.radius
        if self.exact:
            px, py, pz = self.rx - rad * mx, self.ry - rad * my, self.rz - rad * mz
            # -y_p x (p - r) = r y_p x m: the contact point turns with link 2.
            turn_x, turn_z = rad * mz, -rad * mx
        else:
            px, py, pz = self.rx - rad * self.nx, self.ry - rad * self.ny, \
                self.rz - rad * self.nz
            turn_x = turn_z = 0.0
        wx, wy, wz = self.w
        vpx = self.v[0] + wy * pz - wz * py
        vpy = self.v[1] + wz * px - wx * pz
        vpz = self.v[2] + wx * py - wy * px
        cax, caz = self.dax + turn_x, self.daz + turn_z
        cbx, cbz = self.dbx + turn_x, self.dbz + turn_z
        nx, ny, nz = self.nx, self.ny, self.nz
        k11, k12 = nx * cax + nz * caz, nx * cbx + nz * cbz
        k21, k22 = self.dax, self.dbx
        b1 = self.s_n - (nx * vpx + ny * vpy + nz * vpz)
        b2 = self.e_dot
        det = k11 * k22 - k12 * k21
        frob = k11 * k11 + k12 * k12 + k21 * k21 + k22 * k22
        sigma_min = np.sqrt(np.maximum(0.5 * (frob - np.sqrt(np.maximum(
            frob * frob - 4.0 * det * det, 0.0))), 0.0))
        # Variable damping: lambda^2 = d^2 (1 - (sigma/threshold)^2) below the threshold.
        lam2 = np.where(sigma_min < threshold,
                        damping * damping * (1.0 - (sigma_min / threshold) ** 2), 0.0)
        if np.any(lam2 > 0.0):
            # (K^T K + lam2 I) x = K^T b, closed form for 2x2.
            g11 = k11 * k11 + k21 * k21 + lam2
            g12 = k11 * k12 + k21 * k22
            g22 = k12 * k12 + k22 * k22 + lam2
            q1, q2 = k11 * b1 + k21 * b2, k12 * b1 + k22 * b2
            gdet = g11 * g22 - g12 * g12
            ad, bd = (g22 * q1 - g12 * q2) / gdet, (g11 * q2 - g12 * q1) / gdet
        else:
            ad, bd = (b1 * k22 - k12 * b2) / det, (k11 * b2 - k21 * b1) / det
        vx = vpx + cax * ad + cbx * bd
        vy = vpy
        vz = vpz + caz * ad + cbz * bd
        omega = (tx * vx + ty * vy + tz * vz) / rad
        return dict(ad=ad, bd=bd, omega=omega, vx=vx, vy=vy, vz=vz, tx=tx, ty=ty, tz=tz,
                    k=(k11, k12, k21, k22), t_c=(tx * cax + tz * caz, tx * cbx + tz * cbz),
                    sigma_min=sigma_min, damped=bool(np.any(lam2 > 0.0)))

    def steering(self, state: dict, current: np.ndarray, hold_speed: float):
        """gamma from y(g) . (V - s_n n) = 0; hold where the in-plane speed is tiny."""
        vx = state['vx'] - self.s_n * self.nx
        vy = state['vy'] - self.s_n * self.ny
        vz = state['vz'] - self.s_n * self.nz
        along_e1 = vy
        along_e2 = self.sab * vx - self.cab * vz
        speed = np.hypot(along_e1, along_e2)
        root = np.arctan2(-along_e1, along_e2)
        candidates = root[:, None] + np.pi * np.arange(-2, 3)[None, :]
        inside = (candidates >= self.low) & (candidates <= self.high)
        distance = np.where(inside, np.abs(candidates - current[:, None]), np.inf)
        best = np.argmin(distance, axis=1)
        gamma = candidates[np.arange(4), best]
        reachable = np.isfinite(distance[np.arange(4), best])
        gamma = np.where(reachable, gamma, np.clip(root, self.low, self.high))
        held = speed < hold_speed
        return np.where(held, current, gamma), reachable | held


def solve_inverse_velocity(geometry, configuration: Configuration, xi_dot, *,
                           damping: float = 0.01, singular_threshold: float = 0.02,
                           exact: bool = True, hold_speed: float = 1e-4,
                           limit: bool = True, normal_slip=None, max_iterations: int = 30,
                           tolerance: float = 1e-12) -> InverseVelocitySolution:
    """u = -(J~^-1 L~) xi_dot (eq. 31) and gamma from l_i . v_s = 0 (eq. 32).

    xi_dot (10,) = (rho_dot in the yaw-aligned world frame, phi_dot, e_dot).
    normal_slip (4,) is the commanded s_n (eq. 37), zero by default. damping (m) is the
    largest damping of a leg block whose smallest singular value is below
    singular_threshold (m). hold_speed (m/s): below this in-plane contact speed the
    current gamma is held (tan gamma is 0/0 there). With limit, the whole xi_dot (and
    s_n) is scaled so that every |u| stays within the rate limits of the geometry.
    Never raises on data: a failure returns u = 0, the current gamma and a reason.
    """
    xi_dot = np.asarray(xi_dot, dtype=float)
    if xi_dot.shape != (10,):
        raise ValueError(f'xi_dot must have shape (10,), got {xi_dot.shape}')
    if normal_slip is None:
        normal_slip = np.zeros(4)
    normal_slip = np.asarray(normal_slip, dtype=float)
    if normal_slip.shape != (4,):
        raise ValueError(f'normal_slip must have shape (4,), got {normal_slip.shape}')
    if not (np.all(np.isfinite(xi_dot)) and np.all(np.isfinite(normal_slip))):
        return _failure(configuration, 'non-finite xi_dot or normal_slip')
    current = np.asarray(configuration.gamma, dtype=float)
    legs = _Legs(geometry, configuration, xi_dot, normal_slip, exact)
    gamma = current.copy()
    reachable = np.ones(4, dtype=bool)
    moved = math.inf
    iterations = 0
    try:
        while iterations < max_iterations and moved > tolerance:
            iterations += 1
            state = legs.evaluate(gamma, damping, singular_threshold)
            new_gamma, reachable = legs.steering(state, current, hold_speed)
            moved = float(np.max(np.abs(new_gamma - gamma)))
            if moved > tolerance:
                gamma = new_gamma
        if moved > tolerance:
            # Not converged: return u consistent with the gamma that is returned.
            state = legs.evaluate(gamma, damping, singular_threshold)
    except FloatingPointError as error:
        return _failure(configuration, str(error))
    u = np.column_stack((state['ad'], state['bd'], state['omega'])).reshape(12)
    if not np.all(np.isfinite(u)):
        return _failure(configuration, 'non-finite joint rates')
    scale = 1.0
    if limit:
        peak = float(np.max(np.abs(u) / geometry.joint_rate_limits))
        if peak > 1.0:
            scale = 1.0 / peak
            u = u * scale
    residual = _residual(legs, state, gamma, scale)
    condition = _condition_number(legs, state)
    reasons = []
    if scale < 1.0:
        reasons.append(f'scaled by {scale:.3f} to the rate limits')
    if state['damped']:
        reasons.append('damped near a singular leg')
    if not np.all(reachable):
        reasons.append('steering angle outside the steering range')
    if moved > tolerance:
        reasons.append(f'gamma fixed point not converged ({moved:.1e} rad)')
    return InverseVelocitySolution(u=u, gamma=gamma, joint_rates=joint_rates_from_u(u),
                                   residual=residual, condition_number=condition,
                                   success=True, reason='; '.join(reasons) or 'ok',
                                   scale=scale, iterations=iterations)


def _residual(legs: _Legs, state: dict, gamma: np.ndarray, scale: float) -> float:
    """max |v_s - (0, 0, s_n)| with the returned u and gamma (exact lateral row)."""
    vx, vy, vz = state['vx'] * scale, state['vy'] * scale, state['vz'] * scale
    tx, ty, tz = state['tx'], state['ty'], state['tz']
    nx, ny, nz = legs.nx, legs.ny, legs.nz
    lx, ly, lz = ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx
    s_t = tx * vx + ty * vy + tz * vz - legs.radius * state['omega'] * scale
    s_l = lx * vx + ly * vy + lz * vz
    s_n = nx * vx + ny * vy + nz * vz - legs.s_n * scale
    return float(np.max(np.abs(np.concatenate((s_t, s_l, s_n)))))


def _condition_number(legs: _Legs, state: dict) -> float:
    """cond(J~) from the singular values of the four 3x3 leg blocks."""
    k11, k12, k21, k22 = state['k']
    tc_a, tc_b = state['t_c']
    blocks = np.zeros((4, 3, 3))
    blocks[:, 0, 0], blocks[:, 0, 1], blocks[:, 0, 2] = tc_a, tc_b, -legs.radius
    blocks[:, 1, 0], blocks[:, 1, 1] = k11, k12
    blocks[:, 2, 0], blocks[:, 2, 1] = k21, k22
    singular = np.linalg.svd(blocks, compute_uv=False)
    smallest = float(singular.min())
    return float(singular.max()) / smallest if smallest > 0.0 else math.inf
