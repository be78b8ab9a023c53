"""Topic level: the trajectory_controller executable follows a reference_path on odom
ticks (pose stamps give the timing), corrects an offset in closed loop, publishes its
tracking error, stops at the end, and does not restart on an identical path."""

import math
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from hylos_common.messages import set_stamp
from hylos_testing.harness import ProbeRig, spin_until
from nav_msgs.msg import Odometry, Path
from rclpy.parameter import Parameter

pytestmark = pytest.mark.topic

S = 1_000_000_000
T0 = 1000 * S    # stamp time of these odom ticks (like sim time, no wall clock involved)


def path_msg(times, xy):
    msg = Path()
    msg.header.frame_id = 'odom'
    for t, (x, y) in zip(times, xy, strict=True):
        pose = PoseStamped()
        set_stamp(pose.header.stamp, t)
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


@pytest.fixture(scope='module')
def rig(tmp_path_factory):
    with ProbeRig(['trajectory_controller'], tmp_path_factory.mktemp('trajectory')) as rig:
        assert rig.wait_for_graph(subscribers={'odom': 2, 'reference_path': 1},
                                  publishers={'cmd_vel': 1, 'tracking_error': 1}), \
            rig.log_tails()
        yield rig


def tick(rig, stamp, x=0.0, y=0.0, yaw=0.0, timeout=5.0):
    """One odom message; the (cmd_vel, tracking_error) stamped like it."""
    odom = Odometry()
    set_stamp(odom.header.stamp, stamp)
    odom.pose.pose.position.x, odom.pose.pose.position.y = x, y
    odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = math.sin(yaw / 2), \
        math.cos(yaw / 2)
    rig.probe.odom_pub.publish(odom)
    history = rig.probe.history
    assert spin_until(rig.executor, lambda: stamp in history.get('cmd_vel', {}) and
                      stamp in history.get('tracking_error', {}), timeout), rig.log_tails()
    cmd = history['cmd_vel'][stamp].twist
    return (np.array([cmd.linear.x, cmd.linear.y, cmd.angular.z]),
            np.asarray(history['tracking_error'][stamp].position))


def tick_until_moving(rig, stamp, step, timeout=10.0, x=0.0):
    """Tick from ``stamp`` every ``step`` ns (odometry at ``x``) until cmd_vel moves (the
    path has arrived); the stamp of that tick."""
    deadline = time.monotonic() + timeout
    while tick(rig, stamp, x=x)[0][0] <= 0.0:
        assert time.monotonic() < deadline, 'the reference_path never took effect'
        stamp += step
    return stamp


def test_path_following_in_closed_loop_then_open_loop(rig):
    # Matched: the first tick may take the discovery time. The rover stands at x = 0.2.
    tick(rig, T0, x=0.2, timeout=20.0)
    rig.probe.path_pub.publish(path_msg([T0 + S, T0 + 3 * S], [(0.0, 0.0), (0.4, 0.0)]))
    # The controller has the path once a tick inside it gives the feed-forward.
    # Half way along, at x = 0.2 (odometry that teleports would be an estimator restart).
    mid = tick_until_moving(rig, T0 + 2 * S, 1, x=0.2)
    velocity, errors = tick(rig, mid + 10, x=0.2)
    np.testing.assert_allclose(velocity, [0.2, 0.0, 0.0], atol=1e-6)
    # 5 cm left of the path and turned: cross-track and heading feedback.
    velocity, errors = tick(rig, mid + 20, x=0.2, y=0.05, yaw=0.1)
    assert errors[1] == pytest.approx(-0.05, abs=1e-6)
    assert errors[2] == pytest.approx(-0.1, abs=1e-6)
    assert velocity[2] < 0.0
    lateral_world = math.sin(0.1) * velocity[0] + math.cos(0.1) * velocity[1]
    assert lateral_world < 0.0   # back towards the path
    # Open loop: the derivative of the reference, whatever the odometry says.
    assert rig.set_parameters('trajectory_controller', [
        Parameter('mode', value='open_loop')])[0].successful
    velocity, _ = tick(rig, mid + 30, x=0.2, y=0.05, yaw=0.1)
    np.testing.assert_allclose(velocity, [0.2, 0.0, 0.0], atol=1e-6)
    # After the last pose: stopped.
    velocity, errors = tick(rig, T0 + 3 * S + 10, x=0.4)
    assert np.all(velocity == 0.0) and errors[4] == 1.0
    rig.set_parameters('trajectory_controller', [Parameter('mode', value='closed_loop')])


def test_identical_untimed_path_does_not_restart(rig):
    start = T0 + 10 * S
    tick(rig, start)
    untimed = path_msg([0, 0], [(0.0, 0.0), (0.1, 0.0)])    # 1 s at path_speed 0.1 m/s
    rig.probe.path_pub.publish(untimed)
    stamp = tick_until_moving(rig, start + S // 100, S // 100)
    velocity, _ = tick(rig, stamp + 2 * S)
    assert np.all(velocity == 0.0)   # finished
    rig.probe.path_pub.publish(untimed)
    rig.spin_for(0.3)
    velocity, _ = tick(rig, stamp + 2 * S + S // 100)
    assert np.all(velocity == 0.0)   # the same path again: not restarted
    shifted = path_msg([0, 0], [(0.0, 0.0), (0.2, 0.0)])
    rig.probe.path_pub.publish(shifted)
    tick_until_moving(rig, stamp + 2 * S + S // 10, S // 100)
