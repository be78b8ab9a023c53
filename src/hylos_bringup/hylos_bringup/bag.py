"""MCAP bags of ROS 2 serialized messages that ``ros2 bag`` and Foxglove open.

The writer stores messages exactly as they travelled (CDR bytes from raw subscriptions),
with the ``ros2`` profile: schema encoding ``ros2msg`` with the complete definition,
message encoding ``cdr`` and the ``offered_qos_profiles`` channel metadata rosbag2 reads.
Log times are simulated time in nanoseconds, so the bag replays the run; publish times
are the publishers' send times.
"""

import dataclasses
import functools
from collections.abc import Iterable, Iterator
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from hylos_bringup.messages import full_definition, message_class, split_type_name

# rosbag2 (Jazzy) QoS profile of a reliable, volatile, keep-last-10 publisher.
_QOS_TEMPLATE = """- history: 1
  depth: 10
  reliability: 1
  durability: {durability}
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: 1
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false
"""


def offered_qos_profiles(transient_local: bool = False) -> str:
    return _QOS_TEMPLATE.format(durability=1 if transient_local else 2)


def canonical_type(type_name: str) -> str:
    package, name = split_type_name(type_name)
    return f'{package}/msg/{name}'


class BagWriter:
    """Append raw CDR messages to an MCAP file; channels are created on first use."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = open(self.path, 'wb')
        self._writer = Writer(self._stream, compression=CompressionType.ZSTD)
        self._writer.start(profile='ros2', library='hylos_bringup')
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self.topics: dict[str, tuple[str, bool]] = {}
        self.message_count = 0
        self.first_ns: int | None = None
        self.last_ns = 0

    def add_channel(self, topic: str, type_name: str, transient_local: bool = False) -> int:
        if topic in self._channels:
            return self._channels[topic]
        type_name = canonical_type(type_name)
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding='ros2msg',
                data=full_definition(type_name).encode('utf-8'))
        self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=self._schemas[type_name],
            metadata={'offered_qos_profiles': offered_qos_profiles(transient_local)})
        self._sequence[topic] = 0
        self.topics[topic] = (type_name, transient_local)
        return self._channels[topic]

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Write one message of a topic registered with :meth:`add_channel`; the publish
        time defaults to the log time."""
        self._sequence[topic] += 1
        publish = int(log_time_ns if publish_time_ns is None else publish_time_ns)
        self._writer.add_message(channel_id=self._channels[topic], log_time=int(log_time_ns),
                                 data=bytes(data), publish_time=publish,
                                 sequence=self._sequence[topic])
        self.message_count += 1
        if self.first_ns is None:
            self.first_ns = int(log_time_ns)
        self.last_ns = max(self.last_ns, int(log_time_ns))

    def close(self) -> None:
        if not self._stream.closed:
            self._writer.finish()
            self._stream.close()

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_metadata(bag: BagWriter) -> Path:
    """rosbag2's ``metadata.yaml`` next to the file, so ``ros2 bag info/play <folder>``
    works as on a bag ``ros2 bag record -s mcap`` wrote (format version 9, Jazzy)."""
    import yaml
    start = bag.first_ns or 0
    duration = max(bag.last_ns - start, 0)
    topics = [{'topic_metadata': {
        'name': topic, 'type': type_name, 'serialization_format': 'cdr',
        'offered_qos_profiles': offered_qos_profiles(latched), 'type_description_hash': ''},
        'message_count': bag._sequence[topic]}
        for topic, (type_name, latched) in bag.topics.items()]
    info = {'rosbag2_bagfile_information': {
        'version': 9, 'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': bag.message_count, 'topics_with_message_count': topics,
        'compression_format': '', 'compression_mode': '',
        'relative_file_paths': [bag.path.name],
        'files': [{'path': bag.path.name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': bag.message_count}],
        'custom_data': {}, 'ros_distro': 'jazzy'}}
    path = bag.path.parent / 'metadata.yaml'
    path.write_text(yaml.safe_dump(info, sort_keys=False), encoding='utf-8')
    return path


def read_bag(path: str | Path, topics: Iterable[str] | None = None,
             log_time_order: bool = True) -> Iterator[tuple[str, str, int, object, int]]:
    """(topic, type name, log time ns, message, publish time ns) in log-time order, or in
    the file's order (``log_time_order`` False: the same for a bag BagWriter wrote, whose
    log times never decrease, without the reader's merge of every message through a heap).

    The messages come from rosbags' pure-Python CDR decoder for Jazzy's types: dataclasses
    with the ROS message's fields (float arrays as numpy arrays), a third to a half of
    what rclpy's ``deserialize_message`` costs on these small messages, where the
    analysis of a 38 s run decodes 80,000 of them. A type rosbags does not know, or bytes
    it refuses, are decoded by rclpy."""
    from rclpy.serialization import deserialize_message
    from rosbags.serde import SerdeError
    store = _typestore()
    wanted = None if topics is None else set(topics)
    rclpy_classes = {}
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        for schema, channel, message in reader.iter_messages(
                topics=None if wanted is None else sorted(wanted),
                log_time_order=log_time_order):
            decoded = None
            if schema.name in store.types:
                try:
                    decoded = store.deserialize_cdr(message.data, schema.name)
                except SerdeError:
                    decoded = None   # e.g. padding after the last field: rclpy reads it
            if decoded is None:
                if schema.name not in rclpy_classes:
                    rclpy_classes[schema.name] = message_class(schema.name)
                decoded = deserialize_message(message.data, rclpy_classes[schema.name])
            yield channel.topic, schema.name, message.log_time, decoded, message.publish_time


def message_fields(message) -> list[str]:
    """The field names of a message :func:`read_bag` decoded (rosbags or rclpy)."""
    if hasattr(message, 'get_fields_and_field_types'):
        return list(message.get_fields_and_field_types())
    return [f.name for f in dataclasses.fields(message) if not f.name.startswith('__')]


@functools.cache
def _typestore():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def bag_topics(path: str | Path) -> dict[str, tuple[str, int]]:
    """topic -> (type name, message count), from the bag's summary."""
    with open(path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    if summary is None or summary.statistics is None:
        return {}
    counts = summary.statistics.channel_message_counts
    return {channel.topic: (summary.schemas[channel.schema_id].name,
                            counts.get(channel_id, 0))
            for channel_id, channel in summary.channels.items()}
