"""Real-time factors of a closed-loop scenario, measured in one run (issue 9 item 1):

1. the world alone: HylosWorld on the scenario's terrain, physics as nodes.yaml sets it,
   stepped and read at the control rate with the wheels rolling (no controller);
2. ``inprocess``: the world and the four cores in this process (hylos_bringup.inprocess),
   the lock-step loop only (no start-up, no analysis);
3. ``ros``: the bridge and the four control nodes in separate processes, lock-step,
   every topic recorded, as run_scenario runs it (issue 5 target: 3x on a 2-core machine).

The in-process target is at least 0.8 of the world alone. The world-alone and in-process
figures alternate ``--repeat`` times and the best of each is kept, so that a load spike
from another process does not decide the ratio.

    python bench/bench_scenario.py [scenario] [--duration S] [--repeat N] [--no-ros]
"""

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from hylos_bringup.run_scenario import run
from hylos_bringup.scenario import load_scenario

from hylos_bringup import inprocess

TARGET_ROS = 3.0
TARGET_RATIO = 0.8


def world_alone(scenario, duration: float) -> float:
    """Real-time factor of the world alone on the scenario's terrain."""
    values = inprocess.node_values(scenario)['sim_bridge']
    world, substeps, _, _ = inprocess.make_world(values)
    try:
        zero = np.zeros(4)
        speed = scenario.trajectory.speed / world.geometry.wheel_radius
        world.set_command(zero, zero, zero, np.full(4, speed))
        steps = int(round(duration * float(values['control_rate'])))
        start = time.perf_counter()
        for _ in range(steps):
            world.step(substeps)
            world.read()
        return steps / float(values['control_rate']) / (time.perf_counter() - start)
    finally:
        world.close()


def in_process(scenario, out: Path) -> float:
    folder = inprocess.run(scenario, out, quiet=True, plots=False)
    return json.loads((folder / 'summary.json').read_text())['real_time_factor']


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('scenario', nargs='?', default='asymmetric')
    parser.add_argument('--duration', type=float, default=10.0, help='simulated seconds')
    parser.add_argument('--repeat', type=int, default=2,
                        help='alternations of world alone and in-process')
    parser.add_argument('--no-ros', action='store_true', help='skip the ROS transport')
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario).with_overrides(duration=args.duration)
    worlds, locals_ = [], []
    with tempfile.TemporaryDirectory() as out:
        for _ in range(args.repeat):
            worlds.append(world_alone(scenario, args.duration))
            locals_.append(in_process(scenario, Path(out)))
        ros = None
        if not args.no_ros:
            folder = run(scenario, Path(out) / 'ros', quiet=True)
            ros = json.loads((folder / 'summary.json').read_text())['real_time_factor']
    world, local = max(worlds), max(locals_)
    print(f'scenario {scenario.name}, {args.duration:g} s simulated')
    print(f'world alone   {world:5.2f}x real time  (runs: '
          f'{", ".join(f"{w:.2f}" for w in worlds)})')
    print(f'inprocess     {local:5.2f}x real time  (runs: '
          f'{", ".join(f"{v:.2f}" for v in locals_)})')
    if ros is not None:
        print(f'ros           {ros:5.2f}x real time  (target {TARGET_ROS:g}x: '
              f'{"met" if ros >= TARGET_ROS else "NOT met"})')
    ratio = local / world
    print(f'inprocess / world alone = {ratio:.2f} (target {TARGET_RATIO}: '
          f'{"met" if ratio >= TARGET_RATIO else "NOT met"})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
