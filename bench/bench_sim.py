"""Speed of the simulated Hylos (issue 3, item 4).

1. The world alone: physics steps per second (wheels rolling, sensors read at 100 Hz)
   and the real-time factor at 240 Hz and 400 Hz physics, on flat and asymmetric ground.
   Target: at least 10x real time at 240 Hz.
2. The bridge in lock-step, in its own process, against a trivial command echo in
   another process (sensors at 100 Hz, physics at 400 Hz): its real-time factor.
   Target: at least 5x.

Run from the workspace root after ``source scripts/setup.sh``::

    python bench/bench_sim.py [--sim-seconds 20]

Prints one line per figure and a JSON summary. ``--echo`` runs the echo side only (the
benchmark starts it in a second process itself).
"""

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'src' / 'hylos_bringup' / 'config' / 'nodes.yaml'


def bench_world(terrain_name: str, physics_rate: float, sim_seconds: float) -> float:
    """Real-time factor of HylosWorld alone: step + read at 100 Hz, wheels at 0.1 m/s."""
    from hylos_sim_bridge.terrain import make_terrain
    from hylos_sim_bridge.world import HylosWorld
    world = HylosWorld(terrain=make_terrain(terrain_name), physics_rate=physics_rate)
    try:
        substeps = max(1, int(round(physics_rate / 100.0)))
        zero = np.zeros(4)
        world.set_command(zero, zero, zero, np.full(4, 0.1 / world.geometry.wheel_radius))
        steps = int(sim_seconds * physics_rate)
        start = time.perf_counter()
        for _ in range(steps // substeps):
            world.step(substeps)
            world.read()
        wall = time.perf_counter() - start
    finally:
        world.close()
    return steps / physics_rate / wall


def run_echo(sim_seconds: float, wall_limit: float) -> dict:
    """The echo side: answer joint_states until sim_seconds of stamps have passed."""
    import rclpy
    from hylos_sim_bridge.echo import CommandEcho, command_message
    rclpy.init()
    node = CommandEcho(command_message(wheel_rate=2.0))
    deadline = time.monotonic() + wall_limit
    try:
        while time.monotonic() < deadline and (not node.stamps
                                               or node.stamps[-1] - node.stamps[0]
                                               < sim_seconds):
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        stamps, first, last = node.stamps, node.first_wall, node.last_wall
        node.destroy_node()
        rclpy.try_shutdown()
    if len(stamps) < 2 or last <= first:
        return {'steps': len(stamps), 'real_time_factor': 0.0}
    return {'steps': len(stamps), 'sim_seconds': stamps[-1] - stamps[0],
            'wall_seconds': last - first,
            'real_time_factor': (stamps[-1] - stamps[0]) / (last - first)}


def bench_bridge(sim_seconds: float, log_dir: Path, ros_args=None) -> dict:
    """The bridge in lock-step with the echo; ``ros_args`` replace its default
    ``--ros-args --params-file nodes.yaml``."""
    from hylos_bringup.ros_env import NodeProcess, lease_domain_id, node_process, ros_environment
    with lease_domain_id() as lease:
        env = ros_environment(lease.domain_id, log_dir)
        bridge = node_process('hylos_sim_bridge', 'sim_bridge', env,
                              ros_args or ['--ros-args', '--params-file', str(CONFIG)],
                              log_dir / 'sim_bridge.log').start()
        echo = NodeProcess('echo', [sys.executable, __file__, '--echo', '--sim-seconds',
                                    str(sim_seconds)], env, None)
        try:
            out = subprocess.run(echo.argv, env=dict(env), capture_output=True, text=True,
                                 timeout=sim_seconds * 10 + 60)
        finally:
            bridge.stop()
        lines = [line for line in out.stdout.splitlines() if line.startswith('{')]
        if not lines:
            raise RuntimeError(f'echo failed: {out.stderr[-2000:]}')
        return json.loads(lines[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--sim-seconds', type=float, default=20.0)
    parser.add_argument('--echo', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.echo:
        print(json.dumps(run_echo(args.sim_seconds, wall_limit=args.sim_seconds * 10 + 30)))
        return 0
    results = {}
    for terrain in ('flat', 'asymmetric'):
        for rate in (240.0, 400.0):
            rtf = bench_world(terrain, rate, min(args.sim_seconds, 10.0))
            results[f'world_{terrain}_{rate:g}hz_rtf'] = round(rtf, 2)
            print(f'world alone, {terrain:10s} {rate:5g} Hz physics: {rtf * rate:8.0f} '
                  f'steps/s = {rtf:6.1f}x real time (target >= 10x at 240 Hz)')
    log_dir = ROOT / 'build' / 'bench_sim'
    log_dir.mkdir(parents=True, exist_ok=True)
    bridge = bench_bridge(args.sim_seconds, log_dir)
    results['bridge_lockstep_rtf'] = round(bridge['real_time_factor'], 2)
    print(f'bridge lock-step + echo in another process, 400 Hz physics, 100 Hz sensors: '
          f'{bridge["real_time_factor"]:.1f}x real time over {bridge.get("sim_seconds", 0):.1f} '
          f'sim s (target >= 5x)')
    print(json.dumps(results))
    return 0 if not math.isnan(results['bridge_lockstep_rtf']) else 1


if __name__ == '__main__':
    sys.exit(main())
