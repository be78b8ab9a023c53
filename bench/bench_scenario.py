"""Real-time factor of a closed-loop scenario (issue 5 item 6): the bridge and the four
control nodes in separate processes, lock-step, every topic recorded, as run_scenario
runs it. Target: `asymmetric` at least 3x real time on a 2-core machine.

    python bench/bench_scenario.py [scenario] [--duration S]

Prints the simulated duration, the wall time of the lock-step phase, the real-time
factor, the start-up and analysis times and the CPU seconds of the runner and of its
children.
"""

import argparse
import json
import resource
import sys
import tempfile
import time
from pathlib import Path

from hylos_bringup.run_scenario import run
from hylos_bringup.scenario import load_scenario

TARGET_RTF = 3.0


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
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    rtf = summary['real_time_factor']
    sim = summary['duration_s']
    print(f'scenario {scenario.name}: {sim:.1f} s simulated, lock-step at {rtf:.2f}x real '
          f'time ({sim / rtf:.1f} s wall); whole run incl. start-up and analysis {wall:.1f} s')
    print(f'CPU: runner (recorder, analysis) {own.ru_utime + own.ru_stime:.1f} s, bridge and '
          f'nodes {children.ru_utime + children.ru_stime:.1f} s')
    print(f'target {TARGET_RTF:.0f}x: {"met" if rtf >= TARGET_RTF else "NOT met"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
