"""The bridge in its own process, seen from the topics (issue 3, item 3): one stamp per
step on every hardware topic with the clock agreeing, lock-step waits, reproducible runs,
bad commands rejected without effect, the real-time mode and its watchdog."""

import math
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from hylos_description.geometry import JOINT_NAMES, LEGS
from hylos_sim_bridge.echo import command_message
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String

# Serial: the real-time bridge is paced against the wall clock (alone on the cores,
# after the parallel tests).
pytestmark = [pytest.mark.topic, pytest.mark.serial]
NANO = 1_000_000_000
PERIOD = NANO // 100
HARDWARE = {'joint_states': JointState, 'imu': Imu, 'ground_truth/odom': Odometry,
            'ground_truth/wheel_slip': JointState,
            **{f'contact_forces/{leg}': WrenchStamped for leg in LEGS}}


def _ns(stamp) -> int:
    return stamp.sec * NANO + stamp.nanosec


class Rover(Node):
    """Listens to every bridge topic; answers joint_states with ``schedule(k)`` (a list of
    messages to publish for step k, stamped t_k) while ``answering``."""

    def __init__(self, context, schedule=None):
        super().__init__('bridge_probe', context=context)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.received = {topic: [] for topic in HARDWARE}
        self.clock = []
        self.diagnostics = []
        self.description = []
        self.schedule = schedule or (lambda k: [command_message()])
        self.answering = False
        self.answered = set()
        for topic, kind in HARDWARE.items():
            self.create_subscription(kind, topic, lambda m, t=topic: self._store(t, m), qos)
        self.create_subscription(Clock, 'clock', lambda m: self.clock.append(_ns(m.clock)),
                                 qos)
        self.create_subscription(DiagnosticArray, 'diagnostics', self.diagnostics.append, qos)
        self.publisher = self.create_publisher(JointState, 'joint_commands', qos)

    def listen_to_description(self):
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(String, 'robot_description', self.description.append,
                                 latched)

    def _store(self, topic, msg):
        stamp = _ns(msg.header.stamp)
        self.received[topic].append((stamp, msg))
        if topic == 'joint_states' and self.answering and stamp not in self.answered:
            self.answered.add(stamp)
            self.answer(stamp)

    def answer(self, stamp: int):
        for msg in self.schedule(round(stamp / PERIOD)):
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, NANO)
            self.publisher.publish(msg)

    def all_connected(self) -> bool:
        return all(self.received[t] for t in HARDWARE) and bool(self.clock)

    def last_stamp(self) -> int:
        return self.received['joint_states'][-1][0] if self.received['joint_states'] else -1

    def status(self) -> DiagnosticStatus | None:
        return self.diagnostics[-1].status[0] if self.diagnostics else None


def spin_until(executor, predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.01)
    return bool(predicate())


def _run(ros, start_bridge, schedule, steps, **parameters):
    context, executor = ros
    bridge = start_bridge(**parameters)
    rover = Rover(context, schedule)
    executor.add_node(rover)
    try:
        assert spin_until(executor, rover.all_connected, 20.0), bridge.log_tail()
        rover.answering = True
        rover.answer(rover.last_stamp())
        assert spin_until(executor, lambda: rover.last_stamp() >= steps * PERIOD, 30.0), \
            bridge.log_tail()
        rover.answering = False
        spin_until(executor, lambda: False, 0.1)
        return rover
    finally:
        executor.remove_node(rover)
        rover.destroy_node()
        bridge.stop()


def test_every_hardware_topic_arrives_once_per_step_and_the_clock_agrees(ros, start_bridge):
    context, executor = ros
    bridge = start_bridge(**{'terrain.type': 'slope', 'terrain.angle': 0.1})
    rover = Rover(context, lambda k: [command_message(wheel_rate=3.0)])
    executor.add_node(rover)
    assert spin_until(executor, rover.all_connected, 20.0), bridge.log_tail()
    # Before the first command the bridge holds t_0: nothing but t_0 is ever published.
    spin_until(executor, lambda: False, 0.3)
    assert {s for s, _ in rover.received['joint_states']} == {0}
    assert set(rover.clock) == {0}
    rover.answering = True
    rover.answer(0)
    steps = 40
    assert spin_until(executor, lambda: rover.last_stamp() >= steps * PERIOD, 20.0)
    rover.answering = False
    spin_until(executor, lambda: False, 0.1)
    last = rover.last_stamp()
    expected = list(range(PERIOD, last + 1, PERIOD))
    for topic in HARDWARE:
        stamps = [s for s, _ in rover.received[topic]]
        assert set(stamps[:stamps.index(PERIOD)]) == {0}, topic   # t_0, maybe repeated
        assert stamps[stamps.index(PERIOD):] == expected, topic   # then once per step
    clocks = [c for c in rover.clock if c > 0]
    assert clocks == expected
    assert len(rover.received['ground_truth/wheel_slip']) == len(rover.received['imu'])
    joints = rover.received['joint_states'][-1][1]
    assert list(joints.name) == list(JOINT_NAMES)
    assert joints.velocity[3] == pytest.approx(3.0, rel=0.01)   # servo compliance on a slope
    assert all(math.isfinite(v) for v in joints.position)
    wrench = rover.received['contact_forces/fl'][-1][1]
    assert wrench.header.frame_id == 'base_link' and wrench.wrench.force.z > 20.0
    imu = rover.received['imu'][-1][1]
    assert imu.orientation_covariance[8] >= 1e3       # yaw unknown to an inclinometer
    odom = rover.received['ground_truth/odom'][-1][1]
    assert odom.header.frame_id == 'odom' and odom.child_frame_id == 'base_link'
    assert odom.twist.twist.linear.x == pytest.approx(0.18, rel=0.05)
    # A late subscriber still gets the URDF (transient local).
    rover.listen_to_description()
    assert spin_until(executor, lambda: rover.description, 5.0)
    assert '<robot name="hylos">' in rover.description[0].data
    assert rover.status() is not None and rover.status().level == DiagnosticStatus.OK
    executor.remove_node(rover)
    rover.destroy_node()


def test_lockstep_advances_only_on_a_command_with_the_current_stamp(ros, start_bridge):
    context, executor = ros
    bridge = start_bridge(step_timeout=0.6)
    rover = Rover(context)
    executor.add_node(rover)
    assert spin_until(executor, rover.all_connected, 20.0), bridge.log_tail()
    rover.answering = True
    rover.answer(0)
    assert spin_until(executor, lambda: rover.last_stamp() >= 10 * PERIOD, 10.0)
    rover.answering = False
    spin_until(executor, lambda: False, 0.05)
    held = rover.last_stamp()
    # A command for the next step is not the one awaited: time stays put.
    rover.answer(held + PERIOD)
    waited = time.monotonic()
    spin_until(executor, lambda: rover.last_stamp() > held, 0.4)
    assert rover.last_stamp() == held
    # Nothing for step_timeout: one step (legs and wheels stopped), then it waits again.
    assert spin_until(executor, lambda: rover.last_stamp() > held, 3.0)
    assert time.monotonic() - waited >= 0.5
    assert rover.last_stamp() == held + PERIOD
    assert spin_until(executor, lambda: any(
        kv.key == 'step_timeouts' and int(kv.value) >= 1
        for d in rover.diagnostics for kv in d.status[0].values), 3.0)
    # The awaited stamp advances it at once.
    held = rover.last_stamp()
    rover.answer(held)
    assert spin_until(executor, lambda: rover.last_stamp() > held, 0.3)
    assert rover.last_stamp() == held + PERIOD
    # A second, different answer to the step just taken changes nothing but is reported.
    rover.schedule = lambda k: [command_message(wheel_rate=7.0)]
    rover.answer(held)
    spin_until(executor, lambda: False, 0.2)
    assert rover.last_stamp() == held + PERIOD
    assert spin_until(executor, lambda: any(
        kv.key == 'differing_duplicate_commands' and int(kv.value) == 1
        for d in rover.diagnostics for kv in d.status[0].values), 3.0)
    executor.remove_node(rover)
    rover.destroy_node()



def test_lockstep_step_timeout_stops_legs_and_wheels_and_holds_the_steering(
        ros, start_bridge):
    """A dead solver must not drive the rover (docs/design.md, Pipeline and time; issue 11
    item 5)."""
    context, executor = ros
    bridge = start_bridge(step_timeout=0.2)
    rover = Rover(context, lambda k: [command_message(alpha_rate=0.1, steer=0.4,
                                                      wheel_rate=5.0)])
    executor.add_node(rover)
    assert spin_until(executor, rover.all_connected, 20.0), bridge.log_tail()
    rover.answering = True
    rover.answer(0)
    assert spin_until(executor, lambda: rover.last_stamp() >= 30 * PERIOD, 10.0)
    rover.answering = False
    spin_until(executor, lambda: False, 0.05)
    driving = rover.received['joint_states'][-1][1]
    assert driving.velocity[3] == pytest.approx(5.0, rel=0.05)
    held = rover.last_stamp()
    # Steps now come one per step_timeout, each with the legs and wheels stopped.
    assert spin_until(executor, lambda: rover.last_stamp() >= held + 8 * PERIOD, 5.0)
    stopped = rover.received['joint_states'][-1][1]
    assert max(abs(v) for v in stopped.velocity[3::4]) < 0.2, stopped.velocity
    assert max(abs(v) for v in stopped.velocity[0::4]) < 0.02, stopped.velocity
    assert list(stopped.position[2::4]) == pytest.approx([0.4] * 4, abs=0.02)
    assert spin_until(executor, lambda: any(
        d.status[0].level == DiagnosticStatus.WARN and 'stopped' in d.status[0].message
        and {kv.key: kv.value for kv in d.status[0].values}['stopped_on_step_timeout']
        == 'True' for d in rover.diagnostics), 3.0)
    # The next awaited command drives again.
    rover.answering = True
    rover.answer(rover.last_stamp())
    restart = rover.last_stamp()
    assert spin_until(executor, lambda: rover.last_stamp() >= restart + 20 * PERIOD, 5.0)
    assert rover.received['joint_states'][-1][1].velocity[3] == pytest.approx(5.0, rel=0.05)
    executor.remove_node(rover)
    rover.destroy_node()

def _schedule(bad: bool):
    """Commands that exercise every joint; with ``bad``, invalid messages first."""
    def schedule(k: int):
        phase = 2.0 * math.pi * k / 100.0
        good = command_message(alpha_rate=0.2 * math.sin(phase),
                               beta_rate=-0.2 * math.sin(phase), steer=0.3 * math.sin(phase),
                               wheel_rate=4.0)
        if not bad or k % 7 != 3:
            return [good]
        nan = command_message(wheel_rate=math.nan)
        unknown = command_message(wheel_rate=9.0)
        unknown.name = ['fl_knee'] + unknown.name[1:]
        short = command_message(wheel_rate=9.0)
        short.velocity = short.velocity[:15]
        missing = command_message(wheel_rate=9.0)
        missing.name, missing.velocity, missing.position = (
            missing.name[:12], missing.velocity[:12], missing.position[:12])
        steer_nan = command_message(wheel_rate=9.0, steer=math.nan)
        return [nan, unknown, short, missing, steer_nan, good]
    return schedule


def _truth(rover):
    poses = []
    for stamp, msg in rover.received['ground_truth/odom']:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        poses.append((stamp, p.x, p.y, p.z, q.x, q.y, q.z, q.w))
    imu = [(s, m.orientation.x, m.orientation.y) for s, m in rover.received['imu']]
    return sorted(set(poses)), sorted(set(imu))


def test_same_seed_and_commands_give_the_same_run_and_bad_commands_change_nothing(
        ros, start_bridge):
    noisy = {'seed': 11, 'noise.attitude': 0.01, 'terrain.type': 'rough'}
    steps = 60
    first = _run(ros, start_bridge, _schedule(False), steps, **noisy)
    second = _run(ros, start_bridge, _schedule(False), steps, **noisy)
    spoiled = _run(ros, start_bridge, _schedule(True), steps, **noisy)
    a, b, c = _truth(first), _truth(second), _truth(spoiled)
    n = min(len(a[0]), len(b[0]), len(c[0]))
    assert n > steps
    assert a[0][:n] == b[0][:n] and a[1][:n] == b[1][:n]
    assert a[0][:n] == c[0][:n] and a[1][:n] == c[1][:n]
    assert a[0][n - 1][1] > 0.1           # it did move
    rejected = [int(kv.value) for d in spoiled.diagnostics for kv in d.status[0].values
                if kv.key == 'commands_rejected']
    # Diagnostics are rate-limited, so the last count seen may lag the true total.
    assert max(rejected) >= 5
    warnings = [d.status[0] for d in spoiled.diagnostics
                if d.status[0].level == DiagnosticStatus.WARN]
    assert warnings and any('rejected' in s.message for s in warnings)
    assert all(d.status[0].level == DiagnosticStatus.OK for d in first.diagnostics)


def test_realtime_mode_paces_with_the_wall_clock_and_stops_on_stale_commands(
        ros, start_bridge):
    context, executor = ros
    bridge = start_bridge(mode='realtime', command_timeout=0.3)
    rover = Rover(context)
    executor.add_node(rover)
    assert spin_until(executor, rover.all_connected, 20.0), bridge.log_tail()
    t_wall, t_sim = time.monotonic(), rover.clock[-1]
    command = command_message(wheel_rate=5.0)

    def drive():
        if rover.clock:
            command.header.stamp.sec, command.header.stamp.nanosec = divmod(rover.clock[-1],
                                                                            NANO)
            rover.publisher.publish(command)
        return False

    deadline = time.monotonic() + 1.0
    while time.monotonic() < deadline:
        drive()
        executor.spin_once(timeout_sec=0.02)
    rate = (rover.clock[-1] - t_sim) / NANO / (time.monotonic() - t_wall)
    assert 0.5 < rate < 1.3
    assert rover.received['joint_states'][-1][1].velocity[3] == pytest.approx(5.0, rel=0.02)
    # No more commands: after command_timeout the wheels stop.
    assert spin_until(executor, lambda: abs(
        rover.received['joint_states'][-1][1].velocity[3]) < 0.05, 3.0)
    executor.remove_node(rover)
    rover.destroy_node()


def test_lockstep_start_waits_for_the_observers_of_ground_truth(ros, start_bridge):
    """With startup_observers = 2 the answered t_0 is held until a second subscriber of
    ground_truth/odom (a recorder) listens, and that subscriber hears t_0 itself."""
    context, executor = ros
    bridge = start_bridge(startup_observers=2)
    rover = Rover(context)
    executor.add_node(rover)
    assert spin_until(executor, rover.all_connected, 20.0), bridge.log_tail()
    rover.answering = True
    rover.answer(0)
    spin_until(executor, lambda: False, 0.5)
    assert rover.last_stamp() == 0
    heard = []
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    rover.create_subscription(Odometry, 'ground_truth/odom',
                              lambda m: heard.append(_ns(m.header.stamp)), qos)
    assert spin_until(executor, lambda: rover.last_stamp() >= 5 * PERIOD, 10.0), \
        bridge.log_tail()
    assert heard and heard[0] == 0
    executor.remove_node(rover)
    rover.destroy_node()
