"""The runner's pieces on synthetic data: figures, the MCAP bag (decoded by an independent
decoder from the schemas we write), the bag-to-time-series join, plots and compare."""

import json
import math
import tracemalloc

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import WrenchStamped
from hylos_bringup.bag import BagWriter, bag_topics, read_bag, write_metadata
from hylos_bringup.messages import full_definition
from hylos_bringup.recorder import first_element_stamp, stamp_of, stamp_reader
from hylos_bringup.scenario import load_scenario, reference_trajectory
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String

from hylos_bringup import analysis, compare, metrics, plots

LEGS = ('fl', 'fr', 'rl', 'rr')
JOINTS = [f'{leg}_{kind}' for leg in LEGS for kind in ('alpha', 'beta', 'steer', 'wheel')]


# --- metrics ---------------------------------------------------------------------------

def test_attitude_errors_ignore_the_settling_window():
    t = np.linspace(0.0, 2.0 + 4.0 * math.pi, 2001)   # two periods after settling
    actual = np.radians(np.where(t < 2.0, 20.0, 2.0 * np.sin(t - 2.0)))
    peak, rms = metrics.attitude_errors(t, actual, np.zeros_like(t), settle_time=2.0)
    assert peak == pytest.approx(2.0, abs=1e-3)
    assert rms == pytest.approx(math.sqrt(2.0), rel=0.01)
    assert metrics.attitude_errors(t, actual, np.zeros_like(t))[0] == pytest.approx(20.0)


def test_cross_track_is_the_distance_to_the_polyline():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    points = np.array([[0.5, 0.1], [1.2, 0.5], [2.0, 2.0], [-1.0, 0.0]])
    assert np.allclose(metrics.cross_track_errors(points, path),
                       [0.1, 0.2, math.sqrt(2.0), 1.0])
    errors = metrics.path_errors(np.arange(4.0), points, path, np.array([-1.0, 0.5]))
    assert errors['final_position_error_m'] == pytest.approx(0.5)
    assert errors['cross_track_max_m'] == pytest.approx(math.sqrt(2.0))


def test_cross_track_of_a_long_run_is_the_same_in_bounded_memory():
    """A 10-minute soak (60,000 samples against a path of 6,000) once took 24 GB in one
    broadcast: the blocks give the same distances (the brute force below, point by point)
    with memory bounded by the block, not by samples x path points."""
    rng = np.random.default_rng(3)
    path = np.cumsum(rng.normal(size=(3000, 2)) * 0.01, axis=0)
    points = path[rng.integers(0, len(path), 10000)] + rng.normal(size=(10000, 2)) * 0.05
    tracemalloc.start()
    errors = metrics.cross_track_errors(points, path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 300e6, peak                        # all pairs at once: about 2 GB
    a, ab = path[:-1], np.diff(path, axis=0)
    for k in rng.integers(0, len(points), 50):
        u = np.clip(((points[k] - a) * ab).sum(axis=1) / (ab * ab).sum(axis=1), 0.0, 1.0)
        brute = np.min(np.hypot(*(points[k] - a - u[:, None] * ab).T))
        assert errors[k] == pytest.approx(brute, abs=1e-12)


def test_vertical_loads_rotate_base_forces_to_the_world_vertical():
    # On a platform pitched nose-down by 30 deg, a world-vertical 10 N shows in base_link
    # as R^T (0, 0, 10) = (-10 sin 30, 0, 10 cos 30); it must come back as 10 N.
    pitch = math.radians(30.0)
    forces = np.tile([-10 * math.sin(pitch), 0.0, 10 * math.cos(pitch)], (1, 4, 1))
    loads = metrics.vertical_loads(forces, np.array([0.0]), np.array([pitch]))
    assert np.allclose(loads, 10.0)
    roll = math.radians(20.0)
    forces = np.tile([0.0, 10 * math.sin(roll), 10 * math.cos(roll)], (1, 4, 1))
    assert np.allclose(metrics.vertical_loads(forces, np.array([roll]), np.array([0.0])), 10.0)


def test_load_spread_and_lift_off():
    loads = np.array([[30.0, 30.0, 27.0, 33.0]] * 10)
    spread = metrics.load_spread(loads)
    assert spread['load_spread'] == pytest.approx(0.2)
    assert spread['load_max_deviation'] == pytest.approx(0.1)
    t = np.arange(100) * 0.01
    norms = np.full((100, 4), 30.0)
    norms[10:25, 2] = 0.0   # 0.15 s off the ground
    norms[50:52, 0] = 0.5
    lift = metrics.lift_off(t, norms, threshold=1.0)
    assert lift['lift_off_longest_s'] == pytest.approx([0.02, 0.0, 0.15, 0.0])
    assert metrics.longest_run(t, np.ones(100, bool)) == pytest.approx(1.0)


def test_contact_chatter_is_not_a_lift_off_but_a_real_one_is():
    t = np.arange(200) * 0.01
    chatter = np.tile([0.0, 60.0], 100)          # one physics step in two carries the load
    norms = np.column_stack([chatter, np.full(200, 30.0), np.full(200, 30.0),
                             np.where((t >= 0.5) & (t < 0.8), 0.0, 30.0)])
    lift = metrics.lift_off(t, norms, threshold=1.0, window=5)
    assert lift['lift_off_longest_s'][0] == 0.0
    assert lift['lift_off_longest_s'][3] == pytest.approx(0.3)
    raw = metrics.lift_off(t, norms, threshold=1.0)
    assert raw['lift_off_longest_s'][0] == pytest.approx(0.01)
    assert np.allclose(metrics.moving_average(np.full(7, 3.0), 4), 3.0)


def test_margin_recovery_counts_from_the_return_of_the_whole_stance():
    t = np.arange(300) * 0.01
    whole = ~((t >= 0.5) & (t < 0.9))               # a wheel in the air for 0.4 s
    margin = np.radians(np.where(t < 0.5, 20.0, np.where(t < 1.2, 0.5, 18.0)))
    figures = metrics.margin_recovery(t, margin, whole, math.radians(10.0))
    assert metrics.contact_returns(t, whole) == pytest.approx([0.9])
    assert figures['contact_returns'] == 1
    assert figures['margin_recovery_max_s'] == pytest.approx(0.3)
    never = metrics.margin_recovery(t, np.zeros_like(t), whole, math.radians(10.0))
    assert never['margin_recovery_max_s'] == pytest.approx(t[-1] - 0.9)
    assert metrics.margin_recovery(t, margin, np.ones_like(whole), 0.1) == {
        'margin_recovery_max_s': 0.0, 'contact_returns': 0}


def test_a_held_margin_never_crosses_a_change_of_stance():
    """The margins are evaluated on a stride (here every third step) and held between:
    the rear-right wheel in the air on a strided step and back on the next must not lend
    its three-wheel margin to the four-wheel steps after it, nor the four-wheel margin to
    a three-wheel step off the stride."""
    from hylos_description.geometry import load_default_geometry
    geometry = load_default_geometry()
    n = 300
    columns = {'t': np.arange(n) * 0.01, 'gt_roll': np.zeros(n), 'gt_pitch': np.zeros(n)}
    for i, leg in enumerate(LEGS):
        columns[f'alpha_{leg}'] = np.full(n, geometry.alpha_nominal[i])
        columns[f'beta_{leg}'] = np.full(n, geometry.beta_nominal[i])
        columns[f'steer_{leg}'] = np.zeros(n)
    contact = np.ones((n, 4), dtype=bool)
    contact[99, 3] = contact[151, 3] = False    # 99 on the stride of 3, 151 off it
    margins = np.degrees(analysis.stability_margins(columns, contact, max_evaluations=100))
    four = np.delete(margins, [99, 151])
    assert np.allclose(four, four[0]) and four[0] > 30.0
    assert abs(margins[99]) < 1.0 and margins[151] == pytest.approx(margins[99])


def test_odometry_drift_aligns_the_start_pose():
    s = np.linspace(0.0, 1.0, 11)
    gt = np.column_stack((2.0 + s * 0.0, 1.0 + s))          # heading +y from (2, 1)
    odom = np.column_stack((s, 0.02 * s))                     # heading +x from the origin
    drift = metrics.odometry_drift(gt, np.full(11, math.pi / 2), odom, np.zeros(11))
    assert drift['odometry_drift_m'] == pytest.approx(0.02, abs=1e-9)
    assert drift['distance_travelled_m'] == pytest.approx(1.0)


def test_slope_pitch_is_negative_climbing_and_zero_across():
    eta = math.radians(30.0)
    assert metrics.slope_pitch(eta, 0.0, np.array([0.0]))[0] == pytest.approx(-eta)
    assert metrics.slope_pitch(eta, math.pi / 2, np.array([0.0]))[0] == pytest.approx(0.0)
    assert metrics.slope_pitch(eta, math.pi, np.array([0.0]))[0] == pytest.approx(eta)


def test_load_ratio_min_sees_what_the_mean_hides():
    loads = np.full((100, 4), 30.0)
    loads[40, 1], loads[41, 1] = 0.0, 60.0        # one wheel reads 0 N for one sample
    ratios = metrics.load_ratio_min(loads)
    assert ratios[0] == pytest.approx(1.0) and ratios[1] == pytest.approx(0.0)
    assert metrics.load_spread(loads)['load_max_deviation'] < 0.01


def test_steering_swings_count_sign_changes_beyond_the_threshold_only():
    t = np.linspace(0.0, 10.0, 1001)
    gamma = np.column_stack((0.2 * np.sin(t), 1.0 * np.sin(t), 0.5 + 0.0 * t,
                             np.where(t < 5.0, 0.4, -0.1)))
    # sin(t) over 10 s crosses +-0.3 from one side to the other three times.
    assert metrics.steering_swings(gamma) == [0, 3, 0, 0]
    assert metrics.steering_swings(gamma, threshold=0.05) == [3, 3, 0, 1]


def test_advance_and_drift_against_the_plan():
    s = np.linspace(0.0, 0.15, 51)
    heading = math.radians(30.0)
    along = np.array([math.cos(heading), math.sin(heading)])
    across = np.array([-along[1], along[0]])
    reference = np.outer(s, along) + [1.0, 2.0]
    position = np.outer(0.9 * s, along) + np.outer(0.02 * np.sin(20 * s), across)
    figures = metrics.advance_and_drift(position, reference, heading)
    assert figures['advance_m'] == pytest.approx(0.9 * 0.15, abs=1e-3)
    assert figures['advance_ratio'] == pytest.approx(0.9, abs=1e-2)
    assert figures['sideways_drift_m'] == pytest.approx(0.02, abs=1e-3)


def test_tipped_over_by_angle():
    assert metrics.tipped_over(np.radians([0.0, 50.0]), np.zeros(2), math.radians(45.0))
    assert not metrics.tipped_over(np.radians([0.0, 40.0]), np.zeros(2), math.radians(45.0))


# --- bag -------------------------------------------------------------------------------

def _joint_state(t, positions, velocities=None, names=JOINTS):
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
    msg.name = list(names)
    msg.position = [float(v) for v in positions]
    msg.velocity = [float(v) for v in (velocities if velocities is not None
                                       else np.zeros(len(names)))]
    return msg


def _odom(t, x, y, roll=0.0):
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
    msg.header.frame_id = 'odom'
    msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
    msg.pose.pose.orientation.x = math.sin(roll / 2)
    msg.pose.pose.orientation.w = math.cos(roll / 2)
    return msg


def _wrench(t, fz):
    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
    msg.wrench.force.z = fz
    return msg


def test_definitions_are_complete_ros2msg():
    text = full_definition('nav_msgs/msg/Odometry')
    assert text.startswith('# This represents an estimate')
    for dep in ('std_msgs/msg/Header', 'builtin_interfaces/msg/Time',
                'geometry_msgs/msg/PoseWithCovariance', 'geometry_msgs/msg/Point',
                'geometry_msgs/msg/Quaternion', 'geometry_msgs/msg/Vector3'):
        assert text.count(f'\nMSG: {dep}\n') == 1, dep
    assert '=' * 80 + '\nMSG: ' in text


def _write_bag(path, steps=50, nan_imu_at=None, command_nan_in_used=False, extra=()):
    """A bag of ``steps`` synthetic steps; ``extra`` (topic, type, message) at time 0."""
    with BagWriter(path) as bag:
        for topic, kind, msg in extra:
            bag.add_channel(topic, kind)
            bag.write(topic, serialize_message(msg), 0)
        for topic, kind in (('/ground_truth/odom', 'nav_msgs/msg/Odometry'),
                            ('/joint_states', 'sensor_msgs/msg/JointState'),
                            ('/joint_commands', 'sensor_msgs/msg/JointState'),
                            ('/imu', 'sensor_msgs/msg/Imu'),
                            *[(f'/contact_forces/{leg}', 'geometry_msgs/msg/WrenchStamped')
                              for leg in LEGS]):
            bag.add_channel(topic, kind)
        for k in range(steps):
            t = 0.01 * k
            ns = int(round(t * 1e9))
            roll = math.radians(5.0) * math.sin(2 * math.pi * t)
            bag.write('/ground_truth/odom', serialize_message(_odom(t, 0.1 * t, 0.0, roll)), ns)
            positions = np.tile([0.0, -1.5, 0.1 * k, 0.0], 4)
            bag.write('/joint_states', serialize_message(_joint_state(t, positions)), ns)
            cmd = _joint_state(t, [math.nan if j % 4 != 2 else 0.2 for j in range(16)],
                               [0.0 if j % 4 != 2 else math.nan for j in range(16)])
            if command_nan_in_used and k == 3:
                cmd.velocity[0] = math.nan
            bag.write('/joint_commands', serialize_message(cmd), ns)
            imu = Imu()
            imu.header.stamp = cmd.header.stamp
            if k == nan_imu_at:
                imu.angular_velocity.x = math.nan
            bag.write('/imu', serialize_message(imu), ns)
            for i, leg in enumerate(LEGS):
                force = 0.0 if (leg == 'rl' and 20 <= k < 30) else 29.0 + i
                bag.write(f'/contact_forces/{leg}', serialize_message(_wrench(t, force)), ns)
    return bag


def test_bag_round_trip_with_rclpy_and_an_independent_decoder(tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    path = tmp_path / 'bag_0.mcap'
    bag = _write_bag(path, steps=5)
    messages = list(read_bag(path, topics=['/joint_states']))
    assert len(messages) == 5
    assert list(messages[2][3].name) == JOINTS
    assert messages[2][3].position[2] == pytest.approx(0.2)
    assert messages[2][2] == 20_000_000
    # mcap_ros2 builds its decoders from the ros2msg schema text alone.
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        decoded = {}
        for schema, channel, _, msg in reader.iter_decoded_messages():
            assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
            assert 'offered_qos_profiles' in channel.metadata
            decoded.setdefault(channel.topic, msg)
    assert decoded['/ground_truth/odom'].header.frame_id == 'odom'
    assert decoded['/contact_forces/fr'].wrench.force.z == pytest.approx(30.0)
    assert bag_topics(path)['/imu'] == ('sensor_msgs/msg/Imu', 5)
    info = yaml.safe_load(write_metadata(bag).read_text())['rosbag2_bagfile_information']
    assert info['storage_identifier'] == 'mcap' and info['message_count'] == 5 * 8
    assert info['relative_file_paths'] == ['bag_0.mcap']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert counts['/joint_commands'] == 5


def test_read_run_joins_topics_and_finds_non_finite_values(tmp_path):
    path = tmp_path / 'bag_0.mcap'
    _write_bag(path, steps=50, nan_imu_at=7)
    columns, checks = analysis.read_run(path)
    assert len(columns['t']) == 50
    assert columns['steer_fl'][10] == pytest.approx(1.0)
    assert columns['force_rl_z'][25] == 0.0 and columns['force_fr_z'][25] == 30.0
    # joint_commands' NaN in the unused fields is the contract, not a fault
    assert checks['non_finite_messages'] == {'/imu': 1}
    _write_bag(path, steps=10, command_nan_in_used=True)
    assert analysis.read_run(path)[1]['non_finite_messages'] == {'/joint_commands': 1}


def test_unstamped_wheel_slip_joins_by_the_bridges_send_order(tmp_path):
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray
    path = tmp_path / 'bag_0.mcap'
    with BagWriter(path) as bag:
        for topic, kind in (('/clock', 'rosgraph_msgs/msg/Clock'),
                            ('/ground_truth/odom', 'nav_msgs/msg/Odometry'),
                            ('/ground_truth/wheel_slip', 'std_msgs/msg/Float64MultiArray')):
            bag.add_channel(topic, kind)
        for k in range(5):
            t, sent = 0.01 * k, 1_000_000 * k
            clock = Clock()
            clock.clock.nanosec = int(round(t * 1e9))
            slip = Float64MultiArray(data=[0.1 * k] * 4)
            # delivered out of order at k = 2: the slip before its step's clock
            order = [('/ground_truth/wheel_slip', slip, sent + 2), ('/clock', clock, sent)] \
                if k == 2 else [('/clock', clock, sent), ('/ground_truth/wheel_slip', slip,
                                                            sent + 2)]
            for topic, msg, sent_ns in order:
                log = int(round((t if topic == '/clock' or k != 2 else t - 0.01) * 1e9))
                bag.write(topic, serialize_message(msg), log, publish_time_ns=sent_ns)
            bag.write('/ground_truth/odom', serialize_message(_odom(t, 0.0, 0.0)),
                      int(round(t * 1e9)), publish_time_ns=sent + 1)
    columns, _ = analysis.read_run(path)
    assert np.allclose(columns['slip_fl'], [0.0, 0.1, 0.2, 0.3, 0.4])


def test_summary_plots_and_timeseries_from_a_synthetic_run(tmp_path):
    path = tmp_path / 'bag_0.mcap'
    _write_bag(path, steps=50)
    scenario = load_scenario('asymmetric').with_overrides(duration=0.5)
    columns, checks = analysis.read_run(path)
    columns = analysis.add_derived_columns(columns, scenario)
    summary = analysis.summarize(columns, checks, scenario, real_time_factor=3.0)
    assert summary['roll_error_max_deg'] == pytest.approx(5.0, abs=0.05)
    assert summary['lift_off_longest_s'][2] == pytest.approx(0.1)
    assert summary['tipped_over'] is False and summary['non_finite_messages'] == 0
    json.dumps(summary)
    analysis.write_timeseries(columns, tmp_path / 'timeseries.csv')
    back = analysis.read_timeseries(tmp_path / 'timeseries.csv')
    assert np.allclose(back['gt_roll'], columns['gt_roll'], atol=1e-6)
    written = plots.write_plots(columns, reference_trajectory(scenario), tmp_path, 'test')
    assert [p.name for p in written] == ['attitude.png', 'trajectory.png', 'steering.png',
                                         'contact_loads.png']
    for png in written:
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and png.stat().st_size > 5000


# --- compare ---------------------------------------------------------------------------

def _summary(name, roll, pitch, tipped, **extra):
    return {'scenario': name, 'posture_mode': 'nominal', 'roll_error_max_deg': roll,
            'pitch_error_max_deg': pitch, 'tipped_over': tipped,
            'roll_abs_max_deg': roll, **extra}


def test_compare_prints_the_paper_next_to_the_runs(tmp_path, capsys):
    runs = []
    for name, roll, tipped in (('asymmetric', 0.6, False), ('asymmetric_rolling', 31.0, True)):
        for stamp in ('20260101-000000', '20260102-000000'):
            folder = tmp_path / name / stamp
            folder.mkdir(parents=True)
            (folder / 'summary.json').write_text(json.dumps(
                _summary(name, roll + (stamp[7] == '2'), 0.4, tipped)))
        runs.append(str(tmp_path / name))
    assert compare.main(runs) == 0
    out = capsys.readouterr().out
    assert 'paper: asymmetric' in out and 'max roll error (deg)' in out
    assert '1.6' in out   # the latest run of the folder is taken
    assert 'asymmetric: max roll/pitch error 1.60/0.40 deg' in out and 'reproduced' in out
    assert 'asymmetric_rolling: max |roll| 32.0 deg, tipped over' in out
    assert compare.main([str(tmp_path / 'nothing')]) == 1


# --- recorder --------------------------------------------------------------------------

def test_the_recorder_reads_the_opening_stamp_of_the_serialized_bytes():
    odometry = Odometry()
    odometry.header.stamp.sec, odometry.header.stamp.nanosec = 37, 990_000_000
    odometry.pose.pose.position.x = 1.5
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 2, 5
    assert stamp_of(serialize_message(odometry)) == 37_990_000_000
    assert stamp_of(serialize_message(clock)) == 2_000_000_005
    # big-endian CDR: representation identifier 0x0000
    assert stamp_of(b'\x00\x00\x00\x00' + (3).to_bytes(4, 'big') + (7).to_bytes(4, 'big')) \
        == 3_000_000_007
    assert stamp_reader(Odometry) is stamp_of and stamp_reader(Clock) is stamp_of
    assert stamp_reader(String) is None
    # /tf: a sequence of stamped transforms, read by its first element's stamp.
    from geometry_msgs.msg import TransformStamped

    from tf2_msgs.msg import TFMessage
    transforms = TFMessage()
    for sec in (4, 9):
        transform = TransformStamped()
        transform.header.stamp.sec, transform.header.stamp.nanosec = sec, 250
        transform.header.frame_id = 'odom'
        transforms.transforms.append(transform)
    assert stamp_reader(TFMessage) is first_element_stamp
    assert first_element_stamp(serialize_message(transforms)) == 4_000_000_250
    assert first_element_stamp(serialize_message(TFMessage())) == -1


# --- process stop ----------------------------------------------------------------------

def test_stop_all_overlaps_the_teardowns_and_escalates_past_an_ignored_sigint(tmp_path):
    """Three processes that take 1 s to exit on SIGINT stop in about 1 s, not 3; one that
    ignores SIGINT gets SIGTERM after the SIGINT wait."""
    import sys
    import time

    from hylos_bringup.ros_env import NodeProcess, stop_all
    slow = ('import signal, sys, time\n'
            'signal.signal(signal.SIGINT, lambda *a: (time.sleep(1.0), sys.exit(0)))\n'
            'print("up", flush=True)\n'
            'time.sleep(60)\n')
    deaf = ('import signal, time\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\n'
            'print("up", flush=True)\ntime.sleep(60)\n')
    processes = [NodeProcess(f'p{k}', [sys.executable, '-c', code], {},
                             tmp_path / f'p{k}.log').start()
                 for k, code in enumerate((slow, slow, slow, deaf))]
    deadline = time.monotonic() + 30.0
    while not all('up' in p.log_path.read_text() for p in processes):
        assert time.monotonic() < deadline, 'the processes did not start'
        time.sleep(0.05)
    wall = time.monotonic()
    codes = stop_all(processes, timeout=2.5)
    wall = time.monotonic() - wall
    assert codes[:3] == [0, 0, 0]
    assert codes[3] == -15                      # SIGTERM after the 2.5 s SIGINT wait
    assert 2.5 <= wall < 4.0, wall


def test_non_finite_values_are_found_in_nested_arrays_and_lists_of_messages(tmp_path):
    """Every float field, whatever its nesting, as read_bag decodes it: a covariance entry
    (a fixed float array), a transform inside a list of messages, a JointState sequence."""
    from geometry_msgs.msg import TransformStamped

    from tf2_msgs.msg import TFMessage
    path = tmp_path / 'bag_0.mcap'
    odometry = Odometry()
    odometry.pose.covariance[5] = math.inf
    tf = TFMessage(transforms=[TransformStamped(), TransformStamped()])
    tf.transforms[1].transform.translation.y = math.nan
    state = _joint_state(0.1, [0.0] * 16, [0.0] * 15 + [math.nan])
    with BagWriter(path) as bag:
        for topic, type_name, msg in (('/odom', 'nav_msgs/msg/Odometry', odometry),
                                      ('/tf', 'tf2_msgs/msg/TFMessage', tf),
                                      ('/joint_states', 'sensor_msgs/msg/JointState', state)):
            bag.add_channel(topic, type_name)
            bag.write(topic, serialize_message(msg), 1)
    found = {topic: analysis._finite_fields(msg) for topic, _, _, msg, _ in read_bag(path)}
    assert found == {'/odom': ['pose.covariance'],
                     '/tf': ['transforms[].transform.translation.y'],
                     '/joint_states': ['velocity']}


def test_the_quick_finite_check_agrees_with_the_field_walk(tmp_path):
    """_all_finite (one sum of a class's float scalars, its arrays, its sequences) against
    the field-by-field walk, one non-finite value at a time in every place of an Odometry,
    a TFMessage and a JointState as read_bag decodes them; finite values whose sum
    overflows are no non-finite field."""
    from geometry_msgs.msg import TransformStamped

    from tf2_msgs.msg import TFMessage
    cases = []
    for value in (math.nan, math.inf, -math.inf):
        odometry = Odometry()
        odometry.twist.twist.angular.z = value
        cases.append((odometry, ['twist.twist.angular.z']))
        odometry = Odometry()
        odometry.pose.covariance[35] = value
        cases.append((odometry, ['pose.covariance']))
        tf = TFMessage(transforms=[TransformStamped() for _ in range(3)])
        tf.transforms[2].transform.rotation.w = value
        cases.append((tf, ['transforms[].transform.rotation.w']))
        cases.append((_joint_state(0.1, [0.0] * 16, [0.0] * 3 + [value] + [0.0] * 12),
                      ['velocity']))
    huge = Odometry()
    huge.pose.pose.position.x = huge.pose.pose.position.y = 1e308
    cases += [(huge, []), (Odometry(), []), (TFMessage(), []),
              (TFMessage(transforms=[TransformStamped()]), [])]
    path = tmp_path / 'bag_0.mcap'
    with BagWriter(path) as bag:
        for index, (msg, _) in enumerate(cases):
            topic = f'/case_{index}'
            bag.add_channel(topic, type(msg).__module__.split('.')[0] + '/msg/'
                            + type(msg).__name__)
            bag.write(topic, serialize_message(msg), index)
    decoded = {topic: msg for topic, _, _, msg, _ in read_bag(path)}
    for index, (_, expected) in enumerate(cases):
        msg = decoded[f'/case_{index}']
        assert analysis._finite_fields(msg) == expected, index
        # The overflowing sum is a false alarm of the quick check, which the walk settles.
        overflow = index == len(cases) - 4
        assert analysis._all_finite(msg) == (not expected and not overflow), index



def test_a_nan_parameter_value_is_not_a_non_finite_message(tmp_path):
    """The bridge declares the doubles it does not use as NaN (terrain.cell_size on a
    slope): parameter_events is not data, a NaN elsewhere in a list of messages is."""
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterType, ParameterValue
    event = ParameterEvent(new_parameters=[Parameter(
        name='terrain.cell_size', value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                       double_value=math.nan))])
    path = tmp_path / 'bag_0.mcap'
    _write_bag(path, steps=10, extra=[('/parameter_events', 'rcl_interfaces/msg/ParameterEvent',
                                       event)])
    assert analysis.read_run(path)[1]['non_finite_messages'] == {}
