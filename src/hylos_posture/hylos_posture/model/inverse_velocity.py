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
  nearest the branch reference (the last commanded gamma, else the current one) is
  taken; the wheel rate flips with it through t_i. Near 90 deg of crab both roots lie in
  the range, and a reversed root (the wheel rolling backwards) must be nearer by
  ``branch_hysteresis`` to be taken: a steady command never flips the wheels between
  branches, and from a reference midway (straight ahead, 90 deg crab asked) the forward
  root wins whatever the noise. The printed mu_i of eq. 33 is not used (docs/design.md,
  Conventions).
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
from .velocity import joint_jacobian, locomotion_matrix

# rad beyond the steering range within which locomotion steering clips rather than
# flips to the other root (a lateral slip of at most sin(0.25) of the wheel speed).
EDGE_MARGIN = 0.25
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


def _platform_twist(roll: float, pitch: float, xi: list) -> tuple:
    """v = R^T rho_dot and omega = T_phi phi_dot (eq. 2-5, yaw 0) as floats."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    rx, ry, rz, d_roll, d_pitch, d_yaw = xi[:6]
    v = (cp * rx - sp * rz, sp * sr * rx + cr * ry + cp * sr * rz,
         sp * cr * rx - sr * ry + cp * cr * rz)
    w = (d_roll - sp * d_yaw, cr * d_pitch + cp * sr * d_yaw, -sr * d_pitch + cp * cr * d_yaw)
    return v, w


def _solve_leg(leg: tuple, v: tuple, w: tuple, radius: float, exact: bool,
               options: tuple) -> tuple:
    """One leg: its 3x3 block of eq. 30 and its lateral row of eq. 26, in floats.

    The four leg problems are independent once xi_dot is given, and at this size python
    float arithmetic is far cheaper than numpy calls on (4,) arrays, which is what keeps
    a full solve within tens of microseconds. Returns (alpha_dot, beta_dot, omega,
    gamma, s_l, s_n error, J~ block entries, damped, evaluations, reachable).
    """
    (sab, cab, rx, ry, rz, dax, daz, dbx, dbz, nx, ny, nz, e_dot, s_n, current) = leg
    vx, vy, vz = v
    wx, wy, wz = w
    (damping2, threshold2, low, high, hold_speed, tolerance, max_evaluations,
     hysteresis, steer) = options[:9]
    steer_twist = options[9]
    current, reference = current
    # n in the steering basis e1 = y_p, e2 = a x y_p = (sab, 0, -cab), a = -(cab, 0, sab).
    n2 = nx * sab - nz * cab
    n3 = -(nx * cab + nz * sab)
    # Eq. 8 contact point of the paper's model: independent of gamma.
    paper_point = (rx - radius * nx, ry - radius * ny, rz - radius * nz)

    def evaluate(gamma):
        cg, sg = math.cos(gamma), math.sin(gamma)
        # Heading h = y x a = sin g e1 - cos g e2; |y x n| = hypot(n . h, n . a).
        nh = sg * ny - cg * n2
        dn = math.sqrt(nh * nh + n3 * n3)
        if dn < 1e-9:
            raise FloatingPointError('wheel axis parallel to the contact normal')
        hx, hz = -cg * sab, cg * cab
        if exact:
            # Rim contact p = r - r m, m = ((n . h) h + (n . a) a) / |y x n|.
            scale = radius / dn
            rmx, rmz = (nh * hx - n3 * cab) * scale, (nh * hz - n3 * sab) * scale
            px, py, pz = rx - rmx, ry - nh * sg * scale, rz - rmz
            # -y_p x (p - r) = r y_p x m: the contact point turns with link 2.
            tx, tz = rmz, -rmx
        else:
            px, py, pz = paper_point
            tx = tz = 0.0
        vpx = vx + wy * pz - wz * py
        vpy = vy + wz * px - wx * pz
        vpz = vz + wx * py - wy * px
        cax, caz, cbx, cbz = dax + tx, daz + tz, dbx + tx, dbz + tz
        # Rows n (contact) and e (half wheelbase) for (alpha_dot, beta_dot).
        k11, k12 = nx * cax + nz * caz, nx * cbx + nz * cbz
        b1 = s_n - (nx * vpx + ny * vpy + nz * vpz)
        det = k11 * dbx - k12 * dax
        det2 = det * det
        frob = k11 * k11 + k12 * k12 + dax * dax + dbx * dbx
        # sigma_min^2 = 2 det^2 / (frob + sqrt(frob^2 - 4 det^2)) >= det^2 / frob: the
        # square root is needed only near the threshold.
        small2 = threshold2 if det2 >= threshold2 * frob else \
            2.0 * det2 / (frob + math.sqrt(max(frob * frob - 4.0 * det2, 0.0)))
        if small2 < threshold2:
            # Damped least squares with lambda^2 = d^2 (1 - (sigma_min / threshold)^2).
            lam2 = damping2 * (1.0 - small2 / threshold2)
            g11, g22 = k11 * k11 + dax * dax + lam2, k12 * k12 + dbx * dbx + lam2
            g12 = k11 * k12 + dax * dbx
            q1, q2 = k11 * b1 + dax * e_dot, k12 * b1 + dbx * e_dot
            gdet = g11 * g22 - g12 * g12
            ad, bd, damped = (g22 * q1 - g12 * q2) / gdet, (g11 * q2 - g12 * q1) / gdet, True
        else:
            ad, bd, damped = (b1 * dbx - k12 * e_dot) / det, (k11 * e_dot - dax * b1) / det, False
        big_x, big_z = vpx + cax * ad + cbx * bd, vpz + caz * ad + cbz * bd
        # Lateral row: y(g) . (V - s_n n) = cos g (e1 . V') + sin g (e2 . V').
        e1v = vpy - s_n * ny
        e2v = sab * (big_x - s_n * nx) - cab * (big_z - s_n * nz)
        return (cg * e1v + sg * e2v, e1v, e2v, ad, bd, big_x, vpy, big_z, nh, dn, hx, hz, sg,
                cax, caz, cbx, cbz, k11, k12, damped)

    def branch(e1v, e2v):
        """Root of the lateral row with V frozen, in the steering range, nearest the
        reference; a reversed root (heading h = sin g e1 - cos g e2 against V) pays
        ``hysteresis``."""
        root = math.atan2(-e1v, e2v)
        best = cost = None
        for turn in (-2, -1, 0, 1, 2):
            candidate = root + turn * math.pi
            if not low <= candidate <= high:
                continue
            reversed_ = math.sin(candidate) * e1v - math.cos(candidate) * e2v < 0.0
            candidate_cost = abs(candidate - reference) + (hysteresis if reversed_ else 0.0)
            if best is None or candidate_cost < cost:
                best, cost = candidate, candidate_cost
        return (best, True) if best is not None else (min(max(root, low), high), False)

    if steer_twist is not None:
        # Locomotion steering: the heading of the point under the wheel's centre as the
        # commanded platform twist alone moves it; the legs' own motion (posture rates,
        # s_n) does not turn the wheel, and below hold_speed gamma is held.
        (svx, svy, svz), (swx, swy, swz), sideways, scrub = steer_twist
        previous = reference
        px, py, pz = paper_point
        e1v = svy + swz * px - swx * pz
        e2v = sab * (svx + swy * pz - swz * py) - cab * (svz + swx * py - swy * px)
        gamma, reachable = previous, True
        speed = math.hypot(e1v, e2v)
        if speed >= hold_speed:
            # A commanded sideways speed of the wheel along its axis y (= l_i) at the
            # previous angle: a small toe angle while it rolls.
            e1v += sideways * math.cos(previous)
            e2v += sideways * math.sin(previous)
            # The root nearest the previous command (a reversed one paying hysteresis,
            # as in branch), clipped to the range when it is within EDGE_MARGIN outside
            # it: a heading near +-pi/2 has both roots near the range ends, and flipping
            # between them swung the wheels lock to lock.
            root, gamma, cost = math.atan2(-e1v, e2v), None, math.inf
            for turn in (-2, -1, 0, 1, 2):
                candidate = root + turn * math.pi
                if not low - EDGE_MARGIN <= candidate <= high + EDGE_MARGIN:
                    continue
                reversed_ = math.sin(candidate) * e1v - math.cos(candidate) * e2v < 0.0
                candidate_cost = abs(candidate - previous) + (hysteresis if reversed_
                                                              else 0.0)
                if candidate_cost < cost:
                    gamma, cost = candidate, candidate_cost
            if gamma is None:
                gamma, reachable = branch(e1v, e2v)
            gamma = min(max(gamma, low), high)
            if scrub is not None:
                # |n x a| = sin(tilt); n . a = -n3.
                offset = radius * math.sqrt(max(1.0 - n3 * n3, 0.0))
                if offset > 1e-9:
                    step = scrub * speed / offset
                    gamma = min(max(gamma, previous - step), previous + step)
        state, evaluations = evaluate(gamma), 1
    else:
        gamma, state = current, evaluate(current)
        evaluations, reachable = 1, True
    if steer and steer_twist is None and math.hypot(state[1], state[2]) >= hold_speed and \
            abs(state[0]) > tolerance:
        previous, previous_state = gamma, state
        gamma, reachable = branch(state[1], state[2])
        state = evaluate(gamma)
        evaluations = 2
        while abs(state[0]) > tolerance and evaluations < max_evaluations:
            step_secant = gamma - previous
            slope = state[0] - previous_state[0]
            if abs(step_secant) < 0.1 and slope != 0.0:
                # Secant on the full lateral slip (u re-solved): superlinear.
                candidate = gamma - state[0] * step_secant / slope
                if not low <= candidate <= high:
                    candidate, reachable = branch(state[1], state[2])
            else:
                candidate, reachable = branch(state[1], state[2])
            previous, previous_state = gamma, state
            gamma, state = candidate, evaluate(candidate)
            evaluations += 1
        if abs(state[0]) > tolerance:
            # The fixed point does not contract (a leaning wheel at a low contact speed,
            # where V turns with gamma): bracket the roots over the range instead.
            gamma, state, reachable, spent = _bracketed_root(evaluate, low, high, reference,
                                                             tolerance)
            evaluations += spent
    (_, _, _, ad, bd, big_x, big_y, big_z, nh, dn, hx, hz, sg, cax, caz, cbx, cbz,
     k11, k12, damped) = state
    tx, ty, tz = (n3 * hx + nh * cab) / dn, n3 * sg / dn, (n3 * hz + nh * sab) / dn
    omega = (tx * big_x + ty * big_y + tz * big_z) / radius
    lx, ly, lz = ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx
    lateral = lx * big_x + ly * big_y + lz * big_z
    normal = nx * big_x + ny * big_y + nz * big_z - s_n
    high, low = _block_eigen_range(tx * cax + tz * caz, tx * cbx + tz * cbz, k11, k12,
                                   dax, dbx, radius)
    return ad, bd, omega, gamma, lateral, normal, high, low, damped, evaluations, reachable


def _bracketed_root(evaluate, low: float, high: float, current: float, tolerance: float,
                    samples: int = 36, refinements: int = 80) -> tuple:
    """Roots of the lateral row over the steering range by sign changes on a grid, each
    refined by the Illinois method; returns the root nearest the current gamma."""
    grid = [low + (high - low) * k / samples for k in range(samples + 1)]
    values = [evaluate(gamma) for gamma in grid]
    spent = len(grid)
    best = None
    for k in range(samples):
        (a, fa), (b, fb) = (grid[k], values[k][0]), (grid[k + 1], values[k + 1][0])
        if fa * fb > 0.0:
            continue
        state_a, state_b = values[k], values[k + 1]
        side = 0
        gamma, state = (a, state_a) if abs(fa) <= abs(fb) else (b, state_b)
        for _ in range(refinements):
            if abs(state[0]) <= tolerance or fa == fb:
                break
            gamma = (a * fb - b * fa) / (fb - fa)
            state = evaluate(gamma)
            spent += 1
            if state[0] * fb > 0.0:
                b, fb = gamma, state[0]
                if side == -1:
                    fa *= 0.5
                side = -1
            else:
                a, fa = gamma, state[0]
                if side == 1:
                    fb *= 0.5
                side = 1
        if best is None or abs(gamma - current) < abs(best[0] - current):
            best = (gamma, state)
    if best is None:
        gamma, state = min(zip(grid, values, strict=True), key=lambda item: abs(item[1][0]))
        return gamma, state, False, spent
    return best[0], best[1], True, spent


def _block_eigen_range(tca: float, tcb: float, k11: float, k12: float, dax: float,
                       dbx: float, radius: float) -> tuple[float, float]:
    """Largest and smallest eigenvalues of M^T M for the leg block of J~
    M = [[t.c_a, t.c_b, -r], [n.c_a, n.c_b, 0], [e_a, e_b, 0]] (closed form), so that
    cond(J~) = sqrt(max over legs / min over legs)."""
    a11 = tca * tca + k11 * k11 + dax * dax
    a22 = tcb * tcb + k12 * k12 + dbx * dbx
    a33 = radius * radius
    a12, a13, a23 = tca * tcb + k11 * k12 + dax * dbx, -radius * tca, -radius * tcb
    mean = (a11 + a22 + a33) / 3.0
    d11, d22, d33 = a11 - mean, a22 - mean, a33 - mean
    spread = math.sqrt((d11 * d11 + d22 * d22 + d33 * d33 +
                        2.0 * (a12 * a12 + a13 * a13 + a23 * a23)) / 6.0)
    if spread == 0.0:
        return mean, mean
    det = (d11 * (d22 * d33 - a23 * a23) - a12 * (a12 * d33 - a23 * a13) +
           a13 * (a12 * a23 - d22 * a13)) / (spread * spread * spread)
    angle = math.acos(min(1.0, max(-1.0, 0.5 * det))) / 3.0
    high = mean + 2.0 * spread * math.cos(angle)
    low = mean + 2.0 * spread * math.cos(angle + 2.0 * math.pi / 3.0)
    middle = 3.0 * mean - high - low
    if middle > 0.0:
        # det(M^T M) = (r det K)^2 gives the smallest eigenvalue without cancellation.
        low = (radius * (k11 * dbx - k12 * dax)) ** 2 / (high * middle)
    return high, low


_U_COLUMNS = (0, 1, 3, 4, 5, 7, 8, 9, 11, 12, 13, 15)
# rad: how much nearer the reference a reversed steering root must be to be taken. Larger
# than the steering noise and the step-to-step drift of a steady command's root, far
# below the pi between the two branches.
BRANCH_HYSTERESIS = 0.3


def solve_inverse_velocity(geometry, configuration: Configuration, xi_dot, *,
                           damping: float = 0.01, singular_threshold: float = 0.02,
                           exact: bool = True, hold_speed: float = 1e-4,
                           limit: bool = True, normal_slip=None, tangential_slip=None,
                           steering_xi_dot=None, lateral_slip=None, steer_scrub=None,
                           max_iterations: int = 12, tolerance: float = 1e-11,
                           branch_reference=None, branch_hysteresis: float = BRANCH_HYSTERESIS,
                           steer: bool = True) -> InverseVelocitySolution:
    """u = -(J~^-1 L~) xi_dot (eq. 31) and gamma from l_i . v_s = 0 (eq. 32).

    xi_dot (10,) = (rho_dot in the yaw-aligned world frame, phi_dot, e_dot).
    normal_slip (4,) is the commanded s_n (eq. 37), zero by default; tangential_slip
    (4,) a commanded s_t along t_i, taken off the rolling speed: omega = (t_i . V_i -
    s_t) / r (model.control.traction_correction). damping (m) is the
    largest damping of a leg block whose smallest singular value is below
    singular_threshold (m). hold_speed (m/s): below this in-plane contact speed the
    current gamma is held (tan gamma is 0/0 there). The gamma fixed point stops when the
    lateral slip is below tolerance (m/s); a leg still slipping after max_iterations
    evaluations falls back to bracketing the roots over the steering range.
    branch_reference (4,): the gamma each leg's steering branch is chosen near (the last
    command; None: the current gamma), branch_hysteresis (rad) what a reversed root
    must be nearer by (module docstring).
    steering_xi_dot (10,), when given, steers the wheels for that state velocity instead
    (the locomotion part of xi_dot: posture motion of the legs must not turn the wheels,
    DESIGN.md sec. 3): gamma_i heads the point under the wheel centre (eq. 8) along the
    velocity it gets from that platform twist, held below hold_speed; u is then solved for
    the whole xi_dot at that gamma, and the lateral slip of the leg motion is left in the
    residual; the branch reference (the last commanded angles) is what that rule holds
    and the root it stays nearest, so that a steering servo's lag cannot flip the
    choice. lateral_slip (4,): a sideways speed (m/s) along each wheel's axis added to
    the heading it steers for while it rolls (a toe angle). steer_scrub (s), when given,
    limits each wheel's change of gamma from the branch reference to steer_scrub times
    its contact speed over the distance r sin(tilt) of the contact point from the
    steering axis (tilt: the axis off the contact normal): steering about a tilted axis
    sweeps the contact sideways by that distance per radian, a slip the legs cannot take
    up (the solver passes its scrub ratio times the control period).
    steer False keeps every wheel at its current gamma (no steering_xi_dot): u solves
    eq. 31 at those angles, each wheel rolls at the component of its contact velocity
    along its heading, and the lateral row (eq. 32) is left unmet, its slip in the
    residual (a wheel that is still re-steering, model.locomotion).
    With limit, the whole xi_dot (and s_n) is scaled so that every |u| stays within the
    rate limits of the geometry. Raises ValueError only for wrong shapes; bad numbers or
    a degenerate wheel return u = 0, the current gamma, success False and a reason.
    """
    xi_dot = np.asarray(xi_dot, dtype=float)
    if xi_dot.shape != (10,):
        raise ValueError(f'xi_dot must have shape (10,), got {xi_dot.shape}')
    if normal_slip is None:
        slips = [0.0] * 4
    else:
        normal_slip = np.asarray(normal_slip, dtype=float)
        if normal_slip.shape != (4,):
            raise ValueError(f'normal_slip must have shape (4,), got {normal_slip.shape}')
        slips = normal_slip.tolist()
    if tangential_slip is None:
        spins = [0.0] * 4
    else:
        tangential_slip = np.asarray(tangential_slip, dtype=float)
        if tangential_slip.shape != (4,):
            raise ValueError(f'tangential_slip must have shape (4,), got '
                             f'{tangential_slip.shape}')
        spins = tangential_slip.tolist()
    xi = xi_dot.tolist()
    steering = []
    if steering_xi_dot is not None:
        if not steer:
            raise ValueError('steering_xi_dot steers the wheels: not with steer False')
        steering = np.asarray(steering_xi_dot, dtype=float)
        if steering.shape != (10,):
            raise ValueError(f'steering_xi_dot must have shape (10,), got {steering.shape}')
        steering = steering.tolist()
    # One sum is finite exactly when every term is (NaN and inf propagate).
    if not math.isfinite(sum(xi) + sum(slips) + sum(spins) + sum(steering)):
        return _failure(configuration, 'non-finite xi_dot, slips or steering_xi_dot')
    c = configuration
    v, w = _platform_twist(c.roll, c.pitch, xi)
    steer_twist = None
    if steering:
        steer_twist = _platform_twist(c.roll, c.pitch, steering)
        sideways = [0.0] * 4 if lateral_slip is None else \
            np.asarray(lateral_slip, float).reshape(4).tolist()
        if not math.isfinite(sum(sideways)):
            return _failure(configuration, 'non-finite lateral_slip')
    l1, l2, radius = geometry.l1, geometry.l2, geometry.wheel_radius
    options = (damping * damping, singular_threshold * singular_threshold,
               geometry.steer_min, geometry.steer_max, hold_speed, tolerance, max_iterations,
               branch_hysteresis, steer)
    references = (c.gamma if branch_reference is None else
                  np.asarray(branch_reference, dtype=float)).tolist()
    hips = geometry.hips.tolist()
    normals = c.normals.tolist()
    legs = []
    try:
        for i, (alpha, beta, current) in enumerate(zip(c.alpha.tolist(), c.beta.tolist(),
                                                       c.gamma.tolist(), strict=True)):
            if not math.isfinite(references[i]):
                raise FloatingPointError('non-finite branch reference')
            sa, ca = math.sin(alpha), math.cos(alpha)
            sab, cab = math.sin(alpha + beta), math.cos(alpha + beta)
            nx, ny, nz = normals[i]
            leg = (sab, cab, hips[i][0] + l1 * ca + l2 * cab, hips[i][1], l1 * sa + l2 * sab,
                   -(l1 * sa + l2 * sab), l1 * ca + l2 * cab, -l2 * sab, l2 * cab,
                   nx, ny, nz, xi[6 + i], slips[i], (current, references[i]))
            twist = None if steer_twist is None else (*steer_twist, sideways[i], steer_scrub)
            legs.append(_solve_leg(leg, v, w, radius, exact, (*options, twist)))
    except (FloatingPointError, ZeroDivisionError) as error:
        return _failure(c, str(error))
    u = []
    peak = residual = largest = 0.0
    smallest = math.inf
    leg_rate, wheel_rate = geometry.leg_rate, geometry.wheel_rate
    for (ad, bd, omega, _, lateral, normal, high, low, _, _, _), spin in zip(legs, spins,
                                                                            strict=True):
        omega -= spin / radius
        u += (ad, bd, omega)
        peak = max(peak, abs(ad) / leg_rate, abs(bd) / leg_rate, abs(omega) / wheel_rate)
        residual = max(residual, abs(lateral), abs(normal))
        largest, smallest = max(largest, high), min(smallest, low)
    if not math.isfinite(peak + residual):
        return _failure(c, 'non-finite joint rates')
    scale = 1.0
    if limit and peak > 1.0:
        scale = 1.0 / peak
        u = [rate * scale for rate in u]
        residual *= scale
    reasons = []
    if scale < 1.0:
        reasons.append(f'scaled by {scale:.3f} to the rate limits')
    if any(leg[8] for leg in legs):
        reasons.append('damped near a singular leg')
    if not all(leg[10] for leg in legs):
        reasons.append('steering angle outside the steering range')
    if residual > 1e3 * tolerance and steer_twist is None and steer:
        reasons.append(f'lateral slip {residual:.1e} m/s left: no exact steering angle')
    rates = [0.0] * 16
    for column, rate in zip(_U_COLUMNS, u, strict=True):
        rates[column] = rate
    return InverseVelocitySolution(
        u=np.array(u), gamma=np.array([leg[3] for leg in legs]), joint_rates=np.array(rates),
        residual=residual,
        condition_number=math.sqrt(largest / smallest) if smallest > 0.0 else math.inf,
        success=True, reason='; '.join(reasons) or 'ok', scale=scale,
        iterations=max(leg[9] for leg in legs))
