"""Quasi-static model (eq. 14-16) and the control laws (eq. 36-37)."""

import numpy as np
import pytest
from hylos_description.geometry import load_default_geometry
from hylos_posture.model.control import (
    RECTANGLE_TWIST,
    contact_force_correction,
    grounded_clearance,
    lift_descent_speed,
    lifted_wheel_correction,
    lifted_wheels,
    posture_rate,
    reference_normal_forces,
    stance_twist_mode,
    traction_correction,
    twist_mode,
    wheel_heights,
)
from hylos_posture.model.kinematics import Configuration, leg_kinematics
from hylos_posture.model.sampling import random_configuration
from hylos_posture.model.statics import (
    centre_of_mass,
    contact_forces,
    gravity_wrench,
    joint_torques,
    leg_weight_forces,
    vertical_load_spread,
)
from hylos_posture.model.velocity import joint_jacobian, locomotion_matrix

GEOMETRY = load_default_geometry()
WEIGHT = GEOMETRY.total_mass * 9.81


@pytest.mark.parametrize('seed', range(8))
def test_minimum_norm_forces_are_the_pseudo_inverse_for_any_wrench(seed):
    """The closed form (a 3x3 system about the contact centroid) is lstsq on L^T."""
    rng = np.random.default_rng(seed)
    c = random_configuration(GEOMETRY, rng)
    wrench = rng.normal(0.0, 30.0, 6)
    lin_t = locomotion_matrix(leg_kinematics(GEOMETRY, c), c.roll, c.pitch).T
    forces = contact_forces(GEOMETRY, c, wrench)
    np.testing.assert_allclose(forces.forces.reshape(12),
                               np.linalg.lstsq(lin_t, wrench, rcond=None)[0], atol=1e-12)
    assert forces.residual < 1e-12


def test_centre_of_mass_at_nominal():
    # Legs are front/rear and left/right symmetric: only z moves, by the leg masses.
    c = Configuration.nominal(GEOMETRY)
    leg_z = (GEOMETRY.mass_link1 * 0.0 + GEOMETRY.mass_link2 * -0.1 +
             GEOMETRY.mass_wheel * -0.2) * 4
    np.testing.assert_allclose(centre_of_mass(GEOMETRY, c.alpha, c.beta),
                               [0.0, 0.0, leg_z / GEOMETRY.total_mass], atol=1e-15)


def test_equal_loads_on_flat_ground_at_nominal():
    forces = contact_forces(GEOMETRY, Configuration.nominal(GEOMETRY))
    np.testing.assert_allclose(forces.vertical_loads, WEIGHT / 4, rtol=1e-12)
    np.testing.assert_allclose(forces.forces[:, :2], 0.0, atol=1e-12)
    assert vertical_load_spread(forces.vertical_loads) < 1e-12


@pytest.mark.parametrize('seed', range(8))
def test_forces_balance_the_weight_and_both_methods_agree(seed):
    c = random_configuration(GEOMETRY, np.random.default_rng(seed))
    least = contact_forces(GEOMETRY, c)
    waldron = contact_forces(GEOMETRY, c, method='zero_interaction')
    assert least.residual < 1e-9 and waldron.residual < 1e-9
    # f_0 is the same minimum-norm balance, bit for bit.
    np.testing.assert_array_equal(reference_normal_forces(GEOMETRY, c), least.normal_forces)
    np.testing.assert_allclose(least.forces, waldron.forces, atol=1e-9)
    # Force and moment balance about G in base_link, with the weight at the robot's COM.
    weight = c.rotation.T @ np.array([0.0, 0.0, -WEIGHT])
    com = centre_of_mass(GEOMETRY, c.alpha, c.beta)
    points = leg_kinematics(GEOMETRY, c).contact_points
    np.testing.assert_allclose(least.forces_base.sum(axis=0), -weight, atol=1e-9)
    np.testing.assert_allclose(np.cross(points, least.forces_base).sum(axis=0),
                               -np.cross(com, weight), atol=1e-9)
    assert least.vertical_loads.sum() == pytest.approx(WEIGHT)
    # Zero interaction: no pair of contacts squeezes or pulls each other.
    for i in range(4):
        for j in range(i + 1, 4):
            chord = points[i] - points[j]
            assert abs((least.forces_base[i] - least.forces_base[j]) @ chord) < 1e-9


def test_gravity_wrench_sign_follows_eq15():
    c = Configuration.nominal(GEOMETRY, pitch=0.2)
    w = gravity_wrench(GEOMETRY, c)
    np.testing.assert_allclose(w[:3], [0.0, 0.0, WEIGHT])


@pytest.mark.parametrize('seed', range(4))
def test_joint_torques_satisfy_virtual_work(seed):
    """tau . Theta_dot + f . (J Theta_dot) + w_s . Theta_dot = 0 for any Theta_dot, and
    the wheel torque is r f_t."""
    rng = np.random.default_rng(seed)
    c = random_configuration(GEOMETRY, rng)
    forces = contact_forces(GEOMETRY, c).forces
    tau = joint_torques(GEOMETRY, c, forces)
    jac = joint_jacobian(leg_kinematics(GEOMETRY, c), GEOMETRY)
    rates = rng.normal(size=16)
    power = tau @ rates + forces.reshape(12) @ (jac @ rates) + \
        leg_weight_forces(GEOMETRY, c) @ rates
    assert abs(power) < 1e-9
    np.testing.assert_allclose(tau.reshape(4, 4)[:, 3], GEOMETRY.wheel_radius * forces[:, 0])


def test_front_hip_pushes_down_at_nominal():
    c = Configuration.nominal(GEOMETRY)
    tau = joint_torques(GEOMETRY, c, contact_forces(GEOMETRY, c).forces).reshape(4, 4)
    # Ground pushes the wheel up, which would raise link 1 (alpha up): tau_alpha < 0.
    assert tau[0, 0] < -1.0 and tau[1, 0] < -1.0
    # Rear legs mirror the front: alpha near pi, so the torque sign flips.
    assert tau[2, 0] > 1.0 and tau[3, 0] > 1.0


def test_vertical_load_spread_and_bad_input():
    assert vertical_load_spread([10, 20, 30, 40]) == pytest.approx(30 / 25)
    with pytest.raises(ValueError, match='positive mean'):
        vertical_load_spread([0, 0, 0, 0])
    with pytest.raises(ValueError, match='method'):
        contact_forces(GEOMETRY, Configuration.nominal(GEOMETRY), method='magic')


def test_posture_rate_is_proportional_and_clipped():
    pi = np.zeros(7)
    pi_d = np.array([0.1, -0.2, 0.3, 0.01, -0.01, 0.0, 1.0])
    gains = np.full(7, 2.0)
    limits = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.5])
    np.testing.assert_allclose(posture_rate(pi_d, pi, gains, limits),
                               [0.2, -0.4, 0.6, 0.02, -0.02, 0.0, 0.5])
    with pytest.raises(ValueError, match='non-negative'):
        posture_rate(pi_d, pi, -gains, limits)
    with pytest.raises(ValueError, match='shape'):
        posture_rate(pi_d[:6], pi, gains, limits)


def test_contact_force_correction_unloads_an_overloaded_wheel():
    c = Configuration.nominal(GEOMETRY)
    f_0 = reference_normal_forces(GEOMETRY, c)
    np.testing.assert_allclose(f_0, WEIGHT / 4)
    f_n = f_0 + np.array([10.0, -10.0, 0.0, 0.0])
    s_n = contact_force_correction(f_n, f_0, 1e-3)
    np.testing.assert_allclose(s_n, [0.01, -0.01, 0.0, 0.0])
    np.testing.assert_allclose(contact_force_correction(f_n, f_0, 1e-3 * np.eye(4)), s_n)
    with pytest.raises(ValueError):
        contact_force_correction(f_n, f_0, np.eye(3))


def test_twist_mode_is_the_load_pattern_statics_leaves_free():
    c = Configuration.nominal(GEOMETRY)
    np.testing.assert_allclose(stance_twist_mode(GEOMETRY, c), RECTANGLE_TWIST, atol=1e-12)
    # Any quadrilateral: d balances no force and no moment, and is unit.
    points = np.array([[0.35, 0.16, -0.3], [0.28, -0.14, -0.25], [-0.3, 0.15, -0.28],
                       [-0.33, -0.15, -0.26]])
    normal = np.array([0.1, -0.05, 1.0]) / np.linalg.norm([0.1, -0.05, 1.0])
    d = twist_mode(points, normal)
    assert d[0] > 0.0 and abs(np.linalg.norm(d) - 1.0) < 1e-12
    moment = np.cross(points, normal).T @ d
    assert abs(d.sum()) < 1e-12 and np.abs(moment).max() < 1e-12
    with pytest.raises(ValueError, match='collinear'):
        twist_mode(np.array([[0.0, y, 0.0] for y in (0.0, 0.1, 0.2, 0.3)]), [0.0, 0.0, 1.0])


def test_contact_force_correction_of_the_twist_form_ignores_what_statics_fixes():
    f_0 = np.full(4, 30.0)
    statics_fixed = np.array([1.0, 1.0, 1.0, 1.0]) * 3 + np.array([1.0, 1.0, -1.0, -1.0]) \
        + np.array([2.0, -2.0, 2.0, -2.0])
    np.testing.assert_allclose(
        contact_force_correction(f_0 + statics_fixed, f_0, 1e-3, twist=RECTANGLE_TWIST), 0.0,
        atol=1e-15)
    twist_load = 4.0 * RECTANGLE_TWIST
    np.testing.assert_allclose(contact_force_correction(
        f_0 + statics_fixed + twist_load, f_0, 1e-3, twist=RECTANGLE_TWIST),
        1e-3 * twist_load)
    with pytest.raises(ValueError, match='scalar'):
        contact_force_correction(f_0, f_0, np.full(4, 1e-3), twist=RECTANGLE_TWIST)
    with pytest.raises(ValueError, match='unit'):
        contact_force_correction(f_0, f_0, 1e-3, twist=2.0 * RECTANGLE_TWIST)


def test_one_wheel_of_each_diagonal_below_its_share_is_lifted():
    f_0 = np.array([30.0, 28.0, 29.0, 31.0])
    assert not lifted_wheels(f_0, f_0, 0.25).any()
    # fl in the air, rr (across the diagonal of fr and rl) nearly unloaded as well.
    np.testing.assert_array_equal(lifted_wheels([0.0, 58.0, 58.0, 2.0], f_0, 0.25),
                                  [True, False, False, False])
    np.testing.assert_array_equal(lifted_wheels([30.0, 28.0, 29.0, 7.0], f_0, 0.25),
                                  [False, False, False, True])
    assert not lifted_wheels([30.0, 28.0, 29.0, 8.0], f_0, 0.25).any()
    # Two diagonal partners at 0 N: the wheel that left first stays the lifted one.
    diagonal = [0.0, 60.0, 60.0, 0.0]
    np.testing.assert_array_equal(lifted_wheels(diagonal, f_0, 0.25, previous=[True, False,
                                                                                False, False]),
                                  [True, False, False, False])
    np.testing.assert_array_equal(lifted_wheels(diagonal, f_0, 0.25, previous=[False, False,
                                                                                False, True]),
                                  [False, False, False, True])
    # Both front wheels at 0 N (a drop under both tracks): both are lifted.
    np.testing.assert_array_equal(lifted_wheels([0.0, 0.0, 60.0, 60.0], f_0, 0.25),
                                  [True, True, False, False])
    # Both 0 N and the heights given: the lower of the two is in the air (the platform
    # tips about the loaded diagonal towards it), whichever the loads or the previous say.
    tipping = [-0.262, -0.260, -0.260, -0.258]
    np.testing.assert_array_equal(lifted_wheels([1.0, 60.0, 60.0, 0.0], f_0, 0.25,
                                                heights=tipping),
                                  [True, False, False, False])
    # A previous answer is left for its partner only beyond switch_height (noise).
    np.testing.assert_array_equal(lifted_wheels(diagonal, f_0, 0.25, previous=[False, False,
                                                                            False, True],
                                                heights=[-0.2605, -0.26, -0.26, -0.2595]),
                                  [False, False, False, True])
    np.testing.assert_array_equal(lifted_wheels(diagonal, f_0, 0.25, previous=[False, False,
                                                                            False, True],
                                                heights=[-0.268, -0.26, -0.26, -0.258]),
                                  [True, False, False, False])
    # Heights decide only between diagonal partners.
    np.testing.assert_array_equal(lifted_wheels([0.0, 58.0, 58.0, 20.0], f_0, 0.25,
                                                heights=[-0.25, -0.26, -0.27, -0.26]),
                                  [True, False, False, False])
    np.testing.assert_array_equal(lifted_wheel_correction([False, True, False, False], 0.3),
                                  [0.0, -0.3, 0.0, 0.0])
    with pytest.raises(ValueError):
        lifted_wheels(f_0, f_0, 1.0)
    with pytest.raises(ValueError):
        lifted_wheel_correction([True, False, False, False], -0.1)


def test_traction_correction_shares_the_traction_in_proportion_to_the_loads():
    """s_t = K_t (f_t - f_n sum(f_t) / sum(f_n)): zero at equal friction ratios, a wheel
    pushing more than its share slows, and the sum is zero for equal normal loads."""
    f_n = np.array([30.0, 20.0, 25.0, 25.0])
    np.testing.assert_allclose(traction_correction(0.2 * f_n, f_n, 1e-3), 0.0, atol=1e-15)
    f_t = np.array([10.0, 2.0, 5.0, 3.0])
    expected = 1e-3 * (f_t - f_n * f_t.sum() / f_n.sum())
    np.testing.assert_allclose(traction_correction(f_t, f_n, 1e-3), expected, rtol=1e-15)
    assert traction_correction(f_t, np.full(4, 25.0), 1e-3).sum() == pytest.approx(0.0)
    np.testing.assert_array_equal(traction_correction(f_t, np.zeros(4), 1e-3), 0.0)
    for bad in ({'k_t': -1.0}, {'k_t': np.nan}, {'f_t': [1.0, np.nan, 0.0, 0.0]},
                {'f_n': [1.0, 2.0, 3.0]}):
        args = {'f_t': f_t, 'f_n': f_n, 'k_t': 1e-3, **bad}
        with pytest.raises(ValueError):
            traction_correction(**args)


def test_wheel_heights_are_the_contact_points_along_the_vertical():
    level = Configuration.nominal(GEOMETRY)
    heights = wheel_heights(level, leg_kinematics(GEOMETRY, level))
    np.testing.assert_allclose(heights, -0.26, atol=1e-9)     # the nominal clearance
    # Rolled by 0.1 rad (left side up): the left wheels higher by L_y sin(0.1) than the
    # right ones.
    rolled = Configuration.nominal(GEOMETRY, roll=0.1)
    kinematics = leg_kinematics(GEOMETRY, rolled)
    heights = wheel_heights(rolled, kinematics)
    np.testing.assert_allclose(heights, rolled.rotation[2] @ kinematics.contact_points.T)
    assert heights[0] - heights[1] == pytest.approx(GEOMETRY.ly * np.sin(0.1), rel=0.05)


def test_the_platform_comes_down_for_a_lifted_wheel_and_stops_at_its_floor():
    lifted = [True, False, False, False]
    level = Configuration.nominal(GEOMETRY)
    points = leg_kinematics(GEOMETRY, level).contact_points.copy()
    points[0, 2] -= 0.24                   # the lifted leg extended towards a drop
    vertical = level.rotation[2]
    # The clearance over the grounded wheels alone: the lifted one's point does not count.
    assert grounded_clearance(points, vertical, lifted) == pytest.approx(0.26, abs=1e-9)
    assert grounded_clearance(points, vertical, [True, True, False, False]) == \
        pytest.approx(0.26, abs=1e-9)
    assert np.isnan(grounded_clearance(points, vertical, [True] * 4))
    assert lift_descent_speed(0.26, 0.3, 0.2, 2.0) == pytest.approx(0.3)
    # Braking at the ramp's 2 m/s^2: 1 cm above the floor it comes down at sqrt(0.04).
    assert lift_descent_speed(0.21, 0.3, 0.2, 2.0) == pytest.approx(0.2)
    # At or below the floor, without speed, or with the clearance unknown it stays.
    assert lift_descent_speed(0.19, 0.3, 0.2, 2.0) == 0.0
    assert lift_descent_speed(0.26, 0.0, 0.2, 2.0) == 0.0
    assert lift_descent_speed(float('nan'), 0.3, 0.2, 2.0) == 0.0
    points[1, 0] = np.nan
    with pytest.raises(ValueError):
        grounded_clearance(points, vertical, lifted)


def test_the_clearance_over_three_wheels_is_to_their_plane_whichever_is_lifted():
    """On a slope the three grounded corners' mean height along the vertical depends on
    which corner is lifted (the platform came down for one corner and not for the next);
    the distance to their plane does not."""
    tilted = Configuration.nominal(GEOMETRY, roll=0.35, pitch=0.35)
    points = leg_kinematics(GEOMETRY, tilted).contact_points
    vertical = tilted.rotation[2]
    corners = np.eye(4, dtype=bool)
    clearances = [grounded_clearance(points, vertical, up) for up in corners]
    np.testing.assert_allclose(clearances, clearances[0], atol=1e-12)
    assert clearances[0] == pytest.approx(0.26, abs=0.005)    # rims tilted on the plane
    means = [-np.mean(points[~up] @ vertical) for up in corners]
    assert max(means) - min(means) > 0.05
