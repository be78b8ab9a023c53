"""A trivial command source for the lock-step bridge: answers every ``joint_states``
with a constant ``joint_commands`` carrying the same stamp (tests and benchmarks)."""

import math
import time

import numpy as np
from hylos_description.geometry import JOINT_NAMES
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState


def command_message(alpha_rate=0.0, beta_rate=0.0, steer=0.0, wheel_rate=0.0) -> JointState:
    """A ``joint_commands`` message: rates for alpha, beta, wheel, angles for steer, NaN
    in the unused fields (docs/design.md, Topic contract). Scalars apply to all four legs."""
    velocity = np.full(16, math.nan)
    position = np.full(16, math.nan)
    velocity[0::4] = alpha_rate
    velocity[1::4] = beta_rate
    velocity[3::4] = wheel_rate
    position[2::4] = steer
    msg = JointState()
    msg.name = list(JOINT_NAMES)
    msg.velocity = velocity.tolist()
    msg.position = position.tolist()
    return msg


class CommandEcho(Node):
    """Publishes ``command`` stamped with each ``joint_states`` stamp it receives."""

    def __init__(self, command: JointState, name: str = 'command_echo', **kwargs):
        super().__init__(name, **kwargs)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.command = command
        self.publisher = self.create_publisher(JointState, 'joint_commands', qos)
        self.create_subscription(JointState, 'joint_states', self._on_states, qos)
        self.stamps = []
        self.first_wall = None
        self.last_wall = None

    def _on_states(self, msg: JointState) -> None:
        self.command.header.stamp = msg.header.stamp
        self.publisher.publish(self.command)
        now = time.monotonic()
        if self.first_wall is None:
            self.first_wall = now
        self.last_wall = now
        self.stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
