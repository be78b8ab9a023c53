"""Topic level: state_estimator, posture_controller and inverse_velocity_solver as
installed executables, each in its own process with nodes.yaml; this test plays the robot
(lock-step: sensors stamped t_k, wait for joint_commands stamped t_k).

The three processes start once for the module; each test sets the parameters it needs
and publishes its own cmd_vel, so the tests do not depend on each other's order.
"""

import time

import numpy as np
import pytest
import yaml
from hylos_description.geometry import JOINT_NAMES, load_default_geometry
from hylos_posture.model.inverse_velocity import joint_rates_from_u
from hylos_posture.model.kinematics import Configuration
from hylos_posture.model.posture import (
    direct_kinematics,
    nominal_posture,
    slope_angles,
    slope_posture,
)
from hylos_posture.model.state_velocity import state_velocity
from hylos_posture.model.velocity import slip_velocity
from hylos_testing.harness import ProbeRig, command_arrays, spin_until
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from hylos_bringup.config import config_path

# Serial: stamped on the wall clock, against the solver's sensor time-out (alone on
# the cores, after the parallel tests).
pytestmark = [pytest.mark.topic, pytest.mark.serial]

GEOMETRY = load_default_geometry()
R = GEOMETRY.wheel_radius
NODES = ('state_estimator', 'posture_controller', 'inverse_velocity_solver')
with open(config_path('nodes.yaml'), encoding='utf-8') as _stream:
    CONTROLLER = yaml.safe_load(_stream)['posture_controller']['ros__parameters']


@pytest.fixture(scope='module')
def rig(tmp_path_factory):
    with ProbeRig(NODES, tmp_path_factory.mktemp('pipeline')) as rig:
        assert rig.wait_for_graph(
            subscribers={'joint_states': 2, 'imu': 1, 'contact_forces/fl': 2, 'cmd_vel': 1,
                         'posture_setpoint': 1, 'posture': 3, 'posture_rate': 2,
                         'stability_margin': 1, 'contact_plane': 3},
            publishers={'joint_commands': 1, 'posture': 1, 'posture_rate': 1, 'odom': 1}), \
            rig.log_tails()
        # Stamp time starts on the wall clock and then advances 10 ms a step, whatever the
        # load: a jump longer than posture_rate_timeout would (rightly) stop the rover.
        rig.next_stamp()
        # So on a loaded machine, with round trips over 10 ms, the stamps fall behind the
        # wall clock, which the solver's sensor watchdog (0.1 s of its node clock) took for
        # stale sensors in CI, 60 steps into a run. The watchdog has its own test
        # (test_nodes_solver.py); here it waits 5 s.
        assert rig.set_parameters('inverse_velocity_solver', [
            Parameter('sensor_timeout', value=5.0)])[0].successful, rig.log_tails()
        # Matched on both ends of every topic: our cmd_vel reaches the solver.
        deadline = time.monotonic() + 20.0
        while True:
            rig.probe.cmd_vel(rig.advance_stamp(10_000_000), 0.1)
            rig.spin_for(0.05)
            if np.any(run(rig, 1)[0][1] != 0.0):
                break
            assert time.monotonic() < deadline, 'the solver never used our cmd_vel'
        yield rig


@pytest.fixture
def nominal_mode(rig):
    """Every test starts in nominal mode with zero cmd_vel and leaves it so."""
    assert rig.set_parameters('posture_controller', [Parameter('mode', value='nominal')])[
        0].successful
    rig.probe.cmd_vel(rig.advance_stamp(10_000_000), 0.0)
    yield
    rig.set_parameters('posture_controller', [Parameter('mode', value='nominal')])


def received(rig, topic, stamp):
    """The message of ``topic`` stamped ``stamp``, waiting for it (bounded)."""
    history = rig.probe.history.setdefault(topic, {})
    assert spin_until(rig.executor, lambda: stamp in history, 5.0), f'no {topic} at {stamp}'
    return history[stamp]


def run(rig, steps, feed_back_steering=False, **sensors):
    """``steps`` lock-step cycles; the (stamp, u, gamma, gamma_measured) of each."""
    probe = rig.probe
    gamma = sensors.pop('gamma', np.zeros(4))
    out = []
    for _ in range(steps):
        stamp = rig.advance_stamp(10_000_000)  # 100 Hz of stamp time, whatever the load
        probe.sensors(stamp, gamma=gamma, **sensors)
        msg = probe.step(rig.executor)
        assert msg is not None, f'no joint_commands at {stamp}\n{rig.log_tails()}'
        u, commanded, position, velocity = command_arrays(msg)
        assert np.all(np.isfinite(u)) and np.all(np.isfinite(commanded))
        out.append((stamp, u, commanded, gamma))
        if feed_back_steering:
            gamma = commanded
    return out


def test_forward_speed_gives_wheel_rates_v_over_r(rig, nominal_mode):
    rig.probe.cmd_vel(rig.advance_stamp(10_000_000), 0.1)
    *_, (_, u, gamma, _) = run(rig, 3)
    legs = u.reshape(4, 3)
    np.testing.assert_allclose(legs[:, 2], 0.1 / R, rtol=1e-6)
    np.testing.assert_allclose(legs[:, :2], 0.0, atol=1e-6)
    np.testing.assert_allclose(gamma, 0.0, atol=1e-9)


def test_yaw_rate_gives_tangent_steering(rig, nominal_mode):
    rig.probe.cmd_vel(rig.advance_stamp(10_000_000), 0.0, 0.0, 0.2)
    *_, (_, u, gamma, _) = run(rig, 4, feed_back_steering=True)
    points = direct_kinematics(GEOMETRY, 0, 0, GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal,
                               gamma).contact_points
    heading = np.column_stack((np.cos(gamma), np.sin(gamma)))
    np.testing.assert_allclose(np.einsum('ij,ij->i', heading, points[:, :2]), 0.0, atol=1e-6)
    assert np.all(np.abs(gamma) > 0.5)
    speed = np.abs(u.reshape(4, 3)[:, 2]) * R
    np.testing.assert_allclose(speed, 0.2 * np.hypot(points[:, 0], points[:, 1]), rtol=1e-4)
    np.testing.assert_allclose(u.reshape(4, 3)[:, :2], 0.0, atol=1e-6)


@pytest.fixture
def exact_steering(rig):
    """The solver steers for the whole xi_dot (eq. 32), posture rates included, instead of
    its default locomotion rule (cmd_vel alone), and goes back to the default after."""
    assert rig.set_parameters('inverse_velocity_solver',
                              [Parameter('steering', value='exact')])[0].successful
    yield
    rig.set_parameters('inverse_velocity_solver', [Parameter('steering', value='locomotion')])


def test_roll_command_steers_and_does_not_slip_once_fed_back(rig, nominal_mode,
                                                            exact_steering):
    setpoint = nominal_posture(GEOMETRY) + np.array([0.05, 0, 0, 0, 0, 0, 0])
    assert rig.set_parameters('posture_controller', [Parameter('mode', value='commanded')])[
        0].successful
    deadline = time.monotonic() + 10.0
    while received(rig, 'posture_rate', run(rig, 1)[0][0]).velocity[0] == 0.0:
        rig.probe.setpoint(setpoint)   # until the controller has it
        assert time.monotonic() < deadline, 'posture_setpoint never arrived'
    steps = run(rig, 6, feed_back_steering=True)
    stamp, u, gamma, measured = steps[-1]
    rate = np.asarray(received(rig, 'posture_rate', stamp).velocity)
    gains, limits = CONTROLLER['gains'], CONTROLLER['rate_limits']
    assert rate[0] == pytest.approx(min(gains[0] * 0.05, limits[0]), rel=1e-6)   # eq. 36
    assert np.max(np.abs(gamma)) > 1.0
    assert np.max(np.abs(u.reshape(4, 3)[:, :2])) > 1e-3
    normal = direct_kinematics(GEOMETRY, 0, 0, GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal,
                               measured).plane_normal
    configuration = Configuration.make(0.0, 0.0, GEOMETRY.alpha_nominal,
                                       GEOMETRY.beta_nominal, measured, normal)
    x_dot = state_velocity(configuration, normal, np.zeros(2), 0.0, rate)[:6]
    slip = slip_velocity(GEOMETRY, configuration, x_dot, joint_rates_from_u(u))
    assert np.max(np.abs(slip)) < 1e-6


def test_estimated_posture_is_the_direct_kinematics(rig, nominal_mode):
    alpha = GEOMETRY.alpha_nominal + np.array([0.05, -0.02, 0.03, -0.04])
    beta = GEOMETRY.beta_nominal + np.array([-0.03, 0.01, 0.02, 0.05])
    gamma = np.array([0.1, -0.2, 0.0, 0.3])
    (stamp, *_), = run(rig, 1, alpha=alpha, beta=beta, gamma=gamma, roll=0.04, pitch=-0.03)
    expected = direct_kinematics(GEOMETRY, 0.04, -0.03, alpha, beta, gamma)
    posture = received(rig, 'posture', stamp)
    np.testing.assert_allclose(posture.position, expected.posture, atol=1e-12)
    plane = received(rig, 'contact_plane', stamp).pose.position
    np.testing.assert_allclose([plane.x, plane.y, plane.z], expected.plane_centroid, atol=1e-12)


def test_odometry_integrates_a_known_motion_within_one_percent(rig, nominal_mode):
    rates = np.zeros(16)
    rates[3::4] = 0.1 / R
    history = rig.probe.history.setdefault('odom', {})
    steps = run(rig, 60, joint_velocity=rates)
    first, last = steps[1][0], steps[-1][0]
    assert spin_until(rig.executor, lambda: last in history, 5.0)
    start, end = history[first].pose.pose.position, history[last].pose.pose.position
    travelled = np.array([end.x - start.x, end.y - start.y, end.z - start.z])
    expected = 0.1 * (last - first) * 1e-9
    assert travelled[0] == pytest.approx(expected, rel=0.01)
    assert np.hypot(travelled[1], travelled[2]) < 0.01 * expected
    assert history[last].twist.twist.linear.x == pytest.approx(0.1, rel=1e-6)


def test_slope_mode_asks_for_pi_s_on_a_tilted_plane(rig, nominal_mode):
    assert rig.set_parameters('posture_controller', [Parameter('mode', value='slope')])[
        0].successful
    (stamp, *_), = run(rig, 1, roll=0.04, pitch=-0.12)
    estimate = direct_kinematics(GEOMETRY, 0.04, -0.12, GEOMETRY.alpha_nominal,
                                 GEOMETRY.beta_nominal)
    eta, theta = slope_angles(estimate.plane_normal, 0.04, -0.12)
    assert eta > 0.1
    desired = np.asarray(received(rig, 'posture_rate', stamp).position)
    np.testing.assert_allclose(desired, slope_posture(GEOMETRY, eta, theta), atol=1e-9)
    rate = np.asarray(received(rig, 'posture_rate', stamp).velocity)
    assert rate[0] < 0.0   # roll back to zero, as pi_s has no roll


def test_off_mode_holds_the_legs(rig, nominal_mode):
    """Off: no posture rate; with the loads at their reference (s_n = 0), no leg motion."""
    assert rig.set_parameters('posture_controller', [Parameter('mode', value='off')])[
        0].successful
    *_, (stamp, u, _, _) = run(rig, 2, roll=0.05, pitch=0.05)
    assert np.all(np.asarray(received(rig, 'posture_rate', stamp).velocity) == 0.0)
    np.testing.assert_allclose(u, 0.0, atol=1e-12)


def test_invalid_parameters_are_refused(rig, nominal_mode):
    result, = rig.set_parameters('posture_controller', [Parameter('mode', value='bogus')])
    assert not result.successful and 'mode' in result.reason
    result, = rig.set_parameters('posture_controller', [Parameter('gains', value=[1.0])])
    assert not result.successful
    result, = rig.set_parameters('inverse_velocity_solver',
                                 [Parameter('cmd_vel_timeout', value=-1.0)])
    assert not result.successful
    result, = rig.set_parameters('state_estimator', [Parameter('geometry.lx', value=0.5)])
    assert not result.successful   # the robot description is read-only
    # Still working, in nominal mode.
    rig.probe.cmd_vel(rig.advance_stamp(10_000_000), 0.1)
    *_, (_, u, _, _) = run(rig, 2)
    np.testing.assert_allclose(u[2::3], 0.1 / R, rtol=1e-6)


def test_nan_and_malformed_input_never_give_nan_and_show_in_diagnostics(rig, nominal_mode):
    probe = rig.probe
    probe.diagnostics.clear()
    stamp = rig.advance_stamp(10_000_000)
    probe.sensors(stamp)
    bad = JointState(header=probe._joint_msg.header, name=list(JOINT_NAMES),
                     position=[float('nan')] * 16, velocity=[0.0] * 16)
    probe.joint_pub.publish(bad)
    probe.cmd_vel(stamp, float('nan'))
    short = JointState(header=probe._joint_msg.header, name=list(JOINT_NAMES[:15]),
                       position=[0.0] * 15, velocity=[0.0] * 15)
    probe.joint_pub.publish(short)
    seen = {}

    def flagged():
        for array in probe.diagnostics:
            for status in array.status:
                if 'rejected' in status.message:
                    seen[status.name] = status
        return {'state_estimator', 'inverse_velocity_solver'} <= set(seen)

    assert spin_until(rig.executor, flagged, 5.0), [s.name for s in seen.values()]
    assert all(s.level == b'\x01' for s in seen.values())
    for msg in probe.commands.values():
        assert not np.any(np.isnan(command_arrays(msg)[0]))
    # And the pipeline goes on with good input.
    run(rig, 2)
