"""Posture of the rover: direct kinematics, slope angles, nominal and slope postures
(sec. 3.4, 4.1-4.3, eq. 34-35).

pi = (roll, pitch, z_g, e_fl, e_fr, e_rl, e_rr): e_i = x_p . r_i (half wheelbases at the
wheel centres), z_g the distance of G from the average contact plane along its normal.
ROS pitch is positive nose-down, so a rover climbing a slope has negative pitch.
"""

import math
from dataclasses import dataclass

import numpy as np
from hylos_description.rotations import rotation_matrix

from .contact import PARALLEL_TOLERANCE, contact_points, validate_normals
from .kinematics import Configuration
from .leg import wheel_axes, wheel_centres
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
    centroid, normal = _plane_fit(points.tolist())
    return np.array(centroid), np.array(normal)


def _svd_plane(points: list) -> tuple[tuple, tuple]:
    array = np.array(points)
    centroid = array.mean(axis=0)
    _, singular, vt = np.linalg.svd(array - centroid)
    if singular[1] < 1e-9:
        raise ValueError('contact points are collinear: no contact plane')
    normal = vt[2] if vt[2][2] >= 0.0 else -vt[2]
    return tuple(centroid.tolist()), tuple(normal.tolist())


def _plane_fit(points: list) -> tuple[tuple, tuple]:
    """The plane of :func:`average_contact_plane` from finite (x, y, z) tuples.

    The normal is the eigenvector of the smallest eigenvalue lambda_3 of the scatter
    matrix C: lambda_3 by Newton on det(C - lambda I) from 0 (monotone: the roots are all
    >= 0), the vector as the largest cross product of two rows of C - lambda_3 I. This
    runs twice per fixed-point step of the direct model, where numpy's SVD on 12 numbers
    costs several times the arithmetic. When lambda_2 is close to 0 or to lambda_3 the
    plane is ill-conditioned and the SVD (:func:`_svd_plane`) decides instead.
    """
    cx = cy = cz = 0.0
    for x, y, z in points:
        cx, cy, cz = cx + x, cy + y, cz + z
    count = len(points)
    cx, cy, cz = cx / count, cy / count, cz / count
    sxx = sxy = sxz = syy = syz = szz = 0.0
    for x, y, z in points:
        x, y, z = x - cx, y - cy, z - cz
        sxx += x * x
        sxy += x * y
        sxz += x * z
        syy += y * y
        syz += y * z
        szz += z * z
    trace = sxx + syy + szz
    # Newton on det(C - lambda I) from 0, evaluated on the shifted matrix: its rounding is
    # then ~ eps |C| (lambda_1 - lambda)(lambda_2 - lambda), so lambda_3 is found to
    # ~ eps |C|, as a Rayleigh quotient would be, rather than ~ eps |C| lambda_1 / lambda_2
    # from the characteristic polynomial's coefficients.
    # Nearly collinear points (lambda_2 lambda_1 ~ sum of the principal minors below
    # ~ 1e-3 trace^2) are left to the SVD: there Newton would follow rounding noise.
    if not ((syy * szz - syz * syz) + (sxx * szz - sxz * sxz) + (sxx * syy - sxy * sxy) >
            1e-3 * trace * trace):
        return _svd_plane(points)
    lam = 0.0
    for _ in range(50):
        a, b, c = sxx - lam, syy - lam, szz - lam
        minor_x, minor_y, minor_z = b * c - syz * syz, a * c - sxz * sxz, a * b - sxy * sxy
        value = a * minor_x - sxy * (sxy * c - syz * sxz) + sxz * (sxy * syz - b * sxz)
        slope = minor_x + minor_y + minor_z  # -d/d lambda det(C - lambda I)
        if not slope > 0.0:
            break
        step = value / slope
        if not step > 1e-17 * trace:  # also stops on a rounding-negative det at lambda = 0
            break
        lam += step
    row_x, row_y, row_z = (sxx - lam, sxy, sxz), (sxy, syy - lam, syz), (sxz, syz, szz - lam)
    best, normal = -1.0, (0.0, 0.0, 1.0)
    for a, b in ((row_x, row_y), (row_x, row_z), (row_y, row_z)):
        v = (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
        size = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
        if size > best:
            best, normal = size, v
    # sqrt(best) ~ (lambda_1 - lambda_3)(lambda_2 - lambda_3) and the vector is off by
    # ~ eps trace / (lambda_2 - lambda_3): below a gap of 1e-2 trace the SVD is used.
    if not best > 1e-4 * trace ** 4:
        return _svd_plane(points)
    scale = 1.0 / math.sqrt(best) if normal[2] >= 0.0 else -1.0 / math.sqrt(best)
    return (cx, cy, cz), (normal[0] * scale, normal[1] * scale, normal[2] * scale)


def slope_angles(plane_normal, roll: float, pitch: float) -> tuple[float, float]:
    """(eta_s, theta_s) of the contact plane (sec. 4.3, Fig. 11).

    eta_s: the plane's largest slope angle. theta_s: angle, measured in the plane about
    its normal, from the up-slope direction to the platform's x_p axis projected on the
    plane (0: facing up the slope, pi/2: up-slope on the right). 0 on level ground.
    """
    nx, ny, nz = validate_normals(plane_normal)[0].tolist()
    return _slope_angles(nx, ny, nz, math.cos(roll), math.sin(roll), math.cos(pitch),
                         math.sin(pitch))


def _slope_angles(nx, ny, nz, cr, sr, cp, sp) -> tuple[float, float]:
    # world = R(roll, pitch) n and the heading x' = R x_p = (cp, 0, -sp) projected on the
    # plane; plain floats, numpy on 3-vectors costs more than the arithmetic.
    wx = cp * nx + sp * sr * ny + sp * cr * nz
    wy = cr * ny - sr * nz
    wz = -sp * nx + cp * sr * ny + cp * cr * nz
    eta = math.atan2(math.hypot(wx, wy), wz)
    along = cp * wx - sp * wz
    hx, hy, hz = cp - along * wx, -along * wy, -sp - along * wz
    ux, uy, uz = -wz * wx, -wz * wy, 1.0 - wz * wz
    if math.sqrt(ux * ux + uy * uy + uz * uz) < 1e-12 or \
            math.sqrt(hx * hx + hy * hy + hz * hz) < 1e-12:
        return eta, 0.0
    # N . (u x x')
    triple = (wx * (uy * hz - uz * hy) + wy * (uz * hx - ux * hz) + wz * (ux * hy - uy * hx))
    return eta, math.atan2(triple, ux * hx + uy * hy + uz * hz)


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
    plane's normal: a fixed point started from the gravity vertical R^T z_0, stopped when
    no component of the normal moves by more than tolerance; the estimate is the plane of
    the contact points of that normal.

    This runs on every joint_states message, so it works on Python floats per leg (as
    :mod:`.inverse_velocity` does): r_i (eq. 20), y_i, the rim points p_i = r_i - r m_i
    and the plane fit of :func:`average_contact_plane`, with the input checked once.
    """
    alpha, beta, gamma = _leg_lists(alpha, beta, gamma)
    roll, pitch = float(roll), float(pitch)
    if not math.isfinite(roll + pitch):
        raise ValueError(f'roll and pitch must be finite, got {roll!r}, {pitch!r}')
    if max_iterations < 1:
        raise ValueError(f'max_iterations must be >= 1, got {max_iterations}')
    l1, l2, radius = geometry.l1, geometry.l2, geometry.wheel_radius
    centres, axes = [], []
    for (hx, hy, hz), a, b, g in zip(geometry.hips.tolist(), alpha, beta, gamma,
                                     strict=True):
        sab, cab, sg = math.sin(a + b), math.cos(a + b), math.sin(g)
        centres.append((hx + (l1 * math.cos(a) + l2 * cab), hy,
                        hz + (l1 * math.sin(a) + l2 * sab)))
        axes.append((sg * sab, math.cos(g), -sg * cab))
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    normal = (-sp, cp * sr, cp * cr)
    for iterations in range(1, max_iterations + 1):  # noqa: B007
        _, new_normal = _plane_fit(_rim_points(centres, axes, normal, radius))
        moved = max(abs(new_normal[0] - normal[0]), abs(new_normal[1] - normal[1]),
                    abs(new_normal[2] - normal[2]))
        normal = new_normal
        if moved <= tolerance:
            break
    points = _rim_points(centres, axes, normal, radius)
    centroid, normal = _plane_fit(points)
    eta, theta = _slope_angles(*normal, cr, sr, cp, sp)
    offset = -(normal[0] * centroid[0] + normal[1] * centroid[1] + normal[2] * centroid[2])
    posture = np.array([roll, pitch, offset] + [centre[0] for centre in centres])
    return PostureEstimate(posture, np.array(points), np.array(centroid), np.array(normal),
                           eta, theta, np.array([normal] * 4), np.array(centres), iterations)


def _leg_lists(alpha, beta, gamma) -> tuple[list, list, list]:
    alpha = np.asarray(alpha, dtype=float)
    beta = np.asarray(beta, dtype=float)
    if alpha.shape != (4,) or beta.shape != (4,):
        raise ValueError(f'alpha and beta must have shape (4,), got {alpha.shape}, '
                         f'{beta.shape}')
    alpha, beta = alpha.tolist(), beta.tolist()
    # A sum is finite exactly when every term is.
    if not math.isfinite(sum(alpha) + sum(beta)):
        raise ValueError('alpha and beta must be finite')
    if gamma is None:
        return alpha, beta, [0.0] * 4
    array = np.asarray(gamma, dtype=float)
    if array.shape != (4,) or not math.isfinite(sum(array.tolist())):
        raise ValueError(f'gamma must be 4 finite angles, got {gamma!r}')
    return alpha, beta, array.tolist()


def _rim_points(centres, axes, normal, radius) -> list:
    """p_i = r_i - r m_i with m_i the normal projected on the wheel plane (contact.py)."""
    nx, ny, nz = normal
    points, flat = [], []
    for leg, ((cx, cy, cz), (yx, yy, yz)) in enumerate(zip(centres, axes, strict=True)):
        along = nx * yx + ny * yy + nz * yz
        mx, my, mz = nx - along * yx, ny - along * yy, nz - along * yz
        norm = math.sqrt(mx * mx + my * my + mz * mz)
        if norm < PARALLEL_TOLERANCE:
            flat.append(leg)
            continue
        mx, my, mz = mx / norm, my / norm, mz / norm
        points.append((cx - radius * mx, cy - radius * my, cz - radius * mz))
    if flat:
        raise ValueError(f'wheel axis parallel to the contact normal (wheel lying flat) on '
                         f'legs {flat}')
    return points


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
        # Keep rear legs near +pi (angles are not wrapped, docs/design.md, Conventions).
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


@dataclass(frozen=True, eq=False)
class UprightLegs:
    """:func:`upright_legs` of k postures: alpha, beta (k,4); normals (k,3), the ground
    normal in each posture's base_link; within (k,): reachable, upright and inside the
    joint limits (less ``joint_margin``)."""

    alpha: np.ndarray
    beta: np.ndarray
    normals: np.ndarray
    within: np.ndarray


def upright_legs(geometry, postures, ground_normal=None, joint_margin: float = 0.0
                 ) -> UprightLegs:
    """:func:`leg_angles_for_posture` with upright wheels (gamma = 0) for each row of
    ``postures`` (k, 7), in one numpy pass. With gamma = 0 the wheel axis is y_p, so the
    rim direction m_i is n projected on the x-z plane and m_i . n = |(n_x, n_z)|.
    ``joint_margin`` (rad) narrows every joint range on both sides for ``within``."""
    postures = np.asarray(postures, dtype=float).reshape(-1, 7)
    wx, wy, wz = Z_0 if ground_normal is None else validate_normals(ground_normal)[0]
    cr, sr = np.cos(postures[:, 0]), np.sin(postures[:, 0])
    cp, sp = np.cos(postures[:, 1]), np.sin(postures[:, 1])
    # n = R(roll, pitch)^T N, R of eq. 3 with zero yaw
    nx = cp * wx - sp * wz
    ny = sp * sr * wx + cr * wy + cp * sr * wz
    nz = sp * cr * wx - sr * wy + cp * cr * wz
    l1, l2, radius = geometry.l1, geometry.l2, geometry.wheel_radius
    hips, e = geometry.hips, postures[:, 3:]
    upright = np.abs(nz) >= 1e-9
    nz_safe = np.where(upright, nz, 1.0)
    dz = ((-postures[:, 2:3] - nx[:, None] * e - ny[:, None] * hips[:, 1]
           + radius * np.hypot(nx, nz_safe)[:, None]) / nz_safe[:, None])
    dx = e - hips[:, 0]
    cos_beta = (dx * dx + dz * dz - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    beta = np.sign(geometry.beta_nominal) * np.arccos(np.clip(cos_beta, -1.0, 1.0))
    alpha = np.arctan2(dz, dx) - np.arctan2(l2 * np.sin(beta), l1 + l2 * np.cos(beta))
    alpha += 2.0 * np.pi * np.round((geometry.alpha_nominal - alpha) / (2.0 * np.pi))
    m = joint_margin
    within = upright & np.all(
        (np.abs(cos_beta) <= 1.0) & (alpha >= geometry.alpha_min + m)
        & (alpha <= geometry.alpha_max - m) & (beta >= geometry.beta_min + m)
        & (beta <= geometry.beta_max - m), axis=1)
    return UprightLegs(alpha, beta, np.column_stack((nx, ny, nz)), within)


def legs_within_limits(geometry, postures, ground_normal=None) -> np.ndarray:
    """:func:`leg_angles_for_posture` ``.within_limits`` (upright wheels, gamma = 0) of each
    row of ``postures`` (k, 7) (:func:`upright_legs`): the search of
    :func:`reachable_posture` costs a few calls instead of thirty. One posture, the
    controller's check in every cycle, goes the same way on floats
    (:func:`_one_posture_within_limits`), where numpy calls on 4 legs cost more than the
    arithmetic."""
    postures = np.asarray(postures, dtype=float)
    if postures.shape == (7,) or postures.shape == (1, 7):
        normal = Z_0 if ground_normal is None else validate_normals(ground_normal)[0]
        return np.array([_one_posture_within_limits(geometry, postures.ravel().tolist(),
                                                    normal.tolist())])
    return upright_legs(geometry, postures, ground_normal).within


def _one_posture_within_limits(geometry, posture: list, ground: list) -> bool:
    """:func:`upright_legs` ``.within`` of one posture, on floats: the same operations in
    the same order, leg by leg."""
    roll, pitch, z_g = posture[:3]
    wx, wy, wz = ground
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    nx = cp * wx - sp * wz
    ny = sp * sr * wx + cr * wy + cp * sr * wz
    nz = sp * cr * wx - sr * wy + cp * cr * wz
    if abs(nz) < 1e-9:
        return False
    l1, l2, radius = geometry.l1, geometry.l2, geometry.wheel_radius
    rim = radius * math.hypot(nx, nz)
    legs = zip(geometry.hips.tolist(), posture[3:], geometry.alpha_nominal.tolist(),
               geometry.beta_nominal.tolist(), geometry.alpha_min.tolist(),
               geometry.alpha_max.tolist(), geometry.beta_min.tolist(),
               geometry.beta_max.tolist(), strict=True)
    for (hip_x, hip_y, _), e, alpha_n, beta_n, alpha_min, alpha_max, beta_min, beta_max in legs:
        dz = (-z_g - nx * e - ny * hip_y + rim) / nz
        dx = e - hip_x
        cos_beta = (dx * dx + dz * dz - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if abs(cos_beta) > 1.0:
            return False
        beta = math.copysign(1.0, beta_n) * math.acos(cos_beta)
        alpha = math.atan2(dz, dx) - math.atan2(l2 * math.sin(beta), l1 + l2 * math.cos(beta))
        alpha += 2.0 * math.pi * round((alpha_n - alpha) / (2.0 * math.pi))
        if not (alpha_min <= alpha <= alpha_max and beta_min <= beta <= beta_max):
            return False
    return True


def reachable_posture(geometry, posture, ground_normal=None, *, levels: int = 3,
                      samples: int = 32) -> np.ndarray:
    """Clip a posture to what the legs reach within their joint limits.

    If the requested posture is not reachable, returns the furthest point on the segment
    from the nominal posture towards it before the first one whose legs leave their
    limits, so the direction of the request is kept: ``levels`` grids of ``samples``
    steps, each within the step of the previous one where the limits were first left
    (32^3: 3e-5 of the segment). Where the nominal posture is out of reach itself (a
    steep slope: the level platform's legs leave their limits), no segment from it
    clips, and the request is returned as it is: the joint limits hold the legs on their
    way to it. (Returning the nominal posture there turned a slope posture read just past
    the limits, with inclinometer noise, into the unreachable level platform: a 22 deg
    step of the desired pitch.)
    """
    posture = _posture_vector(posture)
    if legs_within_limits(geometry, posture, ground_normal)[0]:
        return posture
    start = nominal_posture(geometry)
    if not legs_within_limits(geometry, start, ground_normal)[0]:
        return posture
    low, high = 0.0, 1.0
    for _ in range(levels):
        s = np.linspace(low, high, samples + 1)
        within = legs_within_limits(geometry, start + s[:, None] * (posture - start),
                                    ground_normal)
        first_out = int(np.argmin(within[1:])) + 1 if not within[1:].all() else samples
        low, high = s[first_out - 1], s[first_out]
    return start + low * (posture - start)
