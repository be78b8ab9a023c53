"""Fixtures of the topic-level tests: each test gets its own ROS domain and processes."""

from pathlib import Path

import pytest
from hylos_bringup.ros_env import lease_domain_id, node_process, ros_environment, stop_all

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'src' / 'hylos_bringup' / 'config' / 'nodes.yaml'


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
