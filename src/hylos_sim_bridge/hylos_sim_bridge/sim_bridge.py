"""The ``sim_bridge`` node: the simulated Hylos behind the hardware topics
(docs/design.md: Topic contract, Pipeline and time, Safety).

It wraps a :class:`~hylos_sim_bridge.world.HylosWorld` and serves what a real Hylos
driver serves (``joint_states``, ``imu``, ``contact_forces/{leg}``, ``joint_commands``)
plus ``clock``, ``ground_truth/odom``, ``ground_truth/wheel_slip``, ``robot_description``
(transient local) and ``diagnostics``; for viewers, the link tree on ``/tf`` (parameter
``publish_link_tf``), world -> odom on ``/tf_static`` and the ground as a latched Marker
on ``terrain`` (docs/visualization.md).

Modes (section 5). ``lockstep``: publish the sensors stamped t_k, wait for a
``joint_commands`` stamped t_k (at most ``step_timeout`` wall seconds, then warn, zero the
leg and wheel rates and hold the steering: a dead solver must not drive the rover), apply
it and step the physics to t_k+1. At start t_0 is republished
until the first command stamped t_0 arrives and ``startup_observers`` subscribers listen on
``ground_truth/odom`` (a recorder), or ``startup_timeout`` passes; then t_0 is published
once more, so that the observers record it, and the run goes on. ``realtime``: the
same hold of t_0 (a restarted bridge runs no sim time before the controller hears it),
then step at wall-clock pace and apply each command when it arrives; a command older than
``command_timeout`` stops the legs and wheels. The node is event driven (a subscription
and a steady wall-clock timer), so it runs in its own process or in a shared executor;
its own process spins the suite's lean executor (``hylos_common.node``), as the
control nodes do: in lock-step the bridge's turn-around is on the critical path.
"""

import math
import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from hylos_common.diagnostics import ERROR, WARN, Diagnostics
from hylos_common.messages import float_array, stamp_ns
from hylos_common.node import SuiteNode, run_nodes
from hylos_common.parameter_spec import ParameterField, load_spec
from hylos_common.parameters import ParameterTable, declare_geometry
from hylos_common.tf import TfWriter, create_tf_publisher, set_transform
from hylos_description.geometry import JOINT_NAMES, LEGS
from hylos_description.rotations import quaternion_from_rpy
from hylos_description.urdf import robot_urdf
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String
from visualization_msgs.msg import Marker

from hylos_sim_bridge.terrain import TERRAIN_DEFAULTS, TERRAINS, make_terrain
from hylos_sim_bridge.visualization import WORLD_FRAME, LinkTreeTf, terrain_marker
from hylos_sim_bridge.world import Friction, HylosWorld, SensorNoise

TIMER_PERIOD = 0.02          # wall seconds between time-out checks
REPUBLISH_PERIOD = 0.1       # wall seconds between repeats of t_0 at start-up
EXTRA_DIAGNOSTICS_PERIOD = 0.1   # sim seconds between diagnostics sent on a rejection
LOG_THROTTLE = 2.0           # wall seconds between two log lines of one kind
TIP_OVER_ANGLE = math.radians(60.0)
UNKNOWN_YAW_VARIANCE = 1.0e6
NANO = 1_000_000_000
SPEC = load_spec('hylos_sim_bridge', 'sim_bridge')
RUN_TIME_PARAMETERS = ('step_timeout', 'startup_timeout', 'command_timeout',
                       'diagnostics_period')
_STEER = np.arange(2, 16, 4)
_RATE_JOINTS = np.sort(np.concatenate((np.arange(0, 16, 4), np.arange(1, 16, 4),
                                       np.arange(3, 16, 4))))


# Every terrain parameter is one ROS parameter terrain.<key> (the union over terrains),
# unset by default so that each terrain keeps its own default.
TERRAIN_KEYS = {}
for _defaults in TERRAIN_DEFAULTS.values():
    for _key, _value in _defaults.items():
        TERRAIN_KEYS.setdefault(_key, type(_value))
UNSET = {float: math.nan, int: -1, str: ''}
TYPE_NAMES = {float: 'double', int: 'int', str: 'string'}


def _unset(value) -> bool:
    if isinstance(value, float):
        return math.isnan(value)
    return value == UNSET[type(value)]


def _check_rates(values: dict) -> list[str]:
    """The cross-field rule the spec cannot say: whole physics steps per control step."""
    physics, control = values['physics_rate'], values['control_rate']
    ratio = physics / control
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        return [f'physics_rate {physics} must be a whole multiple of control_rate {control}']
    return []


def parse_command(msg: JointState) -> tuple[np.ndarray | None, np.ndarray | None, str]:
    """(rates (16,), steering angles (4,), '') of a valid ``joint_commands`` message, or
    (None, None, reason). Velocity is needed for alpha, beta and the wheels, position
    for the steering joints; the other field may hold anything, NaN included."""
    names = list(msg.name)
    if len(names) != 16 or set(names) != set(JOINT_NAMES):
        unknown = sorted(set(names) - set(JOINT_NAMES))
        missing = sorted(set(JOINT_NAMES) - set(names))
        if unknown:
            return None, None, f'unknown joint names {unknown}'
        if missing:
            return None, None, f'missing joints {missing}'
        return None, None, f'duplicate joint names in {names}'
    if len(msg.velocity) != 16 or len(msg.position) != 16:
        return None, None, (f'wrong lengths: {len(names)} names, {len(msg.position)} '
                            f'positions, {len(msg.velocity)} velocities (need 16 each)')
    order = [names.index(name) for name in JOINT_NAMES] if names != list(JOINT_NAMES) \
        else slice(None)
    velocity = np.asarray(msg.velocity, dtype=float)[order]
    position = np.asarray(msg.position, dtype=float)[order]
    rates = velocity.copy()
    rates[_STEER] = 0.0
    if not np.all(np.isfinite(velocity[_RATE_JOINTS])):
        bad = [JOINT_NAMES[i] for i in _RATE_JOINTS if not math.isfinite(velocity[i])]
        return None, None, f'non-finite velocity for {bad}'
    steer = position[_STEER]
    if not np.all(np.isfinite(steer)):
        bad = [JOINT_NAMES[i] for i in _STEER if not math.isfinite(position[i])]
        return None, None, f'non-finite position for {bad}'
    return rates, steer, ''


class SimBridge(SuiteNode):
    """The simulated robot's driver node (see the module docstring). A SuiteNode: no
    default QoS event handlers and no type-description service, whose entities every
    executor wake-up would otherwise visit."""

    def __init__(self, **kwargs):
        super().__init__('sim_bridge', **kwargs)
        if self.get_parameter('use_sim_time').value:
            # The bridge is the clock: it never listens to its own /clock.
            self.set_parameters([Parameter('use_sim_time', value=False)])
            self.get_logger().info('use_sim_time ignored: this node publishes the clock')
        self._declare_parameters()
        p = self._read_start_parameters()
        self.mode = p['mode']
        self.world = HylosWorld(self.geometry, p['terrain'], p['physics_rate'], p['friction'],
                                p['noise'], p['seed'], gui=p['gui'], cfm=p['physics_cfm'],
                                control_rate=p['control_rate'])
        self.world.spawn(p['start_x'], p['start_y'], p['start_yaw'])
        self.substeps = int(round(p['physics_rate'] / p['control_rate']))
        self.period_ns = int(round(NANO / p['control_rate']))
        self.start_ns = int(round(p['start_time'] * NANO))
        self.k = 0
        self.startup_observers = self.params.values['startup_observers']
        self.odom_frame, self.base_frame = p['odom_frame'], p['base_frame']
        self.yaw_known = p['imu_yaw_known']
        self.noise = p['noise']

        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.pub_clock = self.create_publisher(ClockMsg, 'clock', qos)
        self.pub_joints = self.create_publisher(JointState, 'joint_states', qos)
        self.pub_imu = self.create_publisher(Imu, 'imu', qos)
        self.pub_forces = [self.create_publisher(WrenchStamped, f'contact_forces/{leg}', qos)
                           for leg in LEGS]
        self.pub_odom = self.create_publisher(Odometry, 'ground_truth/odom', qos)
        self.pub_slip = self.create_publisher(JointState, 'ground_truth/wheel_slip', qos)
        self.diagnostics = Diagnostics(self, hardware_id='hylos_sim', period=None,
                                       log_period=LOG_THROTTLE,
                                       name='sim_bridge: simulated Hylos')
        self.pub_description = self.create_publisher(String, 'robot_description', latched)
        urdf = robot_urdf(self.geometry)
        self.pub_description.publish(String(data=urdf))
        self._messages = self._make_messages()
        self._start_viewer_topics(urdf, p)

        self._rates = np.zeros(16)
        self._steer = np.zeros(4)
        self._last_command_ns = None
        self._accepted = 0
        self._step_timeouts = 0
        self._stopped_on_timeout = False   # lockstep: the last step had no command
        self._differing = 0
        self._started = False         # both modes hold t_0 until the controller answers
        self._first_command = False   # t_0 answered, waiting for the observers
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._wall_start = time.monotonic()
        self._published_at = time.monotonic()
        self._last_republish = time.monotonic()
        self._last_diag_ns = None
        self._last_extra_diag = -NANO
        self._rtf_mark = (time.monotonic(), self.start_ns)
        self._rtf = 0.0

        self.create_subscription(JointState, 'joint_commands', self._on_command, qos)
        period = TIMER_PERIOD if self.mode == 'lockstep' else self.period_ns / NANO
        self.timer = self.create_timer(period, self._on_timer, clock=self._wall)
        self._publish_step()
        self.get_logger().info(
            f'{self.mode} on terrain {p["terrain"].name!r}, physics {p["physics_rate"]:g} Hz, '
            f'control {p["control_rate"]:g} Hz, spawned at ({p["start_x"]:g}, '
            f'{p["start_y"]:g}, yaw {p["start_yaw"]:g})')

    def _start_viewer_topics(self, urdf: str, p: dict) -> None:
        """The terrain marker and world -> odom (latched), and the link tree on /tf
        unless robot_state_publisher does it (docs/visualization.md)."""
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.pub_terrain = self.create_publisher(Marker, 'terrain', latched)
        self.pub_terrain.publish(terrain_marker(p['terrain'], (p['start_x'], p['start_y'])))
        self.link_tf = None
        if self.get_parameter('publish_link_tf').value:
            self.link_tf = LinkTreeTf(urdf, JOINT_NAMES)
            self.pub_tf = create_tf_publisher(self)
        # odom starts at the spawn pose's x, y and yaw (the runner's initial_pose) and at
        # z = 0 (DESIGN.md sec. 3): its origin is the spawn height above world.
        statics = self.link_tf.static_transforms() if self.link_tf is not None else []
        writer = TfWriter([(WORLD_FRAME, self.odom_frame)]
                          + [(t.parent, t.child) for t in statics])
        set_transform(writer.transform(self.odom_frame),
                      (0.0, 0.0, float(self.world.base_position()[2])), (0.0, 0.0, 0.0, 1.0))
        for t in statics:
            set_transform(writer.transform(t.child), t.translation, t.rotation)
        self.pub_tf_static = create_tf_publisher(self, static=True)
        self.pub_tf_static.publish(writer.stamped(self._messages['clock'].clock))

    # -- parameters -------------------------------------------------------------------

    def _declare_parameters(self) -> None:
        """The spec's parameters; from the terrain module, terrain.type and one
        terrain.<key> per terrain parameter (unset: the terrain's own default); the robot
        of hylos.yaml's ``/**``, read-only."""
        terrain = [ParameterField(
            'terrain.type', 'string', 'flat', 'terrain kind (docs/sim.md, terrains)',
            read_only=True, validation={'one_of<>': [list(TERRAINS)]})]
        terrain += [ParameterField(
            f'terrain.{key}', TYPE_NAMES[kind], UNSET[kind],
            f'parameter of the {", ".join(n for n, d in TERRAIN_DEFAULTS.items() if key in d)} '
            f'terrain (docs/sim.md); {UNSET[kind]!r} = the terrain default', read_only=True)
            for key, kind in TERRAIN_KEYS.items()]
        self.params = ParameterTable(self, SPEC, self._apply_parameters, _check_rates,
                                     extra=terrain)
        self.geometry = declare_geometry(self)
        self.params.start()

    def _apply_parameters(self, values: dict) -> None:
        self._timeouts = {name: values[name] for name in RUN_TIME_PARAMETERS}

    def _read_start_parameters(self) -> dict:
        """Validated start-up parameters; raises ValueError naming the bad one."""
        value = self.params.values
        physics, control = value['physics_rate'], value['control_rate']
        name = value['terrain.type']
        # make_terrain rejects a parameter set that this terrain does not take.
        terrain = make_terrain(name, {key: value[f'terrain.{key}'] for key in TERRAIN_KEYS
                                      if not _unset(value[f'terrain.{key}'])})
        return dict(
            mode=value['mode'], physics_rate=physics, control_rate=control,
            physics_cfm=value['physics_cfm'],
            start_time=value['start_time'], terrain=terrain,
            friction=Friction(value['friction.lateral'], value['friction.rolling'],
                              value['friction.spinning']),
            noise=SensorNoise(value['noise.attitude'], value['noise.gyro'],
                              value['noise.accel'], value['noise.encoder_resolution'],
                              value['noise.joint_velocity'], value['noise.contact_force']),
            seed=value['seed'], gui=value['gui'], start_x=value['start.x'],
            start_y=value['start.y'], start_yaw=value['start.yaw'],
            imu_yaw_known=value['imu_yaw_known'], odom_frame=value['odom_frame'],
            base_frame=value['base_frame'])

    # -- messages ---------------------------------------------------------------------

    def _make_messages(self) -> dict:
        joints = JointState()
        joints.name = list(JOINT_NAMES)
        imu = Imu()
        imu.header.frame_id = self.base_frame
        forces = []
        for _ in LEGS:
            wrench = WrenchStamped()
            wrench.header.frame_id = self.base_frame
            forces.append(wrench)
        odom = Odometry()
        odom.header.frame_id = self.odom_frame
        odom.child_frame_id = self.base_frame
        # Stamped and named, so that the analysis places it by stamp, never by arrival.
        slip = JointState()
        slip.header.frame_id = self.base_frame
        slip.name = [f'{leg}_wheel' for leg in LEGS]
        angle_var = max(self.noise.attitude ** 2, 1e-12)
        imu.orientation_covariance = [angle_var, 0.0, 0.0, 0.0, angle_var, 0.0, 0.0, 0.0,
                                      angle_var if self.yaw_known else UNKNOWN_YAW_VARIANCE]
        gyro_var = max(self.noise.gyro ** 2, 1e-12)
        accel_var = max(self.noise.accel ** 2, 1e-12)
        imu.angular_velocity_covariance = [gyro_var, 0.0, 0.0, 0.0, gyro_var, 0.0, 0.0, 0.0,
                                           gyro_var]
        imu.linear_acceleration_covariance = [accel_var, 0.0, 0.0, 0.0, accel_var, 0.0, 0.0,
                                              0.0, accel_var]
        return dict(clock=ClockMsg(), joints=joints, imu=imu, forces=forces, odom=odom,
                    slip=slip)

    @property
    def stamp_ns(self) -> int:
        """t_k in nanoseconds: exact, no accumulated floating-point error."""
        return self.start_ns + self.k * self.period_ns

    def _fill(self) -> None:
        """Read the world at t_k into the reusable messages."""
        reading = self.world.read()
        m = self._messages
        ns = self.stamp_ns
        sec, nanosec = divmod(ns, NANO)
        m['clock'].clock.sec, m['clock'].clock.nanosec = sec, nanosec
        joints = m['joints']
        joints.header.stamp = m['clock'].clock
        joints.position = float_array(reading.joint_position)
        joints.velocity = float_array(reading.joint_velocity)
        joints.effort = float_array(reading.joint_effort)
        imu = m['imu']
        imu.header.stamp = m['clock'].clock
        roll, pitch = reading.imu_roll_pitch
        yaw = float(reading.rpy[2]) if self.yaw_known else 0.0
        q = quaternion_from_rpy(roll, pitch, yaw)
        o = imu.orientation
        o.x, o.y, o.z, o.w = float(q[0]), float(q[1]), float(q[2]), float(q[3])
        w = imu.angular_velocity
        w.x, w.y, w.z = (float(v) for v in reading.imu_angular_velocity)
        a = imu.linear_acceleration
        a.x, a.y, a.z = (float(v) for v in reading.imu_linear_acceleration)
        for i, wrench in enumerate(m['forces']):
            wrench.header.stamp = m['clock'].clock
            f, t = wrench.wrench.force, wrench.wrench.torque
            f.x, f.y, f.z = (float(v) for v in reading.contact_force[i])
            t.x, t.y, t.z = (float(v) for v in reading.contact_torque[i])
        odom = m['odom']
        odom.header.stamp = m['clock'].clock
        pose = odom.pose.pose
        pose.position.x, pose.position.y, pose.position.z = (float(v)
                                                             for v in reading.position)
        q = reading.orientation
        pose.orientation.x, pose.orientation.y = float(q[0]), float(q[1])
        pose.orientation.z, pose.orientation.w = float(q[2]), float(q[3])
        twist = odom.twist.twist
        twist.linear.x, twist.linear.y, twist.linear.z = (float(v)
                                                          for v in reading.linear_velocity)
        twist.angular.x, twist.angular.y, twist.angular.z = (
            float(v) for v in reading.angular_velocity)
        m['slip'].header.stamp = m['clock'].clock
        m['slip'].velocity = float_array(reading.wheel_slip)
        self._reading = reading

    def _publish_messages(self) -> None:
        m = self._messages
        self.pub_clock.publish(m['clock'])
        self.pub_joints.publish(m['joints'])
        self.pub_imu.publish(m['imu'])
        for publisher, wrench in zip(self.pub_forces, m['forces'], strict=True):
            publisher.publish(wrench)
        self.pub_odom.publish(m['odom'])
        self.pub_slip.publish(m['slip'])

    def _publish_step(self) -> None:
        self._fill()
        self._publish_messages()
        if self.link_tf is not None:   # once per stamp: tf2 warns of repeated ones
            self.pub_tf.publish(self.link_tf.message(self._reading.joint_position,
                                                     self._messages['clock'].clock))
        self._published_at = time.monotonic()
        ns = self.stamp_ns
        period = int(self._timeouts['diagnostics_period'] * NANO)
        if self._last_diag_ns is None or ns - self._last_diag_ns >= period:
            self._publish_diagnostics()

    # -- stepping ---------------------------------------------------------------------

    def _advance(self) -> None:
        """Apply the command in force, step the physics to t_k+1 and publish it."""
        r = self._rates
        self.world.set_command(r[0::4], r[1::4], self._steer, r[3::4])
        self.world.step(self.substeps)
        self.k += 1
        self._publish_step()

    def _reject(self, reason: str) -> None:
        self.diagnostics.reject('joint_commands', f'{reason}; the last valid command stays '
                                                  'in force')
        self._report_now()

    def _report_now(self) -> None:
        """Diagnostics at once, but at most every EXTRA_DIAGNOSTICS_PERIOD of sim time."""
        if self.stamp_ns - self._last_extra_diag >= EXTRA_DIAGNOSTICS_PERIOD * NANO:
            self._last_extra_diag = self.stamp_ns
            self._publish_diagnostics()

    def _on_command(self, msg: JointState) -> None:
        stamp = stamp_ns(msg.header.stamp)
        current = self.stamp_ns
        if self.mode == 'lockstep':
            if stamp == current - self.period_ns and self.k > 0:
                # A second answer to the step already taken (t_0 is published several
                # times). Harmless if equal; if not, the run depends on arrival order.
                rates, steer, _ = parse_command(msg)
                if rates is not None and not (np.array_equal(rates, self._rates)
                                              and np.array_equal(steer, self._steer)):
                    self._differing += 1
                    self.diagnostics.event('differing_duplicates', 'a step got two different '
                                           f'commands; the first one was applied (stamp '
                                           f'{stamp / NANO:.6f} s)')
                    self._report_now()
                return
            if stamp != current:
                when = 'stale' if stamp < current else 'future'
                self._reject(f'{when} stamp {stamp / NANO:.6f} s, waiting for '
                             f'{current / NANO:.6f} s')
                return
        else:
            if self._last_command_ns is not None and stamp < self._last_command_ns:
                self._reject(f'out-of-order stamp {stamp / NANO:.6f} s after '
                             f'{self._last_command_ns / NANO:.6f} s')
                return
            if current - stamp > self._timeouts['command_timeout'] * NANO:
                self._reject(f'stale stamp {stamp / NANO:.6f} s at {current / NANO:.6f} s')
                return
        rates, steer, reason = parse_command(msg)
        if rates is None:
            self._reject(reason)
            return
        self._rates, self._steer = rates, steer
        self._last_command_ns = stamp
        self._accepted += 1
        self._stopped_on_timeout = False
        if not self._started:
            self._first_command = True   # the timer starts the run once the observers listen
        elif self.mode == 'lockstep':
            self._advance()

    def _observed(self) -> bool:
        return self.pub_odom.get_subscription_count() >= self.startup_observers

    def _on_timer(self) -> None:
        now = time.monotonic()
        if not self._started:
            if self._first_command and self._observed():
                # Publish t_0 once more so the observers record it, then go.
                self._publish_messages()
                self._started = True
                self._advance()
            elif now - self._wall_start > self._timeouts['startup_timeout']:
                self.diagnostics.event('startup_timeout', 'no joint_commands stamped t_0 '
                                       'within startup_timeout '
                                       f'{self._timeouts["startup_timeout"]:g} s: stepping '
                                       'on with the zero command')
                self._started = True
                self._step_timeouts += 1
                self._advance()
            elif now - self._last_republish >= REPUBLISH_PERIOD:
                self._last_republish = now
                self._publish_messages()
                self._publish_diagnostics()
            return
        if self.mode == 'realtime':
            if (self._last_command_ns is None or self.stamp_ns - self._last_command_ns
                    > self._timeouts['command_timeout'] * NANO):
                # Safety stop: legs and wheels halt, steering holds its last target.
                self._rates = np.zeros(16)
            self._advance()
            return
        if now - self._published_at > self._timeouts['step_timeout']:
            # docs/design.md, Pipeline and time: legs and wheels halt, the steering holds.
            self._rates = np.zeros(16)
            self._stopped_on_timeout = True
            self._step_timeouts += 1
            self.diagnostics.event('step_timeout', 'no joint_commands stamped '
                                   f'{self.stamp_ns / NANO:.6f} s within '
                                   f'{self._timeouts["step_timeout"]:g} s: legs and wheels '
                                   'stopped, steering held')
            self._advance()
            self._publish_diagnostics()

    # -- diagnostics ------------------------------------------------------------------

    def _publish_diagnostics(self) -> None:
        now, ns = time.monotonic(), self.stamp_ns
        wall0, sim0 = self._rtf_mark
        if now > wall0 and ns > sim0:
            self._rtf = (ns - sim0) / NANO / (now - wall0)
        self._rtf_mark = (now, ns)
        reading = self._reading
        roll, pitch, _ = reading.rpy
        tipped = abs(roll) > TIP_OVER_ANGLE or abs(pitch) > TIP_OVER_ANGLE
        d = self.diagnostics
        d.condition('tipped_over', ERROR if tipped else None, 'rover tipped over')
        d.condition('stopped_on_step_timeout', WARN if self._stopped_on_timeout else None,
                    f'no joint_commands within step_timeout ({self._step_timeouts} '
                    'time-outs): legs and wheels stopped, steering held')
        d.values = {
            'mode': self.mode, 'sim_time': f'{ns / NANO:.6f}', 'step': self.k,
            'real_time_factor': f'{self._rtf:.3f}', 'started': self._started,
            'commands_accepted': self._accepted, 'commands_rejected': d.rejected_total,
            'last_rejection': d.last_rejection, 'step_timeouts': self._step_timeouts,
            'differing_duplicate_commands': self._differing,
            'stopped_on_step_timeout': self._stopped_on_timeout,
            'wheels_in_contact': ''.join('1' if c else '0' for c in reading.wheel_in_contact),
            'body_in_contact': reading.body_in_contact, 'tipped_over': tipped,
        }
        d.publish(ns)
        self._last_diag_ns = ns

    def destroy_node(self):
        self.world.close()
        return super().destroy_node()


def main(args=None) -> int:
    return run_nodes([SimBridge], args=args, description=__doc__)
