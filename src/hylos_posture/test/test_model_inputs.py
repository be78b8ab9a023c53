"""Round trips of the attitude helpers and bad input raising clear ValueErrors."""

import numpy as np
import pytest
from hylos_description.geometry import Geometry, load_default_geometry
from hylos_description.rotations import (
    quaternion_from_rpy,
    rotation_matrix,
    rpy_from_matrix,
    rpy_from_quaternion,
)
from hylos_posture.model.contact import contact_frames, validate_normals
from hylos_posture.model.kinematics import Configuration
from hylos_posture.model.leg import wheel_axes, wheel_centres

GEOMETRY = load_default_geometry()


@pytest.mark.parametrize('seed', range(20))
def test_quaternion_and_rotation_round_trips(seed):
    rng = np.random.default_rng(seed)
    rpy = rng.uniform([-np.pi, -1.5, -np.pi], [np.pi, 1.5, np.pi])
    q = quaternion_from_rpy(*rpy)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    np.testing.assert_allclose(rpy_from_quaternion(q), rpy, atol=1e-12)
    np.testing.assert_allclose(rpy_from_matrix(rotation_matrix(*rpy)), rpy, atol=1e-12)
    # The quaternion and the matrix describe the same rotation.
    x, y, z, w = q
    from_q = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    np.testing.assert_allclose(from_q, rotation_matrix(*rpy), atol=1e-12)


def test_ros_pitch_is_nose_down():
    assert (rotation_matrix(0.0, 0.3, 0.0) @ [1.0, 0.0, 0.0])[2] < 0.0


@pytest.mark.parametrize('normals, message', [
    (np.tile([0.0, 0.0, 1.1], (4, 1)), 'unit'),
    (np.tile([0.0, np.nan, 1.0], (4, 1)), 'finite'),
    (np.zeros((3, 3)), 'shape'),
    (np.zeros((4, 2)), 'shape'),
])
def test_bad_normals_raise(normals, message):
    with pytest.raises(ValueError, match=message):
        validate_normals(normals)
    with pytest.raises(ValueError, match=message):
        Configuration.make(geometry=GEOMETRY, normals=normals)


def test_one_normal_is_broadcast():
    np.testing.assert_array_equal(validate_normals([0, 0, 1.0]), np.tile([0, 0, 1.0], (4, 1)))


def test_bad_configuration_and_leg_input_raise():
    with pytest.raises(ValueError, match='alpha'):
        Configuration.make(alpha=np.zeros(3), beta=np.zeros(4))
    with pytest.raises(ValueError, match='roll'):
        Configuration.make(roll=np.nan, geometry=GEOMETRY)
    with pytest.raises(ValueError, match='gamma'):
        Configuration.make(geometry=GEOMETRY, gamma=[0, 0, np.inf, 0])
    with pytest.raises(ValueError, match='alpha and beta'):
        wheel_centres(GEOMETRY, np.zeros(4), np.zeros(5))
    axes = wheel_axes(GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal, np.zeros(4))
    with pytest.raises(ValueError, match='parallel'):
        contact_frames(axes, axes)


@pytest.mark.parametrize('key, value', [('l1', -0.2), ('l2', 0.0), ('wheel_radius', -1.0),
                                        ('mass_platform', -8.0), ('ly', float('nan'))])
def test_negative_or_zero_lengths_and_masses_raise(key, value):
    fields = {name: getattr(GEOMETRY, name) for name in Geometry.__dataclass_fields__
              if name != 'hips'}
    fields[key] = value
    with pytest.raises(ValueError, match=key):
        Geometry(**fields)
