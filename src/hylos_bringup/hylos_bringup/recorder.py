"""Record every topic of a ROS graph to an MCAP bag, as ``ros2 bag record -a`` would.

Raw subscriptions hand over the serialized CDR bytes, which go to the bag untouched and
are never deserialized: ``clock``'s stamp, read from its bytes, stamps the bag in
simulated time and drives the run. The log
time is the simulated time of the last ``clock`` received; the publish time is the
publisher's send time (as rosbag2 records it), which orders the messages of one publisher
exactly, whatever the order they were delivered in. Topics
appear while the run starts, so the graph is polled and new topics are subscribed.

The stamp of every message that opens with a header is read from its bytes, so that the
runner knows what has arrived: it starts the run once every topic has been heard and ends
it once every topic has reached the last step (run_scenario), whatever the delivery delays.
"""

from collections.abc import Callable

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hylos_bringup.bag import BagWriter
from hylos_bringup.messages import message_class

# A deep reader queue: in lock-step the bridge never waits for the recorder, so the
# recorder must absorb bursts without losing samples.
RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
LATCHED_TOPICS = ('robot_description', 'tf_static', 'terrain')


def _time_at(data: bytes, offset: int, order: str) -> int:
    """A CDR builtin_interfaces/Time (int32 sec, uint32 nanosec) at ``offset``, in ns."""
    sec = int.from_bytes(data[offset:offset + 4], order, signed=True)
    return sec * 1_000_000_000 + int.from_bytes(data[offset + 4:offset + 8], order)


def stamp_of(data: bytes) -> int:
    """The opening stamp (ns) of a CDR message whose first field is a Header or a Time: it
    follows the 4-byte encapsulation header (bytes 0-1 say the byte order)."""
    return _time_at(data, 4, 'little' if data[1] & 1 else 'big')


def first_element_stamp(data: bytes) -> int:
    """The opening stamp (ns) of the first element of a CDR message whose first field is a
    sequence of stamped messages (tf2_msgs/TFMessage): after the encapsulation header and
    the uint32 length; -1 for an empty sequence."""
    order = 'little' if data[1] & 1 else 'big'
    if int.from_bytes(data[4:8], order) == 0:
        return -1
    return _time_at(data, 8, order)


def stamp_reader(cls) -> Callable[[bytes], int] | None:
    """How to read the opening stamp of ``cls``'s messages: :func:`stamp_of` for a message
    that opens with a Header or a Time, :func:`first_element_stamp` for one that opens
    with a sequence of such messages (the TF topics); None for any other."""
    first = next(iter(cls.get_fields_and_field_types().values()), None)
    if first in ('std_msgs/Header', 'builtin_interfaces/Time'):
        return stamp_of
    if first and first.startswith('sequence<') and '/' in first:
        element = message_class(first[len('sequence<'):].split(',')[0].rstrip('>'))
        if stamp_reader(element) is stamp_of:
            return first_element_stamp
    return None


class TopicRecorder:
    """Subscribes ``node`` to every topic it can decode and writes each message to ``bag``.

    ``on_clock(t_ns)`` is called with each simulated time received on ``clock``.
    ``last_stamps`` holds, per topic that opens with a stamp (or a sequence of stamped
    messages: /tf), the newest stamp received.
    """

    def __init__(self, node: Node, bag: BagWriter,
                 on_clock: Callable[[int], None] | None = None):
        self.node = node
        self.bag = bag
        self.on_clock = on_clock
        self.now_ns = 0
        self.counts: dict[str, int] = {}
        self._subscriptions = {}
        self.skipped: dict[str, str] = {}
        self.last_stamps: dict[str, int] = {}

    def subscribe(self, topic: str, type_name: str) -> bool:
        """Record ``topic`` (absolute or relative to the node's namespace)."""
        name = self.node.resolve_topic_name(topic)
        if name in self._subscriptions or name in self.skipped:
            return False
        try:
            cls = message_class(type_name)
            self.bag.add_channel(name, type_name,
                                 transient_local=name.rsplit('/', 1)[-1] in LATCHED_TOPICS)
        except (ValueError, FileNotFoundError) as error:
            self.skipped[name] = str(error)
            return False
        qos = LATCHED_QOS if name.rsplit('/', 1)[-1] in LATCHED_TOPICS else RECORD_QOS
        is_clock = name.rsplit('/', 1)[-1] == 'clock' and type_name.endswith('Clock')
        self.counts[name] = 0
        self._subscriptions[name] = self.node.create_subscription(
            cls, name, self._recorder_of(name, is_clock, stamp_reader(cls)), qos, raw=True)
        return True

    def resolve(self, topic: str) -> str:
        return self.node.resolve_topic_name(topic)

    def publisher_count(self, topic: str) -> int:
        """Publishers matched by the recording subscription of ``topic`` (0 if none)."""
        subscription = self._subscriptions.get(self.resolve(topic))
        return subscription.get_publisher_count() if subscription is not None else 0

    def _recorder_of(self, name: str, is_clock: bool, stamp: Callable[[bytes], int] | None):
        # Two arguments: rclpy then passes the message info with the publisher's send time.
        def record(data: bytes, info) -> None:
            self._record(name, data, is_clock, info.get('source_timestamp', 0))
            if stamp is not None:
                self.last_stamps[name] = max(self.last_stamps.get(name, -1), stamp(data))
        return record

    def discover(self) -> list[str]:
        """Subscribe to every topic of the graph not yet recorded; returns the new ones."""
        added = []
        for name, types in self.node.get_topic_names_and_types():
            if types and self.subscribe(name, types[0]):
                added.append(name)
        return added

    def _record(self, name: str, data: bytes, is_clock: bool, sent_ns: int) -> None:
        if is_clock:
            self.now_ns = max(self.now_ns, stamp_of(data))
        self.bag.write(name, data, self.now_ns, publish_time_ns=sent_ns)
        self.counts[name] += 1
        if is_clock and self.on_clock is not None:
            self.on_clock(self.now_ns)
