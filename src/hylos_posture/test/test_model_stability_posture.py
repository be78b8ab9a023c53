"""The stability posture (model.stability_posture): its batch model against the one-posture
functions, and the search against random postures of the same box."""

import math

import numpy as np
import pytest
from hylos_description.geometry import load_default_geometry
from hylos_description.rotations import rotation_matrix
from hylos_posture.model.contact import contact_points
from hylos_posture.model.leg import wheel_axes, wheel_centres
from hylos_posture.model.posture import (
    leg_angles_for_posture,
    nominal_posture,
    slope_angles,
    slope_posture,
    upright_legs,
)
from hylos_posture.model.stability import force_angle_margin
from hylos_posture.model.stability_posture import (
    RESOLUTION,
    StabilityBounds,
    _Box,
    centres_of_mass,
    force_angle_margins,
    friction_ratio,
    parallel_attitude,
    quadrilateral_is_hull,
    stability_posture,
    support_points,
    weight_directions,
)
from hylos_posture.model.statics import centre_of_mass

GEOMETRY = load_default_geometry()
NOMINAL = nominal_posture(GEOMETRY)
LEVEL = np.array([0.0, 0.0, 1.0])
CROSS_20 = rotation_matrix(math.radians(20.0), 0.0) @ LEVEL     # uphill on the left
CLIMB_30 = rotation_matrix(0.0, math.radians(-30.0)) @ LEVEL    # uphill ahead
GROUNDS = {'level': LEVEL, 'cross_20': CROSS_20, 'climb_30': CLIMB_30}


def random_postures(ground, count=300, seed=3):
    rng = np.random.default_rng(seed)
    roll, pitch = parallel_attitude(ground)
    postures = NOMINAL + rng.normal(scale=[0.2, 0.2, 0.04, 0.05, 0.05, 0.05, 0.05],
                                    size=(count, 7))
    postures[:, :2] += [roll, pitch]
    return postures


@pytest.mark.parametrize('ground', GROUNDS.values(), ids=GROUNDS.keys())
def test_batch_legs_points_and_margins_are_the_one_posture_functions(ground):
    postures = random_postures(ground)
    legs = upright_legs(GEOMETRY, postures, ground)
    points = support_points(GEOMETRY, legs)
    com = centres_of_mass(GEOMETRY, legs.alpha, legs.beta)
    weight = weight_directions(postures[:, 0], postures[:, 1])
    margins = force_angle_margins(points, com, weight)
    checked = 0
    for k in np.flatnonzero(legs.within):
        one = leg_angles_for_posture(GEOMETRY, postures[k], ground)
        np.testing.assert_allclose([legs.alpha[k], legs.beta[k]], [one.alpha, one.beta],
                                   atol=1e-12)
        normal = rotation_matrix(*postures[k, :2]).T @ ground
        np.testing.assert_allclose(legs.normals[k], normal, atol=1e-15)
        exact = contact_points(GEOMETRY, wheel_centres(GEOMETRY, one.alpha, one.beta),
                               wheel_axes(one.alpha, one.beta, np.zeros(4)), normal)
        np.testing.assert_allclose(points[k], exact, atol=1e-12)
        np.testing.assert_allclose(com[k], centre_of_mass(GEOMETRY, one.alpha, one.beta),
                                   atol=1e-15)
        np.testing.assert_allclose(weight[k], -rotation_matrix(*postures[k, :2]).T @ LEVEL,
                                   atol=1e-15)
        # The quadrilateral fl, rl, rr, fr is the convex hull force_angle_margin finds.
        assert quadrilateral_is_hull(points[k:k + 1], weight[k:k + 1])[0]
        assert margins[k] == pytest.approx(
            force_angle_margin(exact, com[k], weight[k]).margin_rad, abs=1e-12)
        checked += 1
    assert checked >= 100


def test_a_quadrilateral_that_is_not_its_hull_is_told():
    square = np.array([[0.3, 0.2, 0.0], [0.3, -0.2, 0.0], [-0.3, 0.2, 0.0], [-0.3, -0.2, 0.0]])
    down = np.array([[0.0, 0.0, -1.0]])
    assert quadrilateral_is_hull(square[None], down)[0]
    inside = square.copy()
    inside[0] = [-0.2, 0.1, 0.0]          # fl inside the triangle of the other three
    crossed = square[[1, 0, 2, 3]]        # fl and fr swapped: the edges cross
    for points in (inside, crossed):
        assert not quadrilateral_is_hull(points[None], down)[0]
    assert not quadrilateral_is_hull(square[None], -down)[0]   # seen from below: clockwise


@pytest.mark.parametrize('ground', GROUNDS.values(), ids=GROUNDS.keys())
def test_parallel_attitude_puts_the_plane_under_the_platform(ground):
    roll, pitch = parallel_attitude(ground)
    np.testing.assert_allclose(rotation_matrix(roll, pitch).T @ ground, LEVEL, atol=1e-15)


def margin_of(posture, ground):
    legs = upright_legs(GEOMETRY, posture, ground)
    assert legs.within[0]
    points = support_points(GEOMETRY, legs)[0]
    com = centre_of_mass(GEOMETRY, legs.alpha[0], legs.beta[0])
    weight = -rotation_matrix(posture[0], posture[1]).T @ LEVEL
    return force_angle_margin(points, com, weight).margin_rad, legs


@pytest.mark.parametrize('ground', GROUNDS.values(), ids=GROUNDS.keys())
def test_the_stability_posture_meets_its_constraints_and_beats_nominal_and_slope(ground):
    bounds = StabilityBounds()
    found = stability_posture(GEOMETRY, ground, NOMINAL, bounds)
    margin, legs = margin_of(found.posture, ground)
    assert margin == pytest.approx(found.margin, abs=1e-12)
    assert found.posture[2] >= bounds.min_clearance - 1e-12
    assert upright_legs(GEOMETRY, found.posture, ground, bounds.joint_margin).within[0]
    assert friction_ratio(GEOMETRY, found.posture, legs.alpha[0], legs.beta[0],
                          legs.normals[0]) <= bounds.friction
    # pi_s on the same plane, the paper's choice for a slope (pi_n where it is reachable).
    others = [slope_posture(GEOMETRY, *slope_angles(ground, 0.0, 0.0))]
    if upright_legs(GEOMETRY, NOMINAL, ground).within[0]:
        others.append(NOMINAL)
    for other in others:
        assert found.margin >= margin_of(other, ground)[0] + math.radians(3.0)


@pytest.mark.parametrize('ground', GROUNDS.values(), ids=GROUNDS.keys())
def test_no_posture_of_the_box_scores_better_than_the_search_by_more_than_its_step(ground):
    """5000 random candidates of the search box: none beats the result by more than the
    score a last step can change (the search is not stuck in a corner of the grid)."""
    bounds = StabilityBounds()
    found = stability_posture(GEOMETRY, ground, NOMINAL, bounds)
    box = _Box(GEOMETRY, NOMINAL, ground, bounds)
    rng = np.random.default_rng(11)
    x = box.low + rng.random((5000, 5)) * (box.high - box.low)
    score, _, _ = box.scores(x)
    best, _, _ = box.scores(found.coordinates[None, :])
    assert np.isfinite(score).sum() >= 500
    assert np.max(score) <= best[0] + math.radians(0.5)


def test_the_stability_posture_lowers_the_platform_and_leans_into_a_cross_slope():
    level = stability_posture(GEOMETRY, LEVEL, NOMINAL)
    np.testing.assert_allclose(level.posture, [0, 0, 0.2, 0.31, 0.31, -0.31, -0.31],
                               atol=0.02)
    across = stability_posture(GEOMETRY, CROSS_20, NOMINAL)
    roll, _ = parallel_attitude(CROSS_20)
    # Past level (the slope posture's zero roll): the uphill side lower than level.
    assert roll > 0.0 and across.posture[0] < -0.05
    assert across.margin >= level.margin - math.radians(6.0)


@pytest.mark.parametrize('tilt', [(0.05, 0.03), (-0.04, 0.06), (0.02, -0.08), (0.05, 0.0)])
def test_a_gently_tilted_ground_keeps_the_platform_near_level(tilt):
    """Rough ground tilts the contact plane by a few degrees: the margin hardly depends on
    the attitude there, and the posture must not wander to the edge of the tilt range
    (with the attitude costing as much as the other coordinates it pitched by 22 to 28 deg
    on three of these planes, for 0.3 deg of margin)."""
    ground = rotation_matrix(*tilt) @ LEVEL
    found = stability_posture(GEOMETRY, ground, NOMINAL)
    roll, pitch = parallel_attitude(ground)
    for value, parallel in zip(found.posture[:2], (roll, pitch), strict=True):
        # Between level and parallel to the ground, or at most 2 deg beyond either.
        low, high = sorted((0.0, parallel))
        assert low - math.radians(2.0) <= value <= high + math.radians(2.0)
    assert found.margin >= stability_posture(GEOMETRY, LEVEL, NOMINAL).margin - \
        math.radians(1.0)


def test_a_warm_start_on_the_same_plane_finds_the_same_posture_at_a_fraction_of_the_cost():
    cold = stability_posture(GEOMETRY, CROSS_20, NOMINAL)
    warm = stability_posture(GEOMETRY, CROSS_20, NOMINAL, start=cold.coordinates)
    box = _Box(GEOMETRY, NOMINAL, CROSS_20, StabilityBounds())
    assert np.all(np.abs(warm.coordinates - cold.coordinates) <= 4 * RESOLUTION * box.width)
    assert warm.margin >= cold.margin - 1e-9
    assert warm.candidates * 3 <= cold.candidates


def test_no_posture_in_a_friction_cone_narrower_than_the_slope_is_an_error():
    with pytest.raises(ValueError, match='friction cone'):
        stability_posture(GEOMETRY, CROSS_20, NOMINAL, StabilityBounds(friction=0.2))
