"""Latency of the control pipeline: joint_states publish -> matching joint_commands.

Plays the robot in lock-step at 100 Hz (sensors stamped t_k, wait for joint_commands
stamped t_k) through state_estimator -> posture_controller -> inverse_velocity_solver,
once with the nodes in separate processes and once with ``suite`` (all four nodes, one
process). Prints p50 / p99 / max in milliseconds and checks them against the targets:
separate processes p50 <= 1.5 ms and p99 <= 5 ms; one process p50 <= 1 ms.

    source scripts/setup.sh && python bench/bench_pipeline.py [--cycles 2000]
"""

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from hylos_common.node import SuiteExecutor
from hylos_testing.harness import ProbeRig, spin_until

SETUPS = {
    'separate processes': (('state_estimator', 'posture_controller',
                            'inverse_velocity_solver'), 1.5, 5.0),
    'one process (suite)': (('suite',), 1.0, None),
}


def measure(executables, cycles: int, rate: float, log_dir: Path) -> np.ndarray:
    """Latencies (s) of ``cycles`` lock-step cycles after a warm-up."""
    # The probe receives with the suite's own executor, as the nodes do.
    with ProbeRig(executables, log_dir, record=False, executor_factory=SuiteExecutor) as rig:
        if not rig.wait_for_graph(
                subscribers={'joint_states': 2, 'imu': 1, 'contact_forces/rr': 2,
                             'posture': 2, 'posture_rate': 1, 'contact_plane': 2},
                publishers={'joint_commands': 1, 'posture_rate': 1}):
            raise RuntimeError('the nodes did not come up:\n' + rig.log_tails())
        probe = rig.probe
        sent = {}
        arrival = {}

        def on_command(msg):
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            arrival.setdefault(stamp, time.perf_counter())

        probe.on_command = on_command
        period = 1.0 / rate
        rates = np.zeros(16)
        rates[3::4] = 0.05 / rig.geometry.wheel_radius
        latencies = []
        warm_up = 100
        next_time = time.perf_counter()
        for k in range(warm_up + cycles):
            stamp = rig.next_stamp(int(period * 1e9))
            if k == 0:
                probe.cmd_vel(stamp - 1, 0.05)
            probe.sent = None
            probe.sensors(stamp, joint_velocity=rates)
            sent[stamp] = time.perf_counter()  # joint_states is the last message out
            if not spin_until(rig.executor, lambda s=stamp: s in arrival, 2.0):
                probe.publish_sensors()  # the bridge republishes when it waits long
                if not spin_until(rig.executor, lambda s=stamp: s in arrival, 3.0):
                    raise RuntimeError(f'no joint_commands at cycle {k}:\n{rig.log_tails()}')
            if k >= warm_up:
                latencies.append(arrival[stamp] - sent[stamp])
            next_time += period
            idle = next_time - time.perf_counter()
            if idle > 0.0:
                spin_until(rig.executor, lambda: False, idle)
            else:
                next_time = time.perf_counter()
        return np.array(latencies)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--cycles', type=int, default=2000)
    parser.add_argument('--rate', type=float, default=100.0)
    parser.add_argument('--json', type=Path, help='also write the figures here')
    args = parser.parse_args(argv)
    figures = {}
    ok = True
    with tempfile.TemporaryDirectory(prefix='bench_pipeline_') as tmp:
        for name, (executables, p50_target, p99_target) in SETUPS.items():
            latency = measure(executables, args.cycles, args.rate, Path(tmp) / name[:3]) * 1e3
            p50, p99 = float(np.percentile(latency, 50)), float(np.percentile(latency, 99))
            passed = p50 <= p50_target and (p99_target is None or p99 <= p99_target)
            ok &= passed
            figures[name] = {'cycles': len(latency), 'p50_ms': round(p50, 3),
                             'p99_ms': round(p99, 3), 'max_ms': round(float(latency.max()), 3),
                             'target_p50_ms': p50_target, 'target_p99_ms': p99_target,
                             'met': passed}
            target = f'p50 <= {p50_target}' + (f', p99 <= {p99_target}' if p99_target else '')
            print(f'{name:22s} {len(latency)} cycles at {args.rate:.0f} Hz: p50 {p50:.3f} ms, '
                  f'p99 {p99:.3f} ms, max {latency.max():.3f} ms  (target {target} ms: '
                  f'{"met" if passed else "MISSED"})', flush=True)
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2))
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
