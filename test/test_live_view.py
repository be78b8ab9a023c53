"""The live view's server (hylos_bringup.live_view.FoxgloveSink) against a plain WebSocket
client (the pinned ``websockets``), without ROS: what a client that connects and
subscribes at once is served.

A channel added while a client is connected is advertised to it before the SDK files it
for that client, so a subscription sent the instant the advertisement arrives can be
refused ("Unknown channel ID"; once in a few runs of test_visualization on loaded cores).
The channels declared before ``serve`` are the ones a client finds at connection, and
those are never refused.
"""

import json
import re
import struct
import time

import pytest
from hylos_bringup.live_view import FoxgloveSink

PROTOCOLS = ['foxglove.sdk.v1', 'foxglove.websocket.v1']
TF = bytes([0, 1, 0, 0]) + bytes(8)             # any CDR bytes: the sink never parses them
DESCRIPTION = bytes([0, 1, 0, 0]) + b'<robot/>'
CLIENTS = 20
WAIT = 10.0   # wall s for any one frame
DISCOVERY_WAIT = 8.0   # live_view's: ample for loopback discovery on loaded cores


def _next(ws, deadline: float):
    """The next frame: a parsed text op, or (subscription id, payload) for data."""
    frame = ws.recv(timeout=max(deadline - time.monotonic(), 0.01))
    if isinstance(frame, str):
        return json.loads(frame)
    assert frame[0] == 0x01, frame[:1]           # message data
    subscription, _ = struct.unpack_from('<IQ', frame, 1)
    return subscription, bytes(frame[13:])


@pytest.fixture
def sink():
    sink = FoxgloveSink('127.0.0.1', 0)
    sink.add_channel('/tf', 'tf2_msgs/msg/TFMessage')
    sink.add_channel('/robot_description', 'std_msgs/msg/String', transient_local=True)
    sink.write('/robot_description', DESCRIPTION, 0)
    yield sink
    sink.close()


def test_no_port_until_served():
    sink = FoxgloveSink('127.0.0.1', 0)
    try:
        assert sink.port is None
        assert sink.serve() == sink.port > 0
    finally:
        sink.close()


def test_a_client_that_subscribes_at_once_is_served_every_time(sink, caplog):
    from websockets.sync.client import connect
    port = sink.serve()
    for client in range(CLIENTS):
        with connect(f'ws://127.0.0.1:{port}', subprotocols=PROTOCOLS,
                     open_timeout=WAIT) as ws:
            deadline = time.monotonic() + WAIT
            assert _next(ws, deadline)['op'] == 'serverInfo'
            advertised = _next(ws, deadline)
            assert advertised['op'] == 'advertise'
            ids = {c['topic']: c['id'] for c in advertised['channels']}
            # Both in the first advertisement, subscribed the instant it arrived.
            assert set(ids) == {'/tf', '/robot_description'}
            ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                {'id': 1, 'channelId': ids['/tf']},
                {'id': 2, 'channelId': ids['/robot_description']}]}))
            got = {}
            while len(got) < 2:
                # The subscription reaches the server on its own thread: write until it
                # has (the first writes may find no subscriber).
                sink.write('/tf', TF, 1_000_000 * (client + 1))
                sink.resend_latched()
                try:
                    frame = _next(ws, min(deadline, time.monotonic() + 0.05))
                except TimeoutError:
                    assert time.monotonic() < deadline, (client, got)
                    continue
                assert isinstance(frame, tuple), (client, frame)   # no status: no refusal
                got[frame[0]] = frame[1]
            assert got == {1: TF, 2: DESCRIPTION}
    # A client leaving calls the listener's on_unsubscribe, which must exist (the SDK
    # logs a failed callback to Python's logging). Stopping waits for the clients' ends.
    sink.close()
    assert not [r.getMessage() for r in caplog.records if 'Callback failed' in r.getMessage()]


@pytest.mark.topic
def test_the_live_view_node_advertises_the_graphs_topics_at_connection(tmp_path):
    """``live_view`` started next to a publisher of /tf: the first advertisement has /tf,
    and a subscription sent at once gets the messages published after it, as CDR."""
    import rclpy
    from geometry_msgs.msg import TransformStamped
    from hylos_bringup.ros_env import lease_domain_id, node_process, ros_environment, stop_all
    from rclpy.serialization import deserialize_message
    from websockets.sync.client import connect

    from tf2_msgs.msg import TFMessage
    with lease_domain_id() as lease:
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=lease.domain_id)
        process = None
        try:
            node = rclpy.create_node('tf_source', context=context)
            publisher = node.create_publisher(TFMessage, '/tf', 10)
            transform = TransformStamped()
            transform.header.frame_id, transform.child_frame_id = 'odom', 'base_link'
            transform.transform.translation.x = 1.25
            log = tmp_path / 'live_view.log'
            process = node_process('hylos_bringup', 'live_view',
                                   ros_environment(lease.domain_id, tmp_path / 'ros_log'),
                                   ['--ros-args', '-p', 'port:=0', '-p',
                                    f'discovery_wait:={DISCOVERY_WAIT}'], log).start()
            deadline = time.monotonic() + 60.0
            url = None
            while url is None and time.monotonic() < deadline and process.running:
                publisher.publish(TFMessage(transforms=[transform]))
                time.sleep(0.1)
                found = re.search(r'serving Foxglove at (ws://127\.0\.0\.1:\d+)',
                                  log.read_text(errors='replace'))
                url = found and found.group(1)
            assert url, process.log_tail()
            with connect(url, subprotocols=PROTOCOLS, open_timeout=WAIT) as ws:
                assert _next(ws, deadline)['op'] == 'serverInfo'
                advertised = _next(ws, deadline)
                ids = {c['topic']: c['id'] for c in advertised['channels']}
                assert '/tf' in ids, sorted(ids)
                ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                    {'id': 5, 'channelId': ids['/tf']}]}))
                frame = None
                while not isinstance(frame, tuple) and time.monotonic() < deadline:
                    publisher.publish(TFMessage(transforms=[transform]))
                    try:
                        frame = _next(ws, min(deadline, time.monotonic() + 0.1))
                    except TimeoutError:
                        continue
                    assert isinstance(frame, tuple) or frame['op'] == 'advertise', frame
            assert isinstance(frame, tuple) and frame[0] == 5, frame
            (received,) = deserialize_message(frame[1], TFMessage).transforms
            assert received.child_frame_id == 'base_link'
            assert received.transform.translation.x == 1.25
        finally:
            if process is not None:
                assert stop_all([process])[0] == 0, process.log_tail()
            rclpy.try_shutdown(context=context)
