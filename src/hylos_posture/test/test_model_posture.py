"""Posture model: contact plane, direct kinematics, slope angles, slope posture (sec. 4)."""

import time

import numpy as np
import pytest
from hylos_description.geometry import load_default_geometry
from hylos_description.rotations import rotation_matrix
from hylos_posture.model.contact import contact_points, wheel_plane_normals
from hylos_posture.model.kinematics import Configuration
from hylos_posture.model.leg import wheel_axes, wheel_centres
from hylos_posture.model.posture import (
    average_contact_plane,
    direct_kinematics,
    leg_angles_for_posture,
    legs_within_limits,
    longitudinal_slope,
    nominal_posture,
    printed_slope_posture,
    reachable_posture,
    slope_angles,
    slope_configuration,
    slope_ground_normal,
    slope_posture,
)
from hylos_posture.model.state_velocity import state_velocity
from hylos_posture.model.statics import contact_forces, vertical_load_spread

GEOMETRY = load_default_geometry()
ETA = np.radians(30.0)


def test_average_contact_plane_is_total_least_squares():
    rng = np.random.default_rng(0)
    normal = np.array([0.2, -0.1, 1.0])
    normal /= np.linalg.norm(normal)
    basis = np.linalg.svd(normal[None, :])[2][1:]
    coordinates = rng.normal(size=(4, 2))
    points = coordinates @ basis + np.array([0.1, 0.2, -0.3])
    # Residuals orthogonal to every affine function of the in-plane coordinates: the
    # orthogonal-residual fit must return the plane itself.
    affine = np.column_stack((np.ones(4), coordinates))
    noise = 1e-3 * np.linalg.svd(affine.T)[2][-1]
    centroid, fitted = average_contact_plane(points + noise[:, None] * normal)
    np.testing.assert_allclose(fitted, normal, atol=1e-12)
    np.testing.assert_allclose(centroid, points.mean(axis=0), atol=1e-12)
    _, flipped = average_contact_plane(points[::-1])
    assert flipped[2] > 0.0
    with pytest.raises(ValueError, match='collinear'):
        average_contact_plane(np.outer(np.arange(4.0), [1.0, 0.0, 0.0]))


def test_nominal_posture_of_default_geometry():
    np.testing.assert_allclose(nominal_posture(GEOMETRY),
                               [0, 0, 0.26, 0.31, 0.31, -0.31, -0.31], atol=1e-12)


@pytest.mark.parametrize('roll, pitch', [(0.0, 0.0), (0.15, -0.1), (-0.2, 0.25)])
def test_direct_kinematics_inverts_leg_angles_for_posture(roll, pitch):
    posture = np.array([roll, pitch, 0.24, 0.28, 0.33, -0.3, -0.27])
    legs = leg_angles_for_posture(GEOMETRY, posture)
    assert legs.reachable
    estimate = direct_kinematics(GEOMETRY, roll, pitch, legs.alpha, legs.beta)
    np.testing.assert_allclose(estimate.posture, posture, atol=1e-10)
    np.testing.assert_allclose(estimate.plane_normal, rotation_matrix(roll, pitch).T[:, 2],
                               atol=1e-10)
    assert estimate.eta_s == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize('theta', np.radians([0.0, 45.0, 90.0, -120.0]))
def test_slope_angles_round_trip_and_eq34(theta):
    posture = slope_posture(GEOMETRY, np.radians(15.0), theta)
    c = slope_configuration(GEOMETRY, posture, np.radians(15.0), theta)
    estimate = direct_kinematics(GEOMETRY, c.roll, c.pitch, c.alpha, c.beta)
    assert estimate.eta_s == pytest.approx(np.radians(15.0), abs=1e-9)
    assert estimate.theta_s == pytest.approx(theta, abs=1e-9)
    eta, theta_s = slope_angles(estimate.plane_normal, c.roll, c.pitch)
    assert -c.pitch == pytest.approx(longitudinal_slope(eta, theta_s), abs=1e-9)
    assert longitudinal_slope(np.radians(30), 0.0) == pytest.approx(np.radians(30))


@pytest.mark.parametrize('theta_deg', [0.0, 45.0, 90.0, 180.0, -45.0])
def test_slope_posture_gives_equal_vertical_loads(theta_deg):
    theta = np.radians(theta_deg)
    posture = slope_posture(GEOMETRY, ETA, theta)
    assert posture[0] == 0.0
    assert posture[1] == pytest.approx(-longitudinal_slope(ETA, theta))
    shift = posture[3:] - nominal_posture(GEOMETRY)[3:]
    np.testing.assert_allclose(shift, shift[0], atol=1e-15)  # all four e move together
    c = slope_configuration(GEOMETRY, posture, ETA, theta)
    forces = contact_forces(GEOMETRY, c)
    assert forces.residual < 1e-9
    assert vertical_load_spread(forces.vertical_loads) < 1e-6
    np.testing.assert_allclose(forces.vertical_loads, GEOMETRY.total_mass * 9.81 / 4,
                               rtol=1e-6)
    legs = leg_angles_for_posture(GEOMETRY, posture, (c.rotation @ c.normals.T).T[0])
    assert legs.within_limits


@pytest.mark.parametrize('theta_deg', [0.0, 45.0])
def test_nominal_wheelbases_and_printed_eq35_do_not_equalise_loads(theta_deg):
    theta = np.radians(theta_deg)
    posture = slope_posture(GEOMETRY, ETA, theta)
    nominal_on_slope = np.concatenate((posture[:3], nominal_posture(GEOMETRY)[3:]))
    printed = printed_slope_posture(GEOMETRY, ETA, theta, z_g=posture[2])
    for other in (nominal_on_slope, printed):
        c = slope_configuration(GEOMETRY, other, ETA, theta)
        assert vertical_load_spread(contact_forces(GEOMETRY, c).vertical_loads) > 0.3


def test_level_nominal_posture_on_a_gentle_slope_is_unequal():
    eta = np.radians(10.0)
    nominal = nominal_posture(GEOMETRY)
    c = slope_configuration(GEOMETRY, nominal, eta, 0.0)
    assert vertical_load_spread(contact_forces(GEOMETRY, c).vertical_loads) > 0.05
    c = slope_configuration(GEOMETRY, slope_posture(GEOMETRY, eta, 0.0), eta, 0.0)
    assert vertical_load_spread(contact_forces(GEOMETRY, c).vertical_loads) < 1e-6


def test_slope_posture_on_level_ground_is_nominal():
    np.testing.assert_allclose(slope_posture(GEOMETRY, 0.0, 0.3), nominal_posture(GEOMETRY),
                               atol=1e-12)


def test_reachable_posture_clips_towards_nominal():
    nominal = nominal_posture(GEOMETRY)
    fine = nominal + np.array([0.05, 0.0, -0.02, 0.01, 0.0, 0.0, -0.01])
    np.testing.assert_array_equal(reachable_posture(GEOMETRY, fine), fine)
    far = nominal + np.array([0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0])
    clipped = reachable_posture(GEOMETRY, far)
    assert nominal[2] < clipped[2] < far[2]
    assert leg_angles_for_posture(GEOMETRY, clipped).within_limits
    np.testing.assert_allclose(clipped[[0, 1, 3, 4, 5, 6]], nominal[[0, 1, 3, 4, 5, 6]])


def test_reachable_posture_where_the_nominal_is_out_of_reach_keeps_the_request():
    """On a 30 deg slope the level nominal posture is out of reach, so no segment from it
    clips: a request just past the limits (pi_s of a slope read with inclinometer noise)
    stays the request, it does not turn into that level platform (a 22 deg pitch step)."""
    eta, theta = np.radians(30.0), np.radians(45.0)
    pi_s = slope_posture(GEOMETRY, eta, theta)
    ground = rotation_matrix(0.0, pi_s[1]) @ slope_ground_normal(eta, theta)
    assert legs_within_limits(GEOMETRY, pi_s, ground)[0]
    assert not legs_within_limits(GEOMETRY, nominal_posture(GEOMETRY), ground)[0]
    request = pi_s + np.array([0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    assert not legs_within_limits(GEOMETRY, request, ground)[0]
    np.testing.assert_array_equal(reachable_posture(GEOMETRY, request, ground), request)
    np.testing.assert_array_equal(reachable_posture(GEOMETRY, pi_s, ground), pi_s)


def test_legs_within_limits_is_the_leg_solution_of_each_posture():
    rng = np.random.default_rng(5)
    nominal = nominal_posture(GEOMETRY)
    postures = nominal + rng.normal(scale=[0.3, 0.3, 0.08, 0.08, 0.08, 0.08, 0.08],
                                    size=(400, 7))
    for ground in (None, rotation_matrix(0.2, -0.3) @ np.array([0.0, 0.0, 1.0])):
        batch = legs_within_limits(GEOMETRY, postures, ground)
        one_by_one = [leg_angles_for_posture(GEOMETRY, p, ground).within_limits
                      for p in postures]
        np.testing.assert_array_equal(batch, one_by_one)
        # One posture at a time: the float path of the controller's check.
        single = [legs_within_limits(GEOMETRY, p, ground)[0] for p in postures]
        np.testing.assert_array_equal(single, one_by_one)
        assert 0.2 < batch.mean() < 0.9     # both kinds are exercised


def test_reachable_posture_of_an_unreachable_request_is_cheap_and_on_the_boundary():
    """Issue 11 item 10: a new, unreachable posture_setpoint cost 32 leg solves."""
    nominal = nominal_posture(GEOMETRY)
    far = nominal + np.array([0.8, -0.5, 0.2, 0.1, 0.0, -0.1, 0.0])
    start = time.process_time()
    for _ in range(20):
        clipped = reachable_posture(GEOMETRY, far)
    cpu = (time.process_time() - start) / 20
    assert leg_angles_for_posture(GEOMETRY, clipped).within_limits
    beyond = clipped + 1e-4 * (far - nominal)
    assert not leg_angles_for_posture(GEOMETRY, beyond).within_limits
    assert cpu < 2e-3, cpu

def test_state_velocity_follows_the_plane_and_moves_g_along_its_normal():
    c = Configuration.make(0.1, -0.2, geometry=GEOMETRY)
    normal = rotation_matrix(0.1, -0.2).T @ np.array([np.sin(0.3), 0.0, np.cos(0.3)])
    rate = np.array([0.05, -0.02, 0.03, 0.01, 0.02, 0.03, 0.04])
    xi_dot = state_velocity(c, normal, [0.1, 0.05], 0.2, rate)
    world = rotation_matrix(0.1, -0.2) @ normal
    np.testing.assert_allclose(xi_dot[:2] - rate[2] * world[:2], [0.1, 0.05])
    assert world @ xi_dot[:3] == pytest.approx(0.03)
    np.testing.assert_allclose(xi_dot[3:6], [0.05, -0.02, 0.2])
    np.testing.assert_allclose(xi_dot[6:], rate[3:])
    with pytest.raises(ValueError, match='unit'):
        state_velocity(c, 2 * normal, [0, 0], 0.0, rate)


def _reference_plane(points):
    centroid = points.mean(axis=0)
    normal = np.linalg.svd(points - centroid)[2][2]
    return centroid, (normal if normal[2] >= 0.0 else -normal)


def _reference_direct_kinematics(roll, pitch, alpha, beta, gamma):
    """The direct model written with numpy and the SVD plane, as it was before the
    float fast path: the fast path must reproduce it."""
    centres = wheel_centres(GEOMETRY, alpha, beta)
    axes = wheel_axes(alpha, beta, gamma)
    rotation = rotation_matrix(roll, pitch)
    normal = rotation.T[:, 2]
    for iterations in range(1, 21):  # noqa: B007
        points = centres - GEOMETRY.wheel_radius * wheel_plane_normals(axes, normal)
        new_normal = _reference_plane(points)[1]
        moved = np.max(np.abs(new_normal - normal))
        normal = new_normal
        if moved <= 1e-10:
            break
    points = contact_points(GEOMETRY, centres, axes, normal)
    centroid, normal = _reference_plane(points)
    world = rotation @ normal
    eta = np.arctan2(np.hypot(world[0], world[1]), world[2])
    heading = rotation[:, 0] - (rotation[:, 0] @ world) * world
    uphill = np.array([0.0, 0.0, 1.0]) - world[2] * world
    theta = np.arctan2(world @ np.cross(uphill, heading), uphill @ heading)
    posture = np.concatenate(([roll, pitch, -normal @ centroid], centres[:, 0]))
    return posture, points, centroid, normal, eta, theta, iterations


def test_direct_kinematics_fast_path_equals_the_reference():
    rng = np.random.default_rng(7)
    for _ in range(300):
        roll, pitch = rng.uniform(-0.5, 0.5, size=2)
        alpha = np.array(GEOMETRY.alpha_nominal) + rng.uniform(-0.4, 0.4, size=4)
        beta = np.array(GEOMETRY.beta_nominal) + rng.uniform(-0.4, 0.4, size=4)
        gamma = rng.uniform(-0.8, 0.8, size=4) * rng.integers(0, 2)
        estimate = direct_kinematics(GEOMETRY, roll, pitch, alpha, beta, gamma)
        posture, points, centroid, normal, eta, theta, iterations = (
            _reference_direct_kinematics(roll, pitch, alpha, beta, gamma))
        np.testing.assert_allclose(estimate.posture, posture, rtol=0, atol=1e-12)
        np.testing.assert_allclose(estimate.contact_points, points, rtol=0, atol=1e-12)
        np.testing.assert_allclose(estimate.plane_centroid, centroid, rtol=0, atol=1e-12)
        np.testing.assert_allclose(estimate.plane_normal, normal, rtol=0, atol=1e-12)
        np.testing.assert_allclose(estimate.normals, np.tile(normal, (4, 1)), rtol=0,
                                   atol=1e-12)
        np.testing.assert_allclose(estimate.centres, wheel_centres(GEOMETRY, alpha, beta),
                                   rtol=0, atol=1e-12)
        assert estimate.eta_s == pytest.approx(eta, abs=1e-12)
        assert estimate.theta_s == pytest.approx(theta, abs=1e-12)
        assert estimate.iterations == iterations


def test_average_contact_plane_equals_the_svd_fit():
    rng = np.random.default_rng(3)
    for spread in (1.0, 0.1, 1e-2, 1e-3, 1e-6):
        for _ in range(100):
            # Points around a line: the smaller the spread, the closer lambda_2 to 0 (the
            # SVD branch); 3-d noise also brings lambda_2 close to lambda_3.
            count = rng.integers(3, 7)
            line = rng.normal(size=3) * rng.normal(size=count)[:, None]
            points = line + spread * rng.normal(size=(count, 3)) + rng.normal(size=3)
            centroid, normal = average_contact_plane(points)
            expected_centroid, expected_normal = _reference_plane(points)
            np.testing.assert_allclose(centroid, expected_centroid, rtol=0, atol=1e-12)
            np.testing.assert_allclose(normal, expected_normal, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match='finite'):
        average_contact_plane([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, np.nan, 0.0]])


def test_direct_kinematics_rejects_bad_input():
    alpha, beta = GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal
    with pytest.raises(ValueError, match='shape'):
        direct_kinematics(GEOMETRY, 0.0, 0.0, alpha[:3], beta)
    with pytest.raises(ValueError, match='finite'):
        direct_kinematics(GEOMETRY, 0.0, 0.0, alpha, np.full(4, np.nan))
    with pytest.raises(ValueError, match='finite'):
        direct_kinematics(GEOMETRY, np.inf, 0.0, alpha, beta)
    with pytest.raises(ValueError, match='gamma'):
        direct_kinematics(GEOMETRY, 0.0, 0.0, alpha, beta, [0.0, 0.0, np.nan, 0.0])
