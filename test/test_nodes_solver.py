"""Topic level: the inverse_velocity_solver executable alone, fed directly with what the
estimator and the posture controller would send; its safety behaviour (docs/design.md, Safety):
time-outs in stamp time, rejections in diagnostics, a zero command on shutdown."""

import signal
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from hylos_common.messages import set_stamp
from hylos_description.geometry import POSTURE_NAMES, load_default_geometry
from hylos_posture.model.posture import direct_kinematics
from hylos_posture.nodes.common import plane_quaternion
from hylos_testing.harness import ProbeRig, command_arrays, spin_until
from sensor_msgs.msg import JointState

# Serial: stamped on the wall clock, against the solver's sensor time-out (alone on
# the cores, after the parallel tests).
pytestmark = [pytest.mark.topic, pytest.mark.serial]

GEOMETRY = load_default_geometry()
R = GEOMETRY.wheel_radius
ESTIMATE = direct_kinematics(GEOMETRY, 0.0, 0.0, GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal)
MS = 1_000_000
GRAPH = dict(subscribers={'posture_rate': 1, 'posture': 1, 'joint_states': 1,
                          'contact_plane': 1, 'contact_forces/rr': 1, 'cmd_vel': 1},
             publishers={'joint_commands': 1})


def feed(rig, stamp, pi_dot=None, rate=True):
    """Everything the solver joins for one stamp; posture_rate last unless ``rate`` is
    False (the posture controller has died)."""
    probe = rig.probe
    probe.sensors(stamp)
    posture = JointState(name=list(POSTURE_NAMES), position=ESTIMATE.posture.tolist())
    set_stamp(posture.header.stamp, stamp)
    probe.posture_pub.publish(posture)
    plane = PoseStamped()
    plane.header.stamp = posture.header.stamp
    o = plane.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in plane_quaternion(ESTIMATE.plane_normal))
    probe.plane_pub.publish(plane)
    if rate:
        msg = JointState(header=posture.header, name=list(POSTURE_NAMES),
                         position=ESTIMATE.posture.tolist(),
                         velocity=[0.0] * 7 if pi_dot is None else list(pi_dot))
        probe.rate_pub.publish(msg)


def command_at(rig, stamp, timeout=5.0):
    assert spin_until(rig.executor, lambda: stamp in rig.probe.commands, timeout), \
        f'no joint_commands at {stamp}\n{rig.log_tails()}'
    return command_arrays(rig.probe.commands[stamp])


def ready(rig):
    """Up and matched on every topic (a cmd_vel and a full input set give motion), and
    fresh: the last command answered the last inputs, with motion."""
    assert rig.wait_for_graph(**GRAPH), rig.log_tails()
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline:
        stamp = rig.next_stamp()
        rig.probe.cmd_vel(stamp - 1, 0.1)
        rig.spin_for(0.05)
        stamp = rig.next_stamp()
        feed(rig, stamp)
        # Not answered (a loaded machine can make the inputs stale): feed afresh.
        if spin_until(rig.executor, lambda s=stamp: s in rig.probe.commands, 5.0) and (
                np.any(command_arrays(rig.probe.commands[stamp])[0] != 0.0)):
            return rig
    raise AssertionError('the solver never used our cmd_vel\n' + rig.log_tails())


def steering_not_fed_back(folder):
    """A later --params-file turning the re-steering hold off (docs/teleop.md): the
    probe's steering does not follow the commands."""
    path = folder / 'steering.yaml'
    path.write_text('inverse_velocity_solver:\n  ros__parameters:\n'
                    '    steer_before_drive: false\n')
    return ['--params-file', str(path)]


@pytest.fixture(scope='module')
def rig(tmp_path_factory):
    folder = tmp_path_factory.mktemp('solver')
    with ProbeRig(['inverse_velocity_solver'], folder,
                  extra_args=steering_not_fed_back(folder)) as rig:
        yield ready(rig)


def test_stale_cmd_vel_stops_the_horizontal_motion_only(rig):
    ready(rig)
    t0 = rig.next_stamp()
    rig.probe.cmd_vel(t0, 0.1)
    rig.spin_for(0.1)
    roll = np.array([0.05, 0, 0, 0, 0, 0, 0])
    ages = []
    while not ages or ages[-1][0] < 700 * MS:
        stamp = rig.advance_stamp(20 * MS)
        feed(rig, stamp, roll)
        u, *_ = command_at(rig, stamp)
        ages.append((stamp - t0, u))
    assert sum(age <= 500 * MS for age, _ in ages) >= 3
    for age, u in ages:
        # The posture is still controlled. Once in CI (load beyond the cores: the real-time
        # rigs before it measured 2.2 to 2.6 CPU s per sim s) every rate of some step was
        # zero, cause not found: the step's age and the solver's log say more next time.
        assert np.any(u.reshape(4, 3)[:, :2] != 0.0), (age, [a for a, _ in ages],
                                                       rig.log_tails())
        # 0.1 m/s forward is 1.67 rad/s at the wheels; the roll alone needs about 0.2.
        if age <= 500 * MS:
            assert np.all(np.abs(u[2::3]) > 1.0), age
        else:
            assert np.all(np.abs(u[2::3]) < 0.5), age


def test_stale_posture_rate_stops_the_rover_within_two_periods(rig):
    ready(rig)
    stamp = rig.next_stamp()
    rig.probe.cmd_vel(stamp - 1, 0.1)
    rig.spin_for(0.1)
    feed(rig, stamp)
    moving, gamma, *_ = command_at(rig, stamp)
    assert np.any(moving != 0.0)
    last_rate = stamp
    # Sensors go on, posture_rate stops: stale once 0.1 s of stamp time older.
    while stamp - last_rate <= 130 * MS:
        stamp = rig.advance_stamp(10 * MS)
        feed(rig, stamp, rate=False)
        if stamp - last_rate > 100 * MS:
            u, held, *_ = command_at(rig, stamp)
            assert np.all(u == 0.0)
            np.testing.assert_array_equal(held, gamma)
        else:
            rig.spin_for(0.02)
            assert stamp not in rig.probe.commands


def test_stale_sensors_stop_the_rover_on_the_node_clock(rig):
    ready(rig)
    last = rig._stamp
    stops = []
    rig.probe.on_command = stops.append
    try:
        assert spin_until(rig.executor, lambda: stops, 3.0)
    finally:
        rig.probe.on_command = None
    stop = stops[0]
    assert np.all(command_arrays(stop)[0] == 0.0)
    stop_stamp = stop.header.stamp.sec * 10**9 + stop.header.stamp.nanosec
    # sensor_timeout 0.1 s, watchdog period 0.01 s: stopped within two periods of the
    # time-out (stamped on the node clock when the watchdog fired).
    assert 100 * MS < stop_stamp - last <= 120 * MS


def test_bad_input_is_rejected_in_diagnostics_and_never_gives_nan(rig):
    probe = ready(rig).probe
    probe.diagnostics.clear()
    stamp = rig._stamp + 10 * MS
    probe.cmd_vel(stamp, float('nan'))
    feed(rig, stamp, [float('nan')] + [0.0] * 6)
    bad = JointState(name=['roll', 'pitch'], velocity=[0.0, 0.0])
    set_stamp(bad.header.stamp, stamp)
    probe.rate_pub.publish(bad)

    def flagged():
        return any('rejected' in s.message and s.name == 'inverse_velocity_solver'
                   for a in probe.diagnostics for s in a.status)

    assert spin_until(rig.executor, flagged, 5.0)
    assert stamp not in probe.commands
    for msg in probe.commands.values():
        u, gamma, *_ = command_arrays(msg)
        assert np.all(np.isfinite(u)) and np.all(np.isfinite(gamma))


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_shutdown_publishes_a_zero_command(tmp_path, signum):
    with ProbeRig(['inverse_velocity_solver'], tmp_path) as rig:
        ready(rig)
        received = []
        rig.probe.on_command = received.append
        process = rig.processes[0]
        process.popen.send_signal(signum)
        deadline = time.monotonic() + 10.0
        assert spin_until(rig.executor, lambda: received, 10.0), rig.log_tails()
        u, *_ = command_arrays(received[-1])
        assert np.all(u == 0.0)
        assert process.popen.wait(max(0.1, deadline - time.monotonic())) == 0
