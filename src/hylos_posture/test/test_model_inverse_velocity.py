"""Inverse velocity model (eq. 25-33): no slip after a solve, and the flat-ground cases."""

import numpy as np
import pytest
from hylos_description.geometry import load_default_geometry
from hylos_posture.model.inverse_velocity import (
    reduced_matrices,
    s_gamma,
    s_u,
    s_x,
    solve_inverse_velocity,
    wheelbase_jacobian,
)
from hylos_posture.model.kinematics import Configuration, leg_kinematics
from hylos_posture.model.leg import steering_axes, wheel_axes
from hylos_posture.model.sampling import random_configuration, random_xi_dot
from hylos_posture.model.state_velocity import state_velocity
from hylos_posture.model.velocity import platform_velocity_from_joint_rates, slip_velocity

GEOMETRY = load_default_geometry()
R = GEOMETRY.wheel_radius


def xi(rho=(0, 0, 0), phi=(0, 0, 0), e=(0, 0, 0, 0)) -> np.ndarray:
    return np.concatenate((rho, phi, e)).astype(float)


def steady_state(configuration, xi_dot, **options):
    """Solve, feed gamma back, solve again: the steady state of a steering loop."""
    first = solve_inverse_velocity(GEOMETRY, configuration, xi_dot, **options)
    fed = configuration.with_gamma(first.gamma)
    return fed, solve_inverse_velocity(GEOMETRY, fed, xi_dot, **options)


@pytest.mark.parametrize('seed', range(40))
def test_no_slip_at_random_states_with_gamma_fed_back(seed):
    rng = np.random.default_rng(1000 + seed)
    c = random_configuration(GEOMETRY, rng)
    xi_dot = random_xi_dot(rng)
    fed, solution = steady_state(c, xi_dot)
    assert solution.success, solution.reason
    assert 'damped' not in solution.reason
    scaled = solution.scale * xi_dot
    slip = slip_velocity(GEOMETRY, fed, scaled[:6], solution.joint_rates)
    assert np.max(np.abs(slip)) < 1e-9
    assert solution.residual < 1e-9
    kin = leg_kinematics(GEOMETRY, fed)
    np.testing.assert_allclose(wheelbase_jacobian(kin) @ solution.u, scaled[6:], atol=1e-12)
    np.testing.assert_array_equal(solution.gamma, fed.gamma)
    assert np.all(solution.gamma >= GEOMETRY.steer_min)
    assert np.all(solution.gamma <= GEOMETRY.steer_max)


@pytest.mark.parametrize('seed', range(10))
def test_block_solve_equals_dense_eq31(seed):
    rng = np.random.default_rng(seed)
    c = random_configuration(GEOMETRY, rng)
    xi_dot = random_xi_dot(rng, 0.3)
    solution = solve_inverse_velocity(GEOMETRY, c, xi_dot, limit=False)
    kin = leg_kinematics(GEOMETRY, c.with_gamma(solution.gamma))
    reduced_l, reduced_j = reduced_matrices(kin, GEOMETRY, c.roll, c.pitch)
    np.testing.assert_allclose(solution.u, -np.linalg.solve(reduced_j, reduced_l @ xi_dot),
                               atol=1e-10)
    assert solution.condition_number == pytest.approx(np.linalg.cond(reduced_j), rel=1e-9)


def test_selection_matrices_shapes_and_rows():
    assert s_x().shape == (8, 12) and s_u().shape == (12, 16) and s_gamma().shape == (4, 12)
    np.testing.assert_array_equal(s_x()[:2, :3], [[1, 0, 0], [0, 0, 1]])
    np.testing.assert_array_equal(s_u()[:3, :4], [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
    np.testing.assert_array_equal(s_gamma()[0, :3], [0, 1, 0])


def test_forward_speed_on_flat_ground():
    c = Configuration.nominal(GEOMETRY)
    solution = solve_inverse_velocity(GEOMETRY, c, xi(rho=(0.12, 0, 0)))
    u = solution.u.reshape(4, 3)
    np.testing.assert_allclose(u[:, 2], 0.12 / R, atol=1e-12)
    np.testing.assert_allclose(u[:, :2], 0.0, atol=1e-12)
    np.testing.assert_allclose(solution.gamma, 0.0, atol=1e-12)


def test_yaw_rate_steers_tangent_to_circle_about_g():
    c = Configuration.nominal(GEOMETRY)
    yaw_rate = 0.3
    solution = solve_inverse_velocity(GEOMETRY, c, xi(phi=(0, 0, yaw_rate)))
    kin = leg_kinematics(GEOMETRY, c.with_gamma(solution.gamma))
    u = solution.u.reshape(4, 3)
    np.testing.assert_allclose(u[:, :2], 0.0, atol=1e-12)
    for leg in range(4):
        p = kin.contact_points[leg]
        circle = yaw_rate * np.array([-p[1], p[0], 0.0])
        rolling = u[leg, 2] * R * kin.tangents[leg]
        np.testing.assert_allclose(rolling, circle, atol=1e-12)
    assert np.all(np.abs(solution.gamma) > 0.5)
    assert np.all(np.abs(solution.gamma) < np.pi / 2)


def test_roll_rate_needs_steering_and_legs_produce_that_roll():
    c = Configuration.nominal(GEOMETRY)
    roll_rate = 0.2
    fed, solution = steady_state(c, xi(phi=(roll_rate, 0, 0)))
    assert np.all(np.abs(solution.gamma) > 1.0)  # Fig. 10: wheels steered across
    np.testing.assert_allclose(np.abs(solution.gamma), np.pi / 2, atol=0.2)
    x_dot, residual = platform_velocity_from_joint_rates(GEOMETRY, fed, solution.joint_rates)
    np.testing.assert_allclose(x_dot, [0, 0, 0, roll_rate, 0, 0], atol=1e-10)
    assert residual < 1e-10
    assert np.any(np.abs(solution.u.reshape(4, 3)[:, :2]) > 0.01)


def test_standstill_and_pure_clearance_hold_gamma():
    gamma = np.array([0.3, -0.2, 0.1, 0.0])
    c = Configuration.make(geometry=GEOMETRY, gamma=gamma)
    still = solve_inverse_velocity(GEOMETRY, c, xi())
    np.testing.assert_array_equal(still.gamma, gamma)
    np.testing.assert_array_equal(still.u, 0.0)
    rise = state_velocity(c, [0, 0, 1], [0, 0], 0.0, [0, 0, 0.02, 0, 0, 0, 0])
    solution = solve_inverse_velocity(GEOMETRY, c, rise)
    np.testing.assert_allclose(solution.gamma, gamma, atol=1e-9)
    assert np.max(np.abs(solution.u.reshape(4, 3)[:, :2])) > 0.05
    assert np.max(np.abs(slip_velocity(GEOMETRY, c, rise[:6], solution.joint_rates))) < 1e-9


def test_lateral_motion_picks_root_nearest_current_gamma_and_flips_wheel_rate():
    left = Configuration.make(geometry=GEOMETRY, gamma=np.full(4, 1.4))
    right = Configuration.make(geometry=GEOMETRY, gamma=np.full(4, -1.4))
    command = xi(rho=(0, 0.1, 0))
    to_left = solve_inverse_velocity(GEOMETRY, left, command)
    to_right = solve_inverse_velocity(GEOMETRY, right, command)
    np.testing.assert_allclose(to_left.gamma, np.pi / 2, atol=1e-12)
    np.testing.assert_allclose(to_right.gamma, -np.pi / 2, atol=1e-12)
    np.testing.assert_allclose(to_left.u.reshape(4, 3)[:, 2], 0.1 / R, atol=1e-12)
    np.testing.assert_allclose(to_right.u.reshape(4, 3)[:, 2], -0.1 / R, atol=1e-12)


def test_rate_limits_scale_the_whole_command():
    c = Configuration.nominal(GEOMETRY)
    command = xi(rho=(2.0, 0, 0), phi=(0.5, 0, 0.5), e=(0.1, 0, 0, 0))
    free = solve_inverse_velocity(GEOMETRY, c, command, limit=False)
    limited = solve_inverse_velocity(GEOMETRY, c, command)
    assert limited.scale < 1.0 and 'scaled' in limited.reason
    np.testing.assert_allclose(limited.u, limited.scale * free.u, atol=1e-12)
    assert np.max(np.abs(limited.u) / GEOMETRY.joint_rate_limits) == pytest.approx(1.0)
    np.testing.assert_allclose(limited.gamma, free.gamma)


def test_singular_leg_is_damped_not_blown_up():
    # Front left leg stretched straight down: its contact cannot move along n.
    alpha = GEOMETRY.alpha_nominal.copy()
    beta = GEOMETRY.beta_nominal.copy()
    alpha[0], beta[0] = -np.pi / 2, 0.0
    c = Configuration.make(0.0, 0.0, alpha, beta, geometry=GEOMETRY)
    solution = solve_inverse_velocity(GEOMETRY, c, xi(rho=(0, 0, 0.05)))
    assert solution.success and 'damped' in solution.reason
    assert np.all(np.isfinite(solution.u))
    assert np.max(np.abs(solution.u)) <= np.max(GEOMETRY.joint_rate_limits)
    assert solution.condition_number > 1e3


def test_failures_return_zero_rates_and_current_gamma():
    gamma = np.array([0.1, 0.2, 0.3, 0.4])
    c = Configuration.make(geometry=GEOMETRY, gamma=gamma)
    bad = solve_inverse_velocity(GEOMETRY, c, xi(rho=(np.nan, 0, 0)))
    assert not bad.success and 'non-finite' in bad.reason
    np.testing.assert_array_equal(bad.u, 0.0)
    np.testing.assert_array_equal(bad.gamma, gamma)
    # Wheel lying flat on the ground: the contact frame is undefined.
    axes = wheel_axes(c.alpha, c.beta, c.gamma)
    flat = Configuration.make(geometry=GEOMETRY, gamma=gamma, normals=axes)
    result = solve_inverse_velocity(GEOMETRY, flat, xi(rho=(0.1, 0, 0)))
    assert not result.success and np.all(result.u == 0.0)
    with pytest.raises(ValueError, match='xi_dot'):
        solve_inverse_velocity(GEOMETRY, c, np.zeros(9))


def test_paper_approximation_slips_on_a_leaning_wheel():
    """Eq. 8-9 (exact=False) on a cross slope: a half-wheelbase change slips."""
    normal = np.array([0.0, np.sin(0.4), np.cos(0.4)])
    c = Configuration.make(geometry=GEOMETRY, normals=normal)
    command = xi(e=(0.05, 0.05, 0.05, 0.05))
    paper = solve_inverse_velocity(GEOMETRY, c, command, exact=False)
    exact = solve_inverse_velocity(GEOMETRY, c, command)
    assert np.max(np.abs(slip_velocity(GEOMETRY, c, command[:6], paper.joint_rates))) > 1e-3
    assert np.max(np.abs(slip_velocity(GEOMETRY, c, command[:6], exact.joint_rates))) < 1e-9


def test_normal_slip_command_is_realised():
    """Eq. 37: the commanded s_n appears as the normal slip, the rest stays zero."""
    rng = np.random.default_rng(3)
    c = random_configuration(GEOMETRY, rng)
    xi_dot = random_xi_dot(rng, 0.3)
    s_n = np.array([0.01, -0.01, 0.005, 0.0])
    fed, solution = steady_state(c, xi_dot, normal_slip=s_n)
    slip = slip_velocity(GEOMETRY, fed, solution.scale * xi_dot[:6], solution.joint_rates)
    np.testing.assert_allclose(slip[:, 2], solution.scale * s_n, atol=1e-9)
    np.testing.assert_allclose(slip[:, :2], 0.0, atol=1e-9)


def test_steering_axes_point_up_at_nominal():
    c = Configuration.nominal(GEOMETRY)
    np.testing.assert_allclose(steering_axes(c.alpha, c.beta), np.tile([0, 0, 1.0], (4, 1)),
                               atol=1e-15)


@pytest.mark.parametrize('noise', [-1e-4, 0.0, 1e-4])
def test_crab_90_from_straight_takes_the_forward_branch_whatever_the_noise(noise):
    """Both roots (+-pi/2) lie in the steering range and are equally near gamma = 0: the
    hysteresis makes the forward one win, not the sign of a noise."""
    c = Configuration.nominal(GEOMETRY)
    solution = solve_inverse_velocity(GEOMETRY, c, xi(rho=(noise, 0.1, 0)),
                                      branch_reference=np.zeros(4))
    np.testing.assert_allclose(solution.gamma, np.pi / 2, atol=2e-3)
    assert np.all(solution.u.reshape(4, 3)[:, 2] > 0.0)


@pytest.mark.parametrize('start', [np.pi / 2, -np.pi / 2])
def test_steady_crab_90_never_flips_branch_with_a_jittering_command(start):
    """A steady 90 deg crab whose direction jitters by +-3 deg (noise, yaw corrections):
    fed back through the last command, every leg stays on the branch it started on."""
    rng = np.random.default_rng(7)
    reference = np.full(4, start)
    c = Configuration.nominal(GEOMETRY).with_gamma(reference)
    for _ in range(200):
        heading = np.pi / 2 + rng.uniform(-0.05, 0.05)
        command = xi(rho=(0.05 * np.cos(heading), 0.05 * np.sin(heading),
                          rng.uniform(-0.01, 0.01)))
        solution = solve_inverse_velocity(GEOMETRY, c, command, branch_reference=reference)
        assert solution.success, solution.reason
        np.testing.assert_array_less(np.abs(solution.gamma - start), 0.2)
        assert np.all(np.sign(solution.u.reshape(4, 3)[:, 2]) == np.sign(start))
        reference = solution.gamma
        c = c.with_gamma(rng.uniform(-0.02, 0.02, 4) + solution.gamma)   # steering lag


def test_spot_turn_steering_is_tangent_and_unique_in_the_range():
    """A spot turn steers each wheel across its radius from G; only one root of the
    lateral row lies in the steering range, so no reference can flip it."""
    c = Configuration.nominal(GEOMETRY)
    turns = [solve_inverse_velocity(GEOMETRY, c, xi(phi=(0, 0, 0.3)),
                                    branch_reference=np.full(4, g)) for g in (-1.7, 0, 1.7)]
    for solution in turns[1:]:
        np.testing.assert_allclose(solution.gamma, turns[0].gamma, atol=1e-9)
    hip_x, hip_y = GEOMETRY.lx / 2 + GEOMETRY.l1, GEOMETRY.ly / 2
    expected = np.arctan(hip_x / hip_y)
    np.testing.assert_allclose(np.abs(turns[0].gamma), expected, atol=0.02)


def test_locomotion_steering_ignores_posture_motion_and_holds_below_hold_speed():
    """steering_xi_dot: the wheels head along the commanded motion; a roll rate (which the
    exact rule answers with gamma = +-pi/2) leaves them there, and the leg rates still
    realise the whole xi_dot except the lateral slip of the roll."""
    c = Configuration.nominal(GEOMETRY)
    forward = xi(rho=(0.03, 0, 0))
    rolling = forward + xi(phi=(0.2, 0, 0))
    fed, solution = steady_state(c, rolling, steering_xi_dot=forward)
    np.testing.assert_allclose(solution.gamma, 0.0, atol=1e-12)
    slip = slip_velocity(GEOMETRY, fed, rolling[:6], solution.joint_rates)
    np.testing.assert_allclose(slip[:, [0, 2]], 0.0, atol=1e-10)  # rolling and normal rows
    assert np.max(np.abs(slip[:, 1])) > 0.01                      # the roll slips sideways
    assert solution.success and solution.reason == 'ok'
    # Crab motion steers every wheel the same way; below hold_speed gamma is held.
    crab = xi(rho=(0.02, 0.02, 0))
    _, turned = steady_state(c, crab + xi(phi=(0.2, 0, 0)), steering_xi_dot=crab)
    np.testing.assert_allclose(turned.gamma, np.pi / 4, atol=1e-9)
    held = Configuration.make(geometry=GEOMETRY, gamma=np.full(4, 0.3))
    creep = solve_inverse_velocity(GEOMETRY, held, rolling, hold_speed=0.05,
                                   steering_xi_dot=forward)
    np.testing.assert_array_equal(creep.gamma, 0.3)


def test_tangential_slip_is_taken_off_the_rolling_speed():
    c = Configuration.nominal(GEOMETRY)
    forward = xi(rho=(0.05, 0, 0))
    s_t = np.array([0.002, -0.001, 0.0, 0.004])
    solution = solve_inverse_velocity(GEOMETRY, c, forward, tangential_slip=s_t)
    np.testing.assert_allclose(solution.u.reshape(4, 3)[:, 2], (0.05 - s_t) / R, atol=1e-12)
    slip = slip_velocity(GEOMETRY, c, forward[:6], solution.joint_rates)
    np.testing.assert_allclose(slip[:, 0], s_t, atol=1e-12)
    with pytest.raises(ValueError):
        solve_inverse_velocity(GEOMETRY, c, forward, tangential_slip=np.zeros(3))
    assert not solve_inverse_velocity(GEOMETRY, c, forward,
                                      tangential_slip=np.full(4, np.nan)).success


def test_steer_scrub_limits_the_steering_rate_on_a_tilted_axis_only():
    """steer_scrub: about a steering axis tilted off the contact normal, turning the wheel
    sweeps its contact point sideways by r sin(tilt) per radian; gamma moves from the
    previous command by at most steer_scrub x contact speed / (r sin(tilt))."""
    crab = xi(rho=(0.03, 0.03, 0))
    speed, scrub, tilt = np.hypot(0.03, 0.03), 0.2 * 0.01, 0.5
    level = Configuration.nominal(GEOMETRY)
    free = solve_inverse_velocity(GEOMETRY, level, crab, steering_xi_dot=crab,
                                  steer_scrub=scrub)
    np.testing.assert_allclose(free.gamma, np.pi / 4, atol=1e-9)   # upright axes: no sweep
    tilted = Configuration.nominal(
        GEOMETRY, normals=np.tile([np.sin(tilt), 0.0, np.cos(tilt)], (4, 1)))
    limited = solve_inverse_velocity(GEOMETRY, tilted, crab, steering_xi_dot=crab,
                                     steer_scrub=scrub)
    step = scrub * speed / (R * np.sin(tilt))
    assert 0.0 < step < np.pi / 8
    np.testing.assert_allclose(limited.gamma, step, rtol=1e-6)
    unlimited = solve_inverse_velocity(GEOMETRY, tilted, crab, steering_xi_dot=crab)
    assert np.all(unlimited.gamma > 0.5)
