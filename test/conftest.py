"""Fixtures of the topic-level tests: each test gets its own ROS domain and processes."""

import json
import subprocess
from pathlib import Path

import pytest
from hylos_bringup.ros_env import lease_domain_id, node_process, ros_environment, stop_all

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'src' / 'hylos_bringup' / 'config' / 'nodes.yaml'
RUNNER = ROOT / 'install' / 'hylos_bringup' / 'lib' / 'hylos_bringup' / 'run_scenario'


@pytest.fixture
def ros_domain(tmp_path):
    """(domain_id, env) for child processes; the test's own rclpy Context must use
    ``rclpy.init(context=..., domain_id=domain_id)``."""
    with lease_domain_id() as lease:
        yield lease.domain_id, ros_environment(lease.domain_id, tmp_path / 'ros_log')


@pytest.fixture
def launch(ros_domain, tmp_path):
    """launch(package, executable, *ros_args) starts an installed node with nodes.yaml in
    its own process; all are stopped (by pid) at teardown."""
    _, env = ros_domain
    started = []

    def _launch(package, name, *extra, params_file=CONFIG):
        args = ['--ros-args', '--params-file', str(params_file), *extra]
        proc = node_process(package, name, env, args, tmp_path / f'{name}.log').start()
        started.append(proc)
        return proc

    yield _launch
    stop_all(started)


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    """run(scenario, *options) -> summary dict of ``run_scenario scenario *options`` (the
    installed executable, as a user runs it); each distinct call runs once per module, in a
    results root of its own."""
    cache = {}
    root = tmp_path_factory.mktemp('results')

    def _run(scenario, *options):
        key = (scenario, *map(str, options))
        if key not in cache:
            out = root / f'run{len(cache)}'
            result = subprocess.run(
                [str(RUNNER), scenario, '--quiet', '--output', str(out), *map(str, options)],
                capture_output=True, text=True, timeout=280, stdin=subprocess.DEVNULL)
            assert result.returncode == 0, result.stderr + result.stdout
            folders = sorted((out / Path(scenario).stem).iterdir())
            summary = json.loads((folders[-1] / 'summary.json').read_text())
            summary['_folder'] = str(folders[-1])
            cache[key] = summary
        return cache[key]

    return _run
