"""SIGINT (once, or twice within 10 ms, as a non-interactive ``ros2 launch`` and the process
group deliver it) and SIGTERM stop every long-running executable with exit code 0, no
traceback, and the solver's zero command on the way out (issue 11 item 7, docs/safety.md).

Signals land while messages flow (the issue's failures came from a KeyboardInterrupt
raised inside rclpy's ``take_message``): this process publishes sensors and the suite's
inputs at 100 Hz to every process. Each round starts every executable once and signals
them all; TRIES tries per signal kind in all.
"""

import os
import signal
import time

import numpy as np
import pytest
import rclpy
from hylos_bringup.ros_env import lease_domain_id, node_process, ros_environment, stop_all
from hylos_common.node import SuiteNode
from hylos_description.geometry import load_default_geometry
from hylos_testing.harness import RobotProbe, command_arrays, spin_until
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from hylos_bringup.config import config_path

pytestmark = pytest.mark.closed_loop

TRIES = 50
NAMESPACE = '/suite_ns'    # the suite's four nodes, apart from the separate ones
# (package, executable, extra arguments, graph name of one of its nodes)
EXECUTABLES = (
    ('hylos_sim_bridge', 'sim_bridge', ['-p', 'startup_timeout:=3600.0'], '/sim_bridge'),
    ('hylos_posture', 'state_estimator', [], '/state_estimator'),
    ('hylos_posture', 'posture_controller', [], '/posture_controller'),
    ('hylos_posture', 'trajectory_controller', [], '/trajectory_controller'),
    ('hylos_posture', 'inverse_velocity_solver', [], '/inverse_velocity_solver'),
    ('hylos_posture', 'suite', ['-r', f'__ns:={NAMESPACE}'],
     f'{NAMESPACE}/inverse_velocity_solver'),
    ('hylos_bringup', 'publish_path', [], '/publish_path'),
)
KINDS = {'sigint': (signal.SIGINT,), 'double_sigint': (signal.SIGINT, signal.SIGINT),
         'sigterm': (signal.SIGTERM,)}
SECOND_SIGNAL_AFTER = 0.003    # s, "twice within 10 ms"


@pytest.fixture(scope='module')
def graph(tmp_path_factory):
    """(probes, executor, node, env, log folder): probes publishing to the root and the
    suite's namespace, in a leased domain."""
    with lease_domain_id() as lease:
        folder = tmp_path_factory.mktemp('signals')
        env = ros_environment(lease.domain_id, folder / 'ros_log')
        context = Context()
        rclpy.init(context=context, domain_id=lease.domain_id)
        try:
            node = SuiteNode('signal_probe', context=context)
            suite_node = SuiteNode('signal_probe', namespace=NAMESPACE, context=context)
            geometry = load_default_geometry()
            probes = [RobotProbe(node, geometry, record=False),
                      RobotProbe(suite_node, geometry, record=False)]
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            executor.add_node(suite_node)
            yield probes, executor, node, env, folder
            executor.shutdown()
            node.destroy_node()
            suite_node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)


def _traffic(probes, executor, seconds: float) -> None:
    """Sensors, posture inputs and cmd_vel at 100 Hz for ``seconds`` (wall clock)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        stamp = time.time_ns()
        for probe in probes:
            probe.sensors(stamp)
            probe.cmd_vel(stamp, 0.05)
        spin_until(executor, lambda: False, 0.01)


def _round(graph, kind: str, index: int) -> list[str]:
    """Start every executable, signal them all with ``kind`` while messages flow; the
    problems found (empty: all well)."""
    probes, executor, node, env, folder = graph
    rng = np.random.default_rng(index)
    processes = []
    problems = []
    try:
        for package, name, extra, _ in EXECUTABLES:
            args = ['asymmetric'] if name == 'publish_path' else []
            args += ['--ros-args', '--params-file', str(config_path('nodes.yaml')), *extra]
            log = folder / f'{kind}_{index}_{name}.log'
            processes.append(node_process(package, name, env, args, log).start())

        def all_up():
            names = {f'{ns.rstrip("/")}/{n}' for n, ns in node.get_node_names_and_namespaces()}
            return all(graph_name in names for *_, graph_name in EXECUTABLES)

        deadline = time.monotonic() + 60.0
        while not all_up():
            assert time.monotonic() < deadline, 'executables did not start'
            _traffic(probes, executor, 0.1)
        # The solvers command on every step: each must be running before the signal.
        commands = {probe: [] for probe in probes}
        for probe in probes:
            probe.on_command = commands[probe].append
        deadline = time.monotonic() + 30.0
        while not all(commands.values()):
            assert time.monotonic() < deadline, 'no command from a solver before the signal'
            _traffic(probes, executor, 0.1)
        _traffic(probes, executor, 0.3 * rng.random())
        for probe in probes:
            commands[probe].clear()
        for k, signum in enumerate(KINDS[kind]):
            if k:
                time.sleep(SECOND_SIGNAL_AFTER)
            for process in processes:
                os.kill(process.popen.pid, signum)
        for process in processes:
            deadline = time.monotonic() + 15.0
            while process.running and time.monotonic() < deadline:
                _traffic(probes, executor, 0.05)
            code = process.popen.poll()
            text = process.log_path.read_text(errors='replace')
            if code != 0:
                problems.append(f'{process.name}: exit code {code}\n{text[-2000:]}')
            elif 'Traceback' in text:
                problems.append(f'{process.name}: traceback\n{text[-2000:]}')
            elif 'most recent call first' in text:    # the teardown bound ended it
                print(f'\n{process.name}: teardown bounded\n{text[-2000:]}')
        spin_until(executor, lambda: False, 0.2)
        for probe, got in commands.items():
            last = got[-1] if got else None
            if last is None or np.any(command_arrays(last)[0] != 0.0):
                problems.append(f'{probe.node.get_namespace()}: last command {last!r} is '
                                'not the zero command')
    finally:
        stop_all(processes)
    return problems


@pytest.mark.parametrize('kind', list(KINDS))
def test_every_executable_exits_cleanly_on_signals(graph, kind):
    rounds = -(-TRIES // len(EXECUTABLES))
    problems = []
    for index in range(rounds):
        problems += _round(graph, kind, index)
    print(f'\n{kind}: {rounds * len(EXECUTABLES)} tries, {len(problems)} problems')
    assert not problems, problems[:3]

