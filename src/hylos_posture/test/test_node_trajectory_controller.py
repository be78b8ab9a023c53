"""Trajectory controller: reference sampling, open / closed loop laws, path handling."""

import math
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped, TwistStamped
from hylos_common.diagnostics import WARN
from hylos_common.messages import QOS, set_stamp, stamp_ns
from hylos_description.rotations import quaternion_from_rpy
from hylos_posture.nodes.trajectory_controller import (
    ReferencePath,
    TrajectoryController,
    TrajectoryControllerCore,
    odometry_jump,
    path_arrays,
)
from hylos_testing.harness import spin_until
from nav_msgs.msg import Odometry, Path
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter


def straight_path(speed=0.1, start=10.0, duration=5.0):
    times = np.linspace(start, start + duration, 6)
    xy = np.column_stack((speed * (times - start), np.zeros(6)))
    return ReferencePath.make(times, xy, np.zeros(6))


def test_sample_interpolates_and_differentiates():
    path = ReferencePath.make([0.0, 1.0, 3.0], [[0, 0], [1, 0], [1, 2]], [0.0, 0.0, math.pi])
    p, yaw, v, w = path.sample(2.0)
    np.testing.assert_allclose(p, [1.0, 1.0])
    assert yaw == pytest.approx(math.pi / 2)
    np.testing.assert_allclose(v, [0.0, 1.0])
    assert w == pytest.approx(math.pi / 2)
    # Before the start and after the end the reference stands still.
    assert np.all(path.sample(-1.0)[2] == 0.0) and np.all(path.sample(5.0)[2] == 0.0)
    np.testing.assert_allclose(path.sample(5.0)[0], [1.0, 2.0])
    # At a pose stamp the segment that starts there is sampled.
    p, _, v, _ = path.sample(1.0)
    np.testing.assert_array_equal(p, [1.0, 0.0])
    np.testing.assert_array_equal(v, [0.0, 1.0])


def test_yaw_interpolates_the_short_way():
    path = ReferencePath.make([0.0, 1.0], [[0, 0], [0, 0]], [3.0, -3.0])
    _, yaw, _, w = path.sample(0.5)
    assert w == pytest.approx(2 * math.pi - 6.0)
    assert math.cos(yaw) < -0.99


def test_bad_paths_raise():
    with pytest.raises(ValueError):
        ReferencePath.make([0.0, 0.0], [[0, 0], [1, 0]], [0, 0])
    with pytest.raises(ValueError):
        ReferencePath.make([0.0, 1.0], [[0, 0], [np.nan, 0]], [0, 0])


def test_open_loop_is_the_derivative_in_the_reference_heading():
    core = TrajectoryControllerCore()
    core.mode = 'open_loop'
    times = [0.0, 10.0]
    core.set_path(ReferencePath.make(times, [[0, 0], [0, 1]], [math.pi / 2, math.pi / 2]))
    # The robot is far off the path: open loop ignores it.
    result = core.command(5.0, np.array([3.0, -2.0, 0.3]))
    np.testing.assert_allclose(result.velocity, [0.1, 0.0, 0.0], atol=1e-12)
    assert result.state == 'tracking'
    assert result.errors[1] != 0.0


def test_closed_loop_corrects_cross_track_and_heading():
    core = TrajectoryControllerCore()
    core.set_path(straight_path())
    on_path = core.command(12.0, np.array([0.2, 0.0, 0.0]))
    np.testing.assert_allclose(on_path.velocity, [0.1, 0.0, 0.0], atol=1e-12)
    left = core.command(12.0, np.array([0.2, 0.05, 0.0]))
    assert left.errors[1] == pytest.approx(-0.05)
    assert left.velocity[1] == pytest.approx(-core.gains[1] * 0.05)
    behind = core.command(12.0, np.array([0.1, 0.0, 0.0]))
    assert behind.velocity[0] == pytest.approx(0.1 + core.gains[0] * 0.1)
    turned = core.command(12.0, np.array([0.2, 0.0, 0.1]))
    assert turned.velocity[2] == pytest.approx(-core.gains[2] * 0.1)
    # The world-frame command is turned into the robot's yaw-aligned frame.
    assert turned.velocity[1] == pytest.approx(-0.1 * math.sin(0.1))


def test_closed_loop_removes_a_heading_drift():
    """Integrate a robot whose yaw rate is biased (the drift of Fig. 18): closed loop keeps
    it on the path, open loop does not."""
    final = {}
    for mode in ('open_loop', 'closed_loop'):
        core = TrajectoryControllerCore()
        core.mode = mode
        core.set_path(straight_path(start=0.0, duration=10.0))
        pose, dt = np.zeros(3), 0.01
        for k in range(1000):
            v = core.command(k * dt, pose).velocity
            c, s = math.cos(pose[2]), math.sin(pose[2])
            pose = pose + dt * np.array([c * v[0] - s * v[1], s * v[0] + c * v[1],
                                         v[2] + 0.02])
        final[mode] = abs(pose[1])
    assert final['open_loop'] > 0.05
    assert final['closed_loop'] < 0.01


def test_stops_at_the_end_and_limits_speed():
    core = TrajectoryControllerCore()
    core.set_path(straight_path())
    end = core.command(16.0, np.array([0.3, 0.1, 0.0]))
    assert end.state == 'finished' and np.all(end.velocity == 0.0)
    core.max_linear = 0.05
    assert np.hypot(*core.command(12.0, np.zeros(3)).velocity[:2]) == pytest.approx(0.05)


def test_identical_path_does_not_restart_and_constant_velocity_without_path():
    core = TrajectoryControllerCore()
    core.constant_velocity = np.array([0.1, 0.0, 0.2])
    np.testing.assert_allclose(core.command(0.0, np.zeros(3)).velocity, [0.1, 0.0, 0.2])
    assert core.set_path(straight_path())
    assert not core.set_path(straight_path())
    assert core.set_path(straight_path(speed=0.2))


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def make_path_msg(times, xy, yaw):
    msg = Path()
    msg.header.frame_id = 'odom'
    for t, (x, y), a in zip(times, xy, yaw, strict=True):
        pose = PoseStamped()
        set_stamp(pose.header.stamp, int(t * 1e9))
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        q = quaternion_from_rpy(0.0, 0.0, a)
        pose.pose.orientation.x, pose.pose.orientation.y = float(q[0]), float(q[1])
        pose.pose.orientation.z, pose.pose.orientation.w = float(q[2]), float(q[3])
        msg.poses.append(pose)
    return msg


def test_node_follows_a_path_on_odom_ticks(context):
    node = TrajectoryController(context=context, parameter_overrides=[
        Parameter('mode', value='open_loop')])
    probe = rclpy.create_node('probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    received = {}
    probe.create_subscription(TwistStamped, 'cmd_vel',
                              lambda m: received.__setitem__(stamp_ns(m.header.stamp), m), QOS)
    path_pub = probe.create_publisher(Path, 'reference_path', QOS)
    odom_pub = probe.create_publisher(Odometry, 'odom', QOS)
    try:
        assert spin_until(executor, lambda: path_pub.get_subscription_count() > 0
                          and odom_pub.get_subscription_count() > 0, 5.0)
        path = make_path_msg([1.0, 3.0], [[0.0, 0.0], [0.4, 0.0]], [0.0, 0.0])
        path_pub.publish(path)
        assert spin_until(executor, lambda: node.core.path is not None, 5.0)
        first = node.core.path

        def tick(t):
            odom = Odometry()
            set_stamp(odom.header.stamp, int(t * 1e9))
            odom.pose.pose.orientation.w = 1.0
            odom_pub.publish(odom)
            assert spin_until(executor, lambda: int(t * 1e9) in received, 5.0)
            return received[int(t * 1e9)]

        assert tick(2.0).twist.linear.x == pytest.approx(0.2)
        # The same path again (a latched republisher, a second click) changes nothing.
        path_pub.publish(path)
        spin_until(executor, lambda: False, 0.2)
        assert node.core.path is first
        assert tick(4.0).twist.linear.x == 0.0  # after the end: stopped
        # A bad path is refused and the current one kept.
        bad = make_path_msg([2.0, 1.0], [[0.0, 0.0], [1.0, 0.0]], [0.0, 0.0])
        path_pub.publish(bad)
        assert spin_until(executor, lambda: 'bad_path' in node.diagnostics.rejected, 5.0)
        assert node.core.path is first
    finally:
        executor.shutdown()
        node.destroy_node()
        probe.destroy_node()


def test_path_arrays_match_the_per_pose_reading_and_take_a_long_path_fast():
    """Issue 11 item 10: a 10^5-pose path took about 4 s."""
    rng = np.random.default_rng(3)
    n = 100_000
    times = 5.0 + 0.01 * np.arange(n)
    xy = rng.normal(size=(n, 2))
    yaw = rng.uniform(-math.pi, math.pi, n)
    msg = make_path_msg(times, xy, yaw)
    start = time.process_time()
    t, p, a = path_arrays(msg)
    cpu = time.process_time() - start
    np.testing.assert_allclose(t, times, atol=1e-9)
    np.testing.assert_array_equal(p, xy)
    np.testing.assert_allclose(np.cos(a - yaw), 1.0, atol=1e-12)
    assert cpu < 1.0, cpu      # CPU time, so a loaded machine does not fail it
    bad = make_path_msg([0.0], [[0.0, 0.0]], [0.0])
    bad.poses[0].pose.orientation.w = 2.0
    with pytest.raises(ValueError, match='unit norm'):
        path_arrays(bad)
    bad.poses[0].pose.orientation.w, bad.poses[0].pose.position.y = 1.0, math.nan
    with pytest.raises(ValueError, match='non-finite'):
        path_arrays(bad)


def test_odometry_jump_is_faster_than_the_limits_allow():
    pose = np.array([1.0, 2.0, 0.5])
    assert not odometry_jump(pose, pose + [0.005, 0.0, 0.01], 0.01, 0.5, 1.0)
    assert not odometry_jump(pose, pose + [0.08, 0.0, 0.0], 0.1, 0.5, 1.0)   # 0.8 m/s < 2x
    assert odometry_jump(pose, np.zeros(3), 0.01, 0.5, 1.0)      # a restart at the origin
    assert odometry_jump(pose, pose + [0.0, 0.0, 0.5], 0.01, 0.5, 1.0)
    # A long gap does not excuse a jump: the rover stood meanwhile.
    assert odometry_jump(pose, pose + [0.5, 0.0, 0.0], 10.0, 0.5, 1.0)


def test_re_anchored_path_continues_from_the_new_odometry():
    core = TrajectoryControllerCore()
    path = ReferencePath.make([0.0, 10.0], [[0.0, 0.0], [1.0, 0.0]], [0.0, 0.0])
    core.set_path(path)
    before = np.array([0.5, 0.0, 0.0])
    after = np.array([0.0, 0.0, math.pi / 2])    # the estimator restarted at the origin
    reference = core.command(5.0, before)
    core.re_anchor(before, after)
    moved = core.command(5.0, after)
    # The same errors and command as before the jump, and the end moved with the jump.
    np.testing.assert_allclose(moved.errors, reference.errors, atol=1e-12)
    np.testing.assert_allclose(moved.velocity, reference.velocity, atol=1e-12)
    np.testing.assert_allclose(core.path.xy[-1], [0.0, 0.5], atol=1e-12)
    # The original path repeated (a latched republisher) does not undo the re-anchoring.
    assert not core.set_path(path)
    np.testing.assert_allclose(core.path.xy[-1], [0.0, 0.5], atol=1e-12)


def test_node_stops_warns_and_re_anchors_on_an_odometry_jump(context):
    node = TrajectoryController(context=context)
    probe = rclpy.create_node('probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    received = {}
    probe.create_subscription(TwistStamped, 'cmd_vel',
                              lambda m: received.__setitem__(stamp_ns(m.header.stamp), m), QOS)
    path_pub = probe.create_publisher(Path, 'reference_path', QOS)
    odom_pub = probe.create_publisher(Odometry, 'odom', QOS)

    def tick(t, x):
        odom = Odometry()
        set_stamp(odom.header.stamp, int(round(t * 1e9)))
        odom.pose.pose.position.x = float(x)
        odom.pose.pose.orientation.w = 1.0
        odom_pub.publish(odom)
        assert spin_until(executor, lambda: int(round(t * 1e9)) in received, 5.0)
        return received[int(round(t * 1e9))].twist.linear.x

    try:
        assert spin_until(executor, lambda: path_pub.get_subscription_count() > 0
                          and odom_pub.get_subscription_count() > 0, 5.0)
        path_pub.publish(make_path_msg([1.0, 11.0], [[0.0, 0.0], [1.0, 0.0]], [0.0, 0.0]))
        assert spin_until(executor, lambda: node.core.path is not None, 5.0)
        assert tick(5.0, 0.4) == pytest.approx(0.1)
        assert tick(5.01, 0.401) == pytest.approx(0.1, abs=0.01)
        # The estimator restarts at 0: stop for that step, warn, then go on from there.
        assert tick(5.02, 0.0) == 0.0
        assert node.diagnostics.events['odometry_jump'][0] == 1
        status = node.diagnostics.status()
        assert status.level == WARN and 'odometry_jump' in status.message
        assert tick(5.03, 0.0) == pytest.approx(0.1, abs=0.01)   # no chase of 0.4 m
        np.testing.assert_allclose(node.core.path.xy[-1], [0.599, 0.0], atol=1e-9)
    finally:
        executor.shutdown()
        node.destroy_node()
        probe.destroy_node()
