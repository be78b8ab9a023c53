"""Plausibility bounds of the inputs: what the robot can do passes, a broken sensor not."""

import numpy as np
from hylos_description.geometry import load_default_geometry
from hylos_posture.model.plausibility import RATE_MARGIN, InputBounds
from hylos_posture.model.posture import nominal_posture

GEOMETRY = load_default_geometry()
BOUNDS = InputBounds.from_geometry(GEOMETRY)


def nominal_joints():
    return np.column_stack((GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal, np.zeros(4),
                            np.full(4, 123.0))).reshape(16)


def test_the_limits_pass_and_absurd_values_do_not():
    position = nominal_joints()
    rates = np.tile([GEOMETRY.leg_rate, -GEOMETRY.leg_rate, GEOMETRY.steer_rate,
                     GEOMETRY.wheel_rate], 4)
    assert BOUNDS.joints(position, rates) is None
    assert 'fl_alpha rate' in BOUNDS.joints(position, 1.01 * RATE_MARGIN * rates)
    for bad in (1e300, -1e300, 3.0):
        wrong = position.copy()
        wrong[2] = bad                       # fl_steer beyond its limits
        assert 'fl_steer' in BOUNDS.joints(wrong)
    rear = position.copy()
    rear[8] = GEOMETRY.alpha_max[2] + 0.4    # rear alpha near pi, within the margin
    assert BOUNDS.joints(rear) is None
    assert BOUNDS.imu(np.array([0.0, 0.0, 5.0])) is None
    assert BOUNDS.imu(np.array([0.0, 1e300, 0.0])) is not None
    weight = GEOMETRY.total_mass * 9.81
    assert BOUNDS.force(np.array([0.0, 0.0, 3.0 * weight])) is None
    assert BOUNDS.force(np.array([0.0, 0.0, 1e6])) is not None
    posture = np.asarray(nominal_posture(GEOMETRY), float)
    assert BOUNDS.posture(posture) is None
    assert BOUNDS.posture(posture + [2.0, 0, 0, 0, 0, 0, 0]) is not None
    assert BOUNDS.posture(posture + [0, 0, 1e300, 0, 0, 0, 0]) is not None
