"""``run_scenario``: run one scenario in closed loop and write its results folder.

The bridge and the four control nodes run as separate processes, the installed
executables ``ros2 run`` starts, each with nodes.yaml and the scenario's overrides, in a
ROS domain leased for this run, with the bridge in lock-step (docs/design.md, Pipeline and
time). The runner itself only records every topic to an MCAP bag, publishes the planned path and
watches the simulated clock; when the scenario's duration has passed it stops every
process by pid and writes ``results/<scenario>/<YYYYmmdd-HHMMSS>/``: ``summary.json``,
``timeseries.csv``, the plots and ``bag/`` (docs/design.md, Scenarios and reports).

Order of start-up, chosen so that discovery time never changes the run: the four nodes
first, until the recorder hears each of their publishers; then the path, republished
until the trajectory controller has it; then the bridge, which holds and republishes t = 0
until the first command of the complete chain arrives and ``ground_truth/odom`` has two
subscribers (``startup_observers``): the recorder's, and the runner's tip-over watch,
which the runner creates only once the recorder has a t = 0 message of every sensor
topic, so the bag holds t = 0 of every topic whatever the discovery delays. At the end the
runner waits until every per-step topic has reached the last step before it stops the
processes, so a late delivery never shortens the bag.
"""

import argparse
import datetime
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from hylos_bringup import analysis, plots
from hylos_bringup.bag import BagWriter, write_metadata
from hylos_bringup.config import config_path
from hylos_bringup.reference_path import path_message
from hylos_bringup.ros_env import lease_domain_id, node_process, ros_environment, stop_all
from hylos_bringup.scenario import (
    SENSORS,
    Scenario,
    available_scenarios,
    load_scenario,
    node_parameters,
    reference_trajectory,
    terrain_parameters,
    validate_terrain,
)

CONTROL_NODES = ('state_estimator', 'posture_controller', 'trajectory_controller',
                 'inverse_velocity_solver')
# Topics the bridge and nodes serve (docs/design.md, Topic contract), subscribed before
# anything starts so that the bag misses no message; others are found by polling the graph.
KNOWN_TOPICS = {
    'clock': 'rosgraph_msgs/msg/Clock',
    'joint_states': 'sensor_msgs/msg/JointState',
    'imu': 'sensor_msgs/msg/Imu',
    'joint_commands': 'sensor_msgs/msg/JointState',
    'ground_truth/odom': 'nav_msgs/msg/Odometry',
    'ground_truth/wheel_slip': 'sensor_msgs/msg/JointState',
    'posture': 'sensor_msgs/msg/JointState',
    'posture_rate': 'sensor_msgs/msg/JointState',
    'contact_plane': 'geometry_msgs/msg/PoseStamped',
    'odom': 'nav_msgs/msg/Odometry',
    'cmd_vel': 'geometry_msgs/msg/TwistStamped',
    'reference_path': 'nav_msgs/msg/Path',
    'robot_description': 'std_msgs/msg/String',
    # The 3D replay (docs/visualization.md): frames, and the ground as a latched marker.
    '/tf': 'tf2_msgs/msg/TFMessage',
    '/tf_static': 'tf2_msgs/msg/TFMessage',
    'terrain': 'visualization_msgs/msg/Marker',
    **{f'contact_forces/{leg}': 'geometry_msgs/msg/WrenchStamped'
       for leg in ('fl', 'fr', 'rl', 'rr')},
    # The rest of the suite's graph, which discovery would find once the nodes are up:
    # known here, their live-view channels exist before a client can connect
    # (hylos_bringup.live_view.FoxgloveSink.serve).
    'diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    'stability_margin': 'sensor_msgs/msg/JointState',
    'tracking_error': 'sensor_msgs/msg/JointState',
    'posture_setpoint': 'sensor_msgs/msg/JointState',
    'leg_velocity_controller/commands': 'std_msgs/msg/Float64MultiArray',
    'steering_position_controller/commands': 'std_msgs/msg/Float64MultiArray',
    '/rosout': 'rcl_interfaces/msg/Log',
    '/parameter_events': 'rcl_interfaces/msg/ParameterEvent',
}
START_TIMEOUT = 60.0     # wall s for the processes to join the graph (2 loaded cores)
STALL_TIMEOUT = 30.0     # wall s without simulated time advancing
TIP_HOLD = 1.0           # sim s recorded after a tip-over before stopping early
SCENARIO_STEP_TIMEOUT = 10.0  # wall s the lock-step bridge waits for a step's command
END_TIMEOUT = 20.0       # wall s for every per-step topic to reach the last step
# Per-step topics of the nodes and of the bridge that the analysis reads.
NODE_TOPICS = ('joint_commands', 'odom', 'posture', 'cmd_vel')
BRIDGE_TOPICS = ('clock', 'joint_states', 'imu', 'ground_truth/odom', 'ground_truth/wheel_slip',
                 *(f'contact_forces/{leg}' for leg in ('fl', 'fr', 'rl', 'rr')))


class RunError(RuntimeError):
    """A failure the user gets as one line and a non-zero exit."""


def ros_arguments(node: str, parameters: dict, params_file: Path) -> list[str]:
    """``--ros-args --params-file nodes.yaml -p node:name:=value ...`` of one node.

    The overrides name the node: a plain ``-p`` goes to ``/**``, which the node's own
    section of nodes.yaml outranks whatever the order. Strings are quoted: rcl reads
    ``-p`` values as YAML, where ``off`` is a boolean.
    """
    args = ['--ros-args', '--params-file', str(params_file)]
    for name, value in parameters.items():
        args += ['-p', f'{node}:{name}:={_yaml_value(value)}']
    return args


def _yaml_value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_yaml_value(v) for v in value) + ']'
    if isinstance(value, float):
        return repr(value)
    return str(value)


def results_folder(root: Path, name: str) -> Path:
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    folder = root / name / stamp
    suffix = 1
    while folder.exists():
        folder = root / name / f'{stamp}-{suffix}'
        suffix += 1
    folder.mkdir(parents=True)
    return folder


class Progress:
    """A one-line progress bar on stderr: sim time / duration and real-time factor."""

    def __init__(self, duration: float, stream=sys.stderr, width: int = 30):
        self.duration, self.stream, self.width = duration, stream, width
        self.tty = stream.isatty()
        self._last = -math.inf
        self._quarter = 0

    def update(self, sim: float, rtf: float, force: bool = False) -> None:
        now = time.monotonic()
        fraction = min(max(sim / self.duration, 0.0), 1.0)
        if self.tty:
            if not force and now - self._last < 0.2:
                return
            self._last = now
            bar = '#' * int(fraction * self.width)
            self.stream.write(f'\r[{bar:<{self.width}}] {sim:6.1f}/{self.duration:.1f} s sim'
                              f'  {rtf:4.1f}x real time ')
            self.stream.flush()
        elif force or fraction >= 0.25 * (self._quarter + 1):
            self._quarter = int(fraction * 4)
            self.stream.write(f'[run_scenario] {sim:.1f}/{self.duration:.1f} s sim, '
                              f'{rtf:.1f}x real time\n')
            self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write('\n')
            self.stream.flush()


@dataclass
class RunState:
    start_sim: float | None = None
    start_wall: float | None = None
    sim: float = 0.0
    last_advance_wall: float = field(default_factory=time.monotonic)
    tipped_at: float | None = None


def run(scenario: Scenario, output: Path, quiet: bool = False, video: bool = False,
        live: tuple[str, int] | None = None, plots: bool = True) -> Path:
    """Run ``scenario``; returns its results folder. Raises RunError on failure.

    ``video``: also render video.mp4, video.gif and still.png from the run after it
    (hylos_bringup.video). ``live``: serve every topic to Foxglove over its WebSocket
    protocol at (host, port) while the run lasts (hylos_bringup.live_view)."""
    import rclpy
    from hylos_common.node import SuiteNode, make_executor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message

    from hylos_bringup.messages import message_class
    from hylos_bringup.recorder import TopicRecorder

    validate_terrain(scenario)
    params_file = config_path('nodes.yaml')
    folder = results_folder(output, scenario.name)
    log_dir = folder / 'logs'
    bag = BagWriter(folder / 'bag' / 'bag_0.mcap')
    processes = []
    lease = lease_domain_id()
    context = rclpy.Context()
    state = RunState()
    progress = Progress(scenario.duration) if not quiet else None
    odometry_cls = message_class('nav_msgs/msg/Odometry')
    live_sink = None
    try:
        if live is not None:
            from hylos_bringup.live_view import FoxgloveSink, Tee
            live_sink = FoxgloveSink(*live)
        env = ros_environment(lease.domain_id, log_dir)
        rclpy.init(context=context, domain_id=lease.domain_id)
        # The recorder's per-message cost is the executor's wake-up: the suite's node and
        # executor (no QoS event handlers on ~20 subscriptions, one wait set kept, direct
        # callbacks) cut the runner's CPU, which the bridge and nodes share the cores with.
        node = SuiteNode('scenario_runner', context=context)
        executor = make_executor(context)
        executor.add_node(node)

        def on_clock(now_ns: int) -> None:
            sim = now_ns * 1e-9
            if state.start_sim is None:
                state.start_sim = sim
            if sim > state.sim:
                if state.start_wall is None:
                    state.start_wall = time.monotonic()  # the bridge released t_0
                state.last_advance_wall = time.monotonic()
            state.sim = max(state.sim, sim)

        recorder = TopicRecorder(node, bag if live_sink is None else Tee(bag, live_sink),
                                 on_clock)
        for topic, type_name in KNOWN_TOPICS.items():
            recorder.subscribe(topic, type_name)
        if live_sink is not None:
            # After the known topics' channels: a client finds them at connection.
            live_sink.serve()
            if not quiet:
                print(f'[run_scenario] live view at ws://{live[0]}:{live_sink.port}',
                      file=sys.stderr, flush=True)

        def on_truth(data: bytes) -> None:
            msg = deserialize_message(data, odometry_cls)
            q = msg.pose.pose.orientation
            roll, pitch, _ = analysis._rpy(q)
            if state.tipped_at is None and max(abs(roll), abs(pitch)) > scenario.metrics.tip_angle:
                state.tipped_at = state.sim

        path_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE)
        path_pub = node.create_publisher(message_class('nav_msgs/msg/Path'), 'reference_path',
                                         path_qos)
        parameters = node_parameters(scenario)
        # A loaded machine can keep a step's command past the bridge's 1 s (2 step
        # time-outs in a 14 s run at load 5 on 2 cores): the bridge then stepped with the
        # wheels stopped and the run was no longer the seed's (nor the in-process run's).
        # A scenario waits as long as it takes; a dead node is the runner's watch's.
        parameters['sim_bridge']['step_timeout'] = SCENARIO_STEP_TIMEOUT

        def start(package: str, name: str) -> None:
            args = ros_arguments(name, parameters[name], params_file)
            proc = node_process(package, name, env, args, log_dir / f'{name}.log')
            processes.append(proc.start())

        wall0 = time.monotonic()

        def phase(text: str) -> None:
            if not quiet:
                print(f'[run_scenario] {text} ({time.monotonic() - wall0:.1f} s)',
                      file=sys.stderr)

        for name in CONTROL_NODES:
            start('hylos_posture', name)
        _wait_for_nodes(executor, node, processes, CONTROL_NODES, recorder)
        _wait_until(executor, processes, lambda: all(
            recorder.publisher_count(t) for t in NODE_TOPICS), START_TIMEOUT,
            'the recorder did not hear the publishers of ' + ', '.join(NODE_TOPICS))
        phase('control nodes up')
        _send_path(executor, node, path_pub, path_message(scenario), processes)
        phase('reference path delivered')
        start('hylos_sim_bridge', 'sim_bridge')
        _wait_for_nodes(executor, node, processes, ('sim_bridge',), recorder)
        # The bridge republishes t_0 while it waits: once the recorder has every sensor
        # topic, the second observer opens the start gate.
        _wait_until(executor, processes, lambda: all(
            recorder.counts[recorder.resolve(t)] for t in BRIDGE_TOPICS), START_TIMEOUT,
            'the recorder did not hear t_0 on ' + ', '.join(BRIDGE_TOPICS))
        node.create_subscription(odometry_cls, 'ground_truth/odom', on_truth, 10, raw=True)
        phase('sim_bridge up')
        announced = False

        end_sim = None
        deadline = time.monotonic() + START_TIMEOUT + scenario.duration / 0.05
        last_discovery = time.monotonic()
        while True:
            executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if now - last_discovery > 1.0:
                recorder.discover()
                if live_sink is not None:
                    live_sink.resend_latched()
                last_discovery = now
            _check_alive(processes)
            if state.start_sim is not None and end_sim is None:
                end_sim = state.start_sim + scenario.duration
            if state.start_wall is not None and not announced:
                phase('lock-step running')
                announced = True
            if progress is not None and state.start_sim is not None:
                progress.update(state.sim - state.start_sim, _rtf(state))
            if end_sim is not None and state.sim >= end_sim - 1e-9:
                break
            if state.tipped_at is not None and state.sim >= state.tipped_at + TIP_HOLD:
                break
            if now - state.last_advance_wall > STALL_TIMEOUT:
                raise RunError(f'simulation stalled at t = {state.sim:.2f} s '
                               f'(no clock for {STALL_TIMEOUT:.0f} s); logs in {log_dir}')
            if now > deadline:
                raise RunError(f'run took longer than {deadline:.0f} s wall time')
        rtf = _rtf(state)
        if progress is not None:
            progress.update(state.sim - state.start_sim, rtf, force=True)
            progress.close()
        # The run ends at a stamp, not at whatever the recorder had received when it
        # stopped, so the same seed gives the same series and summary.
        end_time = end_sim if state.tipped_at is None else min(end_sim, state.tipped_at
                                                                + TIP_HOLD)
        _wait_for_last_step(executor, processes, recorder, end_time)
    finally:
        stop_all(processes)
        try:
            if 'executor' in locals():
                executor.shutdown()
                node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
            bag.close()
            lease.release()
            if live_sink is not None:
                live_sink.close()
    write_metadata(bag)
    _write_results(scenario, folder, rtf, end_time, plots)
    if video:
        wall = time.monotonic()
        files = _write_video(scenario, folder, state.tipped_at)
        if not quiet:
            print(f'[run_scenario] video: {files.frames} frames in '
                  f'{time.monotonic() - wall:.1f} s', file=sys.stderr)
    return folder


def _write_video(scenario: Scenario, folder: Path, tipped_at: float | None):
    """The video of a finished run, from its series and its bag's robot_description; the
    still shows the tip-over if there was one, else the middle of the run."""
    from hylos_sim_bridge.terrain import make_terrain

    from hylos_bringup.bag import read_bag
    from hylos_bringup.video import render_video
    columns = analysis.read_timeseries(folder / 'timeseries.csv')
    urdf = next(read_bag(folder / 'bag' / 'bag_0.mcap', topics=['/robot_description']))[3]
    terrain = make_terrain(scenario.terrain.kind,
                           terrain_parameters(scenario.terrain, scenario.seed))
    reference = reference_trajectory(scenario)
    return render_video(columns, urdf.data, terrain, (reference.x, reference.y), folder,
                        still_time=tipped_at)


def _rtf(state: RunState) -> float:
    if state.start_wall is None or state.start_sim is None:
        return 0.0
    wall = time.monotonic() - state.start_wall
    return (state.sim - state.start_sim) / wall if wall > 0 else 0.0


def _check_alive(processes) -> None:
    for proc in processes:
        if not proc.running:
            tail = proc.log_tail(1).strip()
            raise RunError(f'{proc.name} exited with code {proc.popen.returncode}'
                           + (f': {tail}' if tail else ''))


def _wait_for_nodes(executor, node, processes, names, recorder) -> None:
    """Spin until every node of ``names`` is in the graph, then let the recorder match
    their topics; RunError naming the missing ones after START_TIMEOUT wall seconds."""
    def missing() -> list[str]:
        return sorted(set(names) - set(node.get_node_names()))

    _wait_until(executor, processes, lambda: not missing(), START_TIMEOUT,
                lambda: f'{", ".join(missing())} did not start')
    recorder.discover()


def _wait_until(executor, processes, condition, timeout: float, failure) -> None:
    """Spin until ``condition()``; RunError(``failure``, a text or a callable giving it)
    after ``timeout`` wall seconds."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            text = failure() if callable(failure) else failure
            raise RunError(f'{text} within {timeout:.0f} s')
        executor.spin_once(timeout_sec=0.05)
        _check_alive(processes)


def _wait_for_last_step(executor, processes, recorder, end_time: float) -> None:
    """Spin until every per-step topic has a message stamped at or after ``end_time``
    (the bridge steps on meanwhile); warns after END_TIMEOUT wall seconds."""
    end_ns = round(end_time * 1e9)
    topics = [recorder.resolve(t) for t in (*NODE_TOPICS, *BRIDGE_TOPICS)]
    # /tf too once it is recorded (the bridge's link tree and the estimator's odom ->
    # base_link share it, two messages a step: on a loaded machine its queue fell 0.3 s
    # behind the others, and the bag lost its end).
    if '/tf' in recorder.last_stamps:
        topics.append('/tf')

    def behind() -> list[str]:
        return [t for t in topics if recorder.last_stamps.get(t, -1) < end_ns]

    try:
        _wait_until(executor, processes, lambda: not behind(), END_TIMEOUT, '')
    except RunError:
        print(f'[run_scenario] warning: {", ".join(behind())} did not reach '
              f't = {end_time:.2f} s within {END_TIMEOUT:.0f} s: the bag ends early',
              file=sys.stderr)


def _send_path(executor, node, publisher, message, processes) -> None:
    """Publish the path until the trajectory controller subscribes, then a few times more
    (the stamps are absolute, so a repeated path changes nothing)."""
    deadline = time.monotonic() + START_TIMEOUT

    def subscribed() -> bool:
        return any(info.node_name == 'trajectory_controller'
                   for info in node.get_subscriptions_info_by_topic(publisher.topic_name))

    while not subscribed() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
        _check_alive(processes)
    if not subscribed():
        raise RunError('the trajectory controller did not subscribe to reference_path')
    for _ in range(5):
        publisher.publish(message)
        end = time.monotonic() + 0.1
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)


def _write_results(scenario: Scenario, folder: Path, rtf: float,
                   end_time: float | None = None, plots: bool = True) -> dict:
    columns, checks = analysis.read_run(folder / 'bag' / 'bag_0.mcap', end_time=end_time)
    return write_results(scenario, folder, columns, checks, rtf, with_plots=plots)


def write_results(scenario: Scenario, folder: Path, columns: dict, checks: dict, rtf: float,
                  with_plots: bool = True) -> dict:
    """summary.json, timeseries.csv and (``with_plots``) the plots of a run's columns."""
    columns = analysis.add_derived_columns(columns, scenario)
    stability = analysis.stability_margins(columns, analysis.in_contact(columns, scenario))
    columns['stability_margin'] = stability
    summary = analysis.summarize(columns, checks, scenario, rtf, stability)
    (folder / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    analysis.write_timeseries(columns, folder / 'timeseries.csv')
    if with_plots:
        plots.write_plots(columns, reference_trajectory(scenario), folder, scenario.name)
    return summary


def parse_address(text: str) -> tuple[str, int]:
    """``HOST:PORT`` -> (host, port); ValueError naming the problem."""
    host, _, port = text.rpartition(':')
    if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f'--live-address must be HOST:PORT, got {text!r}')
    return host, int(port)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='run_scenario',
        description='Run a Hylos scenario in closed loop (PyBullet bridge and the four '
                    'control nodes in separate processes, lock-step) and write '
                    'results/<scenario>/<time>/ with summary.json, timeseries.csv, plots '
                    'and an MCAP bag.',
        epilog='scenarios: ' + ', '.join(available_scenarios()))
    parser.add_argument('scenario', help='scenario name (config/scenarios) or YAML file')
    parser.add_argument('--posture-control', choices=('nominal', 'slope', 'stability', 'off'),
                        help='posture mode: nominal posture, slope-adaptive, largest '
                             'stability margin, or off (pure rolling)')
    parser.add_argument('--trajectory', choices=('open_loop', 'closed_loop'),
                        help='trajectory controller mode')
    parser.add_argument('--terrain-file', help='heightmap: .npy in metres or 16-bit PNG')
    parser.add_argument('--cell-size', type=float, help='heightmap cell size (m)')
    parser.add_argument('--height-scale', type=float,
                        help='height of a full-scale PNG pixel (m)')
    parser.add_argument('--speed', type=float, help='speed along the path (m/s)')
    parser.add_argument('--duration', type=float, help='simulated duration (s)')
    parser.add_argument('--seed', type=int, help='random seed of terrain and noise')
    parser.add_argument('--noise-seed', type=int,
                        help='seed of the sensor noise alone (default: --seed): the same '
                             'terrain, other draws')
    parser.add_argument('--sensors', choices=SENSORS,
                        help="noisy: a Hylos-class rover's sensor noise "
                             '(config/sensor_noise.yaml, the default); exact: none')
    parser.add_argument('--gui', action='store_true', help='open the PyBullet window')
    parser.add_argument('--output', default='results',
                        help='root of the results folders (default: ./results)')
    parser.add_argument('--transport', choices=('ros', 'inprocess'), default='ros',
                        help='ros: the nodes in their own processes over DDS (default); '
                             "inprocess: the world and the nodes' cores in this process, "
                             'same lock-step data flow, no bag (hylos_bringup.inprocess)')
    parser.add_argument('--quiet', action='store_true', help='no progress bar')
    parser.add_argument('--no-plots', action='store_true',
                        help='summary.json and timeseries.csv only (batch runs)')
    parser.add_argument('--video', action='store_true',
                        help='also write video.mp4, video.gif and still.png (rendered '
                             'headless after the run)')
    parser.add_argument('--live', action='store_true',
                        help='serve the run to Foxglove (WebSocket) while it lasts')
    parser.add_argument('--live-address', default='127.0.0.1:8765', metavar='HOST:PORT',
                        help='where --live listens (default: 127.0.0.1:8765, this machine '
                             'only)')
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        scenario = load_scenario(args.scenario).with_overrides(
            posture_control=args.posture_control, trajectory=args.trajectory,
            terrain_file=args.terrain_file, cell_size=args.cell_size,
            height_scale=args.height_scale, speed=args.speed, duration=args.duration,
            seed=args.seed, noise_seed=args.noise_seed, gui=True if args.gui else None,
            sensors=args.sensors)
        live = parse_address(args.live_address) if args.live else None
        if args.transport == 'inprocess':
            if args.video or live is not None:
                raise ValueError('--video and --live need --transport ros')
            from hylos_bringup import inprocess
            folder = inprocess.run(scenario, Path(args.output), quiet=args.quiet,
                                   plots=not args.no_plots)
        else:
            folder = run(scenario, Path(args.output), quiet=args.quiet, video=args.video,
                         live=live, plots=not args.no_plots)
    except (ValueError, RunError, FileNotFoundError, OSError) as error:
        print(f'run_scenario: error: {error}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print('run_scenario: interrupted', file=sys.stderr)
        return 130
    summary = json.loads((folder / 'summary.json').read_text())
    print(f'{scenario.name}: results in {folder}')
    print(f'  max roll/pitch error {summary["roll_error_max_deg"]:.2f}/'
          f'{summary["pitch_error_max_deg"]:.2f} deg, tipped over: {summary["tipped_over"]}, '
          f'cross-track RMS {summary["cross_track_rms_m"] * 100:.1f} cm, '
          f'final position error {summary["final_position_error_m"] * 100:.1f} cm, '
          f'{summary["real_time_factor"]:.1f}x real time')
    return 0


if __name__ == '__main__':
    sys.exit(main())
