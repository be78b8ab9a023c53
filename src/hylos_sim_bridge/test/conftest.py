"""Fixtures of the bridge's topic-level tests: a leased ROS domain, the installed
``sim_bridge`` started with nodes.yaml in its own process, and an rclpy Context in the
same domain for the test's own node."""

from pathlib import Path

import pytest
import rclpy
import yaml
from hylos_bringup.ros_env import lease_domain_id, node_process, ros_environment, stop_all
from rclpy.executors import SingleThreadedExecutor

CONFIG = Path(__file__).resolve().parents[2] / 'hylos_bringup' / 'config' / 'nodes.yaml'


@pytest.fixture
def domain(tmp_path):
    with lease_domain_id() as lease:
        yield lease.domain_id, ros_environment(lease.domain_id, tmp_path / 'ros_log')


@pytest.fixture
def start_bridge(domain, tmp_path):
    """start_bridge(name=value, ...) runs sim_bridge with nodes.yaml plus ``-p`` overrides;
    every bridge started is stopped by pid at teardown."""
    _, env = domain
    started = []

    def _start(**parameters):
        # A second parameter file, not `-p`: nodes.yaml's node section would win over -p.
        overrides = tmp_path / f'overrides_{len(started)}.yaml'
        overrides.write_text(yaml.safe_dump({'sim_bridge': {'ros__parameters': parameters}}))
        args = ['--ros-args', '--params-file', str(CONFIG), '--params-file', str(overrides)]
        proc = node_process('hylos_sim_bridge', 'sim_bridge', env, args,
                            tmp_path / f'sim_bridge_{len(started)}.log').start()
        started.append(proc)
        return proc

    yield _start
    stop_all(started)


@pytest.fixture
def ros(domain):
    """(context, executor) of the test's own nodes, in the bridge's domain."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain[0])
    executor = SingleThreadedExecutor(context=context)
    yield context, executor
    executor.shutdown()
    rclpy.shutdown(context=context)
