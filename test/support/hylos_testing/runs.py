"""What the closed-loop scenario tests share about a run_scenario run."""

import json
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
RUNNER = ROOT / 'install' / 'hylos_bringup' / 'lib' / 'hylos_bringup' / 'run_scenario'
IN_PROCESS = ('--transport', 'inprocess')
# The sensor-noise seeds each closed-loop claim must hold for, each on its own (issue 8
# item 5): the scenario's own (None: its seed, on the transport the test runs it with,
# ROS where it is a user's run) and two more drawn on the same terrain, in process.
NOISE_SEEDS = (None, 101, 102)


def noise_seed_ids(seed) -> str:
    return 'own_noise' if seed is None else f'noise_{seed}'


# A test's parameter ``noise_seed``, one of NOISE_SEEDS (for :func:`seeded`).
BY_NOISE_SEED = pytest.mark.parametrize('noise_seed', NOISE_SEEDS, ids=noise_seed_ids)


def seeded(noise_seed, *options) -> tuple:
    """run_scenario ``options`` for one of NOISE_SEEDS: as they are for the scenario's own,
    else with ``--noise-seed`` on the in-process transport, without plots (the claims
    read summary.json)."""
    if noise_seed is None:
        return options
    options = tuple(options)
    if IN_PROCESS[0] in options:
        at = options.index(IN_PROCESS[0])
        options = options[:at] + options[at + 2:]
    return (*options, '--noise-seed', noise_seed, '--no-plots', *IN_PROCESS)


def run_summary(scenario, out: Path, *options) -> dict:
    """summary.json of ``run_scenario scenario --quiet --output out *options`` (the
    installed executable, as a user runs it; ``scenario`` a name or a YAML file), with no
    NaN or inf on any topic."""
    result = subprocess.run(
        [str(RUNNER), str(scenario), '--quiet', '--output', str(out), *map(str, options)],
        capture_output=True, text=True, timeout=280, stdin=subprocess.DEVNULL)
    assert result.returncode == 0, result.stderr + result.stdout
    folder = sorted((out / Path(scenario).stem).iterdir())[-1]
    summary = json.loads((folder / 'summary.json').read_text())
    assert summary['non_finite_messages'] == 0, summary['non_finite_topics']
    return summary


def assert_complete_ros_run(summary: dict) -> None:
    """A ROS run's bag is whole: no NaN or inf in any message, every control topic at
    least 90 % of the samples, the results folder complete."""
    assert summary['non_finite_messages'] == 0, summary['non_finite_topics']
    counts = summary['message_counts']
    for topic in ('/joint_states', '/joint_commands', '/ground_truth/odom', '/posture',
                  '/posture_rate', '/cmd_vel', '/odom', '/contact_forces/fl'):
        assert counts.get(topic, 0) >= 0.9 * summary['samples'], topic
    folder = Path(summary['_folder'])
    for name in ('summary.json', 'timeseries.csv', 'attitude.png', 'trajectory.png',
                 'steering.png', 'contact_loads.png', 'bag/bag_0.mcap', 'bag/metadata.yaml'):
        assert (folder / name).is_file(), name
