"""State estimator: posture against the direct model, odometry, pi_dot, contact flags,
stamp pairing and rejections (in-process, a fresh Context per test)."""

import math

import numpy as np
import pytest
import rclpy
from hylos_common.diagnostics import WARN
from hylos_common.messages import set_stamp, stamp_ns
from hylos_description.geometry import JOINT_NAMES, LEGS, load_default_geometry
from hylos_description.rotations import rotation_matrix
from hylos_posture.model.posture import direct_kinematics
from hylos_posture.nodes.common import INPUT_TIMEOUT
from hylos_posture.nodes.state_estimator import (
    STABILITY_NAMES,
    StateEstimator,
    StateEstimatorCore,
)
from hylos_testing.harness import RobotProbe, spin_until
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

GEOMETRY = load_default_geometry()
R = GEOMETRY.wheel_radius
MS = 1_000_000
ALPHA = GEOMETRY.alpha_nominal + np.array([0.05, -0.02, 0.03, -0.04])
BETA = GEOMETRY.beta_nominal + np.array([-0.03, 0.01, 0.02, 0.05])


def joints(alpha=ALPHA, beta=BETA, gamma=None, rates=None):
    gamma = np.zeros(4) if gamma is None else gamma
    rates = np.zeros(16) if rates is None else rates
    return np.column_stack((alpha, beta, gamma, np.zeros(4))).reshape(16), rates


def forward(speed):
    rates = np.zeros(16)
    rates[3::4] = speed / R
    return rates


def test_posture_is_the_direct_kinematics():
    core = StateEstimatorCore(GEOMETRY)
    position, rates = joints(gamma=np.array([0.1, -0.1, 0.2, 0.0]))
    out = core.update(0, position, rates, 0.05, -0.03, np.zeros(3))
    expected = direct_kinematics(GEOMETRY, 0.05, -0.03, ALPHA, BETA,
                                 np.array([0.1, -0.1, 0.2, 0.0]))
    np.testing.assert_allclose(out.estimate.posture, expected.posture, atol=1e-12)
    np.testing.assert_allclose(out.estimate.plane_normal, expected.plane_normal, atol=1e-12)
    assert out.margin > 0.3 and np.all(out.in_contact)


def test_odometry_integrates_a_straight_and_a_turning_motion():
    core = StateEstimatorCore(GEOMETRY)
    nominal_alpha, nominal_beta = GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal
    position, _ = joints(nominal_alpha, nominal_beta)
    for k in range(201):
        out = core.update(k * 10 * MS, position, forward(0.1), 0.0, 0.0, np.zeros(3))
    np.testing.assert_allclose(out.position, [0.2, 0.0, 0.0], atol=2e-3 * 0.2)
    np.testing.assert_allclose(out.linear_velocity, [0.1, 0.0, 0.0], atol=1e-9)
    assert out.odometry_residual < 1e-9
    # Turning on the spot: yaw from the gyro, no translation.
    core.reset()
    estimate = direct_kinematics(GEOMETRY, 0.0, 0.0, nominal_alpha, nominal_beta)
    p = estimate.contact_points
    gamma = np.arctan(-p[:, 0] / p[:, 1])
    rates = np.zeros(16)
    # Wheel speed w |p| along the heading (cos g, sin g), which is w (-y, x) / |p| up to sign.
    heading = np.column_stack((np.cos(gamma), np.sin(gamma)))
    rates[3::4] = 0.2 * np.einsum('ij,ij->i', heading, np.column_stack((-p[:, 1], p[:, 0]))) / R
    position, _ = joints(nominal_alpha, nominal_beta, gamma)
    for k in range(101):
        out = core.update(k * 10 * MS, position, rates, 0.0, 0.0, np.array([0.0, 0.0, 0.2]))
    assert out.attitude[2] == pytest.approx(0.2, rel=1e-9)
    np.testing.assert_allclose(out.position, 0.0, atol=1e-9)


def test_odometry_starts_at_the_initial_pose():
    """odom begins at initial_pose (DESIGN.md section 3): driving forward at yaw 0.7 from
    (1.0, -0.5) ends 0.2 m along that heading."""
    core = StateEstimatorCore(GEOMETRY)
    core.reset((1.0, -0.5, 0.7))
    position, _ = joints(GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal)
    for k in range(201):
        out = core.update(k * 10 * MS, position, forward(0.1), 0.0, 0.0, np.zeros(3))
    np.testing.assert_allclose(out.position[:2], [1.0 + 0.2 * math.cos(0.7),
                                                  -0.5 + 0.2 * math.sin(0.7)], atol=1e-3)
    assert out.attitude[2] == pytest.approx(0.7)


def test_node_starts_odom_at_its_initial_pose_parameter():
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = StateEstimator(context=ctx, parameter_overrides=[
            Parameter('initial_pose', value=[1.0, -0.5, 0.7])])
        assert node.core.position.tolist() == [1.0, -0.5, 0.0] and node.core.yaw == 0.7
        assert not node.set_parameters([Parameter('initial_pose', value=[1.0, 2.0])])[
            0].successful
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_posture_rate_estimate_follows_a_leg_motion():
    core = StateEstimatorCore(GEOMETRY, rate_time_constant=0.02)
    outputs = []
    for k in range(50):
        alpha = GEOMETRY.alpha_nominal + np.array([1, 1, -1, -1]) * 0.001 * k
        position, _ = joints(alpha, GEOMETRY.beta_nominal)
        outputs.append(core.update(k * 10 * MS, position, np.zeros(16), 0.0, 0.0, np.zeros(3)))
    true_rate = (outputs[-1].estimate.posture - outputs[-2].estimate.posture) / 0.01
    np.testing.assert_allclose(outputs[-1].posture_rate, true_rate, atol=1e-3)
    assert abs(true_rate[2]) > 0.01


def test_a_wheel_without_load_is_flagged_and_leaves_three_in_the_margin():
    core = StateEstimatorCore(GEOMETRY)
    position, rates = joints(GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal)
    forces = np.tile([0.0, 0.0, 29.0], (4, 1))
    full = core.update(0, position, rates, 0.0, 0.0, np.zeros(3), forces)
    forces[1] = 0.0
    lifted = core.update(10 * MS, position, rates, 0.0, 0.0, np.zeros(3), forces)
    assert list(lifted.in_contact) == [True, False, True, True]
    # The fl-rr diagonal of the rectangle runs under the centred COM: marginal on three.
    assert abs(lifted.margin) < 1e-9 < full.margin
    forces[[1, 2]] = 0.0
    assert core.update(20 * MS, position, rates, 0.0, 0.0, np.zeros(3), forces).margin == 0.0


@pytest.fixture
def rig():
    ctx = Context()
    rclpy.init(context=ctx)
    node = StateEstimator(context=ctx, parameter_overrides=[Parameter('use_sim_time',
                                                                      value=True)])
    probe_node = rclpy.create_node('probe', context=ctx)
    probe = RobotProbe(probe_node, GEOMETRY)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    executor.add_node(probe_node)
    assert spin_until(executor, lambda: all(
        probe_node.count_subscribers(t) > 0 for t in ('joint_states', 'imu'))
        and probe_node.count_publishers('posture') > 0, 5.0)
    yield node, probe, executor
    executor.shutdown()
    node.destroy_node()
    probe_node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def test_node_pairs_joint_states_with_the_imu_of_the_same_stamp(rig):
    node, probe, executor = rig
    probe.sensors(10 * MS, ALPHA, BETA, roll=0.05)
    posture = probe.history.setdefault('posture', {})
    assert spin_until(executor, lambda: 10 * MS in posture, 5.0)
    expected = direct_kinematics(GEOMETRY, 0.05, 0.0, ALPHA, BETA).posture
    np.testing.assert_allclose(posture[10 * MS].position, expected, atol=1e-12)
    # joint_states of t = 20 ms with only the imu of 10 ms around: no estimate yet.
    set_stamp(probe._joint_msg.header.stamp, 20 * MS)
    probe.joint_pub.publish(probe._joint_msg)
    spin_until(executor, lambda: False, 0.2)
    assert 20 * MS not in posture
    probe.sensors(20 * MS, ALPHA, BETA, roll=-0.02)
    assert spin_until(executor, lambda: 20 * MS in posture, 5.0)
    assert posture[20 * MS].position[0] == pytest.approx(-0.02)
    for topic in ('contact_plane', 'odom', 'stability_margin'):
        assert spin_until(executor, lambda t=topic: 20 * MS in probe.history.get(t, {}), 5.0)
    stability = probe.history['stability_margin'][20 * MS]
    assert list(stability.name) == list(STABILITY_NAMES)
    values = np.asarray(stability.position)
    assert values[0] > 0.3 and np.all(values[4:8] == 1.0)
    # Normal forces: the weight's static distribution, projected on the plane normal.
    normal = direct_kinematics(GEOMETRY, -0.02, 0.0, ALPHA, BETA).plane_normal
    vertical = (rotation_matrix(-0.02, 0.0) @ normal)[2]
    assert np.sum(values[8:12]) == pytest.approx(GEOMETRY.total_mass * 9.81 * vertical,
                                                 rel=1e-9)


def test_node_rejects_bad_and_out_of_order_input(rig):
    node, probe, executor = rig
    probe.sensors(30 * MS)
    assert spin_until(executor, lambda: 30 * MS in probe.history.get('posture', {}), 5.0)
    probe.sensors(20 * MS)
    assert spin_until(executor, lambda: 'out_of_order' in node.diagnostics.rejected, 5.0)
    bad = JointState(name=list(JOINT_NAMES), position=[float('nan')] * 16,
                     velocity=[0.0] * 16)
    set_stamp(bad.header.stamp, 40 * MS)
    probe.joint_pub.publish(bad)
    assert spin_until(executor, lambda: 'bad_joint_states' in node.diagnostics.rejected, 5.0)
    short = JointState(header=bad.header, name=list(JOINT_NAMES[:15]), position=[0.0] * 15,
                       velocity=[0.0] * 15)
    probe.joint_pub.publish(short)
    assert spin_until(executor, lambda: node.diagnostics.rejected['bad_joint_states'] > 1, 5.0)
    spin_until(executor, lambda: False, 0.1)
    assert 40 * MS not in probe.history['posture']
    assert 'missing joints' in node.diagnostics.last_rejection
    for msg in probe.history['posture'].values():
        assert np.all(np.isfinite(msg.position)) and np.all(np.isfinite(msg.velocity))
    assert all(stamp_ns(m.header.stamp) in (30 * MS,) for m in probe.history['posture'].values())


def test_node_rejects_absurd_values_and_future_stamps_without_touching_its_state(rig):
    """Issue 11 items 1-2: a finite but absurd rate, gyro or force, and a stamp far ahead
    of the clock, are rejected with a reason; the odometry and the newest stamp stay as
    they were, and the next correct message is estimated."""
    node, probe, executor = rig
    odom = probe.history.setdefault('odom', {})
    rates = forward(0.1)
    probe.sensors(10 * MS, joint_velocity=rates)
    assert spin_until(executor, lambda: 10 * MS in odom, 5.0)
    before = node.core.position.copy()
    cases = [('implausible_joint_states', dict(joint_velocity=np.full(16, 1e300))),
             ('implausible_imu', dict(joint_velocity=rates, gyro=(0.0, 0.0, 1e300))),
             ('implausible_contact_force',
              dict(joint_velocity=rates, forces=np.full((4, 3), 1e6)))]
    for k, (reason, sample) in enumerate(cases):
        probe.sensors((20 + k) * MS, **sample)
        assert spin_until(executor, lambda r=reason: r in node.diagnostics.rejected, 5.0)
    # 1000 s ahead of the clock (sim time, no clock yet: 0): rejected, not adopted.
    probe.sensors(1000 * 1000 * MS, joint_velocity=rates)
    assert spin_until(executor, lambda: 'future_stamp' in node.diagnostics.rejected, 5.0)
    spin_until(executor, lambda: False, 0.1)
    assert set(odom) == {10 * MS}
    np.testing.assert_array_equal(node.core.position, before)
    probe.sensors(30 * MS, joint_velocity=rates)
    assert spin_until(executor, lambda: 30 * MS in odom, 5.0)
    assert 0.0 < odom[30 * MS].pose.pose.position.x < 0.01
    assert 'out_of_order' not in node.diagnostics.rejected
    assert node.diagnostics.status().level == WARN


def clock_publisher(rig):
    """clock(ns): publish /clock at ``ns`` and wait until the node's clock reads it."""
    from rosgraph_msgs.msg import Clock
    node, probe, executor = rig
    clock_pub = probe.node.create_publisher(Clock, 'clock', 10)
    assert spin_until(executor, lambda: clock_pub.get_subscription_count() > 0, 5.0)

    def clock(ns):
        msg = Clock()
        set_stamp(msg.clock, ns)
        clock_pub.publish(msg)
        assert spin_until(executor, lambda: node.get_clock().now().nanoseconds == ns, 5.0)

    return clock


def test_node_reports_a_sensor_topic_silent_while_its_clock_runs(rig):
    """diagnostics ``inputs`` WARNs while a sensor topic has been silent for more than
    INPUT_TIMEOUT of node clock, never heard since the first report or heard long ago, and
    clears once every topic is heard again (a restarted estimator that the middleware
    never fed stayed OK and silent for 90 s)."""
    node, probe, executor = rig
    clock = clock_publisher(rig)

    def silent():
        node.diagnostics.publish()      # a report: the checks run before it
        return node.diagnostics._conditions.get('inputs', (None, ''))

    clock(5_000 * MS)
    assert silent() == (None, '')
    clock(5_000 * MS + INPUT_TIMEOUT + 10 * MS)
    level, message = silent()
    assert level == WARN and 'joint_states (never)' in message and 'imu (never)' in message
    assert 'contact_forces/fl (never)' in message
    assert spin_until(executor, lambda: all(
        probe.node.count_subscribers(f'contact_forces/{leg}') > 0 for leg in LEGS), 5.0)
    probe.sensors(5_510 * MS)
    assert spin_until(executor, lambda: node._join.newest == 5_510 * MS and all(
        buffer.newest_stamp == 5_510 * MS for buffer in (node._imu, *node._forces)), 5.0)
    assert silent() == (None, '')
    clock(5_510 * MS + INPUT_TIMEOUT + 90 * MS)
    level, message = silent()
    assert level == WARN and 'joint_states (0.6 s)' in message


def test_node_starts_again_when_the_clock_jumps_back(rig):
    """Issue 11 item 3: after a simulator restart every stamp was out of order until the
    new time passed the old one. The jump back resets the joins and filters (the pose
    stays) and the new stamps are answered at once."""
    node, probe, executor = rig
    clock = clock_publisher(rig)
    odom = probe.history.setdefault('odom', {})
    clock(50_000 * MS)
    for k in range(3):
        probe.sensors(50_000 * MS + k * 10 * MS, joint_velocity=forward(0.1))
        assert spin_until(executor, lambda k=k: 50_000 * MS + k * 10 * MS in odom, 5.0)
    pose = odom[50_020 * MS].pose.pose.position.x
    assert pose > 0.0
    clock(0)
    probe.sensors(10 * MS, joint_velocity=forward(0.1))
    assert spin_until(executor, lambda: 10 * MS in odom, 5.0)
    assert 'out_of_order' not in node.diagnostics.rejected
    # The pose is kept and nothing is integrated across the jump.
    assert odom[10 * MS].pose.pose.position.x == pytest.approx(pose, abs=1e-12)
    probe.sensors(20 * MS, joint_velocity=forward(0.1))
    assert spin_until(executor, lambda: 20 * MS in odom, 5.0)
    assert odom[20 * MS].pose.pose.position.x == pytest.approx(pose + 0.001, abs=1e-4)
