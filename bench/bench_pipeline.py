"""Latency of the control pipeline: joint_states publish -> matching joint_commands, over
the floor the transport sets.

Plays the robot in lock-step at 100 Hz (sensors stamped t_k, wait for joint_commands
stamped t_k) through state_estimator -> posture_controller -> inverse_velocity_solver,
once with the nodes in separate processes and once with ``suite`` (all four nodes, one
process). The floor is measured in the same run: a bare echo in a second process sends each
joint_states straight back as joint_commands, so its round trip is the two DDS hops and
wake-ups no pipeline can avoid. Prints p50 / p99 / max in milliseconds and their ratios to
the floor's p50, checked against the targets (issue 10): separate processes p50 <= 4x and
p99 <= 12x the floor, one process p50 <= 3x.

    source scripts/setup.sh && python bench/bench_pipeline.py [--cycles 2000]
"""

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from hylos_common.messages import QOS, stamp_ns
from hylos_common.node import SuiteExecutor, SuiteNode

# The probe rig is test support, outside the installed packages (as in conftest.py).
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test' / 'support'))
from hylos_testing.harness import ProbeRig, spin_until  # noqa: E402

# name: (executables, p50 / floor target, p99 / floor target)
SETUPS = {
    'separate processes': (('state_estimator', 'posture_controller',
                            'inverse_velocity_solver'), 4.0, 12.0),
    'one process (suite)': (('suite',), 3.0, None),
}
WARM_UP = 100


def lockstep_latencies(executor, send, arrival: dict, cycles: int, rate: float,
                       next_stamp, republish, describe) -> np.ndarray:
    """Latencies (s) of ``cycles`` lock-step cycles after a warm-up: ``send(stamp)``
    publishes the sensors, ``arrival`` fills with the wall time of each answered stamp."""
    period = 1.0 / rate
    latencies = []
    sent = {}
    next_time = time.perf_counter()
    for k in range(WARM_UP + cycles):
        stamp = next_stamp(int(period * 1e9))
        send(stamp, k)
        sent[stamp] = time.perf_counter()  # joint_states is the last message out
        if not spin_until(executor, lambda s=stamp: s in arrival, 2.0):
            republish()  # the bridge republishes when it waits long
            if not spin_until(executor, lambda s=stamp: s in arrival, 3.0):
                raise RuntimeError(f'no joint_commands at cycle {k}:\n{describe()}')
        if k >= WARM_UP:
            latencies.append(arrival[stamp] - sent[stamp])
        next_time += period
        idle = next_time - time.perf_counter()
        if idle > 0.0:
            spin_until(executor, lambda: False, idle)
        else:
            next_time = time.perf_counter()
    return np.array(latencies)


def measure(executables, cycles: int, rate: float, log_dir: Path) -> np.ndarray:
    """Latencies (s) of the pipeline in ``executables``."""
    # The probe receives with the suite's own executor, as the nodes do.
    with ProbeRig(executables, log_dir, record=False, executor_factory=SuiteExecutor) as rig:
        if not rig.wait_for_graph(
                subscribers={'joint_states': 2, 'imu': 1, 'contact_forces/rr': 2,
                             'posture': 2, 'posture_rate': 1, 'contact_plane': 2},
                publishers={'joint_commands': 1, 'posture_rate': 1}):
            raise RuntimeError('the nodes did not come up:\n' + rig.log_tails())
        probe = rig.probe
        arrival = {}

        def on_command(msg):
            arrival.setdefault(stamp_ns(msg.header.stamp), time.perf_counter())

        probe.on_command = on_command
        rates = np.zeros(16)
        rates[3::4] = 0.05 / rig.geometry.wheel_radius

        def send(stamp, k):
            if k == 0:
                probe.cmd_vel(stamp - 1, 0.05)
            probe.sensors(stamp, joint_velocity=rates)

        return lockstep_latencies(rig.executor, send, arrival, cycles, rate, rig.next_stamp,
                                  probe.publish_sensors, rig.log_tails)


class Echo(SuiteNode):
    """The floor's far end: every joint_states goes straight back as joint_commands."""

    def __init__(self, **kwargs):
        super().__init__('floor_echo', **kwargs)
        from sensor_msgs.msg import JointState
        publisher = self.create_publisher(JointState, 'joint_commands', QOS)
        self.create_subscription(JointState, 'joint_states', publisher.publish, QOS)


def run_echo() -> None:
    """The echo process (``--echo``), under the executor the suite's nodes use."""
    from hylos_common.node import run_nodes
    run_nodes([Echo], description='the floor echo of bench_pipeline')


def measure_floor(cycles: int, rate: float, log_dir: Path) -> np.ndarray:
    """Round trips (s) of one JointState (16 joints, positions and velocities) through the
    echo process, the same lock-step loop as :func:`measure`."""
    from hylos_bringup.ros_env import NodeProcess, ros_environment
    from hylos_description.geometry import JOINT_NAMES
    from sensor_msgs.msg import JointState
    with ProbeRig((), log_dir, record=False, executor_factory=SuiteExecutor) as rig:
        echo = NodeProcess('floor_echo', [sys.executable, __file__, '--echo'],
                           ros_environment(rig.domain_id, log_dir / 'ros_log'),
                           log_dir / 'floor_echo.log')
        rig.processes.append(echo.start())
        node = rig.node
        publisher = node.create_publisher(JointState, 'joint_states', QOS)
        arrival = {}
        node.create_subscription(
            JointState, 'joint_commands',
            lambda msg: arrival.setdefault(stamp_ns(msg.header.stamp), time.perf_counter()),
            QOS)
        if not spin_until(rig.executor, lambda: publisher.get_subscription_count() >= 1
                          and node.count_publishers('joint_commands') >= 1, 30.0):
            raise RuntimeError('the echo did not come up:\n' + rig.log_tails())
        msg = JointState()
        msg.name = list(JOINT_NAMES)
        msg.position = [0.0] * 16
        msg.velocity = [0.0] * 16

        def send(stamp, k):
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
            publisher.publish(msg)

        return lockstep_latencies(rig.executor, send, arrival, cycles, rate, rig.next_stamp,
                                  lambda: publisher.publish(msg), rig.log_tails)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--cycles', type=int, default=2000)
    parser.add_argument('--rate', type=float, default=100.0)
    parser.add_argument('--json', type=Path, help='also write the figures here')
    parser.add_argument('--echo', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.echo:
        run_echo()
        return 0
    ok = True
    with tempfile.TemporaryDirectory(prefix='bench_pipeline_') as tmp:
        floor = measure_floor(args.cycles, args.rate, Path(tmp) / 'floor') * 1e3
        floor_p50 = float(np.percentile(floor, 50))
        figures = {'floor': {'cycles': len(floor), 'p50_ms': round(floor_p50, 3),
                             'p99_ms': round(float(np.percentile(floor, 99)), 3)}}
        print(f'{"floor (echo round trip)":24s} {len(floor)} cycles at {args.rate:.0f} Hz: '
              f'p50 {floor_p50:.3f} ms, p99 {np.percentile(floor, 99):.3f} ms', flush=True)
        for name, (executables, p50_target, p99_target) in SETUPS.items():
            latency = measure(executables, args.cycles, args.rate, Path(tmp) / name[:3]) * 1e3
            p50, p99 = float(np.percentile(latency, 50)), float(np.percentile(latency, 99))
            p50_ratio, p99_ratio = p50 / floor_p50, p99 / floor_p50
            passed = p50_ratio <= p50_target and (p99_target is None or p99_ratio <= p99_target)
            ok &= passed
            figures[name] = {'cycles': len(latency), 'p50_ms': round(p50, 3),
                             'p99_ms': round(p99, 3), 'max_ms': round(float(latency.max()), 3),
                             'p50_over_floor': round(p50_ratio, 2),
                             'p99_over_floor': round(p99_ratio, 2),
                             'target_p50_over_floor': p50_target,
                             'target_p99_over_floor': p99_target, 'met': passed}
            target = f'p50 <= {p50_target:g}x' + (f', p99 <= {p99_target:g}x'
                                                  if p99_target else '')
            print(f'{name:24s} {len(latency)} cycles: p50 {p50:.3f} ms = {p50_ratio:.2f}x '
                  f'floor, p99 {p99:.3f} ms = {p99_ratio:.2f}x, max {latency.max():.3f} ms  '
                  f'(target {target}: {"PASS" if passed else "FAIL"})', flush=True)
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2))
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
