"""Control laws of the posture loop (sec. 4.4, eq. 36-37)."""

import math

import numpy as np

from .kinematics import leg_kinematics
from .statics import contact_forces, gravity_wrench, minimum_norm_forces

# The statically indeterminate ("twist", diagonal) load pattern of a rectangular stance,
# legs fl, fr, rl, rr: one diagonal pair loaded, the other unloaded.
RECTANGLE_TWIST = np.array([0.5, -0.5, -0.5, 0.5])
# The stance's diagonals, legs fl, fr, rl, rr.
DIAGONALS = ((0, 3), (1, 2))
# Each wheel's partner across the stance (its diagonal's other wheel), legs fl, fr, rl, rr.
PARTNERS = np.array([next(a + b - leg for a, b in DIAGONALS if leg in (a, b))
                     for leg in range(4)])


def _values(value, size: int, name: str) -> list[float]:
    """value as ``size`` finite Python floats (a scalar is repeated); ValueError if not."""
    if isinstance(value, np.ndarray) and value.shape == (size,) and value.dtype == float:
        values = value.tolist()   # the usual case, every cycle: no conversion
    elif np.ndim(value) == 0:
        values = [float(value)] * size
    else:
        array = np.asarray(value, dtype=float)
        if array.shape != (size,):
            raise ValueError(f'{name} must have shape ({size},), got {array.shape}')
        values = array.tolist()
    # One sum is finite exactly when every term is (NaN and inf propagate).
    if not math.isfinite(sum(values)):
        raise ValueError(f'{name} must be finite')
    return values


def _vector(value, size: int, name: str) -> np.ndarray:
    return np.array(_values(value, size, name))


def posture_rate(pi_d, pi, gains, rate_limits) -> np.ndarray:
    """pi_dot = K_pi (pi_d - pi) (eq. 36), K_pi diagonal, clipped per coordinate."""
    pi_d, pi = _values(pi_d, 7, 'pi_d'), _values(pi, 7, 'pi')
    gains, rate_limits = _values(gains, 7, 'gains'), _values(rate_limits, 7, 'rate_limits')
    if min(gains) < 0.0 or min(rate_limits) < 0.0:
        raise ValueError('gains and rate_limits must be non-negative')
    # Seven numbers: Python floats cost less than numpy's clip on them.
    return np.array([min(max(k * (d - p), -limit), limit)
                     for d, p, k, limit in zip(pi_d, pi, gains, rate_limits, strict=True)])


def reference_normal_forces(geometry, configuration, method: str = 'minimum_norm',
                            kinematics=None) -> np.ndarray:
    """f_0 (4,): the normal contact forces of the force balance (eq. 15) for the weight.
    ``kinematics``: the configuration's leg_kinematics when the caller has it already.
    The minimum-norm forces straight from their closed form (statics), without the
    balance's residual and base-frame forces that :func:`.statics.contact_forces` adds."""
    if method == 'minimum_norm':
        c = configuration
        kin = leg_kinematics(geometry, c) if kinematics is None else kinematics
        f = minimum_norm_forces(kin, c.roll, c.pitch, gravity_wrench(geometry, c))
        if f is not None:
            return f[2::3]
    return contact_forces(geometry, configuration, method=method,
                          kinematics=kinematics).normal_forces


def twist_mode(contact_points, normal) -> np.ndarray:
    """d (4,), unit, d[0] > 0: the pattern of normal loads that statics leaves free.

    Normal loads f along the plane normal balance the weight with three equations: their
    sum and their moments about the two in-plane axes, sum f_i = W, sum f_i x_i = M_y,
    sum f_i y_i = M_x (x_i, y_i the contact points in the plane). For a given posture these
    fix every load combination but one, the null vector d of [1; x; y]: loading one
    diagonal pair and unloading the other. For a rectangular stance, d = (1, -1, -1, 1)/2
    (RECTANGLE_TWIST) for fl, fr, rl, rr. Raises ValueError when the contact points are
    collinear (no unique d).
    """
    points = np.asarray(contact_points, dtype=float)
    n = np.asarray(normal, dtype=float)
    if points.shape != (4, 3) or n.shape != (3,) or not (
            np.isfinite(points).all() and np.isfinite(n).all()):
        raise ValueError('need 4 finite contact points (4, 3) and a finite normal (3,)')
    nx, ny, nz = n.tolist()
    length = math.sqrt(nx * nx + ny * ny + nz * nz)
    if length < 1e-9:
        raise ValueError('the normal must not be zero')
    nx, ny, nz = nx / length, ny / length, nz / length
    # In-plane axes t1 = n x (x_p or y_p) / |.|, t2 = n x t1; Python floats, as this runs
    # with the solver's reference forces.
    if abs(nx) < 0.9:
        ax, ay, az = 0.0, nz, -ny
    else:
        ax, ay, az = -nz, 0.0, nx
    size = math.sqrt(ax * ax + ay * ay + az * az)
    ax, ay, az = ax / size, ay / size, az / size
    bx, by, bz = ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax
    rows = points.tolist()
    cx, cy, cz = (sum(p[k] for p in rows) / 4.0 for k in range(3))
    planar = [((x - cx) * ax + (y - cy) * ay + (z - cz) * az,
               (x - cx) * bx + (y - cy) * by + (z - cz) * bz) for x, y, z in rows]
    # B = [1; x; y] (3x4) has B B^T = diag(4, S) with S the in-plane scatter (the centred
    # coordinates sum to 0), so its singular values are 2 and sqrt(eig S).
    sxx = sum(x * x for x, _ in planar)
    syy = sum(y * y for _, y in planar)
    sxy = sum(x * y for x, y in planar)
    mean, half = 0.5 * (sxx + syy), math.hypot(0.5 * (sxx - syy), sxy)
    high, low = max(4.0, mean + half), min(4.0, mean - half)
    if not math.sqrt(max(low, 0.0)) >= 1e-6 * max(math.sqrt(high), 1e-12):
        raise ValueError('contact points are collinear: the stance has no twist mode')
    # The null vector of B by its signed 3x3 minors, each twice the signed area of the
    # triangle of the other three points.
    d = []
    for k in range(4):
        (xa, ya), (xb, yb), (xc, yc) = (planar[j] for j in range(4) if j != k)
        area = (xb - xa) * (yc - ya) - (xc - xa) * (yb - ya)
        d.append(area if k % 2 == 0 else -area)
    scale = 1.0 / math.sqrt(sum(v * v for v in d))
    if not d[0] > 0.0:
        scale = -scale
    return np.array([v * scale for v in d])


def stance_twist_mode(geometry, configuration, kinematics=None) -> np.ndarray:
    """:func:`twist_mode` of the configuration's contact points on its first normal
    (``kinematics``: the configuration's leg_kinematics when the caller has it)."""
    kin = leg_kinematics(geometry, configuration) if kinematics is None else kinematics
    return twist_mode(kin.contact_points, configuration.normals[0])


def contact_force_correction(f_n, f_0, k_f, twist=None) -> np.ndarray:
    """s_n (4,) of eq. 37, m/s: the contact detachment velocity commanded from the load
    error. An overloaded wheel (f_n > f_0) gets s_n > 0, a velocity of its contact point
    out of the ground, which the inverse velocity solver turns into leg motion that
    unloads it.

    ``twist=None``: the paper's form s_n = K_f (f_n - f_0), K_f a scalar, (4,) diagonal or
    (4, 4). ``twist=d`` (:func:`twist_mode`): s_n = K_f d d^T (f_n - f_0), K_f a scalar,
    which acts on the statically indeterminate pattern only. Why the latter is the one to
    use: of the four load combinations, statics (eq. 15) fixes three for a given posture
    (the total, the front-rear and the left-right moments), so the legs change them only
    by changing the posture. The per-wheel form drives those too towards f_0, whose model
    errors (a tread that touches at its edge, link masses) then fight the posture
    controller. And on d itself its gain is that of the mode, four times what it is for
    one leg pushed alone (a single wheel moved by h changes the twist by h/2 and its own
    load by k h/4): a gain tuned per wheel ran the twist mode as a two-step limit cycle in
    simulation (one diagonal pair carried the whole load on a 30 deg slope). The gain to
    choose is from the twist loop: K_f x the twist stiffness x the control period well
    below 1 (docs/nodes.md measures it).
    """
    if twist is not None:
        # Python floats: the solver's form, every cycle, on 4-vectors.
        f_n, f_0, d = _values(f_n, 4, 'f_n'), _values(f_0, 4, 'f_0'), _values(twist, 4, 'twist')
        if abs(math.fsum(v * v for v in d) - 1.0) > 1e-9:
            raise ValueError('twist must be a unit vector')
        if np.ndim(k_f) != 0 or not float(k_f) >= 0.0 or not math.isfinite(float(k_f)):
            raise ValueError('k_f of the twist form must be a non-negative scalar')
        load = sum(v * (n - o) for v, n, o in zip(d, f_n, f_0, strict=True))
        return np.array([float(k_f) * v * load for v in d])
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


def lifted_wheels(f_n, f_0, load_fraction: float, previous=None, heights=None,
                  switch_height: float = 0.005) -> np.ndarray:
    """(4,) bool: the wheels that have left the ground or are leaving it, if any: those
    whose normal load f_n is below ``load_fraction`` of their static share f_0 (eq. 15).

    One wheel of each diagonal at most: with a wheel in the air the centre of mass sits
    near the diagonal of the other three, so the wheel opposite it unloads too (both read
    0 N) although it stands on the ground; pushing that one down would tip the platform
    about the diagonal onto the missing wheel. (Two wheels of one axle or one side, over
    a drop under both tracks, are both lifted.) The loads cannot tell diagonal partners
    apart, the wheels' heights can: ``heights`` (4,), m, each contact point along the
    vertical (model.control.wheel_heights). The platform tips about the loaded diagonal
    towards the missing wheel, so of two unloaded diagonal partners the lower one is in
    the air; without heights, the less loaded one relative to its share. The
    ``previous`` answer is kept while its wheel stays below the share, unless its partner
    is below too and lower by more than ``switch_height``: encoder and inclinometer noise
    move a wheel's height by a fraction of a millimetre, and where a step has raised one
    corner (a twist: both partners hang a few millimetres above their ground) each push
    moves the two heights by millimetres, so that a 2 mm threshold made the choice, and
    the leg's ramp, start again every few steps (step_up: unloaded up to 0.13 s, 0.09 s
    with 5 mm).
    """
    f_n, f_0 = _vector(f_n, 4, 'f_n'), _vector(f_0, 4, 'f_0')
    if not 0.0 <= load_fraction < 1.0:
        raise ValueError(f'load_fraction must be in [0, 1), got {load_fraction!r}')
    if heights is not None:
        heights = _values(heights, 4, 'heights')
    ratio = (f_n / np.maximum(f_0, 1e-9)).tolist()
    below = [r < load_fraction for r in ratio]
    before = [False] * 4 if previous is None else np.asarray(previous, dtype=bool).tolist()
    lifted = np.zeros(4, dtype=bool)
    for first, second in DIAGONALS:
        if not (below[first] or below[second]):
            continue
        if before[first] and below[first]:
            wheel, margin = first, switch_height
        elif before[second] and below[second]:
            wheel, margin = second, switch_height
        else:
            wheel = first if ratio[first] <= ratio[second] else second
            margin = 0.0
        partner = first + second - wheel
        if heights is not None and below[partner] and \
                heights[partner] < heights[wheel] - margin:
            wheel = partner
        lifted[wheel] = below[wheel]
    return lifted


def wheel_heights(configuration, kinematics) -> list[float]:
    """m, (4,): each contact point p_i along the vertical, from the base (R p_i, eq. 3):
    the attitude is the inclinometer's, the legs' the encoders'."""
    row = configuration.rotation[2].tolist()
    return [row[0] * x + row[1] * y + row[2] * z
            for x, y, z in kinematics.contact_points.tolist()]


def lifted_wheel_correction(lifted, speed: float) -> np.ndarray:
    """s_n (4,) of eq. 37 for the lifted wheels: -``speed`` (into the ground) on each.

    Eq. 37's intent is that a wheel whose load falls short of f_0 is pushed towards the
    ground by its leg. A wheel in the air has no load left to be proportional to: the
    linear law K_f (f_n - f_0), with K_f small enough for the twist loop on the ground
    (K_f c < 1, docs/nodes.md), drives a 0.12 m drop at 7e-4 m/s per N x 29 N = 2 cm/s,
    6 s, while the platform tips onto the diagonal of the other three. So a lifted wheel
    is driven at ``speed`` (the solver scales the whole xi_dot and s_n to the joint rate
    limits) until its load is back above the threshold, where the twist form takes over:
    a switch, not a gain, because the contact answers a leg velocity within one step (a
    proportional band narrow enough to be useful would have a loop gain of hundreds).
    """
    lifted = np.asarray(lifted, dtype=bool)
    if lifted.shape != (4,):
        raise ValueError(f'lifted must have shape (4,), got {lifted.shape}')
    if not (np.isfinite(speed) and speed >= 0.0):
        raise ValueError(f'speed must be finite and non-negative, got {speed!r}')
    return np.where(lifted, -float(speed), 0.0)


def grounded_clearance(contact_points, vertical, lifted) -> float:
    """m: the platform's height above the ground of the wheels not ``lifted``: on three,
    the distance from the base to the plane through their contact points
    (``contact_points`` (4, 3) in base_link, model.kinematics); on one or two, -mean of
    their heights along ``vertical`` (the unit vertical in base_link, R's third row:
    model.control.wheel_heights); NaN when every wheel is lifted.

    Along the vertical, three corners of a stance on a slope average to a height that
    depends on which one is left out (on the 30 deg of slope_45 the four span 0.33 m:
    0.29 m over fr, rl, rr, 0.21 m over fl, fr, rr), so the platform came down for one
    lifted corner and not for the next: one of the two causes of a stance spawned there
    rocking between two corners for 4.7 s (docs/nodes.md, "Lifted wheels"); on level
    ground both measures agree.
    """
    points = np.asarray(contact_points, dtype=float)
    up = np.asarray(lifted, dtype=bool)
    if points.shape != (4, 3) or not np.all(np.isfinite(points)):
        raise ValueError(f'contact_points must be finite with shape (4, 3), got {points!r}')
    if up.shape != (4,):
        raise ValueError(f'lifted must have shape (4,), got {up.shape}')
    grounded = points[~up]
    if len(grounded) == 3:
        normal = np.cross(grounded[1] - grounded[0], grounded[2] - grounded[0])
        return abs(float(normal @ grounded[0])) / float(np.linalg.norm(normal))
    if len(grounded) == 0:
        return math.nan
    return -float(np.mean(grounded @ _vector(vertical, 3, 'vertical')))


def lift_descent_speed(clearance: float, speed: float, floor: float,
                       deceleration: float) -> float:
    """m/s: how fast the platform comes down while a wheel is lifted, on the legs of the
    others, so that the wheel meets the ground at its own speed plus this one.

    A leg alone extends by the height of a drop at the joint rate limit (0.43 s for 2 r);
    with the platform coming down on the three others at the same rate, the wheel meets
    the ground in about half of it, before the platform tips far about the diagonal of
    the other three. The platform comes down from its ``clearance`` (model.control.
    grounded_clearance) at ``speed`` to ``floor`` at most, braking at ``deceleration``
    (the speed from which it stops there, sqrt(2 a d)); 0 when the clearance is unknown.
    """
    room = float(clearance) - float(floor)
    if not room > 0.0 or speed <= 0.0:
        return 0.0
    return min(float(speed), math.sqrt(2.0 * float(deceleration) * room))


def traction_correction(f_t, f_n, k_t) -> np.ndarray:
    """s_t (4,), m/s: the tangential slip commanded to share the traction in proportion
    to the normal loads, s_t = K_t (f_t - f_n sum(f_t) / sum(f_n)). The inverse velocity
    solver takes s_t off each wheel's rolling speed (omega = (t_i . V_i - s_t) / r), so a
    wheel that pushes more than its share turns a little slower and gives the rest back.

    Why: statics (eq. 15) fixes the sum of the traction forces but not how the wheels
    share it, and velocity-driven wheels on static friction keep the share they were
    loaded with. On a 30 deg slope the rear wheels, heavier at the start, went on
    pushing twice as hard as the front ones, which put 12 % of the weight more on them
    (the friction has a vertical component) after the posture had equalised the normal
    loads. Equal f_t / f_n also keeps every wheel equally far from sliding. The sum of
    f_t is left to statics: sum(s_t) is zero for equal normal loads.
    """
    f_t, f_n = _values(f_t, 4, 'f_t'), _values(f_n, 4, 'f_n')
    k_t = float(k_t)
    if not (math.isfinite(k_t) and k_t >= 0.0):
        raise ValueError('k_t must be finite and non-negative')
    # Python floats: the solver calls this twice per cycle on 4-vectors.
    total = sum(f_n)
    if total <= 0.0:
        return np.zeros(4)
    pushed = sum(f_t)
    return np.array([k_t * (t - n * pushed / total) for t, n in zip(f_t, f_n, strict=True)])
