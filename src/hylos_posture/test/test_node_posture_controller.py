"""Posture controller: modes, eq. 36, parameter validation, stamp join (in-process)."""

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from hylos_common.messages import QOS, set_stamp, stamp_ns
from hylos_description.geometry import POSTURE_NAMES, load_default_geometry
from hylos_description.rotations import rotation_matrix
from hylos_posture.model.posture import direct_kinematics, slope_angles, slope_posture
from hylos_posture.model.stability_posture import stability_posture
from hylos_posture.nodes.common import plane_quaternion
from hylos_posture.nodes.posture_controller import (
    SPEC,
    PostureController,
    PostureControllerCore,
)
from hylos_testing.harness import spin_until
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

GEOMETRY = load_default_geometry()
SPEC_DEFAULTS = SPEC.defaults()
UP = np.array([0.0, 0.0, 1.0])
# The untuned gains and limits these tests were written with (the spec's defaults are the
# tuned ones of docs/parameters.md).
PAPER_GAINS = {'gains': [2.0] * 7, 'rate_limits': [0.3, 0.3, 0.05, 0.05, 0.05, 0.05, 0.05]}


def test_nominal_mode_drives_towards_pi_n_with_clipped_rates():
    core = PostureControllerCore(GEOMETRY, **PAPER_GAINS)
    pi_n = core.nominal
    np.testing.assert_allclose(pi_n, [0, 0, 0.26, 0.31, 0.31, -0.31, -0.31], atol=1e-9)
    posture = pi_n + np.array([0.01, -0.5, 0.0, 0.0, 0.0, 0.0, 0.01])
    target, rate = core.command(posture, UP)
    np.testing.assert_allclose(target, pi_n, atol=1e-12)
    np.testing.assert_allclose(rate, [-0.02, 0.3, 0.0, 0.0, 0.0, 0.0, -0.02], atol=1e-12)


def test_slope_mode_asks_for_pi_s_on_a_tilted_plane():
    core = PostureControllerCore(GEOMETRY, **PAPER_GAINS)
    core.mode = 'slope'
    # Nominal legs on a plane tilted 0.15 rad (pitch, nose up) and 0.05 rad (roll).
    estimate = direct_kinematics(GEOMETRY, 0.05, -0.15, GEOMETRY.alpha_nominal,
                                 GEOMETRY.beta_nominal)
    eta, theta = slope_angles(estimate.plane_normal, 0.05, -0.15)
    assert eta > 0.1
    target, rate = core.command(estimate.posture, estimate.plane_normal)
    expected = slope_posture(GEOMETRY, eta, theta)
    np.testing.assert_allclose(target, expected, atol=1e-9)
    assert target[1] < -0.1 and abs(target[0]) < 1e-12
    assert rate[0] < 0.0  # roll back to zero
    # Within the hysteresis the same pi_s is reused; beyond it, recomputed.
    again, _ = core.command(estimate.posture, estimate.plane_normal)
    assert again is not None and np.array_equal(again, target)


def test_stability_mode_asks_for_the_stability_posture_of_the_filtered_ground():
    core = PostureControllerCore(GEOMETRY, **PAPER_GAINS)
    core.mode = 'stability'
    cross = rotation_matrix(0.3, 0.0) @ UP          # the world ground: a 17 deg cross slope
    expected = stability_posture(GEOMETRY, cross, core.nominal, core.stability_bounds)
    # Parallel to that ground, at rest: the stamp-less call plans on the plane as it is.
    posture = core.nominal + np.array([0.3, 0, 0, 0, 0, 0, 0])
    target, rate = core.command(posture, UP)
    np.testing.assert_allclose(target, expected.posture, atol=1e-12)
    assert target[0] < 0.0 and rate[0] < 0.0     # past level, towards the uphill side
    # Stamped: a level plane seen for 0.1 s after the slope moves the ground it plans on by
    # 0.1 / (1 + 0.1) of the way (time constant 1 s), not all the way.
    core.restart_time()
    core.command(posture, UP, stamp=1_000_000_000)
    core.command(core.nominal, UP, stamp=1_100_000_000)
    seen = core._ground[1]
    blend = 0.1 / 1.1
    mixed = cross + blend * (UP - cross)
    np.testing.assert_allclose(seen, mixed / np.linalg.norm(mixed), atol=1e-12)
    # No posture in a friction cone narrower than the slope: pi_n.
    core.configure({**SPEC_DEFAULTS, 'mode': 'stability', 'friction_coefficient': 0.1})
    target, _ = core.command(posture, UP)
    np.testing.assert_allclose(target, core.reachable(core.nominal, cross), atol=1e-12)


def test_off_mode_rates_are_zero_and_commanded_mode_waits_for_a_setpoint():
    core = PostureControllerCore(GEOMETRY, **PAPER_GAINS)
    posture = core.nominal + 0.02
    core.mode = 'off'
    assert np.all(core.command(posture, UP)[1] == 0.0)
    core.mode = 'commanded'
    assert np.all(core.command(posture, UP)[1] == 0.0)
    setpoint = core.nominal + np.array([0.05, 0, 0, 0, 0, 0, 0])
    target, rate = core.command(core.nominal, UP, setpoint)
    assert rate[0] == pytest.approx(0.1) and np.allclose(rate[1:], 0.0)


def test_commanded_setpoint_out_of_reach_is_clipped():
    core = PostureControllerCore(GEOMETRY, **PAPER_GAINS)
    core.mode = 'commanded'
    target = core.desired(core.nominal, UP, core.nominal + np.array([0, 0, 0.5, 0, 0, 0, 0]))
    assert core.nominal[2] < target[2] < core.nominal[2] + 0.5


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def posture_msg(stamp, posture):
    msg = JointState()
    set_stamp(msg.header.stamp, stamp)
    msg.name = list(POSTURE_NAMES)
    msg.position = [float(v) for v in posture]
    return msg


def plane_msg(stamp, normal):
    msg = PoseStamped()
    set_stamp(msg.header.stamp, stamp)
    q = plane_quaternion(normal)
    msg.pose.orientation.x, msg.pose.orientation.y = float(q[0]), float(q[1])
    msg.pose.orientation.z, msg.pose.orientation.w = float(q[2]), float(q[3])
    return msg


def test_node_joins_posture_and_plane_by_stamp_and_validates_parameters(context):
    node = PostureController(context=context, parameter_overrides=[
        Parameter(name, value=value) for name, value in PAPER_GAINS.items()])
    probe = rclpy.create_node('probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    rates = {}
    probe.create_subscription(JointState, 'posture_rate',
                              lambda m: rates.__setitem__(stamp_ns(m.header.stamp), m), QOS)
    posture_pub = probe.create_publisher(JointState, 'posture', QOS)
    plane_pub = probe.create_publisher(PoseStamped, 'contact_plane', QOS)
    try:
        assert spin_until(executor, lambda: posture_pub.get_subscription_count() > 0
                          and plane_pub.get_subscription_count() > 0
                          and probe.count_subscribers('posture_rate') > 0, 5.0)
        pi_n = node.core.nominal
        # The posture first: no answer until the plane of the same stamp is in.
        posture_pub.publish(posture_msg(1000, pi_n + np.array([0.1, 0, 0, 0, 0, 0, 0])))
        plane_pub.publish(plane_msg(999, UP))
        spin_until(executor, lambda: False, 0.2)
        assert 1000 not in rates
        plane_pub.publish(plane_msg(1000, UP))
        assert spin_until(executor, lambda: 1000 in rates, 5.0)
        assert rates[1000].velocity[0] == pytest.approx(-0.2)
        # A malformed posture is rejected, never answered with NaN.
        bad = posture_msg(2000, pi_n)
        bad.position = [float('nan')] * 7
        posture_pub.publish(bad)
        plane_pub.publish(plane_msg(2000, UP))
        assert spin_until(executor, lambda: 'bad_posture' in node.diagnostics.rejected, 5.0)
        assert 2000 not in rates

        result = node.set_parameters([Parameter('mode', value='bogus')])[0]
        assert not result.successful and 'mode' in result.reason
        result = node.set_parameters([Parameter('gains', value=[1.0, 2.0])])[0]
        assert not result.successful
        assert node.get_parameter('mode').value == 'nominal'
        # An atomic update with one bad value changes nothing.
        results = node.set_parameters_atomically([Parameter('mode', value='off'),
                                                  Parameter('rate_limits', value=[0.0] * 7)])
        assert not results.successful and node.core.mode == 'nominal'
        assert node.set_parameters([Parameter('mode', value='off')])[0].successful
        posture_pub.publish(posture_msg(3000, pi_n + 0.05))
        plane_pub.publish(plane_msg(3000, UP))
        assert spin_until(executor, lambda: 3000 in rates, 5.0)
        assert np.all(np.asarray(rates[3000].velocity) == 0.0)
    finally:
        executor.shutdown()
        node.destroy_node()
        probe.destroy_node()
