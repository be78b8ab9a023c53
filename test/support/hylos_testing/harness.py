"""A stand-in for the robot side of the lock-step pipeline, for tests and benchmarks.

:class:`RobotProbe` wraps a node that publishes ``joint_states``, ``imu`` and
``contact_forces/*`` stamped t_k, as the sim bridge does, and collects what the suite
answers (``joint_commands`` by stamp, and the latest message of every other suite topic).
It never sleeps blindly: :meth:`RobotProbe.step` spins until the command stamped t_k is
in (republishing the sensors, as the bridge does while it waits), within a time bound.
"""

import time
from collections.abc import Callable

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from hylos_common.messages import QOS, set_stamp, stamp_ns
from hylos_common.node import SuiteNode
from hylos_description.geometry import JOINT_NAMES, LEGS, POSTURE_NAMES, Geometry
from hylos_description.rotations import quaternion_from_rpy, rotation_matrix
from hylos_posture.model.kinematics import Configuration
from hylos_posture.model.posture import direct_kinematics
from hylos_posture.model.statics import GRAVITY, contact_forces
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import Imu, JointState

# ns a stamp of the probe may run ahead of the wall clock (the nodes' clock): half the
# nodes' window (hylos_posture.nodes.common.FUTURE_WINDOW).
STAMP_LEAD = 500_000_000


def spin_until(executor, predicate: Callable[[], bool], timeout: float) -> bool:
    """Spin ``executor`` until ``predicate()`` holds or ``timeout`` (wall s) passes."""
    deadline = time.monotonic() + timeout
    while not predicate():
        remaining = deadline - time.monotonic()
        if remaining <= 0.0:
            return False
        executor.spin_once(timeout_sec=min(remaining, 0.01))
    return True


class RobotProbe:
    """Publishes synthetic sensors and records the suite's outputs."""

    def __init__(self, node, geometry: Geometry, record: bool = True):
        self.node = node
        self.geometry = geometry
        self.joint_pub = node.create_publisher(JointState, 'joint_states', QOS)
        self.imu_pub = node.create_publisher(Imu, 'imu', QOS)
        self.force_pubs = [node.create_publisher(WrenchStamped, f'contact_forces/{leg}', QOS)
                           for leg in LEGS]
        self.cmd_pub = node.create_publisher(TwistStamped, 'cmd_vel', QOS)
        self.setpoint_pub = node.create_publisher(JointState, 'posture_setpoint', QOS)
        self.path_pub = node.create_publisher(Path, 'reference_path', QOS)
        self.posture_pub = node.create_publisher(JointState, 'posture', QOS)
        self.rate_pub = node.create_publisher(JointState, 'posture_rate', QOS)
        self.plane_pub = node.create_publisher(PoseStamped, 'contact_plane', QOS)
        self.odom_pub = node.create_publisher(Odometry, 'odom', QOS)
        self.commands = {}
        self.latest = {}
        self.history = {}
        self.diagnostics = []
        self.on_command = None
        node.create_subscription(JointState, 'joint_commands', self._on_command, QOS)
        recorded = (('posture', JointState), ('posture_rate', JointState),
                    ('contact_plane', PoseStamped), ('odom', Odometry),
                    ('stability_margin', JointState), ('cmd_vel', TwistStamped),
                    ('tracking_error', JointState))
        for topic, kind in recorded if record else ():
            node.create_subscription(kind, topic, lambda msg, t=topic: self._store(t, msg), QOS)
        if record:
            node.create_subscription(DiagnosticArray, 'diagnostics', self.diagnostics.append,
                                     QOS)
        self._joint_msg = JointState()
        self._joint_msg.name = list(JOINT_NAMES)
        self._imu_msg = Imu()
        self._imu_msg.header.frame_id = 'base_link'
        self._force_msgs = [WrenchStamped() for _ in LEGS]
        for msg in self._force_msgs:
            msg.header.frame_id = 'base_link'
        self.sent = None

    def _on_command(self, msg: JointState) -> None:
        self.commands[stamp_ns(msg.header.stamp)] = msg
        if self.on_command is not None:
            self.on_command(msg)

    def _store(self, topic: str, msg) -> None:
        self.latest[topic] = msg
        self.history.setdefault(topic, {})[stamp_ns(msg.header.stamp)] = msg

    # -- sensors -------------------------------------------------------------------------

    def sensors(self, stamp: int, alpha=None, beta=None, gamma=None, *, roll=0.0, pitch=0.0,
                joint_velocity=None, gyro=(0.0, 0.0, 0.0), forces=None) -> None:
        """Publish joint_states, imu and the four contact forces stamped ``stamp`` (ns).

        Missing leg angles are the nominal ones; forces default to the static model's
        distribution on level ground (base_link, ground on wheel).
        """
        g = self.geometry
        alpha = g.alpha_nominal if alpha is None else np.asarray(alpha, float)
        beta = g.beta_nominal if beta is None else np.asarray(beta, float)
        gamma = np.zeros(4) if gamma is None else np.asarray(gamma, float)
        velocity = np.zeros(16) if joint_velocity is None else np.asarray(joint_velocity, float)
        if forces is None:
            forces = self.static_forces(roll, pitch, alpha, beta, gamma)
        self.sent = dict(stamp=stamp, alpha=alpha, beta=beta, gamma=gamma, roll=roll,
                         pitch=pitch, velocity=velocity, gyro=np.asarray(gyro, float),
                         forces=np.asarray(forces, float))
        self.publish_sensors()

    def publish_sensors(self) -> None:
        """(Re)publish the last sensor set: forces and imu first, joint_states last."""
        s = self.sent
        for pub, msg, force in zip(self.force_pubs, self._force_msgs, s['forces'], strict=True):
            set_stamp(msg.header.stamp, s['stamp'])
            msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = (float(v)
                                                                          for v in force)
            pub.publish(msg)
        imu = self._imu_msg
        set_stamp(imu.header.stamp, s['stamp'])
        q = quaternion_from_rpy(s['roll'], s['pitch'], 0.0)
        imu.orientation.x, imu.orientation.y, imu.orientation.z, imu.orientation.w = (
            float(v) for v in q)
        imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z = (
            float(v) for v in s['gyro'])
        up = rotation_matrix(s['roll'], s['pitch']).T @ np.array([0.0, 0.0, GRAVITY])
        imu.linear_acceleration.x, imu.linear_acceleration.y, imu.linear_acceleration.z = (
            float(v) for v in up)
        self.imu_pub.publish(imu)
        js = self._joint_msg
        set_stamp(js.header.stamp, s['stamp'])
        js.position = np.column_stack((s['alpha'], s['beta'], s['gamma'],
                                       np.zeros(4))).reshape(16).tolist()
        js.velocity = [float(v) for v in s['velocity']]
        self.joint_pub.publish(js)

    def static_forces(self, roll, pitch, alpha, beta, gamma) -> np.ndarray:
        """Contact forces (4,3) in base_link balancing the weight, the ground being the
        average contact plane of this configuration (as the estimator sees it)."""
        normals = direct_kinematics(self.geometry, roll, pitch, alpha, beta, gamma).normals
        configuration = Configuration(roll=roll, pitch=pitch, alpha=alpha, beta=beta,
                                      gamma=gamma, normals=normals)
        return np.asarray(contact_forces(self.geometry, configuration).forces_base, float)

    def cmd_vel(self, stamp: int, vx=0.0, vy=0.0, yaw_rate=0.0) -> None:
        msg = TwistStamped()
        set_stamp(msg.header.stamp, stamp)
        msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z = (
            float(vx), float(vy), float(yaw_rate))
        self.cmd_pub.publish(msg)

    def setpoint(self, posture) -> None:
        msg = JointState()
        msg.name = list(POSTURE_NAMES)
        msg.position = [float(v) for v in posture]
        self.setpoint_pub.publish(msg)

    # -- lock-step -----------------------------------------------------------------------

    def step(self, executor, timeout: float = 3.0, republish: float = 0.25,
             extra: Callable[[], bool] | None = None) -> JointState | None:
        """Wait for the joint_commands stamped like the last sensors (and ``extra()``),
        republishing the sensors every ``republish`` s meanwhile."""
        stamp = self.sent['stamp']
        deadline = time.monotonic() + timeout

        def ready():
            return stamp in self.commands and (extra is None or extra())

        while time.monotonic() < deadline:
            if spin_until(executor, ready, min(republish, deadline - time.monotonic())):
                return self.commands[stamp]
            self.publish_sensors()
        return self.commands.get(stamp)


def command_arrays(msg: JointState):
    """(u (12,), gamma (4,), raw position (16,), raw velocity (16,)) of a joint_commands."""
    index = [msg.name.index(name) for name in JOINT_NAMES]
    position = np.asarray(msg.position, float)[index]
    velocity = np.asarray(msg.velocity, float)[index]
    legs_p, legs_v = position.reshape(4, 4), velocity.reshape(4, 4)
    u = legs_v[:, [0, 1, 3]].reshape(12)
    return u, legs_p[:, 2].copy(), position, velocity


class ProbeRig:
    """Installed node executables in their own processes, in a leased ROS domain, and a
    :class:`RobotProbe` talking to them from this process (tests and benchmarks).

    Use as a context manager; every process is stopped by pid on exit.
    """

    def __init__(self, executables, log_dir, extra_args=(), params_file=None,
                 executor_factory=None, record: bool = True):
        from pathlib import Path

        from hylos_description.geometry import load_default_geometry

        from hylos_bringup.config import config_path
        self.executables = list(executables)
        self.log_dir = Path(log_dir)
        self.extra_args = list(extra_args)
        self.params_file = str(params_file or config_path('nodes.yaml'))
        self.geometry = load_default_geometry()
        self.executor_factory = executor_factory
        self.record = record
        self.processes = []
        self._lease = None
        self.context = None
        self._stamp = 0

    def __enter__(self) -> 'ProbeRig':
        import rclpy
        from hylos_bringup.ros_env import lease_domain_id, node_process, ros_environment
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        self._lease = lease_domain_id()
        try:
            self.domain_id = self._lease.domain_id
            env = ros_environment(self.domain_id, self.log_dir / 'ros_log')
            for name in self.executables:
                args = ['--ros-args', '--params-file', self.params_file, *self.extra_args]
                self.processes.append(node_process('hylos_posture', name, env, args,
                                                   self.log_dir / f'{name}.log').start())
            self.context = Context()
            rclpy.init(context=self.context, domain_id=self.domain_id)
            self.node = SuiteNode('robot_probe', context=self.context)
            self.probe = RobotProbe(self.node, self.geometry, self.record)
            factory = self.executor_factory or SingleThreadedExecutor
            self.executor = factory(context=self.context)
            self.executor.add_node(self.node)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc) -> None:
        import rclpy
        from hylos_bringup.ros_env import stop_all
        if self.context is not None:
            try:
                self.executor.shutdown()
                self.node.destroy_node()
            finally:
                rclpy.try_shutdown(context=self.context)
                self.context = None
        stop_all(self.processes)
        if self._lease is not None:
            self._lease.release()
            self._lease = None

    def log_tails(self) -> str:
        return '\n'.join(f'--- {p.name}\n{p.log_tail()}' for p in self.processes)

    def wait_for_graph(self, subscribers: dict, publishers: dict, timeout: float = 30.0
                       ) -> bool:
        """Until every topic has at least the given numbers of subscribers / publishers."""
        node = self.node
        # Our own publishers: wait until they have matched the readers (not only seen them
        # in the graph), or the first message on a topic can be lost.
        ours = {pub.topic_name.lstrip('/'): pub for pub in node.publishers}

        def subscribed(topic, count):
            pub = ours.get(topic)
            return (pub.get_subscription_count() if pub else node.count_subscribers(topic)
                    ) >= count

        def ready():
            if any(not p.running for p in self.processes):
                raise RuntimeError('a node process died:\n' + self.log_tails())
            return (all(subscribed(t, n) for t, n in subscribers.items())
                    and all(node.count_publishers(t) >= n for t, n in publishers.items()))

        return spin_until(self.executor, ready, timeout)

    def next_stamp(self, period_ns: int = 10_000_000) -> int:
        """Stamps on the wall clock (the nodes' clock), at least one period apart."""
        self._stamp = max(time.time_ns(), self._stamp + period_ns)
        return self._stamp

    def advance_stamp(self, period_ns: int) -> int:
        """Exactly one period after the last stamp, whatever the wall clock says; at most
        STAMP_LEAD ahead of it, though (this process waits): the nodes reject stamps
        further ahead of their clock, as a robot's never are."""
        self._stamp += period_ns
        ahead = self._stamp - time.time_ns() - STAMP_LEAD
        if ahead > 0:
            self.spin_for(ahead * 1e-9)
        return self._stamp

    def spin_for(self, seconds: float) -> None:
        spin_until(self.executor, lambda: False, seconds)

    def set_parameters(self, node_name: str, parameters, timeout: float = 10.0):
        """Set parameters of a remote node; the list of SetParametersResult."""
        from rclpy.parameter_client import AsyncParameterClient
        clients = self.__dict__.setdefault('_parameter_clients', {})
        if node_name not in clients:
            clients[node_name] = AsyncParameterClient(self.node, node_name)
        client = clients[node_name]
        if not spin_until(self.executor, client.services_are_ready, timeout):
            raise TimeoutError(f'no parameter services of {node_name}')
        future = client.set_parameters(parameters)
        if not spin_until(self.executor, future.done, timeout):
            raise TimeoutError(f'set_parameters of {node_name} timed out')
        return future.result().results
