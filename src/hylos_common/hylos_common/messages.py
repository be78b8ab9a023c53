"""Message plumbing shared by the suite's nodes and the sim bridge: QoS, integer-ns stamps,
cached JointState name look-ups and preallocated outputs (docs/design.md, "Topics").

Per-message work stays small (cached look-ups, preallocated messages) so that the lock-step
pipeline stays well inside one control period.
"""

import array

import numpy as np
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

# docs/design.md, Topic contract: reliable, keep-last 10, volatile on every suite topic.
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                 reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def stamp_ns(stamp) -> int:
    """A builtin_interfaces/Time as integer nanoseconds (exact, no float rounding)."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def set_stamp(stamp, ns: int) -> None:
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def float_array(values) -> array.array:
    """An array.array('d'): the form rclpy's sequence<double> setters accept without a copy
    loop."""
    out = array.array('d')
    out.frombytes(np.ascontiguousarray(values, dtype=float).tobytes())
    return out


def all_finite(*arrays) -> bool:
    return all(bool(np.isfinite(a).all()) for a in arrays)


class JointIndex:
    """Maps a JointState's name list onto a fixed name order, caching the last layout."""

    def __init__(self, names):
        self.names = tuple(names)
        self._lookup = {name: i for i, name in enumerate(self.names)}
        self._layout = None
        self._index = None

    def index(self, names) -> np.ndarray:
        """Positions in the message of ``self.names``; ValueError naming missing joints."""
        if names != self._layout:
            positions = {name: i for i, name in enumerate(names)}
            if len(positions) != len(names):
                raise ValueError('duplicate joint names')
            missing = [name for name in self.names if name not in positions]
            if missing:
                raise ValueError(f'missing joints: {", ".join(missing)}')
            self._index = np.array([positions[name] for name in self.names], dtype=np.intp)
            self._layout = list(names)
        return self._index

    def read(self, msg, need_velocity: bool = True):
        """(position, velocity) in ``self.names`` order from a JointState; ValueError if
        fields are missing, of wrong length or not finite. velocity is None if not needed
        and absent."""
        index = self.index(msg.name)
        count = len(msg.name)
        if len(msg.position) != count:
            raise ValueError(f'{len(msg.position)} positions for {count} names')
        position = np.asarray(msg.position, dtype=float)[index]
        velocity = None
        if need_velocity or len(msg.velocity):
            if len(msg.velocity) != count:
                raise ValueError(f'{len(msg.velocity)} velocities for {count} names')
            velocity = np.asarray(msg.velocity, dtype=float)[index]
            if not np.isfinite(velocity).all():
                raise ValueError('non-finite velocity')
        if not np.isfinite(position).all():
            raise ValueError('non-finite position')
        return position, velocity


class JointStateWriter:
    """A preallocated JointState with fixed names: each publish writes only numbers."""

    def __init__(self, names, frame_id: str = '', velocity: bool = True, position: bool = True):
        self.msg = JointState()
        self.msg.header.frame_id = frame_id
        self.msg.name = list(names)
        count = len(names)
        self.position = self.velocity = None
        # The setters may copy: take the numpy views on the arrays the message holds.
        if position:
            self.msg.position = array.array('d', [0.0] * count)
            self.position = np.frombuffer(self.msg.position, dtype=float)
        if velocity:
            self.msg.velocity = array.array('d', [0.0] * count)
            self.velocity = np.frombuffer(self.msg.velocity, dtype=float)

    def stamped(self, stamp) -> JointState:
        """The message with ``stamp`` (a builtin_interfaces/Time, reused as is)."""
        self.msg.header.stamp = stamp
        return self.msg
