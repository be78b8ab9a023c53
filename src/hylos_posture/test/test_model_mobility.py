"""Mobility indices of Fig. 7 (eq. 23-24) and the force-angle stability measure."""

import numpy as np
import pytest
from hylos_description.geometry import load_default_geometry
from hylos_description.rotations import rotation_matrix
from hylos_posture.model.kinematics import Configuration, leg_kinematics
from hylos_posture.model.leg import steering_axes
from hylos_posture.model.mobility import (
    fig7_cases,
    gruebler_index,
    mobility_of,
    real_mobility_index,
)
from hylos_posture.model.stability import force_angle_margin
from hylos_posture.model.statics import centre_of_mass

GEOMETRY = load_default_geometry()
CASES = fig7_cases(GEOMETRY)


def test_gruebler_index_is_ten():
    assert gruebler_index() == 10
    assert gruebler_index(legs=6) == 12


@pytest.mark.parametrize('case', CASES, ids=[case.name for case in CASES])
def test_fig7_mobility_table(case):
    assert mobility_of(GEOMETRY, case.configuration) == case.expected
    axes = steering_axes(case.configuration.alpha, case.configuration.beta)
    collinear = np.sum(np.abs(np.einsum('ij,ij->i', axes, case.configuration.normals) - 1.0)
                       < 1e-9)
    assert collinear == case.collinear_axes


def test_general_is_ten_and_collinear_is_higher():
    values = {case.collinear_axes: mobility_of(GEOMETRY, case.configuration)
              for case in CASES if 'steered' not in case.name}
    assert values[0] == 10
    assert values[4] > 10 and values[3] > 10


def test_real_index_counts_rank():
    assert real_mobility_index(np.zeros((12, 22))) == 22
    assert real_mobility_index(np.eye(12, 22)) == 10
    with pytest.raises(ValueError):
        real_mobility_index(np.full((2, 2), np.nan))


SQUARE = np.array([[1.0, 1.0, 0.0], [-1.0, 1.0, 0.0], [-1.0, -1.0, 0.0], [1.0, -1.0, 0.0]])
DOWN = np.array([0.0, 0.0, -10.0])


def test_force_angle_on_a_square():
    result = force_angle_margin(SQUARE, np.array([0.0, 0.0, 1.0]), DOWN)
    np.testing.assert_allclose(result.per_edge, np.pi / 4)
    # d: from the tipping axis to the line of the force, here 1 m horizontally.
    assert result.measure == pytest.approx(np.pi / 4 * 1.0 * 10.0)
    shuffled = force_angle_margin(SQUARE[[2, 0, 3, 1]], np.array([0.0, 0.0, 1.0]), DOWN)
    assert shuffled.margin_rad == pytest.approx(np.pi / 4)


def test_force_angle_tipping_edge_and_sign():
    near = force_angle_margin(SQUARE, np.array([0.5, 0.0, 1.0]), DOWN)
    assert near.margin_rad == pytest.approx(np.arctan(0.5))
    start, end = near.edges[near.tipping_edge]
    assert SQUARE[start, 0] == SQUARE[end, 0] == 1.0  # the x = +1 edge
    outside = force_angle_margin(SQUARE, np.array([1.5, 0.0, 1.0]), DOWN)
    assert outside.margin_rad == pytest.approx(-np.arctan(0.5))
    pushed = force_angle_margin(SQUARE, np.array([0.0, 0.0, 1.0]), DOWN + [5.0, 0.0, 0.0])
    assert pushed.margin_rad == pytest.approx(np.pi / 4 - np.arctan(0.5))


def test_rover_margin_at_nominal_and_tilted():
    c = Configuration.nominal(GEOMETRY)
    points = leg_kinematics(GEOMETRY, c).contact_points
    com = centre_of_mass(GEOMETRY, c.alpha, c.beta)
    level = force_angle_margin(points, com, DOWN)
    height = com[2] - points[0, 2]
    assert level.margin_rad == pytest.approx(np.arctan(0.15 / height))
    # Gravity seen from a platform rolled 0.3 rad (the same rover on a cross slope).
    tilted = force_angle_margin(points, com, rotation_matrix(0.3, 0.0).T @ DOWN)
    assert tilted.margin_rad == pytest.approx(np.arctan(0.15 / height) - 0.3)


def test_force_angle_bad_input():
    with pytest.raises(ValueError, match='zero'):
        force_angle_margin(SQUARE, np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match='collinear'):
        force_angle_margin(np.outer(np.arange(4.0), [1.0, 0.0, 0.0]), np.zeros(3), DOWN)
    with pytest.raises(ValueError, match='shape'):
        force_angle_margin(SQUARE[:2], np.zeros(3), DOWN)
