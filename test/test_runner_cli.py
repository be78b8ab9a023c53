"""run_scenario's command line: every option is documented, and a bad scenario, an
unreadable heightmap or a node that fails to start gives one line on stderr, a non-zero
exit and leaves no process behind."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RUNNER = ROOT / 'install' / 'hylos_bringup' / 'lib' / 'hylos_bringup' / 'run_scenario'
OPTIONS = ('--posture-control', '--trajectory', '--terrain-file', '--cell-size',
           '--height-scale', '--speed', '--duration', '--seed', '--sensors', '--gui',
           '--no-plots', '--output')


def _run(*args, timeout=120):
    return subprocess.run([str(RUNNER), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL)


def _processes_logging_under(folder: Path) -> list[int]:
    """Pids whose ROS_LOG_DIR lies under ``folder``: the runner's children of this test."""
    found = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            environ = (entry / 'environ').read_bytes().split(b'\0')
        except OSError:
            continue
        for item in environ:
            if item.startswith(b'ROS_LOG_DIR=') and str(folder).encode() in item:
                found.append(int(entry.name))
    return found


def test_help_lists_every_option():
    result = _run('--help')
    assert result.returncode == 0
    for option in OPTIONS:
        assert option in result.stdout, option
    assert 'asymmetric_rolling' in result.stdout   # the scenarios are listed


def test_unknown_scenario_is_one_line_and_non_zero(tmp_path):
    result = _run('no_such_scenario', '--output', tmp_path)
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('run_scenario: error: unknown scenario')
    assert not any(tmp_path.iterdir())


def test_unreadable_heightmap_is_one_line_and_non_zero(tmp_path):
    bad = tmp_path / 'terrain.png'
    bad.write_bytes(b'\x89PNG but not really')
    result = _run('asymmetric', '--terrain-file', bad, '--output', tmp_path / 'out')
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and 'heightmap' in lines[0], result.stderr
    assert not (tmp_path / 'out').exists()


def test_bad_option_value_is_refused(tmp_path):
    result = _run('asymmetric', '--speed', '-1', '--output', tmp_path)
    assert result.returncode != 0 and 'speed' in result.stderr


@pytest.mark.topic
def test_node_that_fails_to_start_is_reported_and_nothing_is_left_running(tmp_path):
    scenario = tmp_path / 'broken.yaml'
    scenario.write_text('duration: 2.0\nparameters:\n  trajectory_controller:\n'
                        '    gains: [1.0, 2.0]\n')
    result = _run(scenario, '--output', tmp_path / 'out')
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith('run_scenario: error: trajectory_controller exited')
    assert _processes_logging_under(tmp_path) == []
