"""See the rover (issue 12): one short run of ``run_scenario --video --live``, watched
over the live WebSocket while it lasts, then its bag read with an independent reader
(``rosbags``) and its video decoded.

Checked: /tf carries odom -> base_link equal to ``odom`` at every stamp and, with
/tf_static, a tree in which every URDF link is reachable from odom; the terrain marker's
vertices lie on the terrain; robot_description is the URDF; the video has the frames and
size it should; the live view serves /tf to a plain WebSocket client.
"""

import json
import math
import queue
import re
import struct
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hylos_bringup.scenario import load_scenario, terrain_parameters
from hylos_bringup.video import FPS, GIF_EVERY, GIF_SCALE, SIZE, frame_times
from hylos_description.link_tree import LinkTree
from hylos_sim_bridge.terrain import make_terrain

from hylos_bringup import analysis

ROOT = Path(__file__).resolve().parents[1]
RUNNER = ROOT / 'install' / 'hylos_bringup' / 'lib' / 'hylos_bringup' / 'run_scenario'
SCENARIO, DURATION = 'asymmetric', 3.0
LIVE_TIMEOUT = 120.0    # wall s for the live view to serve /tf (start-up on loaded cores)

pytestmark = pytest.mark.closed_loop


def _watch_live(url: str, received: dict) -> None:
    """Subscribe to /tf over the Foxglove WebSocket protocol (the SDK's v1 and the older
    name of the same protocol) and keep the first message, and the topics of each
    advertisement. Every /tf channel advertised is subscribed (should the server advertise
    it again under a new id); what went wrong is kept for the test's message: the error
    that ended the watch, the data frames seen, the text ops (with a refusal's status)."""
    from websockets.sync.client import connect
    deadline = time.monotonic() + LIVE_TIMEOUT
    protocols = ['foxglove.sdk.v1', 'foxglove.websocket.v1']
    received['frames'] = 0
    try:
        # No frame size limit: a frame over the client's default 1 MiB would end the
        # connection, and the watch with it.
        with connect(url, subprotocols=protocols, open_timeout=30, max_size=None) as ws:
            subscriptions = {}
            while time.monotonic() < deadline and 'tf' not in received:
                try:
                    frame = ws.recv(timeout=1.0)
                except TimeoutError:
                    continue
                if isinstance(frame, str):
                    message = json.loads(frame)
                    received.setdefault('ops', []).append(
                        message.get('op') if message.get('op') != 'status' else message)
                    if message.get('op') != 'advertise':
                        continue
                    received.setdefault('advertised', []).append(
                        [c['topic'] for c in message['channels']])
                    for channel in message['channels']:
                        if channel['topic'] == '/tf' and channel['id'] not in subscriptions:
                            received['channel'] = channel
                            subscriptions[channel['id']] = len(subscriptions) + 7
                            ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                                {'id': subscriptions[channel['id']],
                                 'channelId': channel['id']}]}))
                            received.setdefault('subscribed_at', time.monotonic())
                elif frame[0] == 0x01:   # message data: opcode, subscription id, log time
                    received['frames'] += 1
                    subscription, log_time = struct.unpack_from('<IQ', frame, 1)
                    if subscription in subscriptions.values():
                        received['tf'] = bytes(frame[13:])
    except Exception as error:  # noqa: BLE001 - reported by the test
        received['error'] = repr(error)


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    """The results folder of one run, and what the live view served during it."""
    out = tmp_path_factory.mktemp('results')
    proc = subprocess.Popen(
        [str(RUNNER), SCENARIO, '--duration', str(DURATION), '--video', '--live',
         '--live-address', '127.0.0.1:0', '--output', str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True)
    lines, received = queue.Queue(), {}
    reader = threading.Thread(target=lambda: [lines.put(line) for line in proc.stderr],
                              daemon=True)
    reader.start()
    watcher, log = None, []
    try:
        deadline = time.monotonic() + 280
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                line = lines.get(timeout=0.5)
            except queue.Empty:
                continue
            log.append(line)
            found = re.search(r'live view at (ws://127\.0\.0\.1:\d+)', line)
            if found and watcher is None:
                watcher = threading.Thread(target=_watch_live, args=(found.group(1), received),
                                           daemon=True)
                watcher.start()
        proc.wait(timeout=max(deadline - time.monotonic(), 1.0))
        received['run_ended_at'] = time.monotonic()
        stdout = proc.stdout.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    if watcher is not None:
        watcher.join(timeout=10)
    reader.join(timeout=5)
    while not lines.empty():
        log.append(lines.get())
    assert proc.returncode == 0, ''.join(log) + stdout
    folder = sorted((out / SCENARIO).iterdir())[-1]
    return folder, received, ''.join(log)


def _bag_messages(folder: Path, topics) -> dict:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    found = {topic: [] for topic in topics}
    with Reader(folder / 'bag') as reader:
        connections = [c for c in reader.connections if c.topic in found]
        for connection, _, raw in reader.messages(connections=connections):
            found[connection.topic].append(store.deserialize_cdr(raw, connection.msgtype))
    return found


@pytest.fixture(scope='module')
def bag(run):
    return _bag_messages(run[0], ('/tf', '/tf_static', '/terrain', '/robot_description',
                                  '/odom'))


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_tf_odom_to_base_link_is_the_odometry(bag):
    odometry = {_ns(m.header.stamp): m.pose.pose for m in bag['/odom']}
    transforms = {_ns(t.header.stamp): t.transform for m in bag['/tf'] for t in m.transforms
                  if (t.header.frame_id, t.child_frame_id) == ('odom', 'base_link')}
    assert len(transforms) >= 0.9 * DURATION * 100
    # Every odometry stamp has its transform, up to where the recording of /tf stopped.
    assert set(transforms) == {s for s in odometry if s <= max(transforms)}
    for stamp, t in transforms.items():
        pose = odometry[stamp]
        assert (t.translation.x, t.translation.y, t.translation.z) == (
            pose.position.x, pose.position.y, pose.position.z)
        assert (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w) == (
            pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w)
    publishers = {t.child_frame_id for m in bag['/tf'] for t in m.transforms
                  if t.header.frame_id == 'odom'}
    assert publishers == {'base_link'}


def test_every_urdf_link_is_reachable_from_odom_and_world(bag):
    urdf = bag['/robot_description'][0].data
    links = LinkTree.from_urdf(urdf).links
    assert len(links) == 1 + 4 * 4
    parent = {}
    for m in bag['/tf'] + bag['/tf_static']:
        for t in m.transforms:
            assert parent.setdefault(t.child_frame_id, t.header.frame_id) == t.header.frame_id
    for link in links:
        chain, frame = [link], link
        while frame in parent and len(chain) < 20:
            frame = parent[frame]
            chain.append(frame)
        assert 'odom' in chain and chain[-1] == 'world', chain
    # The link tree moves with every joint_states: one /tf of the bridge per step.
    moving = [m for m in bag['/tf'] if any(t.child_frame_id == 'fl_wheel_link'
                                           for t in m.transforms)]
    assert len(moving) >= 0.9 * DURATION * 100


def test_terrain_marker_is_latched_and_lies_on_the_terrain(run, bag):
    from rosbags.rosbag2 import Reader
    with Reader(run[0] / 'bag') as reader:
        durability = {c.topic: c.ext.offered_qos_profiles[0].durability.name
                      for c in reader.connections
                      if c.topic in ('/terrain', '/tf_static', '/robot_description')}
    assert set(durability.values()) == {'TRANSIENT_LOCAL'}, durability
    (marker,) = bag['/terrain']
    assert marker.type == 11 and marker.header.frame_id == 'world'   # TRIANGLE_LIST
    points = np.array([(p.x, p.y, p.z) for p in marker.points])
    assert len(points) % 3 == 0 and len(points) >= 3000
    assert len(marker.colors) == len(points)
    scenario = load_scenario(SCENARIO)
    terrain = make_terrain(scenario.terrain.kind,
                           terrain_parameters(scenario.terrain, scenario.seed))
    heights = terrain.height(points[:, 0], points[:, 1])
    assert np.max(np.abs(points[:, 2] - heights)) < 1e-9
    assert np.ptp(points[:, 2]) >= 0.1       # the raised left track is there
    x_min, x_max, _, _ = terrain.extent
    assert points[:, 0].min() == pytest.approx(x_min) and points[:, 0].max() == \
        pytest.approx(x_max)


def test_video_has_the_frames_and_size_expected(run):
    import imageio.v2 as imageio
    from PIL import Image
    folder = run[0]
    t = analysis.read_timeseries(folder / 'timeseries.csv')['t']
    expected = len(frame_times(np.asarray(t), FPS))
    assert expected == pytest.approx(DURATION * FPS, abs=2)
    with imageio.get_reader(folder / 'video.mp4') as reader:
        assert reader.get_meta_data()['fps'] == pytest.approx(FPS)
        frames = [frame for frame in reader]
    assert len(frames) == expected
    assert frames[0].shape == (SIZE[1], SIZE[0], 3)
    # Not a blank picture: the sky, the ground and the rover differ.
    assert frames[-1].std() > 10.0
    with Image.open(folder / 'video.gif') as gif:
        # The GIF encoder merges identical consecutive frames (a rover standing still) and
        # adds up their durations: the whole length is what must match.
        shown = []
        for index in range(gif.n_frames):
            gif.seek(index)
            shown.append(gif.info['duration'])
        frame_ms = 1000.0 * GIF_EVERY / FPS
        assert sum(shown) == pytest.approx(math.ceil(expected / GIF_EVERY) * frame_ms,
                                           abs=gif.n_frames)
        assert gif.size == (SIZE[0] // GIF_SCALE, SIZE[1] // GIF_SCALE)
    with Image.open(folder / 'still.png') as still:
        assert still.size == SIZE


def test_live_view_serves_tf_to_a_websocket_client(run):
    from rclpy.serialization import deserialize_message

    from tf2_msgs.msg import TFMessage
    _, received, log = run
    assert 'channel' in received, (received.get('ops'), log)
    assert received['channel']['encoding'] == 'cdr'
    assert received['channel']['schemaName'] == 'tf2_msgs/msg/TFMessage'
    # Every channel found at connection, in one advertisement (the runner serves once the
    # channels of the suite's topics exist): a channel advertised to a connected client
    # can refuse a subscription sent at once (docs/visualization.md).
    first, *later = received['advertised']
    assert '/tf' in first and not later, later
    # How long the run lasted after the subscription.
    served_for = received['run_ended_at'] - received['subscribed_at']
    assert 'tf' in received, (f'subscribed {served_for:.2f} s before the run ended',
                              received.get('error'), received.get('frames'),
                              received.get('ops'), log)
    message = deserialize_message(received['tf'], TFMessage)
    assert {t.child_frame_id for t in message.transforms} & {'base_link', 'fl_link1'}
