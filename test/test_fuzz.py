"""Seeded fuzzing of every input topic of the four control nodes (issue 11, docs/safety.md).

The four nodes run as installed executables; this process sends each input topic
FUZZ_MESSAGES messages (``--long``: 10^4), most of them plausible, the rest with NaN,
inf, 1e300, wrong lengths, unknown or missing names, and stamps at 0, far ahead or far
behind. Meanwhile every output must stay finite and within its limits; afterwards every
node is alive, the rejections are counted in ``diagnostics``, and a clean lock-step
sequence is answered again.
"""

import math
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from hylos_common.messages import set_stamp
from hylos_description.geometry import JOINT_NAMES, LEGS, POSTURE_NAMES, load_default_geometry
from hylos_testing.harness import ProbeRig, command_arrays
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

pytestmark = pytest.mark.topic

GEOMETRY = load_default_geometry()
NODES = ('state_estimator', 'posture_controller', 'trajectory_controller',
         'inverse_velocity_solver')
FUZZ_MESSAGES = 2000          # per input topic in CI; --long: LONG_FUZZ_MESSAGES
LONG_FUZZ_MESSAGES = 10_000
BATCH = 50                    # messages of one topic between two spins
BAD = (math.nan, math.inf, -math.inf, 1e300, -1e300, 1e30, -1e30, 5e-324)
S = 1_000_000_000
# nodes.yaml's output limits: trajectory controller speed and yaw rate, posture rates
MAX_LINEAR, MAX_YAW_RATE = 0.5, 1.0
POSTURE_RATE_LIMITS = np.array([0.6, 0.6, 0.1, 0.05, 0.05, 0.05, 0.05])
RATE_LIMITS = np.tile([GEOMETRY.leg_rate, GEOMETRY.leg_rate, GEOMETRY.wheel_rate], 4)
TOLERANCE = 1e-9
# frame_id of every fuzzed message, so that the output check skips what this process sent
# on the topics that are both an input and an output (posture, posture_rate, odom, cmd_vel)
FUZZ_FRAME = 'fuzz'


class Fuzzer:
    """Seeded values, names and stamps: mostly plausible, sometimes absurd."""

    def __init__(self, seed: int, clock):
        self.rng = np.random.default_rng(seed)
        self.clock = clock      # the nodes' clock now, ns

    def chance(self, p: float) -> bool:
        return bool(self.rng.random() < p)

    def values(self, typical: np.ndarray, scale: float) -> list[float]:
        out = np.asarray(typical, float) + self.rng.normal(scale=scale, size=len(typical))
        out = out.tolist()
        if self.chance(0.3):
            for k in self.rng.integers(0, len(out), size=self.rng.integers(1, 3)):
                out[int(k)] = float(self.rng.choice(BAD))
        if self.chance(0.05):
            out = out[:int(self.rng.integers(0, len(out)))]
        return out

    def names(self, names) -> list[str]:
        names = list(names)
        if self.chance(0.9):
            return names
        kind = int(self.rng.integers(0, 4))
        if kind == 0:
            return names[:-1]
        if kind == 1:
            return names[:-1] + ['no_such_joint']
        if kind == 2:
            return names[:-1] + names[:1]
        return [str(n) for n in self.rng.permutation(names)]

    def stamp(self, header) -> None:
        header.frame_id = FUZZ_FRAME
        now = self.clock()
        if self.chance(0.8):
            ns = now + int(self.rng.integers(-20, 5)) * 10_000_000
        else:
            ns = int(self.rng.choice([0, now + 1000 * S, now - 1000 * S, now + S // 2,
                                      int(self.rng.integers(0, 2 ** 31)) * S]))
        set_stamp(header.stamp, max(ns, 0))


def joint_states(f: Fuzzer) -> JointState:
    msg = JointState()
    f.stamp(msg.header)
    msg.name = f.names(JOINT_NAMES)
    nominal = np.column_stack((GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal, np.zeros(4),
                               np.zeros(4))).reshape(16)
    msg.position = f.values(nominal, 0.3)
    msg.velocity = f.values(np.zeros(16), 3.0)
    return msg


def imu(f: Fuzzer) -> Imu:
    msg = Imu()
    f.stamp(msg.header)
    q = f.values([0.0, 0.0, 0.0, 1.0], 0.05)
    q = (q + [0.0] * 4)[:4]
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = q
    w = (f.values(np.zeros(3), 1.0) + [0.0] * 3)[:3]
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = w
    return msg


def wrench(f: Fuzzer) -> WrenchStamped:
    msg = WrenchStamped()
    f.stamp(msg.header)
    force = (f.values([0.0, 0.0, 30.0], 10.0) + [0.0] * 3)[:3]
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = force
    return msg


def posture_like(f: Fuzzer, velocity: bool) -> JointState:
    msg = JointState()
    f.stamp(msg.header)
    msg.name = f.names(POSTURE_NAMES)
    msg.position = f.values([0.0, 0.0, 0.26, 0.31, 0.31, -0.31, -0.31], 0.1)
    if velocity:
        msg.velocity = f.values(np.zeros(7), 0.2)
    return msg


def plane(f: Fuzzer) -> PoseStamped:
    msg = PoseStamped()
    f.stamp(msg.header)
    q = (f.values([0.0, 0.0, 0.0, 1.0], 0.05) + [0.0] * 4)[:4]
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = q
    return msg


def odom(f: Fuzzer) -> Odometry:
    msg = Odometry()
    f.stamp(msg.header)
    p = (f.values([0.0, 0.0], 1.0) + [0.0] * 2)[:2]
    msg.pose.pose.position.x, msg.pose.pose.position.y = p
    q = (f.values([0.0, 0.0, 0.0, 1.0], 0.05) + [0.0] * 4)[:4]
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = q
    return msg


def cmd_vel(f: Fuzzer) -> TwistStamped:
    msg = TwistStamped()
    f.stamp(msg.header)
    if f.chance(0.1):
        msg.header.stamp.sec = msg.header.stamp.nanosec = 0   # teleop without a stamp
    v = (f.values([0.1, 0.0, 0.0], 0.3) + [0.0] * 3)[:3]
    msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z = v
    return msg


def path(f: Fuzzer) -> Path:
    msg = Path()
    msg.header.frame_id = 'odom' if f.chance(0.9) else 'map'
    now = f.clock()
    for k in range(int(f.rng.integers(0, 20))):
        pose = PoseStamped()
        set_stamp(pose.header.stamp, now + k * S // 2 if f.chance(0.95) else 0)
        xy = (f.values([0.1 * k, 0.0], 0.05) + [0.0] * 2)[:2]
        pose.pose.position.x, pose.pose.position.y = xy
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def topics():
    """(topic, message type, generator) of every input of the four nodes."""
    out = [('joint_states', JointState, joint_states), ('imu', Imu, imu),
           ('posture', JointState, lambda f: posture_like(f, False)),
           ('posture_rate', JointState, lambda f: posture_like(f, True)),
           ('posture_setpoint', JointState, lambda f: posture_like(f, False)),
           ('contact_plane', PoseStamped, plane), ('odom', Odometry, odom),
           ('cmd_vel', TwistStamped, cmd_vel), ('reference_path', Path, path)]
    out += [(f'contact_forces/{leg}', WrenchStamped, wrench) for leg in LEGS]
    return out


class OutputCheck:
    """Every output message, checked as it arrives: finite and within its limits."""

    def __init__(self, node):
        self.count = 0
        self.violations = []
        for topic, kind in (('joint_commands', JointState), ('cmd_vel', TwistStamped),
                            ('posture_rate', JointState), ('posture', JointState),
                            ('odom', Odometry), ('leg_velocity_controller/commands',
                                                 Float64MultiArray),
                            ('steering_position_controller/commands', Float64MultiArray)):
            node.create_subscription(kind, topic, lambda m, t=topic: self.check(t, m), 100)

    def check(self, topic, msg) -> None:
        if getattr(msg, 'header', None) is not None and msg.header.frame_id == FUZZ_FRAME:
            return
        self.count += 1
        problem = None
        if topic == 'joint_commands':
            u, gamma, _, _ = command_arrays(msg)
            if not (np.all(np.isfinite(u)) and np.all(np.isfinite(gamma))):
                problem = 'non-finite'
            elif np.any(np.abs(u) > RATE_LIMITS * (1 + TOLERANCE)):
                problem = f'rates {u}'
            elif np.any(gamma < GEOMETRY.steer_min) or np.any(gamma > GEOMETRY.steer_max):
                problem = f'steering {gamma}'
        elif topic == 'leg_velocity_controller/commands':
            u = np.asarray(msg.data)
            if not np.all(np.isfinite(u)) or np.any(np.abs(u) > RATE_LIMITS * (1 + TOLERANCE)):
                problem = f'rates {u}'
        elif topic == 'steering_position_controller/commands':
            gamma = np.asarray(msg.data)
            if not np.all(np.isfinite(gamma)) or np.any(gamma < GEOMETRY.steer_min) or \
                    np.any(gamma > GEOMETRY.steer_max):
                problem = f'steering {gamma}'
        elif topic == 'cmd_vel':
            t = msg.twist
            v = np.array([t.linear.x, t.linear.y, t.angular.z])
            if not np.all(np.isfinite(v)) or math.hypot(v[0], v[1]) > MAX_LINEAR + 1e-9 or \
                    abs(v[2]) > MAX_YAW_RATE + 1e-9:
                problem = f'cmd_vel {v}'
        elif topic == 'posture_rate':
            rate = np.asarray(msg.velocity)
            if not (np.all(np.isfinite(rate)) and np.all(np.isfinite(msg.position))) or \
                    np.any(np.abs(rate) > POSTURE_RATE_LIMITS * (1 + TOLERANCE)):
                problem = f'posture_rate {rate}'
        elif topic == 'posture':
            if not (np.all(np.isfinite(msg.position)) and np.all(np.isfinite(msg.velocity))):
                problem = 'non-finite posture'
        elif topic == 'odom':
            p = msg.pose.pose.position
            if not all(math.isfinite(v) for v in (p.x, p.y, p.z)):
                problem = 'non-finite odom'
        if problem is not None:
            self.violations.append((topic, problem))


def rejections(diagnostics) -> dict[str, dict[str, int]]:
    """node -> {reason: count} from the newest diagnostics of each node."""
    out = {}
    for array in diagnostics:
        for status in array.status:
            out[status.name] = {kv.key[len('rejected.'):]: int(kv.value)
                                for kv in status.values if kv.key.startswith('rejected.')}
    return out


def recovers(rig, timeout: float = 20.0) -> bool:
    """A clean lock-step sequence is answered (finite) again, within ``timeout``."""
    deadline = time.monotonic() + timeout
    answered = 0
    while time.monotonic() < deadline:
        rig.probe.sensors(rig.next_stamp())
        msg = rig.probe.step(rig.executor, timeout=1.0)
        if msg is None:
            answered = 0
            continue
        u, gamma, _, _ = command_arrays(msg)
        assert np.all(np.isfinite(u)) and np.all(np.isfinite(gamma))
        answered += 1
        if answered >= 20:
            return True
    return False


def test_fuzzing_every_input_leaves_the_nodes_alive_bounded_and_answering(
        tmp_path, request):
    count = LONG_FUZZ_MESSAGES if request.config.getoption('--long') else FUZZ_MESSAGES
    with ProbeRig(NODES, tmp_path) as rig:
        assert rig.wait_for_graph(
            subscribers={'joint_states': 2, 'imu': 1, 'posture': 2, 'posture_rate': 1,
                         'contact_plane': 2, 'odom': 1, 'cmd_vel': 1, 'reference_path': 1,
                         'posture_setpoint': 1},
            publishers={'joint_commands': 1, 'cmd_vel': 1, 'posture_rate': 1}, timeout=60.0), \
            rig.log_tails()
        assert recovers(rig), rig.log_tails()
        check = OutputCheck(rig.node)
        fuzzer = Fuzzer(seed=11, clock=time.time_ns)
        publishers = [(rig.node.create_publisher(kind, topic, 10), make)
                      for topic, kind, make in topics()]
        start = time.monotonic()
        for _ in range(0, count, BATCH):
            for publisher, make in publishers:
                for _ in range(BATCH):
                    publisher.publish(make(fuzzer))
                rig.spin_for(0.002)
            assert all(p.running for p in rig.processes), rig.log_tails()
        fuzz_time = time.monotonic() - start
        rig.probe.path_pub.publish(Path())        # the fuzzed paths cancelled
        rig.spin_for(1.5)                         # a diagnostics report of every node
        assert all(p.running for p in rig.processes), rig.log_tails()
        assert recovers(rig), rig.log_tails()
        assert not check.violations, check.violations[:5]
        seen = rejections(rig.probe.diagnostics)
        print(f'\nfuzz: {count} messages on each of {len(publishers)} topics in '
              f'{fuzz_time:.1f} s, {check.count} outputs checked; rejections '
              + '; '.join(f'{node}: {sum(r.values())}' for node, r in sorted(seen.items())))
        assert check.count > 100
        for node in NODES:
            assert sum(seen.get(node, {}).values()) > 0, (node, seen)
        assert seen['state_estimator'].get('implausible_joint_states', 0) > 0
        assert seen['state_estimator'].get('future_stamp', 0) > 0
        assert seen['inverse_velocity_solver'].get('bad_cmd_vel', 0) > 0
