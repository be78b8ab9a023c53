"""The link tree of a URDF: each joint's transform from its parent link to its child link at
given joint values, what robot_state_publisher computes from ``robot_description`` and
``joint_states`` (pure numpy, no ROS).

A joint's transform is its ``<origin>`` (xyz, then fixed-axis roll-pitch-yaw) followed by
the joint motion: a rotation by q about ``<axis>`` (revolute, continuous) or a
translation by q along it (prismatic). Fixed joints never move: they go to ``/tf_static``.
"""

import math
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass

import numpy as np

from hylos_description.rotations import quaternion_from_rpy

MOVING = ('revolute', 'continuous', 'prismatic')


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    kind: str
    parent: str
    child: str
    xyz: np.ndarray          # (3,) origin translation in the parent link
    quaternion: np.ndarray   # (4,) origin rotation (x, y, z, w)
    axis: np.ndarray         # (3,) unit axis in the joint frame


@dataclass(frozen=True)
class LinkTransform:
    """The pose of ``child`` in ``parent``: translation and unit quaternion (x, y, z, w)."""

    parent: str
    child: str
    translation: np.ndarray
    rotation: np.ndarray


def _floats(text: str | None, default: tuple[float, float, float]) -> np.ndarray:
    return np.array([float(v) for v in text.split()] if text else default, dtype=float)


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The Hamilton product a b of quaternions (x, y, z, w): rotation b, then a."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


def axis_angle_quaternion(axis: np.ndarray, angle: float) -> np.ndarray:
    half = 0.5 * angle
    return np.concatenate((axis * math.sin(half), [math.cos(half)]))


class LinkTree:
    """The joints of a URDF, parent before child, and their transforms."""

    def __init__(self, joints: list[UrdfJoint], root: str, links: tuple[str, ...]):
        self.joints = joints
        self.root = root
        self.links = links
        self.moving = [j for j in joints if j.kind in MOVING]
        self.fixed = [j for j in joints if j.kind not in MOVING]

    @classmethod
    def from_urdf(cls, text: str) -> 'LinkTree':
        """Parse a URDF; ValueError if it is not a tree with one root."""
        robot = ElementTree.fromstring(text)
        links = tuple(link.get('name') for link in robot.iter('link'))
        joints = []
        for element in robot.iter('joint'):
            origin = element.find('origin')
            axis = element.find('axis')
            rpy = _floats(origin.get('rpy') if origin is not None else None, (0.0, 0.0, 0.0))
            direction = _floats(axis.get('xyz') if axis is not None else None, (1.0, 0.0, 0.0))
            norm = float(np.linalg.norm(direction))
            if norm == 0.0:
                raise ValueError(f'joint {element.get("name")!r} has a zero axis')
            joints.append(UrdfJoint(
                name=element.get('name'), kind=element.get('type'),
                parent=element.find('parent').get('link'),
                child=element.find('child').get('link'),
                xyz=_floats(origin.get('xyz') if origin is not None else None,
                            (0.0, 0.0, 0.0)),
                quaternion=quaternion_from_rpy(*rpy), axis=direction / norm))
        children = [j.child for j in joints]
        roots = [link for link in links if link not in children]
        if len(roots) != 1 or len(set(children)) != len(children):
            raise ValueError(f'the URDF is not a tree with one root (roots: {roots})')
        return cls(_parent_first(joints, roots[0]), roots[0], links)

    def transforms(self, positions: dict[str, float]) -> list[LinkTransform]:
        """The moving joints' transforms at ``positions`` (joint name -> value); a joint
        without a value is left out, as robot_state_publisher does."""
        out = []
        for joint in self.moving:
            q = positions.get(joint.name)
            if q is None:
                continue
            if joint.kind == 'prismatic':
                translation = joint.xyz + _rotate(joint.quaternion, joint.axis * q)
                rotation = joint.quaternion
            else:
                translation = joint.xyz
                rotation = quaternion_multiply(joint.quaternion,
                                               axis_angle_quaternion(joint.axis, q))
            out.append(LinkTransform(joint.parent, joint.child, translation, rotation))
        return out

    def static_transforms(self) -> list[LinkTransform]:
        return [LinkTransform(j.parent, j.child, j.xyz, j.quaternion) for j in self.fixed]


def _rotate(quaternion: np.ndarray, vector: np.ndarray) -> np.ndarray:
    u, w = quaternion[:3], quaternion[3]
    return vector + 2.0 * np.cross(u, np.cross(u, vector) + w * vector)


def _parent_first(joints: list[UrdfJoint], root: str) -> list[UrdfJoint]:
    by_parent = {}
    for joint in joints:
        by_parent.setdefault(joint.parent, []).append(joint)
    ordered, frontier = [], [root]
    while frontier:
        link = frontier.pop(0)
        for joint in by_parent.get(link, []):
            ordered.append(joint)
            frontier.append(joint.child)
    if len(ordered) != len(joints):
        raise ValueError('the URDF has joints not connected to its root link')
    return ordered
