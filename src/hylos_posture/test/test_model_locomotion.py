"""Locomotion modes (model.locomotion): while the wheels re-steer to a new mode they roll
along their current headings (the default) or wait; through the solver core, a change of
mode steers before the wheels drive the full command. The rolling is judged by the
velocity model itself: the slip each wheel is left with against the commanded twist
(eq. 11-13) and the rigid-body motion the commanded joint rates make (the kinematic
odometry's least squares, sec. 4.4)."""

import numpy as np
import pytest
from hylos_description.geometry import load_default_geometry
from hylos_posture.model.kinematics import Configuration, leg_kinematics
from hylos_posture.model.locomotion import (
    ALIGNED_STEERING_ERROR,
    MISALIGNED_STEERING_ERROR,
    rolling_wheel_rates,
    steering_alignment,
)
from hylos_posture.model.posture import direct_kinematics
from hylos_posture.model.velocity import platform_velocity_from_joint_rates, slip_velocity
from hylos_posture.nodes.inverse_velocity_solver import InverseVelocitySolverCore

GEOMETRY = load_default_geometry()
R = GEOMETRY.wheel_radius
CRAB_SPEED, TURN_RATE = 0.05, 0.3


def flat_ground(gamma) -> tuple[Configuration, np.ndarray]:
    """The nominal stance on flat ground with the wheels at ``gamma`` (4,), and its plane
    normal."""
    estimate = direct_kinematics(GEOMETRY, 0.0, 0.0, GEOMETRY.alpha_nominal,
                                 GEOMETRY.beta_nominal)
    normal = estimate.plane_normal
    return Configuration.make(0.0, 0.0, GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal,
                              np.asarray(gamma, float), normal), normal


def commanded_rates(command) -> np.ndarray:
    """The joint rates (16,) a command drives at its configuration: u, no steering rate
    (the steering is a position servo, its motion is not part of the rolling)."""
    rates = np.zeros((4, 4))
    rates[:, [0, 1, 3]] = command.u.reshape(4, 3)
    return rates.reshape(16)


def test_rolling_wheel_rates_are_never_faster_than_the_commanded_ones():
    target = np.array([2.0, -2.0, 2.0, 0.0])
    np.testing.assert_array_equal(rolling_wheel_rates([1.5, -1.5, -0.5, 0.3], target),
                                  [1.5, -1.5, -0.5, 0.0])
    np.testing.assert_array_equal(rolling_wheel_rates([2.5, -2.5, -3.0, 0.0], target),
                                  [2.0, -2.0, -2.0, 0.0])


@pytest.mark.parametrize('heading', [0.0, 0.3, 0.8, 1.2, np.pi / 2 - 0.12])
def test_a_crab_from_straight_ahead_rolls_as_one_rigid_body_while_the_wheels_turn(heading):
    """90 deg crab asked, the four wheels on their way from straight ahead, all at
    ``heading``: each rolls at v cos e along it (e = pi/2 - heading), so the joint rates
    are those of one rigid translation along the heading, without slip (the odometry's
    least squares leaves no residual), at the commanded velocity's projection on it;
    against the commanded twist each wheel is left v sin e sideways, nothing else."""
    configuration, normal = flat_ground(np.full(4, heading))
    core = InverseVelocitySolverCore(GEOMETRY)
    command = core.solve(configuration, normal, np.array([0.0, CRAB_SPEED, 0.0]),
                         np.zeros(7))
    assert command.success, command.reason
    np.testing.assert_allclose(command.gamma, np.pi / 2, atol=1e-6)
    error = np.pi / 2 - heading
    np.testing.assert_allclose(command.u[2::3], CRAB_SPEED * np.cos(error) / R, atol=1e-12)
    rates = commanded_rates(command)
    x_dot, residual = platform_velocity_from_joint_rates(GEOMETRY, configuration, rates,
                                                         phi_dot=np.zeros(3))
    assert residual < 1e-12
    along = CRAB_SPEED * np.cos(error)
    np.testing.assert_allclose(x_dot[:3], [along * np.cos(heading), along * np.sin(heading),
                                           0.0], atol=1e-12)
    slip = slip_velocity(GEOMETRY, configuration, [0, CRAB_SPEED, 0, 0, 0, 0], rates)
    np.testing.assert_allclose(np.abs(slip[:, 1]), CRAB_SPEED * np.sin(error), atol=1e-12)
    np.testing.assert_allclose(slip[:, [0, 2]], 0.0, atol=1e-12)


def test_from_the_crab_into_the_spot_turn_each_wheel_slips_v_sin_e_sideways_only():
    """From the crab (all wheels at +90 deg) into a spot turn: two wheels re-steer by
    26 deg to their forward roots, the other two by 154 deg to their reversed ones. At
    every angle on the way each wheel rolls at the component of its commanded contact
    velocity along its heading: against the commanded turn it is left the sideways
    v |sin e| alone (s_t = s_n = 0), its contact never moves against the command, and a
    wheel bound for a reversed root rolls forwards while it is more than 90 deg off. At
    the start the four rates are those of the full turn about G (the wheels' common
    heading y); once steered, the turn rolls without slip at the full rate."""
    crab, normal = flat_ground(np.full(4, np.pi / 2))
    core = InverseVelocitySolverCore(GEOMETRY)
    spin = np.array([0.0, 0.0, TURN_RATE])
    turn = [0.0, 0.0, 0.0, 0.0, 0.0, TURN_RATE]
    steered = core.solve(crab.with_gamma(core.solve(crab, normal, spin, np.zeros(7)).gamma),
                         normal, spin, np.zeros(7))
    target = steered.u[2::3]
    speed = np.abs(target) * R           # v of each wheel at the commanded turn
    swing = steered.gamma - crab.gamma
    assert np.count_nonzero(np.abs(swing) > np.pi / 2) == 2
    for fraction in (0.0, 0.25, 0.5, 0.75, 0.95):
        configuration = crab.with_gamma(crab.gamma + fraction * swing)
        command = core.solve(configuration, normal, spin, np.zeros(7))
        np.testing.assert_allclose(command.gamma, steered.gamma, atol=1e-9)
        error = command.gamma - configuration.gamma
        omega = command.u[2::3]
        np.testing.assert_allclose(omega, target * np.cos(error), atol=1e-12)
        slip = slip_velocity(GEOMETRY, configuration, turn, commanded_rates(command))
        np.testing.assert_allclose(slip[:, [0, 2]], 0.0, atol=1e-12)
        np.testing.assert_allclose(np.abs(slip[:, 1]), speed * np.abs(np.sin(error)),
                                   atol=1e-12)
        if fraction == 0.0:
            hip_x = GEOMETRY.lx / 2 + GEOMETRY.l1
            np.testing.assert_allclose(np.abs(omega), TURN_RATE * hip_x / R, atol=1e-12)
    assert steered.alignment == 1.0
    slip = slip_velocity(GEOMETRY, crab.with_gamma(steered.gamma), turn,
                         commanded_rates(steered))
    np.testing.assert_allclose(slip, 0.0, atol=1e-12)


def test_alignment_is_full_when_steered_zero_when_far_and_linear_between():
    target = np.array([1.5, 1.5, 1.5, 1.5])
    assert steering_alignment(target, target) == 1.0
    assert steering_alignment(target, target - ALIGNED_STEERING_ERROR * 0.99) == 1.0
    assert steering_alignment(target, target + [0, 0, 0, MISALIGNED_STEERING_ERROR]) == 0.0
    middle = (ALIGNED_STEERING_ERROR + MISALIGNED_STEERING_ERROR) / 2
    assert steering_alignment(target, target - [middle, 0, 0, 0]) == pytest.approx(0.5)
    # A non-finite angle anywhere means unknown steering, not the others' error.
    for leg in range(4):
        measured = target.copy()
        measured[leg] = np.nan if leg % 2 else np.inf
        assert steering_alignment(target, measured) == 0.0
    with pytest.raises(ValueError):
        steering_alignment(target, target, start=0.3, full=0.2)


def test_a_change_of_mode_waits_for_the_steering_when_asked_to():
    """resteering wait. Straight ahead, then 90 deg crab asked: the first command steers
    the wheels to the crab and holds them; once steered they drive the full speed,
    without slip."""
    straight, normal = flat_ground(np.zeros(4))
    core = InverseVelocitySolverCore(GEOMETRY)
    core.resteering = 'wait'
    crab = np.array([0.0, 0.05, 0.0])
    first = core.solve(straight, normal, crab, np.zeros(7))
    np.testing.assert_allclose(first.gamma, np.pi / 2, atol=1e-6)
    assert first.alignment == 0.0 and np.max(np.abs(first.u)) < 1e-9
    halfway = core.solve(straight.with_gamma(np.full(4, np.pi / 2 - 0.2)), normal, crab,
                         np.zeros(7))
    np.testing.assert_allclose(halfway.gamma, np.pi / 2, atol=1e-6)
    assert 0.0 < halfway.alignment < 1.0
    steered = core.solve(straight.with_gamma(first.gamma), normal, crab, np.zeros(7))
    assert steered.alignment == 1.0
    np.testing.assert_allclose(steered.u.reshape(4, 3)[:, 2], 0.05 / R, atol=1e-9)
    core.align_steering = False
    core_off = core.solve(straight, normal, crab, np.zeros(7))
    assert core_off.alignment == 1.0 and np.max(np.abs(core_off.u)) > 0.5


def test_a_spot_turn_shares_the_traction_along_each_wheels_travel():
    """Steered for a spot turn, two wheels roll backwards on their reversed roots. Each
    wheel pushing the body equally along its direction of travel (loads at f_0) is its
    share: the traction correction takes nothing off any wheel. Shared in the wheels' own
    t_i, the reversed pushes cancelled the forward ones in sum(f_t) and all four turned
    slower."""
    crab, normal = flat_ground(np.full(4, np.pi / 2))
    spin = np.array([0.0, 0.0, TURN_RATE])
    plain = InverseVelocitySolverCore(GEOMETRY)
    steered = crab.with_gamma(plain.solve(crab, normal, spin, np.zeros(7)).gamma)
    target = plain.solve(steered, normal, spin, np.zeros(7)).u[2::3]
    assert np.count_nonzero(target < 0.0) == 2
    core = InverseVelocitySolverCore(GEOMETRY)
    core.contact_force_gain, core.traction_gain = 1e-3, 1e-3
    f_0, _ = core.reference_forces(steered)
    frames = leg_kinematics(GEOMETRY, steered).contact_frames
    travel = np.sign(target)[:, None] * frames[:, :, 0]
    forces = f_0[:, None] * frames[:, :, 2] + 2.0 * travel    # 2 N each along its travel
    for k in range(3):
        command = core.solve(steered, normal, spin, np.zeros(7), f_0, k * 10_000_000, forces)
    np.testing.assert_allclose(command.u[2::3], target, atol=1e-9)
