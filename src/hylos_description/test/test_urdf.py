"""The generated URDF follows docs/design.md, "Conventions", to the letter: names, axes, masses,
limits, and PyBullet's wheel centres are eq. 20 for any leg angles."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hylos_description.geometry import JOINT_NAMES, LEGS, load_default_geometry
from hylos_description.urdf import main, robot_urdf
from hylos_sim_bridge.world import HylosWorld, nominal_wheel_centres

GEOMETRY = load_default_geometry()


@pytest.fixture(scope='module')
def world():
    w = HylosWorld(GEOMETRY)
    yield w
    w.close()


def _joints(text):
    root = ET.fromstring(text)
    return {j.get('name'): j for j in root.findall('joint')}, root


def test_joint_names_axes_and_limits_follow_the_contract():
    joints, root = _joints(robot_urdf(GEOMETRY))
    assert set(joints) == set(JOINT_NAMES)
    axes = {'alpha': '0 -1 0', 'beta': '0 -1 0', 'steer': '-1 0 0', 'wheel': '0 1 0'}
    for i, leg in enumerate(LEGS):
        for kind, axis in axes.items():
            joint = joints[f'{leg}_{kind}']
            assert joint.find('axis').get('xyz') == axis
            assert joint.find('origin').get('rpy') == '0 0 0'
        hip = [float(v) for v in joints[f'{leg}_alpha'].find('origin').get('xyz').split()]
        assert hip == pytest.approx(GEOMETRY.hips[i])
        knee = [float(v) for v in joints[f'{leg}_beta'].find('origin').get('xyz').split()]
        assert knee == pytest.approx([GEOMETRY.l1, 0, 0])
        centre = [float(v) for v in joints[f'{leg}_steer'].find('origin').get('xyz').split()]
        assert centre == pytest.approx([GEOMETRY.l2, 0, 0])
        limit = joints[f'{leg}_alpha'].find('limit')
        assert float(limit.get('lower')) == pytest.approx(GEOMETRY.alpha_min[i])
        assert float(limit.get('upper')) == pytest.approx(GEOMETRY.alpha_max[i])
        assert float(limit.get('velocity')) == pytest.approx(GEOMETRY.leg_rate)
        assert joints[f'{leg}_wheel'].get('type') == 'continuous'
        assert float(joints[f'{leg}_wheel'].find('limit').get('effort')) == \
            pytest.approx(GEOMETRY.wheel_effort)
    mass = sum(float(link.find('inertial/mass').get('value'))
               for link in root.findall('link') if link.find('inertial') is not None)
    assert mass == pytest.approx(GEOMETRY.total_mass) and mass == pytest.approx(12.0)
    wheels = root.findall(".//link[@name='fl_wheel_link']/collision/geometry/cylinder")
    assert float(wheels[0].get('radius')) == GEOMETRY.wheel_radius


def test_generate_urdf_writes_a_file(tmp_path):
    path = tmp_path / 'hylos.urdf'
    assert main(['-o', str(path)]) == 0
    assert path.read_text() == robot_urdf(GEOMETRY)
    assert main(['--config', str(tmp_path / 'missing.yaml')]) == 1


def _base_frame(world):
    c = world.client
    position, orientation = c.getBasePositionAndOrientation(world.robot)
    rotation = np.array(c.getMatrixFromQuaternion(orientation)).reshape(3, 3)
    return np.array(position), rotation


def _set_legs(world, alpha, beta, steer=(0.0, 0.0, 0.0, 0.0)):
    for i in range(4):
        for kind, value in ((0, alpha[i]), (1, beta[i]), (2, steer[i])):
            world.client.resetJointState(world.robot, world.joint_index[4 * i + kind],
                                         float(value), 0.0)


def test_pybullet_wheel_centres_are_eq_20_for_random_leg_angles(world):
    rng = np.random.default_rng(3)
    c = world.client
    for _ in range(5):
        alpha = rng.uniform(GEOMETRY.alpha_min, GEOMETRY.alpha_max)
        beta = rng.uniform(GEOMETRY.beta_min, GEOMETRY.beta_max)
        _set_legs(world, alpha, beta)
        origin, rotation = _base_frame(world)
        expected = nominal_wheel_centres(GEOMETRY, alpha, beta)
        for i, link in enumerate(world.wheel_links):
            centre = rotation.T @ (np.array(c.getLinkState(world.robot, link)[4]) - origin)
            assert centre == pytest.approx(expected[i], abs=1e-6)
            # Joint values read back exactly, rear alpha near pi unwrapped.
            assert c.getJointState(world.robot, world.joint_index[4 * i])[0] == \
                pytest.approx(alpha[i], abs=1e-9)


def test_steering_axis_is_a_i_and_positive_gamma_turns_the_heading_left(world):
    c = world.client
    rng = np.random.default_rng(5)
    alpha = rng.uniform(GEOMETRY.alpha_min, GEOMETRY.alpha_max)
    beta = rng.uniform(GEOMETRY.beta_min, GEOMETRY.beta_max)
    gamma = np.array([0.4, 0.9, 0.4, 0.9])
    for steer in (np.zeros(4), gamma):
        _set_legs(world, alpha, beta, steer)
        _, rotation = _base_frame(world)
        for i, leg in enumerate(LEGS):
            a_i = -np.array([math.cos(alpha[i] + beta[i]), 0.0, math.sin(alpha[i] + beta[i])])
            info = c.getJointInfo(world.robot, world.joint_index[4 * i + 2])
            link2 = c.getLinkState(world.robot, info[16])[5]
            axis = np.array(c.getMatrixFromQuaternion(link2)).reshape(3, 3) @ info[13]
            assert rotation.T @ axis == pytest.approx(a_i, abs=1e-6), leg
            wheel = c.getLinkState(world.robot, world.wheel_links[i])[5]
            y_i = rotation.T @ np.array(c.getMatrixFromQuaternion(wheel)).reshape(3, 3)[:, 1]
            assert np.dot(y_i, a_i) == pytest.approx(0.0, abs=1e-6)
            # Heading of the wheel = y_i x a_i; rotated by gamma about a_i from x_p's
            # projection: positive gamma is a left (counter-clockwise about a_i) turn.
            heading = np.cross(y_i, a_i)
            zero_heading = np.cross([0.0, 1.0, 0.0], a_i)
            turn = math.atan2(np.dot(np.cross(zero_heading, heading), a_i),
                              np.dot(zero_heading, heading))
            assert turn == pytest.approx(steer[i], abs=1e-6), leg
    _set_legs(world, GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal, gamma)
    _, rotation = _base_frame(world)
    y_fl = rotation.T @ np.array(c.getMatrixFromQuaternion(
        c.getLinkState(world.robot, world.wheel_links[0])[5])).reshape(3, 3)[:, 1]
    heading = np.cross(y_fl, [0.0, 0.0, 1.0])
    assert heading[1] > 0.3 and heading[0] > 0.0     # nominal: gamma > 0 heads left


def test_pybullet_agrees_with_the_suite_leg_model(world):
    from hylos_posture.model.leg import wheel_axes, wheel_centres
    c = world.client
    rng = np.random.default_rng(11)
    for _ in range(3):
        alpha = rng.uniform(GEOMETRY.alpha_min, GEOMETRY.alpha_max)
        beta = rng.uniform(GEOMETRY.beta_min, GEOMETRY.beta_max)
        gamma = rng.uniform(GEOMETRY.steer_min, GEOMETRY.steer_max, 4)
        _set_legs(world, alpha, beta, gamma)
        origin, rotation = _base_frame(world)
        centres = wheel_centres(GEOMETRY, alpha, beta)
        axes = wheel_axes(alpha, beta, gamma)
        for i, link in enumerate(world.wheel_links):
            state = c.getLinkState(world.robot, link)
            assert rotation.T @ (np.array(state[4]) - origin) == pytest.approx(centres[i],
                                                                              abs=1e-6)
            y_i = np.array(c.getMatrixFromQuaternion(state[5])).reshape(3, 3)[:, 1]
            assert rotation.T @ y_i == pytest.approx(axes[i], abs=1e-6)
