"""The URDF's link tree, composed from base_link at any joint values, puts each wheel
centre at eq. 20 and each wheel axis where the steering angle turns it (DESIGN.md sec. 3)."""

import math

import numpy as np
import pytest
from hylos_description.geometry import JOINT_NAMES, LEGS, load_default_geometry
from hylos_description.link_tree import LinkTree, quaternion_multiply
from hylos_description.urdf import robot_urdf

GEOMETRY = load_default_geometry()


def _matrix(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _poses_in_base(tree, positions):
    poses = {tree.root: (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))}
    for t in tree.transforms(positions):   # parent first
        p, q = poses[t.parent]
        poses[t.child] = (p + _matrix(q) @ t.translation, quaternion_multiply(q, t.rotation))
    return poses


def test_every_link_is_reached_from_base_link_and_nothing_is_fixed():
    tree = LinkTree.from_urdf(robot_urdf(GEOMETRY))
    assert tree.root == 'base_link'
    assert {j.name for j in tree.moving} == set(JOINT_NAMES)
    assert tree.static_transforms() == []
    poses = _poses_in_base(tree, dict.fromkeys(JOINT_NAMES, 0.0))
    assert set(poses) == set(tree.links)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_wheel_centres_are_eq_20_and_axes_follow_the_steering(seed):
    rng = np.random.default_rng(seed)
    alpha = GEOMETRY.alpha_nominal + rng.uniform(-0.4, 0.4, 4)
    beta = GEOMETRY.beta_nominal + rng.uniform(-0.4, 0.4, 4)
    gamma = rng.uniform(-1.0, 1.0, 4)
    positions = {}
    for i, leg in enumerate(LEGS):
        positions.update({f'{leg}_alpha': alpha[i], f'{leg}_beta': beta[i],
                          f'{leg}_steer': gamma[i], f'{leg}_wheel': rng.uniform(-3, 3)})
    poses = _poses_in_base(LinkTree.from_urdf(robot_urdf(GEOMETRY)), positions)
    for i, leg in enumerate(LEGS):
        a, b = alpha[i], beta[i]
        centre = GEOMETRY.hips[i] + np.array(
            [GEOMETRY.l1 * math.cos(a) + GEOMETRY.l2 * math.cos(a + b), 0.0,
             GEOMETRY.l1 * math.sin(a) + GEOMETRY.l2 * math.sin(a + b)])
        position, rotation = poses[f'{leg}_wheel_link']
        assert position == pytest.approx(centre, abs=1e-12)
        # gamma turns the spin axis y_p about the upward a_i = -(cos(a+b), 0, sin(a+b)).
        up = -np.array([math.cos(a + b), 0.0, math.sin(a + b)])
        y_p = np.array([0.0, 1.0, 0.0])
        g = gamma[i]
        expected = (y_p * math.cos(g) + np.cross(up, y_p) * math.sin(g)
                    + up * np.dot(up, y_p) * (1 - math.cos(g)))
        assert _matrix(rotation)[:, 1] == pytest.approx(expected, abs=1e-12)


def test_a_joint_without_a_value_is_left_out():
    tree = LinkTree.from_urdf(robot_urdf(GEOMETRY))
    transforms = tree.transforms({'fl_alpha': 0.1})
    assert [(t.parent, t.child) for t in transforms] == [('base_link', 'fl_link1')]


def test_a_urdf_with_two_roots_is_refused():
    text = '<robot name="r"><link name="a"/><link name="b"/></robot>'
    with pytest.raises(ValueError, match='one root'):
        LinkTree.from_urdf(text)
