"""``live_view``: serve every topic of a running suite to Foxglove over its WebSocket
protocol (the pinned ``foxglove-sdk``), the same topics and encoding as the bag.

Open Foxglove, "Open connection", "Foxglove WebSocket", ``ws://127.0.0.1:8765``, and
load config/foxglove/hylos.json. The server binds to 127.0.0.1 by default: this machine
only (parameters ``host`` and ``port``; ``run_scenario --live --live-address``). The node
learns the graph for ``discovery_wait`` s before it serves, so that the topics already
there are in the first advertisement a client gets.

Messages go out as they travelled, CDR with the ``ros2msg`` schema, timed by the last
``clock`` (wall time without one). Foxglove's protocol has no latching, so a latched
topic's last message (robot_description, /tf_static, terrain) is sent again soon after
each new subscription.
"""

import sys
import threading
import time

from hylos_bringup.bag import canonical_type
from hylos_bringup.messages import full_definition

DEFAULT_HOST, DEFAULT_PORT = '127.0.0.1', 8765
DISCOVERY_PERIOD = 1.0   # wall s between polls of the graph and latched re-sends
# Wall s to learn the graph before serving: a loopback graph's topics took 0.4 to 2.4 s to
# be seen by a new node on the 2-core machine.
DISCOVERY_WAIT = 3.0


class FoxgloveSink:
    """What TopicRecorder writes to (add_channel, write, as BagWriter), served live."""

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 name: str = 'hylos'):
        import foxglove
        self._foxglove = foxglove
        self._address = (host, port, name)
        self.context = foxglove.Context()
        self.server = None
        self.port = None
        self._channels = {}
        self._latched: dict[str, bytes | None] = {}
        self._resend: set[str] = set()
        self._lock = threading.Lock()

    def serve(self) -> int:
        """Start the server; returns its port. Add the channels known in advance first:
        those a client finds at connection. A channel added while a client is connected
        is advertised to it before the server files it for that client (foxglove-sdk
        0.30.3), so a subscription sent the instant the advertisement arrives can be
        refused ("Unknown channel ID"); the client has to subscribe again."""
        host, port, name = self._address
        self.server = self._foxglove.start_server(name=name, host=host, port=port,
                                                  context=self.context,
                                                  server_listener=self)
        self.port = self.server.port
        return self.port

    def add_channel(self, topic: str, type_name: str, transient_local: bool = False) -> None:
        if topic in self._channels:
            return
        type_name = canonical_type(type_name)
        schema = self._foxglove.Schema(name=type_name, encoding='ros2msg',
                                       data=full_definition(type_name).encode('utf-8'))
        self._channels[topic] = self._foxglove.Channel(
            topic, message_encoding='cdr', schema=schema, context=self.context)
        if transient_local:
            self._latched[topic] = None

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        data = bytes(data)
        # Without a clock yet (a real robot has none) the SDK stamps the wall time.
        self._channels[topic].log(data, log_time=log_time_ns or None)
        if topic in self._latched:
            self._latched[topic] = data

    # ServerListener: called on the server's thread.
    def on_subscribe(self, client, channel) -> None:
        if channel.topic in self._latched:
            with self._lock:
                self._resend.add(channel.topic)

    def on_unsubscribe(self, client, channel) -> None:
        """Nothing to do (the SDK calls it when a client leaves)."""

    def resend_latched(self) -> None:
        """Send the latched topics that were subscribed since the last call again."""
        with self._lock:
            topics, self._resend = self._resend, set()
        for topic in topics:
            if self._latched.get(topic) is not None:
                self._channels[topic].log(self._latched[topic])

    def close(self) -> None:
        if self.server is not None:
            self.server.stop()
            self.server = None


class Tee:
    """One recorder, two sinks: the bag and the live view of ``run_scenario --live``."""

    def __init__(self, *sinks):
        self.sinks = sinks

    def add_channel(self, topic: str, type_name: str, transient_local: bool = False) -> None:
        for sink in self.sinks:
            sink.add_channel(topic, type_name, transient_local=transient_local)

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        for sink in self.sinks:
            sink.write(topic, data, log_time_ns, publish_time_ns=publish_time_ns)


def _parameters():
    """(name, default, descriptor) of the node's parameters."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    return (
        ('host', DEFAULT_HOST, ParameterDescriptor(
            description='address the server binds to (127.0.0.1: this machine only)',
            read_only=True)),
        ('port', DEFAULT_PORT, ParameterDescriptor(
            description='TCP port of the server (0: any free port, logged at start)',
            read_only=True, integer_range=[IntegerRange(from_value=0, to_value=65535,
                                                        step=1)])),
        ('discovery_wait', DISCOVERY_WAIT, ParameterDescriptor(
            description='wall s to learn the graph before serving: the topics found by '
                        'then are in the first advertisement a client gets; later ones are '
                        'advertised as they appear (docs/visualization.md)',
            read_only=True, floating_point_range=[FloatingPointRange(
                from_value=0.0, to_value=60.0, step=0.0)])),
    )


def main(args=None) -> int:
    from hylos_common.cli import print_usage, wants_help
    if wants_help(args):
        print_usage(__doc__)
        return 0
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from hylos_bringup.recorder import TopicRecorder

    rclpy.init(args=args)
    node = sink = None
    try:
        node = rclpy.create_node('live_view')
        host, port, wait = (node.declare_parameter(name, default, description).value
                            for name, default, description in _parameters())
        sink = FoxgloveSink(str(host), int(port))
        recorder = TopicRecorder(node, sink)

        def poll() -> None:
            recorder.discover()
            sink.resend_latched()

        executor = SingleThreadedExecutor()
        executor.add_node(node)
        # Learn the graph first, so that the topics already there are advertised at
        # connection (FoxgloveSink.serve).
        learnt = time.monotonic() + wait
        while time.monotonic() < learnt:
            executor.spin_once(timeout_sec=0.1)
        poll()
        sink.serve()
        node.create_timer(DISCOVERY_PERIOD, poll)
        node.get_logger().info(f'serving Foxglove at ws://{host}:{sink.port} '
                               f'({len(recorder.counts)} topics so far)')
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except OSError as error:
        print(f'live_view: error: {error}', file=sys.stderr)
        return 1
    finally:
        if sink is not None:
            sink.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
