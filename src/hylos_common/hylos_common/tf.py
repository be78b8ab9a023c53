"""``/tf`` and ``/tf_static`` (tf2_msgs/TFMessage) for the suite: QoS as tf2_ros sets them
and preallocated messages, so that a node writes only numbers per step (REP-105).
"""

from collections.abc import Iterable

from geometry_msgs.msg import TransformStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from tf2_msgs.msg import TFMessage

# tf2_ros's TransformBroadcaster and StaticTransformBroadcaster profiles. /tf and
# /tf_static are absolute, as tf2 listeners expect whatever the node's namespace.
TF_TOPIC, TF_STATIC_TOPIC = '/tf', '/tf_static'
TF_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
TF_STATIC_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)


def create_tf_publisher(node, static: bool = False):
    """A publisher of ``/tf`` (or ``/tf_static``, latched) on ``node``."""
    if static:
        return node.create_publisher(TFMessage, TF_STATIC_TOPIC, TF_STATIC_QOS)
    return node.create_publisher(TFMessage, TF_TOPIC, TF_QOS)


def set_transform(transform: TransformStamped, translation, rotation) -> None:
    """Write a translation (3,) and a unit quaternion (x, y, z, w) into ``transform``."""
    t, r = transform.transform.translation, transform.transform.rotation
    t.x, t.y, t.z = float(translation[0]), float(translation[1]), float(translation[2])
    r.x, r.y, r.z, r.w = (float(rotation[0]), float(rotation[1]), float(rotation[2]),
                          float(rotation[3]))


class TfWriter:
    """A preallocated TFMessage of fixed (parent, child) frames."""

    def __init__(self, frames: Iterable[tuple[str, str]]):
        self.msg = TFMessage()
        self.index = {}
        for i, (parent, child) in enumerate(frames):
            transform = TransformStamped()
            transform.header.frame_id, transform.child_frame_id = parent, child
            self.msg.transforms.append(transform)
            self.index[child] = i

    def transform(self, child: str) -> TransformStamped:
        return self.msg.transforms[self.index[child]]

    def stamped(self, stamp) -> TFMessage:
        """The message with every transform stamped ``stamp`` (builtin_interfaces/Time)."""
        for transform in self.msg.transforms:
            transform.header.stamp = stamp
        return self.msg
