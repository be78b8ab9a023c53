"""Posture of the rover: direct kinematics, slope angles, nominal and slope postures
(sec. 3.4, 4.1-4.3, eq. 34-35).

pi = (roll, pitch, z_g, e_fl, e_fr, e_rl, e_rr): e_i = x_p . r_i (half wheelbases at the
wheel centres), z_g the distance of G from the average contact plane along its normal.
ROS pitch is positive nose-down, so a rover climbing a slope has negative pitch.
"""

import math
from dataclasses import dataclass

import numpy as np

from .contact import contact_points, validate_normals, wheel_plane_normals
from .kinematics import Configuration
from .leg import wheel_axes, wheel_centres
from .rotations import rotation_matrix
from .statics import centre_of_mass

Z_0 = np.array([0.0, 0.0, 1.0])


def average_contact_plane(points) -> tuple[np.ndarray, np.ndarray]:
    """Total-least-squares plane of the contact points (orthogonal residuals).

    Returns (centroid (3,), unit normal (3,) with a positive z_p component).
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 3:
        raise ValueError(f'points must have shape (k>=3, 3), got {points.shape}')
    if not np.all(np.isfinite(points)):
        raise ValueError('contact points must be finite')
    centroid = points.mean(axis=0)
    _, singular, vt = np.linalg.svd(points - centroid)
    if singular[1] < 1e-9:
        raise ValueError('contact points are collinear: no contact plane')
    normal = vt[2]
    return centroid, (normal if normal[2] >= 0.0 else -normal)


def slope_angles(plane_normal, roll: float, pitch: float) -> tuple[float, float]:
    """(eta_s, theta_s) of the contact plane (sec. 4.3, Fig. 11).

    eta_s: the plane's largest slope angle. theta_s: angle, measured in the plane about
    its normal, from the up-slope direction to the platform's x_p axis projected on the
    plane (0: facing up the slope, pi/2: up-slope on the right). 0 on level ground.
    """
    normal = validate_normals(plane_normal)[0]
    rotation = rotation_matrix(roll, pitch)
    world = rotation @ normal
    eta = math.atan2(math.hypot(world[0], world[1]), world[2])
    heading = rotation[:, 0] - (rotation[:, 0] @ world) * world
    uphill = Z_0 - world[2] * world
    if np.linalg.norm(uphill) < 1e-12 or np.linalg.norm(heading) < 1e-12:
        return eta, 0.0
    # N . (u x x'), written out: np.cross costs more than the whole rest here.
    triple = (world[0] * (uphill[1] * heading[2] - uphill[2] * heading[1]) +
              world[1] * (uphill[2] * heading[0] - uphill[0] * heading[2]) +
              world[2] * (uphill[0] * heading[1] - uphill[1] * heading[0]))
    return eta, math.atan2(triple, uphill @ heading)


def longitudinal_slope(eta_s: float, theta_s: float) -> float:
    """psi' = arcsin(cos theta_s sin eta_s): slope along the rover's x axis (eq. 34)."""
    return math.asin(math.cos(theta_s) * math.sin(eta_s))


@dataclass(frozen=True, eq=False)
class PostureEstimate:
    """Direct kinematic model output, all in base_link.

    posture (7,); contact_points (4,3); plane_centroid, plane_normal (3,); eta_s,
    theta_s (rad); normals (4,3) used for the contact points (the plane normal);
    centres (4,3) wheel centres; iterations of the normal fixed point.
    """

    posture: np.ndarray
    contact_points: np.ndarray
    plane_centroid: np.ndarray
    plane_normal: np.ndarray
    eta_s: float
    theta_s: float
    normals: np.ndarray
    centres: np.ndarray
    iterations: int


def direct_kinematics(geometry, roll, pitch, alpha, beta, gamma=None, *,
                      max_iterations: int = 20, tolerance: float = 1e-10
                      ) -> PostureEstimate:
    """pi from the inclinometer (roll, pitch) and the joint encoders (sec. 4.4).

    The rim contact points depend on the normals, which are taken as the average contact
    plane's normal: a fixed point started from the gravity vertical R^T z_0.
    """
    gamma = np.zeros(4) if gamma is None else gamma
    centres = wheel_centres(geometry, alpha, beta)
    axes = wheel_axes(alpha, beta, gamma)
    normal = rotation_matrix(roll, pitch).T @ Z_0
    for iterations in range(1, max_iterations + 1):  # noqa: B007
        points = centres - geometry.wheel_radius * wheel_plane_normals(axes, normal)
        centroid, new_normal = average_contact_plane(points)
        moved = float(np.max(np.abs(new_normal - normal)))
        normal = new_normal
        if moved <= tolerance:
            break
    points = contact_points(geometry, centres, axes, normal)
    centroid, normal = average_contact_plane(points)
    eta, theta = slope_angles(normal, roll, pitch)
    posture = np.concatenate(([roll, pitch, -normal @ centroid], centres[:, 0]))
    return PostureEstimate(posture, points, centroid, normal, eta, theta,
                           np.tile(normal, (4, 1)), centres, iterations)


@dataclass(frozen=True, eq=False)
class LegSolution:
    """(alpha, beta) realising a posture; reachable: inside the leg workspace;
    within_limits: also inside the joint limits of the geometry."""

    alpha: np.ndarray
    beta: np.ndarray
    reachable: bool
    within_limits: bool


def _posture_vector(posture) -> np.ndarray:
    posture = np.asarray(posture, dtype=float)
    if posture.shape != (7,) or not np.all(np.isfinite(posture)):
        raise ValueError(f'posture must be 7 finite numbers, got {posture!r}')
    return posture


def leg_angles_for_posture(geometry, posture, ground_normal=None, gamma=None, *,
                           iterations: int = 6) -> LegSolution:
    """Inverse of the direct model: (alpha, beta) putting every contact on the ground
    plane at z_g below G with the half wheelbases e (elbow branch of the nominal).

    ground_normal: the ground plane's normal in the yaw-aligned world frame (default
    level ground); it is seen in base_link as R(roll, pitch)^T N.
    """
    posture = _posture_vector(posture)
    world = Z_0 if ground_normal is None else validate_normals(ground_normal)[0]
    normal = rotation_matrix(posture[0], posture[1]).T @ world
    gamma = np.zeros(4) if gamma is None else np.asarray(gamma, dtype=float)
    l1, l2, radius = geometry.l1, geometry.l2, geometry.wheel_radius
    hips = geometry.hips
    e = posture[3:]
    alpha, beta = np.array(geometry.alpha_nominal), np.array(geometry.beta_nominal)
    reachable = True
    for _ in range(iterations):
        rim = contact_points(geometry, np.zeros((4, 3)), wheel_axes(alpha, beta, gamma),
                             normal) / -radius
        if abs(normal[2]) < 1e-9:
            raise ValueError('ground plane parallel to z_p: no leg solution')
        centre_z = (-posture[2] - normal[0] * e - normal[1] * hips[:, 1] +
                    radius * (rim @ normal)) / normal[2]
        dx, dz = e - hips[:, 0], centre_z
        cos_beta = (dx * dx + dz * dz - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        reachable = bool(np.all(np.abs(cos_beta) <= 1.0))
        beta = np.sign(geometry.beta_nominal) * np.arccos(np.clip(cos_beta, -1.0, 1.0))
        alpha = np.arctan2(dz, dx) - np.arctan2(l2 * np.sin(beta), l1 + l2 * np.cos(beta))
        # Keep rear legs near +pi (angles are not wrapped, DESIGN.md sec. 3).
        alpha += 2.0 * np.pi * np.round((geometry.alpha_nominal - alpha) / (2.0 * np.pi))
        if not np.any(gamma):
            break
    within = reachable and bool(
        np.all((alpha >= geometry.alpha_min) & (alpha <= geometry.alpha_max) &
               (beta >= geometry.beta_min) & (beta <= geometry.beta_max)))
    return LegSolution(alpha, beta, reachable, within)


def nominal_posture(geometry) -> np.ndarray:
    """pi_n = (0, 0, z_g, e_n/2, e_n/2, -e_n/2, -e_n/2) of the nominal legs (sec. 4.2)."""
    estimate = direct_kinematics(geometry, 0.0, 0.0, geometry.alpha_nominal,
                                 geometry.beta_nominal)
    return estimate.posture


def slope_ground_normal(eta_s: float, theta_s: float) -> np.ndarray:
    """The ground normal, in base_link, seen by a platform with zero roll whose x_p lies
    in the slope plane: (0, sin eta sin theta, cos eta) / cos psi'."""
    psi = longitudinal_slope(eta_s, theta_s)
    return np.array([0.0, math.sin(eta_s) * math.sin(theta_s), math.cos(eta_s)]) / math.cos(psi)


def _slope_world_normal(eta_s: float, theta_s: float) -> np.ndarray:
    psi = longitudinal_slope(eta_s, theta_s)
    return rotation_matrix(0.0, -psi) @ slope_ground_normal(eta_s, theta_s)


def slope_configuration(geometry, posture, eta_s: float, theta_s: float) -> Configuration:
    """The configuration (legs from :func:`leg_angles_for_posture`) holding a posture on
    the slope (eta_s, theta_s); raises ValueError when the legs cannot reach it."""
    legs = leg_angles_for_posture(geometry, posture, _slope_world_normal(eta_s, theta_s))
    if not legs.reachable:
        raise ValueError(f'posture {np.round(posture, 4).tolist()} is out of reach of the legs')
    normal = rotation_matrix(posture[0], posture[1]).T @ _slope_world_normal(eta_s, theta_s)
    return Configuration(posture[0], posture[1], legs.alpha, legs.beta, np.zeros(4),
                         np.tile(normal, (4, 1)))


def slope_posture(geometry, eta_s: float, theta_s: float, z_g=None, e_n=None, *,
                  lower_clearance: bool = True, clearance_step: float = 0.005,
                  tolerance: float = 1e-13, max_iterations: int = 50) -> np.ndarray:
    """pi_s: the posture of equal vertical loads on a slope (sec. 4.3, Fig. 12).

    Zero roll balances left and right (the gauge is fixed). The pitch follows the slope
    along x_p: pitch = -psi' (eq. 34; ROS pitch is nose-down positive). Front and rear
    balance then needs the contact centroid straight below the whole-robot centre of
    mass along gravity: for the static model's minimum-norm forces f_i = a + b x p_i this
    makes all four forces equal. All four e_i move by the same shift delta, found here by
    secant iteration with the legs re-solved each time (they move the centre of mass).
    The printed eq. 35 instead shrinks front and rear half wheelbases by |z_g| tan psi',
    which leaves the contact centroid where it was and does not equalise the loads.

    z_g, e_n default to the nominal posture's. On a steep slope the shift can take the
    legs out of their limits; with lower_clearance the clearance is then lowered in
    clearance_step steps (down to half of z_g) until the equal-load posture is within
    limits. Raises ValueError when there is none.
    """
    nominal = nominal_posture(geometry)
    z_g = nominal[2] if z_g is None else float(z_g)
    half = nominal[3:] if e_n is None else np.array([1.0, 1.0, -1.0, -1.0]) * float(e_n) / 2
    clearance = z_g
    while True:
        try:
            return _equal_load_posture(geometry, eta_s, theta_s, clearance, half, tolerance,
                                       max_iterations)
        except ValueError:
            clearance -= clearance_step
            if not lower_clearance or clearance < 0.5 * z_g:
                raise


def _equal_load_posture(geometry, eta_s, theta_s, z_g, half, tolerance, max_iterations):
    psi = longitudinal_slope(eta_s, theta_s)
    down = -np.array([math.sin(psi), 0.0, math.cos(psi)])

    world = _slope_world_normal(eta_s, theta_s)

    def reachable(shift: float) -> bool:
        posture = np.concatenate(([0.0, -psi, z_g], half + shift))
        return leg_angles_for_posture(geometry, posture, world).within_limits

    def imbalance(shift: float) -> float:
        posture = np.concatenate(([0.0, -psi, z_g], half + shift))
        c = slope_configuration(geometry, posture, eta_s, theta_s)
        centres = wheel_centres(geometry, c.alpha, c.beta)
        points = contact_points(geometry, centres, wheel_axes(c.alpha, c.beta, c.gamma),
                                c.normals)
        offset = points.mean(axis=0) - centre_of_mass(geometry, c.alpha, c.beta)
        return float(offset[2] * down[0] - offset[0] * down[2])  # (offset x down)_y

    if not reachable(0.0):
        raise ValueError(f'posture with clearance {z_g:.3f} out of the joint limits')
    at_zero = imbalance(0.0)
    if abs(at_zero) < tolerance:
        return np.concatenate(([0.0, -psi, z_g], half))
    # The imbalance grows with the shift (the centroid moves faster than the centre of
    # mass): bracket the root between 0 and the furthest reachable shift towards it.
    direction = -math.copysign(1.0, at_zero)
    far = geometry.l1 + geometry.l2
    if not reachable(direction * far):
        near = 0.0
        for _ in range(60):
            middle = 0.5 * (near + far)
            near, far = (middle, far) if reachable(direction * middle) else (near, middle)
        far = near
    low, high = 0.0, direction * far
    f_low, f_high = imbalance(low), imbalance(high)
    if f_low * f_high > 0.0:
        raise ValueError(f'no equal-load posture within reach of the legs for eta_s={eta_s:.3f}'
                         f', theta_s={theta_s:.3f}, z_g={z_g:.3f}')
    # Illinois (safeguarded regula falsi): converges superlinearly inside the bracket.
    shift_b, side = low, 0
    for _ in range(max_iterations):
        shift_b = (low * f_high - high * f_low) / (f_high - f_low)
        value = imbalance(shift_b)
        if abs(value) < tolerance:
            break
        if value * f_high > 0.0:
            high, f_high = shift_b, value
            if side == -1:
                f_low *= 0.5
            side = -1
        else:
            low, f_low = shift_b, value
            if side == 1:
                f_high *= 0.5
            side = 1
    return np.concatenate(([0.0, -psi, z_g], half + shift_b))


def printed_slope_posture(geometry, eta_s: float, theta_s: float, z_g=None, e_n=None
                          ) -> np.ndarray:
    """Eq. 35 as printed (half wheelbases shrunk by |z_g| tan psi'), only to compare."""
    nominal = nominal_posture(geometry)
    z_g = nominal[2] if z_g is None else float(z_g)
    half = nominal[3:] if e_n is None else np.array([1.0, 1.0, -1.0, -1.0]) * float(e_n) / 2
    psi = longitudinal_slope(eta_s, theta_s)
    shrink = abs(z_g) * math.tan(psi) * np.array([1.0, 1.0, -1.0, -1.0])
    return np.concatenate(([0.0, -psi, z_g], half - shrink))


def reachable_posture(geometry, posture, ground_normal=None, *, steps: int = 30
                      ) -> np.ndarray:
    """Clip a posture to what the legs reach within their joint limits.

    If the requested posture is not reachable, returns the furthest point on the segment
    from the nominal posture towards it whose legs are within limits (bisection), so the
    direction of the request is kept. Returns the nominal posture if even that fails.
    """
    posture = _posture_vector(posture)
    if leg_angles_for_posture(geometry, posture, ground_normal).within_limits:
        return posture
    start = nominal_posture(geometry)
    low, high = 0.0, 1.0
    if not leg_angles_for_posture(geometry, start, ground_normal).within_limits:
        return start
    for _ in range(steps):
        middle = 0.5 * (low + high)
        if leg_angles_for_posture(geometry, start + middle * (posture - start),
                                  ground_normal).within_limits:
            low = middle
        else:
            high = middle
    return start + low * (posture - start)
