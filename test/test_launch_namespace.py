"""Topic level: the simulated suite under a namespace, as sim.launch.py starts it (the real
``launch`` packages are not among the wheels, so the launch file itself is only parsed, in
test_launch.py).

The bridge and the four control nodes run as installed executables in their own processes
with ``-r __ns:=/hylos``, the clock remap of the launch files (``/clock:=clock``) and each
node's section of nodes.yaml handed over as ``/**`` (what launch_ros makes of the dict the
launch files pass). The pipeline must run under /hylos: joint_commands answer the bridge's
lock-step, stamps advance on sim time, and every node's clock follows /hylos/clock.
"""

import time

import pytest
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter_client import AsyncParameterClient
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hylos_bringup.config import node_section

pytestmark = pytest.mark.topic

NAMESPACE = '/hylos'
CONTROL_NODES = ('state_estimator', 'posture_controller', 'trajectory_controller',
                 'inverse_velocity_solver')
# The launch files' remap; without it the nodes would wait for a /clock nobody publishes.
REMAPS = ('-r', f'__ns:={NAMESPACE}', '-r', '/clock:=clock')
# Far from 0, so a node left on an unset sim clock (time 0) would see every stamp as future.
START_TIME = 1000.0
STEPS = 50
CLOCK_SLACK_NS = 1_000_000_000   # 1 s of sim time (100 steps)
# A section value that differs from the spec default, to see that the section arrived.
GAINS = [9.0, 9.0, 3.0, 2.0, 2.0, 2.0, 2.0]


def _section_file(tmp_path, name, **overrides):
    path = tmp_path / f'{name}.yaml'
    section = {**node_section(name), **overrides}
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': section}}))
    return path


def _nanoseconds(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@pytest.fixture
def namespaced_suite(launch, tmp_path):
    procs = [launch('hylos_sim_bridge', 'sim_bridge', *REMAPS, params_file=_section_file(
        tmp_path, 'sim_bridge', mode='lockstep', start_time=START_TIME, startup_observers=0))]
    for name in CONTROL_NODES:
        extra = {'gains': GAINS} if name == 'posture_controller' else {}
        procs.append(launch('hylos_posture', name, *REMAPS, params_file=_section_file(
            tmp_path, name, use_sim_time=True, **extra)))
    return procs


def test_pipeline_runs_under_a_namespace_on_the_remapped_clock(ros_domain, namespaced_suite):
    domain_id, _ = ros_domain
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        node = Node('namespace_probe', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        commands, clocks, diagnostics = [], [], {}
        node.create_subscription(JointState, f'{NAMESPACE}/joint_commands',
                                 lambda m: commands.append(_nanoseconds(m.header.stamp)), 10)
        node.create_subscription(Clock, f'{NAMESPACE}/clock',
                                 lambda m: clocks.append(_nanoseconds(m.clock)), 10)

        def on_diagnostics(msg: DiagnosticArray):
            for status in msg.status:
                diagnostics.setdefault(status.name, []).append(_nanoseconds(msg.header.stamp))
        node.create_subscription(DiagnosticArray, f'{NAMESPACE}/diagnostics', on_diagnostics,
                                 10)
        start_ns = int(START_TIME * 1e9)

        def ran():
            return (len(set(commands)) >= STEPS
                    and all(name in diagnostics for name in CONTROL_NODES))
        deadline = time.monotonic() + 90.0
        while not ran() and time.monotonic() < deadline:
            assert all(p.running for p in namespaced_suite), \
                '\n'.join(f'--- {p.name}\n{p.log_tail()}' for p in namespaced_suite)
            executor.spin_once(timeout_sec=0.1)
        logs = '\n'.join(f'--- {p.name}\n{p.log_tail()}' for p in namespaced_suite)
        assert len(set(commands)) >= STEPS, f'{len(set(commands))} joint_commands\n{logs}'
        # Lock-step on sim time: commands on the 10 ms grid from t_0 = START_TIME, in order.
        # On a loaded machine a start-up step may time out in the bridge (it then zeroes the
        # rates and steps on), so most steps, not every one, must have their answer.
        assert commands == sorted(commands)
        steps = sorted(set(commands))
        assert steps[0] >= start_ns
        assert all((t - start_ns) % 10_000_000 == 0 for t in steps)
        grid = (steps[-1] - steps[0]) // 10_000_000 + 1
        assert len(steps) >= 0.9 * grid, f'{len(steps)} of {grid} steps answered'
        assert clocks and max(clocks) >= steps[-1]
        # Every node's clock follows /hylos/clock: its diagnostics timer runs on sim time
        # (not the wall clock, not an unset 0). The clock is best effort and this probe
        # stops on a diagnostics message whose clock it may not have heard yet: a second of
        # slack beyond the newest clock heard.
        for name in CONTROL_NODES:
            assert name in diagnostics, f'no diagnostics from {name}\n{logs}'
            off = [t for t in diagnostics[name]
                   if not start_ns <= t <= max(clocks) + CLOCK_SLACK_NS]
            assert not off, (name, off, max(clocks))
        # Each node's section of nodes.yaml reached it under the namespace.
        client = AsyncParameterClient(node, f'{NAMESPACE}/posture_controller')
        assert client.wait_for_services(timeout_sec=10.0)
        future = client.get_parameters(['gains'])
        executor.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.done()
        gains = list(future.result().values[0].double_array_value)
        assert gains == GAINS != node_section('posture_controller')['gains']
    finally:
        rclpy.try_shutdown(context=context)
