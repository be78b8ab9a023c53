"""Memory and latency over a long run (issue 10 item 4): the lock-step pipeline as
run_scenario runs it (bridge, four nodes, recorder) on the ``rough`` scenario, closed
loop, its path slowed down to last the whole run (default 10 simulated minutes).

Prints each process's resident set size (RSS) after the first and at the last minute, and
the sensor -> command latency p99 of every simulated minute (publish stamps in the bag).
Targets: RSS growth at most 10 %, the last minute's p99 at most 1.5x the first's.

    python bench/soak.py [--minutes 10]
"""

import argparse
import json
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from bench_scenario_echo import bag_latencies
from hylos_bringup.run_scenario import run
from hylos_bringup.scenario import load_scenario
from profile_scenario import PROCESSES, process_name

RSS_GROWTH = 0.10
P99_GROWTH = 1.5


def rss_kib(pid: int) -> int | None:
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    except OSError:
        return None
    return None


class RssSampler(threading.Thread):
    """Every second, the RSS of this process (the runner) and of each child of the run,
    with the wall clock (ns, the clock of the bag's publish stamps)."""

    def __init__(self):
        super().__init__(daemon=True)
        self.samples = {}     # name -> [(time ns, KiB)]
        self.stopping = threading.Event()

    def run(self) -> None:
        while not self.stopping.wait(1.0):
            now = time.time_ns()
            pids = {'runner': os.getpid()}
            for child in Path(f'/proc/{os.getpid()}/task').glob('*/children'):
                for pid in map(int, child.read_text().split()):
                    name = process_name(pid)
                    if name:
                        pids[name] = pid
            for name, pid in pids.items():
                kib = rss_kib(pid)
                if kib is not None:
                    self.samples.setdefault(name, []).append((now, kib))


def rss_at(samples, wall_ns: int) -> int:
    """The first sample at or after ``wall_ns`` (else the last one)."""
    return next((kib for t, kib in samples if t >= wall_ns), samples[-1][1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--minutes', type=int, default=10)
    parser.add_argument('--json', type=Path, help='also write the figures here')
    args = parser.parse_args(argv)
    base = load_scenario('rough')
    duration = 60.0 * args.minutes
    scenario = base.with_overrides(duration=duration,
                                   speed=base.trajectory.length / duration)
    sampler = RssSampler()
    sampler.start()
    with tempfile.TemporaryDirectory() as out:
        try:
            folder = run(scenario, Path(out), quiet=True)
        finally:
            sampler.stopping.set()
            sampler.join(5.0)
        summary = json.loads((folder / 'summary.json').read_text())
        stamps, latency, sent = bag_latencies(folder / 'bag' / 'bag_0.mcap')
    minute = (stamps - stamps[0]) // 60_000_000_000
    p99 = [float(np.percentile(latency[minute == m], 99)) * 1e3
           for m in range(args.minutes)]
    print(f'soak: {scenario.name}, {summary["duration_s"]:.0f} s simulated at '
          f'{summary["real_time_factor"]:.2f}x real time, {len(stamps)} steps')
    print('latency p99 per minute (ms): ' + ', '.join(f'{v:.2f}' for v in p99))
    p99_ratio = p99[-1] / p99[0]
    ok = p99_ratio <= P99_GROWTH
    print(f'last / first minute p99: {p99_ratio:.2f} (target <= {P99_GROWTH}: '
          f'{"PASS" if ok else "FAIL"})')
    first_wall = int(sent[np.searchsorted(stamps, stamps[0] + 60_000_000_000)])
    last_wall = int(sent[-1])
    figures = {'p99_ms_per_minute': p99, 'rss_kib': {}}
    for name in ('runner', *PROCESSES):
        samples = sampler.samples.get(name)
        if not samples:
            print(f'{name:24s} no RSS samples')
            ok = False
            continue
        after_1, after_n = rss_at(samples, first_wall), rss_at(samples, last_wall)
        growth = after_n / after_1 - 1.0
        passed = growth <= RSS_GROWTH
        ok &= passed
        figures['rss_kib'][name] = [after_1, after_n]
        print(f'{name:24s} RSS {after_1 / 1024:7.1f} MiB after 1 min, {after_n / 1024:7.1f} '
              f'MiB after {args.minutes} min: {100 * growth:+.1f} % (target <= '
              f'{100 * RSS_GROWTH:.0f} %: {"PASS" if passed else "FAIL"})')
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2))
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
