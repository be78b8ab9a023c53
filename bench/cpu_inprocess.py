"""CPU seconds of each part of an in-process run (issue 9 item 1), median of ``--repeat``.

bench_scenario.py's ratio is of wall-clock real-time factors, which a loaded machine
moves by more than any change to the code (another engineer's test suite takes the core
mid-run). Process CPU time barely moves with the load, so this splits one
``run_scenario --transport inprocess`` run into the world's step and read (what the
world alone costs), the four cores and the transport's glue around them, each call
timed with ``time.process_time``:

    python bench/cpu_inprocess.py [scenario] [--duration S] [--repeat N]

It prints the median CPU seconds per part and the ratio world / (world + the rest of the
loop), the in-process real-time factor over the world alone's that the load leaves
out (target >= 0.8, as bench_scenario.py).
"""

import argparse
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from hylos_bringup.scenario import load_scenario
from hylos_posture.nodes.inverse_velocity_solver import InverseVelocitySolverCore
from hylos_posture.nodes.posture_controller import PostureControllerCore
from hylos_posture.nodes.state_estimator import StateEstimatorCore
from hylos_posture.nodes.trajectory_controller import TrajectoryControllerCore
from hylos_sim_bridge.world import HylosWorld

from hylos_bringup import inprocess

TARGET_RATIO = 0.8
# (class or module, attribute, part): what is timed; the loop's parts add up to 'loop'.
TIMED = (
    (HylosWorld, 'step', 'world step'),
    (HylosWorld, 'read', 'world read'),
    (HylosWorld, 'set_command', 'world command'),
    (StateEstimatorCore, 'posture', 'estimator posture'),
    (PostureControllerCore, 'command', 'posture controller'),
    (InverseVelocitySolverCore, 'solve', 'solver'),
    (StateEstimatorCore, 'odometry', 'estimator odometry'),
    (TrajectoryControllerCore, 'command', 'trajectory controller'),
    (inprocess.Pipeline, 'control', 'pipeline control'),
    (inprocess.Pipeline, 'odometry', 'pipeline odometry'),
    (inprocess, '_record', 'recording'),
    (inprocess, 'write_results', 'results'),
    (inprocess, 'make_world', 'start-up'),
    (inprocess, 'node_values', 'start-up'),
    (inprocess.Pipeline, '__init__', 'start-up'),
)


def timed(function, part: str, spent: dict):
    def wrapper(*args, **kwargs):
        start = time.process_time()
        try:
            return function(*args, **kwargs)
        finally:
            spent[part] += time.process_time() - start
    return wrapper


def one_run(scenario, out: Path) -> dict:
    spent = defaultdict(float)
    originals = [(owner, name, getattr(owner, name)) for owner, name, _ in TIMED]
    for (owner, name, part), (_, _, function) in zip(TIMED, originals, strict=True):
        setattr(owner, name, timed(function, part, spent))
    try:
        start = time.process_time()
        inprocess.run(scenario, out, quiet=True, plots=False)
        spent['run'] = time.process_time() - start
    finally:
        for owner, name, function in originals:
            setattr(owner, name, function)
    spent['world'] = spent['world step'] + spent['world read']
    # The pipeline's own glue: its calls minus the cores inside them.
    spent['transport glue'] = (spent['pipeline control'] + spent['pipeline odometry'] - sum(
        spent[part] for part in ('estimator posture', 'posture controller', 'solver',
                                 'estimator odometry', 'trajectory controller')))
    spent['loop'] = spent['run'] - spent['results'] - spent['start-up']
    return dict(spent)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('scenario', nargs='?', default='asymmetric')
    parser.add_argument('--duration', type=float, default=8.0, help='simulated seconds')
    parser.add_argument('--repeat', type=int, default=3)
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario).with_overrides(duration=args.duration)
    with tempfile.TemporaryDirectory() as out:
        runs = [one_run(scenario, Path(out)) for _ in range(args.repeat)]
    print(f'scenario {scenario.name}, {args.duration:g} s simulated, CPU s (median of '
          f'{args.repeat})')
    for part in ('world', 'estimator posture', 'posture controller', 'solver',
                 'estimator odometry', 'trajectory controller', 'transport glue',
                 'recording', 'world command', 'loop'):
        values = [run[part] for run in runs]
        print(f'{part:22s} {statistics.median(values):6.3f}  (runs: '
              f'{", ".join(f"{v:.3f}" for v in values)})')
    ratio = statistics.median(run['world'] / run['loop'] for run in runs)
    print(f'world / loop = {ratio:.2f} (target {TARGET_RATIO}: '
          f'{"met" if ratio >= TARGET_RATIO else "NOT met"})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
