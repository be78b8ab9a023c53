"""The posture of the largest force-angle margin: the posture mode ``stability``
(docs/model.md, "The stability posture").

Beyond the paper, whose sec. 4.2 leaves the choice of pi_d open. On the current contact
plane (normal N in the yaw-aligned world frame), among the postures whose legs are inside
their joint limits less a margin, whose centre G stays at least ``min_clearance`` above
the plane and whose static contact forces (eq. 15, least norm) stay inside the friction
cone, this is the posture of the largest force-angle margin (Papadopoulos and Rey 1996,
:mod:`.stability`) of the weight over the four contact points, less a cost for each
coordinate moved away from the nominal posture pi_n (COST, rad of margin per range: a
move that gains less than that stays where the paper puts it). The attitude costs five
times more than the other coordinates: the margin hardly depends on it away from a cross
slope (0.4 deg more at 28 deg of pitch than level), and costing as much as z_g and the
e_i, that gain won on ground tilted by 3 deg: the platform pitched by 27 deg on rough
ground.

A posture is searched in five coordinates: roll and pitch about the platform parallel to
the plane, z_g between ``min_clearance`` and the nominal clearance, and
e = e_n + shift + spread sign_x (the support polygon moved fore and aft under G, and
lengthened). The gauge is fixed, so the lateral edges, the critical ones on level
ground, gain only from a lower G and from leaning into a cross slope. The search is a
grid of COARSE points per coordinate over the whole box, then a pattern search: the 3^5
points around the best one at half the step, until the step is below RESOLUTION of the
box; every grid is solved in one numpy pass (upright wheels,
:func:`.posture.upright_legs`). Warm-started from a previous result on a nearby plane,
only the last three steps run.
"""

import math
from dataclasses import dataclass

import numpy as np

from .kinematics import Configuration
from .posture import upright_legs
from .statics import contact_forces

COARSE = 5                 # points per coordinate of the first grid, over the whole box
RESOLUTION = 1.0 / 64.0    # last step, as a share of each coordinate's range
# rad of margin per coordinate (roll, pitch, z_g, shift, spread) moved across its whole
# range from pi_n.
COST = np.array([0.1, 0.1, 0.02, 0.02, 0.02])
# The support polygon, counter-clockwise seen from above: fl, rl, rr, fr.
POLYGON = (0, 2, 3, 1)


@dataclass(frozen=True)
class StabilityBounds:
    """The search box and the constraints (posture_controller parameters ``stability_*``).

    min_clearance (m): lowest z_g; max_tilt (rad): roll and pitch range about the
    platform parallel to the plane; max_shift, max_spread (m): ranges of the e_i moves;
    joint_margin (rad): distance kept from every joint limit; friction: mu, the largest
    |tangential| / normal force of a wheel.
    """

    min_clearance: float = 0.20
    max_tilt: float = 0.5
    max_shift: float = 0.1
    max_spread: float = 0.1
    joint_margin: float = 0.1
    friction: float = 0.8


@dataclass(frozen=True, eq=False)
class StabilityPosture:
    """posture (7,); margin (rad): its force-angle margin; coordinates (5,): where the
    search found it (the start of the next, warm-started search); candidates: how many
    postures were solved."""

    posture: np.ndarray
    margin: float
    coordinates: np.ndarray
    candidates: int


def parallel_attitude(ground_normal) -> tuple[float, float]:
    """(roll, pitch) of the platform parallel to the plane of world normal N: R^T N = z_p."""
    wx, wy, wz = (float(v) for v in ground_normal)
    return math.atan2(-wy, math.hypot(wx, wz)), math.atan2(wx, wz)


def support_points(geometry, legs) -> np.ndarray:
    """Contact points (k,4,3) in base_link of :func:`.posture.upright_legs`' legs: the rim
    point p_i = r_i - r m_i, m_i the normal projected on the wheel plane x-z."""
    a, ab = legs.alpha, legs.alpha + legs.beta
    nx, nz = legs.normals[:, 0:1], legs.normals[:, 2:3]
    norm = np.hypot(nx, nz)
    r = geometry.wheel_radius
    hips = geometry.hips
    x = hips[:, 0] + geometry.l1 * np.cos(a) + geometry.l2 * np.cos(ab) - r * nx / norm
    y = np.broadcast_to(hips[:, 1], a.shape)
    z = hips[:, 2] + geometry.l1 * np.sin(a) + geometry.l2 * np.sin(ab) - r * nz / norm
    return np.stack((x, y, z), axis=-1)


def centres_of_mass(geometry, alpha, beta) -> np.ndarray:
    """Whole-robot centre of mass (k,3) in base_link of legs (k,4) (model.statics
    .centre_of_mass, row by row)."""
    m1, m2, mw = geometry.mass_link1, geometry.mass_link2, geometry.mass_wheel
    first = (0.5 * m1 + m2 + mw) * geometry.l1
    second = (0.5 * m2 + mw) * geometry.l2
    hips = (m1 + m2 + mw) * geometry.hips.sum(axis=0)
    ab = alpha + beta
    x = hips[0] + first * np.cos(alpha).sum(axis=1) + second * np.cos(ab).sum(axis=1)
    z = hips[2] + first * np.sin(alpha).sum(axis=1) + second * np.sin(ab).sum(axis=1)
    return np.column_stack((x, np.full(len(x), hips[1]), z)) / geometry.total_mass


def weight_directions(roll, pitch) -> np.ndarray:
    """Unit gravity (k,3) in base_link: -R(roll, pitch)^T z_0 (eq. 3, yaw 0)."""
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    return np.column_stack((sp, -cp * sr, -cp * cr))


def force_angle_margins(points, com, force) -> np.ndarray:
    """Force-angle margin (k,) of :func:`.stability.force_angle_margin` over the quadrilateral
    fl, rl, rr, fr of points (k,4,3), for force (k,3) at com (k,3): the smallest signed
    angle between the force and the lever from the centre of mass to each edge, both
    perpendicular to the edge."""
    corners = points[:, POLYGON, :]
    ends = np.roll(corners, -1, axis=1)
    axes = ends - corners
    axes /= np.linalg.norm(axes, axis=2, keepdims=True)
    levers = corners - com[:, None, :]
    levers -= (levers * axes).sum(axis=2, keepdims=True) * axes
    pushed = force[:, None, :] - (axes * force[:, None, :]).sum(axis=2, keepdims=True) * axes
    levers /= np.linalg.norm(levers, axis=2, keepdims=True)
    pushed /= np.maximum(np.linalg.norm(pushed, axis=2, keepdims=True), 1e-300)
    angles = np.arccos(np.clip((levers * pushed).sum(axis=2), -1.0, 1.0))
    signs = np.where((np.cross(levers, pushed) * axes).sum(axis=2) >= 0.0, 1.0, -1.0)
    return (signs * angles).min(axis=1)


def quadrilateral_is_hull(points, force) -> np.ndarray:
    """(k,) whether fl, rl, rr, fr of points (k,4,3), seen along -force (k,3), is their
    convex hull counter-clockwise: where :func:`force_angle_margins` is
    :func:`.stability.force_angle_margin` (which takes the hull)."""
    corners = points[:, POLYGON, :]
    edges = np.roll(corners, -1, axis=1) - corners
    turns = (np.cross(edges, np.roll(edges, -1, axis=1)) * -force[:, None, :]).sum(axis=2)
    return np.all(turns > 1e-15 * np.linalg.norm(force, axis=1)[:, None], axis=1)


def friction_ratio(geometry, posture, alpha, beta, normal) -> float:
    """Largest |tangential| / normal static contact force (eq. 15, least norm) of a posture
    with upright wheels; inf when a wheel would pull."""
    configuration = Configuration(float(posture[0]), float(posture[1]), alpha, beta,
                                  np.zeros(4), normal)
    forces = contact_forces(geometry, configuration).forces
    if not np.all(forces[:, 2] > 0.0):
        return math.inf
    return float(np.max(np.hypot(forces[:, 0], forces[:, 1]) / forces[:, 2]))


class _Box:
    """The five search coordinates of the module docstring and their postures."""

    def __init__(self, geometry, nominal, ground, bounds: StabilityBounds):
        self.geometry, self.ground, self.bounds = geometry, ground, bounds
        self.nominal = np.asarray(nominal, dtype=float)
        roll, pitch = parallel_attitude(ground)
        self.attitude = np.array([roll, pitch])
        z_n = float(self.nominal[2])
        tilt = bounds.max_tilt
        self.low = np.array([-tilt, -tilt, min(bounds.min_clearance, z_n),
                             -bounds.max_shift, -bounds.max_spread])
        self.high = np.array([tilt, tilt, z_n, bounds.max_shift, bounds.max_spread])
        self.width = np.maximum(self.high - self.low, 1e-12)
        # pi_n in these coordinates: the level platform, the nominal polygon.
        self.reference = np.array([-roll, -pitch, z_n, 0.0, 0.0])
        self.sign_x = np.sign(self.nominal[3:])

    def postures(self, x: np.ndarray) -> np.ndarray:
        e = self.nominal[3:] + x[:, 3:4] + x[:, 4:5] * self.sign_x
        return np.column_stack((self.attitude + x[:, :2], x[:, 2], e))

    def scores(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, object]:
        """(score, margin, legs) of candidates x (k,5); -inf where the legs cannot."""
        postures = self.postures(x)
        legs = upright_legs(self.geometry, postures, self.ground, self.bounds.joint_margin)
        points = support_points(self.geometry, legs)
        com = centres_of_mass(self.geometry, legs.alpha, legs.beta)
        weight = weight_directions(postures[:, 0], postures[:, 1])
        with np.errstate(invalid='ignore', divide='ignore'):
            margin = force_angle_margins(points, com, weight)
        cost = (COST * np.abs(x - self.reference) / self.width).sum(axis=1)
        ok = legs.within & np.isfinite(margin)
        return np.where(ok, margin - cost, -np.inf), margin, legs


def _mesh(points: int) -> np.ndarray:
    """The (points^5, 5) grid of integer offsets about 0."""
    offsets = np.arange(points) - points // 2
    return np.stack(np.meshgrid(*([offsets] * 5), indexing='ij'), axis=-1).reshape(-1, 5)


def stability_posture(geometry, ground_normal, nominal, bounds: StabilityBounds = None,
                      start=None) -> StabilityPosture:
    """The posture of the module docstring on the plane of world normal ``ground_normal``
    (3,), the cost measured from ``nominal`` (pi_n, 7). ``start`` (5,): the coordinates
    of a previous search on a nearby plane; the search then begins at a fine step around
    them. Raises ValueError when no candidate meets the constraints."""
    bounds = StabilityBounds() if bounds is None else bounds
    ground = np.asarray(ground_normal, dtype=float)
    box = _Box(geometry, nominal, ground, bounds)
    step = box.width / (COARSE - 1)
    centre = 0.5 * (box.low + box.high)
    mesh = _mesh(COARSE)
    if start is not None:
        centre = np.clip(np.asarray(start, dtype=float), box.low, box.high)
        step, mesh = 4.0 * RESOLUTION * box.width, _mesh(3)
    candidates = 0
    best = None
    while True:
        x = np.clip(centre + mesh * step, box.low, box.high)
        if best is not None:
            x = np.vstack((best[None, :], x))
        score, margin, legs = box.scores(x)
        candidates += len(x)
        order = np.argsort(-score, kind='stable')
        chosen = None
        for index in order[:8]:
            if not np.isfinite(score[index]):
                break
            posture = box.postures(x[index:index + 1])[0]
            if friction_ratio(geometry, posture, legs.alpha[index], legs.beta[index],
                              legs.normals[index]) <= bounds.friction:
                chosen = index
                break
        if chosen is None:
            if best is None and start is not None:   # the plane moved too far: search all
                return stability_posture(geometry, ground, nominal, bounds)
            if best is None:
                raise ValueError('no posture within the joint limits, the clearance and the '
                                 'friction cone on this plane')
            break
        best, best_margin = x[chosen], float(margin[chosen])
        if np.all(step <= RESOLUTION * box.width):
            break
        centre, step, mesh = best, step / 2.0, _mesh(3)
    return StabilityPosture(box.postures(best[None, :])[0], best_margin, best, candidates)
