"""Real-time factor of a closed-loop scenario over that of the bridge alone (issue 10).

The scenario runs as run_scenario runs it: the bridge and the four control nodes in
separate processes, lock-step, every topic recorded. In the same run the bridge alone,
with the scenario's terrain and start, runs in lock-step against a trivial command echo in
another process (hylos_sim_bridge/echo.py) for the same simulated time: the speed the
simulator and one DDS round trip per step allow. Target: the scenario's real-time factor
at least 0.5 of the bridge-with-echo figure.

    python bench/bench_scenario_echo.py [scenario] [--duration S]

Prints both real-time factors and their ratio (PASS/FAIL), the scenario's start-up and
analysis times, the CPU seconds of the runner and of its children, and the
sensor -> command latency of the scenario (publish stamps of joint_states and
joint_commands in the bag).
"""

import argparse
import json
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_sim import CONFIG, bench_bridge
from hylos_bringup.bag import read_bag
from hylos_bringup.run_scenario import ros_arguments, run
from hylos_bringup.scenario import load_scenario, node_parameters

TARGET_RATIO = 0.5


def bag_latencies(bag: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(stamp ns, latency s, joint_states publish time ns) per step: the publish time of the
    first joint_commands stamped t_k minus that of the first joint_states stamped t_k, the
    pipeline's latency without the recorder's own delivery."""
    first = {'/joint_states': {}, '/joint_commands': {}}
    for topic, _, _, msg, sent_ns in read_bag(bag, topics=set(first)):
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        first[topic].setdefault(stamp, sent_ns)
    states, commands = first['/joint_states'], first['/joint_commands']
    stamps = np.array(sorted(s for s in states if s in commands), dtype=np.int64)
    sent = np.array([states[s] for s in stamps], dtype=np.int64)
    answered = np.array([commands[s] for s in stamps], dtype=np.int64)
    return stamps, (answered - sent) * 1e-9, sent


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('scenario', nargs='?', default='asymmetric')
    parser.add_argument('--duration', type=float, help='simulated seconds (default: all)')
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario).with_overrides(duration=args.duration)
    with tempfile.TemporaryDirectory() as out:
        start = time.monotonic()
        folder = run(scenario, Path(out), quiet=True)
        wall = time.monotonic() - start
        summary = json.loads((folder / 'summary.json').read_text())
        latency = bag_latencies(folder / 'bag' / 'bag_0.mcap')[1] * 1e3
        own = resource.getrusage(resource.RUSAGE_SELF)
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        # The bridge as the scenario starts it, but nobody but the echo to wait for.
        bridge_params = dict(node_parameters(scenario)['sim_bridge'], startup_observers=0)
        echo = bench_bridge(summary['duration_s'], Path(out) / 'echo',
                            ros_arguments('sim_bridge', bridge_params, CONFIG))
    rtf = summary['real_time_factor']
    sim = summary['duration_s']
    echo_rtf = echo['real_time_factor']
    ratio = rtf / echo_rtf if echo_rtf > 0 else 0.0
    print(f'scenario {scenario.name}: {sim:.1f} s simulated, lock-step at {rtf:.2f}x real '
          f'time ({sim / rtf:.1f} s wall); whole run incl. start-up and analysis {wall:.1f} s')
    print(f'CPU: runner (recorder, analysis) {own.ru_utime + own.ru_stime:.1f} s, bridge and '
          f'nodes {children.ru_utime + children.ru_stime:.1f} s')
    print(f'latency joint_states -> joint_commands: p50 {np.percentile(latency, 50):.2f} ms, '
          f'p99 {np.percentile(latency, 99):.2f} ms over {len(latency)} steps')
    print(f'bridge + echo, same terrain: {echo_rtf:.2f}x real time over '
          f'{echo.get("sim_seconds", 0):.1f} sim s')
    print(f'scenario / bridge-with-echo: {ratio:.2f} (target >= {TARGET_RATIO}: '
          f'{"PASS" if ratio >= TARGET_RATIO else "FAIL"})')
    return 0 if ratio >= TARGET_RATIO else 1


if __name__ == '__main__':
    sys.exit(main())
