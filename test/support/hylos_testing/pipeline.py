"""The whole pipeline as a user runs it, with faults injected: the sim bridge and the four
control nodes as installed executables in their own processes (the arguments
run_scenario gives them), a reference path published, and the outcome watched from this
process (ground truth, clock, commands, diagnostics).

:meth:`PipelineRig.kill` sends SIGKILL to one process (no clean shutdown, no goodbye
command), :meth:`PipelineRig.restart` starts it again with the same arguments. Every wait
is bounded (wall clock) and every process is stopped by pid on exit. The path is
republished once a second, as publish_path does.

This process may read the topics well behind the bridge on a loaded machine (it was 0.4 s
behind in real time at load 5), so the sim time of a kill or a restart is not the newest
clock heard then but the one the bridge had published at that instant: the newest /clock
whose DDS source timestamp (system clock, as ``time.time_ns``) is not later.

Real time needs the cores for it: :meth:`PipelineRig.cpu_demand` measures what the rig's
processes take per second of sim time, and :func:`keeps_real_time` says whether this
machine has the cores for that (the real-time rigs assert their figures
where it has, docs/teleop.md).
"""

import bisect
import math
import os
import signal
import time
from pathlib import Path

import numpy as np
from hylos_bringup.reference_path import path_message
from hylos_bringup.ros_env import lease_domain_id, node_process, ros_environment, stop_all
from hylos_bringup.run_scenario import CONTROL_NODES, ros_arguments
from hylos_bringup.scenario import node_parameters, scenario_from_dict

from hylos_bringup.config import config_path

PACKAGES = {**{name: 'hylos_posture' for name in CONTROL_NODES},
            'sim_bridge': 'hylos_sim_bridge'}
NANO = 1_000_000_000
PATH_PERIOD = 1.0    # wall s between repeats of the path (publish_path's period)
CORES = len(os.sched_getaffinity(0))
# Share of the cores a real-time run may take: the rest is the scheduler's slack, without
# which a node's answer waits for a core behind the others' (one step is 10 ms). Measured
# on 2 cores: at 1.33, 1.59 and 2.09 CPU s per sim s (two thirds of them and more) the
# real-time teleop rig failed all three runs of its 8 s plan (crab 72 to 87 %, up to 158
# steps of stale cmd_vel), so half (docs/teleop.md).
REALTIME_SHARE = 0.5
CLOCK_TICK = os.sysconf('SC_CLK_TCK')
# A process restarted after a SIGKILL gets a DDS participant ID that no process of the rig
# had, counting down from the last one the others' localhost discovery reaches
# (rmw_fastrtps: 32 per domain); first start-ups take the lowest free IDs. With the ID of
# the killed process it would take over the name of its shared-memory port, which writers
# may still hold open (docs/safety.md, "Dead and restarted processes").
RESTART_PARTICIPANT_IDS = range(31, 15, -1)
PARTICIPANT_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="restarted" is_default_profile="true">
    <rtps><participantID>{participant_id}</participantID></rtps>
  </participant>
</profiles>
"""
# The topics whose publishers and subscribers a failed wait reports.
GRAPH_TOPICS = ('/clock', '/joint_states', '/imu', '/posture', '/contact_plane',
                '/posture_rate', '/odom', '/cmd_vel', '/joint_commands')


def _seconds(stamp) -> float:
    """A builtin_interfaces/Time in seconds, as the rig keeps its series."""
    return stamp.sec + stamp.nanosec / NANO


def process_cpu_seconds(pid: int) -> float:
    """User and system CPU seconds of process ``pid`` so far (0 once it is gone)."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except (FileNotFoundError, ProcessLookupError):
        return 0.0
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICK


def keeps_real_time(cpu_per_sim_s: float) -> bool:
    """Whether this machine's cores can run at wall pace a rig that takes
    ``cpu_per_sim_s`` CPU seconds per sim second (with REALTIME_SHARE of them at most)."""
    return cpu_per_sim_s <= REALTIME_SHARE * CORES


def capacity_text(cpu_per_sim_s: float) -> str:
    """The measured demand against the cores, for a report."""
    return (f'the rig takes {cpu_per_sim_s:.2f} CPU s per sim s, this machine has {CORES} '
            f'cores (real time needs at most {REALTIME_SHARE * CORES:.2f})')


def straight_scenario(length: float = 1.0, speed: float = 0.1, duration: float = 20.0,
                      start_time: float = 1.0, sensors: str = 'noisy'):
    """Flat ground, a straight closed-loop path, nominal posture."""
    return scenario_from_dict('faults', {
        'duration': duration, 'seed': 1, 'terrain': {'type': 'flat'}, 'sensors': sensors,
        'trajectory': {'shape': 'straight', 'length': length, 'speed': speed,
                       'controller': 'closed_loop', 'start_time': start_time},
        'posture': {'mode': 'nominal'}})


class PipelineRig:
    """Context manager: every process started, the path delivered, t_0 released."""

    def __init__(self, scenario, log_dir, mode: str = 'lockstep', bridge=None,
                 nodes=CONTROL_NODES):
        self.scenario = scenario
        self.nodes = tuple(nodes)   # the control nodes to start (teleop: no trajectory)
        self.log_dir = Path(log_dir)
        self.parameters = node_parameters(scenario)
        self.parameters['sim_bridge'].update({'mode': mode, 'startup_observers': 1,
                                              **(bridge or {})})
        self.processes = {}
        self.sim = 0.0            # newest clock (s) of the current bridge
        self.published = []       # (source timestamp ns, clock s) of /clock, this epoch
        self.epoch = 0            # bridge starts seen by the clock going back
        self.truth = []           # (t, x, y, speed) of ground_truth/odom, this epoch
        self.commands = []        # (epoch, t, max |wheel rate|) of joint_commands
        self.yaw = []             # (t, yaw) of ground_truth/odom, this epoch
        self.steering = []        # (t, steering angles) of joint_commands
        self.tracking = []        # (t, along-, cross-track m) of tracking_error, this epoch
        self.diagnostics = {}     # node name -> [(stamp s, DiagnosticStatus)]
        self._lease = None
        self.context = None
        self._path_sent = math.inf     # wall time of the last repeat of the path
        self._restarts = 0

    def __enter__(self) -> 'PipelineRig':
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from hylos_common.node import SuiteNode
        from nav_msgs.msg import Odometry, Path
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        self._lease = lease_domain_id()
        try:
            self.env = ros_environment(self._lease.domain_id, self.log_dir / 'ros_log')
            self.context = Context()
            rclpy.init(context=self.context, domain_id=self._lease.domain_id)
            # The suite's lean node: the rig hears clock, ground truth and commands at the
            # control rate, and rclpy's default QoS event handlers cost more per wake-up
            # than those callbacks (hylos_common.node).
            self.node = SuiteNode('fault_rig', context=self.context)
            self.executor = SingleThreadedExecutor(context=self.context)
            self.executor.add_node(self.node)
            qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            n = self.node
            n.create_subscription(Clock, 'clock', self._on_clock, qos)
            n.create_subscription(Odometry, 'ground_truth/odom', self._on_truth, qos)
            n.create_subscription(JointState, 'joint_commands', self._on_command, qos)
            n.create_subscription(JointState, 'tracking_error', self._on_tracking, qos)
            n.create_subscription(DiagnosticArray, 'diagnostics', self._on_diagnostics, qos)
            self._path_pub = n.create_publisher(Path, 'reference_path', 10)
            self._path = path_message(self.scenario)
            for name in self.nodes:
                self.start(name)
            self.spin_until(lambda: set(self.nodes) <= set(n.get_node_names()), 60.0,
                            'control nodes up')
            if 'trajectory_controller' in self.nodes:
                self.deliver_path()
            self.start('sim_bridge')
            self.spin_until(lambda: self.sim > 0.05, 60.0, 'the bridge released t_0')
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc) -> None:
        import rclpy
        stop_all(list(self.processes.values()))
        self.save_series()
        if self.context is not None:
            try:
                self.executor.shutdown()
                self.node.destroy_node()
            finally:
                rclpy.try_shutdown(context=self.context)
                self.context = None
        if self._lease is not None:
            self._lease.release()
            self._lease = None

    def save_series(self) -> None:
        """What the rig heard of the current bridge, for a look after a failure:
        ``rig_series_<epoch>.npz`` in the log folder (ground truth as t, x, y, speed and
        t, yaw; commands as epoch, t, max |wheel rate|; the trajectory controller's
        tracking error as t, along-track, cross-track)."""
        np.savez_compressed(self.log_dir / f'rig_series_{self.epoch}.npz',
                            truth=np.array(self.truth, dtype=float).reshape(-1, 4),
                            yaw=np.array(self.yaw, dtype=float).reshape(-1, 2),
                            commands=np.array(self.commands, dtype=float).reshape(-1, 3),
                            tracking=np.array(self.tracking, dtype=float).reshape(-1, 3))

    # -- processes -------------------------------------------------------------------

    def start(self, name: str, env: dict[str, str] | None = None) -> None:
        args = ros_arguments(name, self.parameters[name], config_path('nodes.yaml'))
        count = sum(1 for p in self.log_dir.glob(f'{name}*.log'))
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.processes[name] = node_process(PACKAGES[name], name, env or self.env, args,
                                            self.log_dir / f'{name}{count}.log').start()

    def kill(self, name: str) -> float:
        """SIGKILL to the process group of ``name``; the sim time it happened at (the
        newest clock heard, for the bridge itself)."""
        process = self.processes[name]
        wall = time.time_ns()
        os.killpg(process.popen.pid, signal.SIGKILL)
        process.popen.wait(10.0)
        return self.sim if name == 'sim_bridge' else self.sim_at(wall)

    def restart(self, name: str) -> float:
        """Start ``name`` again (same arguments, a fresh participant ID of
        RESTART_PARTICIPANT_IDS); the sim time it happened at. A new trajectory controller
        gets the path from the 1 Hz repeats (as from publish_path)."""
        wall = time.time_ns()
        participant_id = RESTART_PARTICIPANT_IDS[self._restarts]
        self._restarts += 1
        profile = self.log_dir / f'participant_{participant_id}.xml'
        profile.write_text(PARTICIPANT_PROFILE.format(participant_id=participant_id))
        self.start(name, {**self.env, 'FASTRTPS_DEFAULT_PROFILES_FILE': str(profile)})
        return self.sim if name == 'sim_bridge' else self.sim_at(wall)

    def cpu_demand(self, start: float, end: float) -> float:
        """CPU seconds per second of sim time that this process and the rig's live
        processes take from sim ``start`` to ``end`` (it runs to each)."""
        marks = []
        for t in (start, end):
            self.run_to(t, timeout=120.0)
            pids = [os.getpid(), *(p.popen.pid for p in self.processes.values() if p.running)]
            marks.append((self.sim, sum(process_cpu_seconds(pid) for pid in pids)))
        (sim0, cpu0), (sim1, cpu1) = marks
        return (cpu1 - cpu0) / max(sim1 - sim0, 1e-9)

    def sim_at(self, wall_ns: int, timeout: float = 30.0) -> float:
        """The bridge's sim time at the system-clock instant ``wall_ns``: the newest /clock
        it had published by then, once a later one has been heard (the lock-step bridge
        publishes one at least every step time-out)."""
        self.spin_until(lambda: self.published and self.published[-1][0] > wall_ns,
                        timeout, 'a /clock published after the kill or restart')
        k = bisect.bisect_right(self.published, (wall_ns, math.inf))
        return self.published[k - 1][1] if k else self.published[0][1]

    def deliver_path(self) -> None:
        def subscribed():
            return any(info.node_name == 'trajectory_controller' for info in
                       self.node.get_subscriptions_info_by_topic('/reference_path'))
        self.spin_until(subscribed, 60.0, 'trajectory_controller subscribed to the path')
        for _ in range(3):
            self._path_pub.publish(self._path)
            self.spin_for(0.1)
        self._path_sent = time.monotonic()

    def log_tails(self) -> str:
        """Each process's log tail, its newest diagnostics and the graph of the pipeline's
        topics: what a failed wait reports (a silent node may be alive, publishing
        diagnostics, and unmatched on one topic)."""
        tails = '\n'.join(f'--- {name}\n{p.log_tail()}' for name, p in self.processes.items())
        return f'{tails}\n--- rig at sim {self.sim:.2f} s\n{self.graph_text()}\n' + (
            self.diagnostics_text())

    def graph_text(self) -> str:
        """Publishers and subscribers (node names) of each pipeline topic, as the rig's
        node sees the graph."""
        lines = []
        for topic in GRAPH_TOPICS:
            pubs = sorted(i.node_name for i in self.node.get_publishers_info_by_topic(topic))
            subs = sorted(i.node_name for i in self.node.get_subscriptions_info_by_topic(topic))
            lines.append(f'{topic}: published by {pubs}, subscribed by {subs}')
        return '\n'.join(lines)

    def diagnostics_text(self) -> str:
        """Each node's newest diagnostics status: stamp, level, message and values."""
        lines = []
        for name, entries in sorted(self.diagnostics.items()):
            stamp, status = entries[-1]
            values = ', '.join(f'{kv.key}={kv.value}' for kv in status.values)
            level = int.from_bytes(status.level, 'big')
            lines.append(f'{name} at {stamp:.2f} s, level {level}: {status.message} '
                         f'[{values}]')
        return '\n'.join(lines)

    # -- observation -----------------------------------------------------------------

    def _on_clock(self, msg, info) -> None:
        t = _seconds(msg.clock)
        if t < self.sim - 0.5:    # a restarted bridge: its clock starts again
            self.save_series()
            self.epoch += 1
            self.truth = []
            self.yaw = []
            self.tracking = []
            self.published = []
            self.sim = t
        self.sim = max(self.sim, t)
        self.published.append((info['source_timestamp'], t))

    def _on_truth(self, msg) -> None:
        t = _seconds(msg.header.stamp)
        p, v = msg.pose.pose.position, msg.twist.twist.linear
        self.truth.append((t, p.x, p.y, math.hypot(v.x, v.y)))
        q = msg.pose.pose.orientation
        self.yaw.append((t, math.atan2(2.0 * (q.w * q.z + q.x * q.y),
                                       1.0 - 2.0 * (q.y * q.y + q.z * q.z))))

    def _on_command(self, msg) -> None:
        t = _seconds(msg.header.stamp)
        rates = [abs(v) for n, v in zip(msg.name, msg.velocity, strict=False)
                 if n.endswith('wheel')]
        self.commands.append((self.epoch, t, max(rates) if rates else math.nan))
        self.steering.append((t, [p for n, p in zip(msg.name, msg.position, strict=False)
                                  if n.endswith('steer')]))

    def _on_tracking(self, msg) -> None:
        t = _seconds(msg.header.stamp)
        values = dict(zip(msg.name, msg.position, strict=False))
        self.tracking.append((t, values.get('along_track', math.nan),
                              values.get('cross_track', math.nan)))

    def _on_diagnostics(self, msg) -> None:
        t = _seconds(msg.header.stamp)
        for status in msg.status:
            self.diagnostics.setdefault(status.name, []).append((t, status))

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def spin_until(self, predicate, timeout: float, what: str = '') -> bool:
        """Spin until ``predicate()`` (wall ``timeout``); raise with ``what`` and the logs
        if given and it did not come."""
        deadline = time.monotonic() + timeout
        while not predicate():
            now = time.monotonic()
            if now - self._path_sent >= PATH_PERIOD:
                self._path_pub.publish(self._path)
                self._path_sent = now
            if now > deadline:
                if what:
                    raise TimeoutError(f'{what}: not within {timeout} s\n{self.log_tails()}')
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True

    def run_to(self, sim: float, timeout: float = 120.0) -> None:
        self.spin_until(lambda: self.sim >= sim, timeout, f'sim time {sim} s')

    def speed_after(self, t: float, until: float = math.inf) -> list[tuple[float, float]]:
        return [(s, v) for s, _, _, v in self.truth if t <= s <= until]

    def stop_time(self, t: float, until: float, below: float = 0.01) -> float:
        """Sim seconds from ``t`` until the true speed stays below ``below`` (m/s) up to
        ``until``; inf if it never does."""
        speeds = self.speed_after(t, until)
        for k, (s, _) in enumerate(speeds):
            if all(v < below for _, v in speeds[k:]):
                return s - t
        return math.inf

    def moving_again(self, t: float, above: float = 0.03) -> float:
        """Sim seconds from ``t`` until the true speed first exceeds ``above`` (m/s)."""
        for s, v in self.speed_after(t):
            if v > above:
                return s - t
        return math.inf
