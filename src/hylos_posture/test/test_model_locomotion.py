"""Locomotion modes: the re-steering factor on the horizontal command (model.locomotion)
and, through the solver core, a change of mode that steers before the wheels drive."""

import numpy as np
import pytest
from hylos_description.geometry import load_default_geometry
from hylos_posture.model.kinematics import Configuration
from hylos_posture.model.locomotion import (
    ALIGNED_STEERING_ERROR,
    MISALIGNED_STEERING_ERROR,
    steering_alignment,
)
from hylos_posture.model.posture import direct_kinematics
from hylos_posture.nodes.inverse_velocity_solver import InverseVelocitySolverCore

GEOMETRY = load_default_geometry()
R = GEOMETRY.wheel_radius


def test_alignment_is_full_when_steered_zero_when_far_and_linear_between():
    target = np.array([1.5, 1.5, 1.5, 1.5])
    assert steering_alignment(target, target) == 1.0
    assert steering_alignment(target, target - ALIGNED_STEERING_ERROR * 0.99) == 1.0
    assert steering_alignment(target, target + [0, 0, 0, MISALIGNED_STEERING_ERROR]) == 0.0
    middle = (ALIGNED_STEERING_ERROR + MISALIGNED_STEERING_ERROR) / 2
    assert steering_alignment(target, target - [middle, 0, 0, 0]) == pytest.approx(0.5)
    assert steering_alignment(target, [np.nan, 0, 0, 0]) == 0.0
    with pytest.raises(ValueError):
        steering_alignment(target, target, start=0.3, full=0.2)


def test_a_change_of_mode_steers_before_the_wheels_drive():
    """Straight ahead, then 90 deg crab asked: the first command steers the wheels to the
    crab and holds them; once steered they drive the full speed, without slip."""
    estimate = direct_kinematics(GEOMETRY, 0.0, 0.0, GEOMETRY.alpha_nominal,
                                 GEOMETRY.beta_nominal)
    normal = estimate.plane_normal
    core = InverseVelocitySolverCore(GEOMETRY)
    straight = Configuration.make(0.0, 0.0, GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal,
                                  np.zeros(4), normal)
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
