"""Where the time of a scenario run goes (issue 10 item 3): every process of
``run_scenario`` (the runner with its recorder, the bridge, the four nodes) sampled by
py-spy (native frames included), and the CPU of each split into function families.

    python bench/profile_scenario.py [scenario] [--duration S] [--out DIR]

Writes one py-spy ``raw`` (collapsed stacks) file per process under ``--out`` and prints a
Markdown table: CPU seconds per process (from /proc, so the sampler's own misses do not
count) and the share of its samples in each family. A sample belongs to the family of the
innermost frame that names one (scanning from the leaf), else to Python glue; samples
of a thread waiting (wait set, lock, sleep) and of the sampler's own thread are left
out.
"""

import argparse
import linecache
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

from hylos_bringup.run_scenario import run
from hylos_bringup.scenario import load_scenario

PROCESSES = ('sim_bridge', 'state_estimator', 'posture_controller', 'trajectory_controller',
             'inverse_velocity_solver')
# (family, substrings of a frame), matched in this order on each frame from the leaf up.
FAMILIES = (
    ('message conversion', ('_convert_from_py', '_convert_to_py', 'rosidl_generator_py',
                            '/msg/_', 'serialize_message', 'hylos_common/messages.py')),
    ('DDS take/publish', ('fastrtps', 'fastdds', 'fastcdr', 'librmw', 'librcl.', 'librcl_',
                          'rcutils', '_rclpy_pybind11', 'rosidl_typesupport')),
    ('model maths', ('hylos_posture/model/', 'hylos_description/')),
    ('physics', ('pybullet', 'hylos_sim_bridge/world.py', 'hylos_sim_bridge/terrain')),
    ('recording', ('mcap', 'hylos_bringup/bag.py', 'hylos_bringup/recorder.py')),
    ('analysis and plots', ('hylos_bringup/analysis.py', 'hylos_bringup/plots.py',
                            'matplotlib')),
    ('start-up imports', ('<frozen importlib',)),
)
GLUE = 'Python glue'
IDLE = 'idle'
BLOCKED = re.compile(r'0x[0-9a-f]+ \(libc\.so')
PYTHON_FRAME = re.compile(r'\((?P<path>[^()]+\.py):(?P<line>\d+)\)$')


def _source(path: str, line: int) -> str:
    for base in sys.path:
        text = linecache.getline(os.path.join(base, path), line)
        if text:
            return text
    return ''


def family(stack: str) -> str:
    """The family of one sample; IDLE when its innermost Python frame waits (a wait set
    a lock or a sleep: py-spy's native mode cannot tell such a thread idle)."""
    frames = stack.split(';')
    if any(frame.startswith('Sampler.run (') for frame in frames):
        return IDLE   # the sampler's own thread
    if BLOCKED.match(frames[-1]) and any(f.startswith('rcl_wait (') for f in frames):
        return IDLE   # blocked in a system call inside the executor's wait
    for frame in reversed(frames):
        match = PYTHON_FRAME.search(frame)
        if match:
            source = _source(match['path'], int(match['line']))
            if any(call in source for call in ('.wait(', 'sleep(', '.acquire(')):
                return IDLE
            break
    for frame in reversed(frames):
        for name, needles in FAMILIES:
            if any(needle in frame for needle in needles):
                return name
    return GLUE


def read_profile(path: Path) -> Counter:
    """Samples per family of one py-spy raw file."""
    counts = Counter()
    if not path.exists():
        return counts
    for line in path.read_text(errors='replace').splitlines():
        stack, _, count = line.rpartition(' ')
        if stack and count.isdigit():
            counts[family(stack)] += int(count)
    counts.pop(IDLE, None)
    return counts


def cpu_seconds(pid: int) -> float | None:
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def process_name(pid: int) -> str | None:
    """Which of PROCESSES ``pid`` runs (the executable is argv[0] or, under a
    python launcher, argv[1])."""
    try:
        argv = Path(f'/proc/{pid}/cmdline').read_bytes().split(b'\0')
    except OSError:
        return None
    return next((n for n in PROCESSES if any(a.endswith(n.encode()) for a in argv[:2])),
                None)


class Sampler(threading.Thread):
    """Attaches py-spy to this process and to each child process of the run as it
    appears, and keeps each child's last CPU time."""

    def __init__(self, out: Path, rate: int):
        super().__init__(daemon=True)
        self.out, self.rate = out, rate
        self.spies = {}      # name -> Popen
        self.pids = {}       # name -> pid
        self.cpu = {}        # name -> CPU s
        self.stopping = threading.Event()

    def attach(self, name: str, pid: int) -> None:
        self.pids[name] = pid
        self.spies[name] = subprocess.Popen(
            [str(Path(sys.executable).with_name('py-spy')), 'record', '--native', '--format',
             'raw', '--rate', str(self.rate), '--pid', str(pid),
             '--output', str(self.out / f'{name}.txt')],
            stdout=subprocess.DEVNULL, stderr=open(self.out / f'{name}.log', 'wb'))

    def run(self) -> None:
        self.attach('runner', os.getpid())
        while not self.stopping.wait(0.2):
            for child in Path(f'/proc/{os.getpid()}/task').glob('*/children'):
                for pid in map(int, child.read_text().split()):
                    name = process_name(pid)
                    if name and name not in self.pids:
                        self.attach(name, pid)
            for name, pid in self.pids.items():
                cpu = cpu_seconds(pid)
                if cpu is not None and name != 'runner':
                    self.cpu[name] = cpu

    def finish(self) -> None:
        self.stopping.set()
        self.join(5.0)
        self.cpu['runner'] = cpu_seconds(os.getpid())
        for name, spy in self.spies.items():
            if name == 'runner':
                spy.send_signal(signal.SIGINT)   # py-spy writes its file on SIGINT
            try:
                spy.wait(60.0)
            except subprocess.TimeoutExpired:
                spy.kill()
                spy.wait(5.0)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('scenario', nargs='?', default='asymmetric')
    parser.add_argument('--duration', type=float, help='simulated seconds (default: all)')
    parser.add_argument('--rate', type=int, default=100, help='samples per second')
    parser.add_argument('--out', type=Path, default=Path('build/profile'))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    scenario = load_scenario(args.scenario).with_overrides(duration=args.duration)
    sampler = Sampler(args.out, args.rate)
    sampler.start()
    with tempfile.TemporaryDirectory() as results:
        start = time.monotonic()
        try:
            run(scenario, Path(results), quiet=True)
        finally:
            wall = time.monotonic() - start
            sampler.finish()
    print(f'{scenario.name}, {scenario.duration:.0f} s simulated, {wall:.0f} s wall '
          f'(start-up and analysis included)\n')
    print_table(args.out, sampler.cpu)
    return 0


def print_table(folder: Path, cpu: dict) -> None:
    """The Markdown table of the profiles in ``folder``."""
    families = [name for name, _ in FAMILIES] + [GLUE]
    print('| process | CPU s | busy samples | ' + ' | '.join(families) + ' |')
    print('|---' * (3 + len(families)) + '|')
    for name in ('runner', *PROCESSES):
        counts = read_profile(folder / f'{name}.txt')
        total = sum(counts.values()) or 1
        shares = ' | '.join(f'{100 * counts[f] / total:.0f} %' for f in families)
        print(f'| {name} | {cpu.get(name) or 0:.1f} | {sum(counts.values())} | {shares} |')


if __name__ == '__main__':
    sys.exit(main())
