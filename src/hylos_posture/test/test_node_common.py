"""Shared node machinery: stamp buffers, joint look-up, the silent-input report, parameter
tables, and the SuiteExecutor (parameter services, timers, deferred work when idle, stop
request)."""

import threading
import time

import numpy as np
import pytest
import rclpy
from hylos_common.diagnostics import WARN
from hylos_common.messages import QOS, JointIndex
from hylos_common.node import SuiteExecutor, SuiteNode, hand_on
from hylos_common.parameter_spec import ParameterField, ParameterSpec
from hylos_common.parameters import ParameterTable
from hylos_common.stamp_join import StampedBuffer
from hylos_description.geometry import LEGS
from hylos_posture.nodes.common import INPUT_TIMEOUT
from hylos_posture.nodes.inverse_velocity_solver import InverseVelocitySolver
from hylos_posture.nodes.posture_controller import PostureController
from hylos_posture.nodes.trajectory_controller import TrajectoryController
from hylos_testing.harness import spin_until
from rclpy.context import Context
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty


def test_stamped_buffer_finds_by_stamp_and_refuses_older():
    buffer = StampedBuffer(size=3)
    assert buffer.add(10, 'a') and buffer.add(20, 'b')
    assert buffer.add(20, 'again')            # a lock-step repeat is not an error
    assert buffer.find(20) == 'b'             # and does not replace the first
    assert not buffer.add(15, 'late')
    assert buffer.find(15) is None and buffer.find(14, tolerance=4) == 'a'
    assert buffer.newest_before(20) == (10, 'a') and buffer.newest_before(10) is None
    buffer.add(30, 'c')
    buffer.add(40, 'd')
    assert buffer.find(10) is None and len(buffer) == 3


@pytest.mark.parametrize(('node_class', 'inputs'), [
    (PostureController, ('posture', 'contact_plane')),
    (TrajectoryController, ('odom',)),
    (InverseVelocitySolver, ('joint_states', 'posture', 'contact_plane', 'posture_rate',
                             *(f'contact_forces/{leg}' for leg in LEGS))),
], ids=['posture_controller', 'trajectory_controller', 'inverse_velocity_solver'])
def test_each_node_reports_its_inputs_silent_while_its_clock_runs(node_class, inputs):
    """Each control node names the inputs it has not heard for INPUT_TIMEOUT of its clock
    (here the system clock): what a user reads in diagnostics when a topic upstream stops
    (the estimator's case, with stamps and their return: test_node_state_estimator.py)."""
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = node_class(context=ctx)
        node.diagnostics.publish()          # the first report: "never" counts from here
        assert 'inputs' not in node.diagnostics._conditions
        time.sleep(INPUT_TIMEOUT * 1e-9 + 0.1)
        node.diagnostics.publish()
        assert node.diagnostics._conditions['inputs'] == (
            WARN, 'silent: ' + ', '.join(f'{topic} (never)' for topic in inputs))
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_joint_index_reorders_and_rejects():
    index = JointIndex(('a', 'b', 'c'))
    msg = JointState(name=['c', 'a', 'b'], position=[3.0, 1.0, 2.0], velocity=[30.0, 10.0, 20.0])
    position, velocity = index.read(msg)
    np.testing.assert_array_equal(position, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(velocity, [10.0, 20.0, 30.0])
    for bad in (JointState(name=['a', 'b'], position=[1.0, 2.0], velocity=[0.0, 0.0]),
                JointState(name=['a', 'b', 'c'], position=[1.0, 2.0], velocity=[0.0] * 3),
                JointState(name=['a', 'b', 'c'], position=[1.0, np.nan, 2.0],
                           velocity=[0.0] * 3),
                JointState(name=['a', 'a', 'c'], position=[0.0] * 3, velocity=[0.0] * 3)):
        with pytest.raises(ValueError):
            index.read(bad)


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def test_parameter_table_is_all_or_nothing(context):
    node = SuiteNode('table', context=context)
    applied = []
    spec = ParameterSpec('table', (
        ParameterField('mode', 'string', 'a', 'mode', validation={'one_of<>': [['a', 'b']]}),
        ParameterField('gains', 'double_array', [1.0, 2.0], 'gains',
                       validation={'fixed_size<>': [2], 'element_bounds<>': [1e-6, 10.0]})))
    table = ParameterTable(node, spec, applied.append)
    table.start()
    assert applied[-1] == {'mode': 'a', 'gains': [1.0, 2.0]}
    result = node.set_parameters_atomically([Parameter('mode', value='b'),
                                             Parameter('gains', value=[1.0, -2.0])])
    assert not result.successful and 'gains' in result.reason
    assert len(applied) == 1 and node.get_parameter('mode').value == 'a'
    assert node.set_parameters([Parameter('mode', value='b')])[0].successful
    assert applied[-1]['mode'] == 'b'
    node.destroy_node()


def test_lean_executor_runs_deferred_work_after_the_chain_and_serves_parameters(context):
    """Three hops in one process: the deferred job runs only once the last hop is done;
    timers fire; a parameter client in another context gets its answers."""
    order = []
    first = SuiteNode('first', context=context)
    second = SuiteNode('second', context=context)
    second.declare_parameter('gain', 1.0)
    out_a = first.create_publisher(Empty, 'a', QOS)
    out_b = second.create_publisher(Empty, 'b', QOS)
    out_c = first.create_publisher(Empty, 'c', QOS)

    def on_a(_):
        order.append('a')
        second.defer(lambda: order.append('deferred'))
        out_b.publish(Empty())

    first.create_subscription(Empty, 'b', lambda _: (order.append('b'), out_c.publish(Empty())),
                              QOS)
    second.create_subscription(Empty, 'a', on_a, QOS)
    second.create_subscription(Empty, 'c', lambda _: order.append('c'), QOS)
    ticks = []
    first.create_timer(0.05, lambda: ticks.append(1))
    executor = SuiteExecutor(context=context)
    # The mechanism, not DDS's latency: each hop reaches the wait set through DDS, and on
    # a loaded machine one took longer than the 1 ms grace (the deferred job ran before
    # 'c' in CI), which costs the nodes nothing (the estimator runs its deferred odometry
    # before the next estimate anyway) but makes the order a race. A 20 ms grace, within
    # the timer's 50 ms period (the executor must find 20 ms with nothing to do).
    executor.IDLE_GRACE = 0.02
    executor.add_node(first)
    executor.add_node(second)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        # Every hop matched first (on a loaded machine a publisher of the chain could
        # still be unmatched when its hop ran, and the chain stopped there).
        deadline = time.monotonic() + 5.0
        while min(p.get_subscription_count() for p in (out_a, out_b, out_c)) < 1 and \
                time.monotonic() < deadline:
            time.sleep(0.01)
        out_a.publish(Empty())
        deadline = time.monotonic() + 5.0
        while 'deferred' not in order and time.monotonic() < deadline:
            time.sleep(0.01)
        assert order == ['a', 'b', 'c', 'deferred']
        deadline = time.monotonic() + 5.0
        while not ticks and time.monotonic() < deadline:
            time.sleep(0.01)
        assert ticks
        client_context = Context()
        rclpy.init(context=client_context)
        try:
            client_node = rclpy.create_node('client', context=client_context)
            from rclpy.executors import SingleThreadedExecutor
            from rclpy.parameter_client import AsyncParameterClient
            client_executor = SingleThreadedExecutor(context=client_context)
            client_executor.add_node(client_node)
            client = AsyncParameterClient(client_node, 'second')
            assert spin_until(client_executor, client.services_are_ready, 5.0)
            future = client.set_parameters([Parameter('gain', value=2.5)])
            assert spin_until(client_executor, future.done, 5.0)
            assert future.result().results[0].successful
            assert second.get_parameter('gain').value == 2.5
        finally:
            rclpy.try_shutdown(context=client_context)
    finally:
        executor.shutdown()
        thread.join(5.0)
        first.destroy_node()
        second.destroy_node()


def _matched(*publishers) -> bool:
    deadline = time.monotonic() + 5.0
    while min(p.get_subscription_count() for p in publishers) < 1:
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def test_suite_executor_hands_messages_on_without_a_wait(context):
    """Three messages from outside the executor's nodes, each starting a chain of two more
    hops between them: one wait finds the first; the other two and every hop (in their
    subscriptions once publish returns) are served right after its callback, not by
    further waits."""
    source = SuiteNode('hand_on_source', context=context)    # not in the executor
    first = SuiteNode('hand_on_first', context=context)
    second = SuiteNode('hand_on_second', context=context)
    out_a = source.create_publisher(Empty, 'hand_a', QOS)
    out_b = second.create_publisher(Empty, 'hand_b', QOS)
    out_c = first.create_publisher(Empty, 'hand_c', QOS)
    order = []
    second.create_subscription(Empty, 'hand_a', lambda _: (order.append('a'),
                                                           out_b.publish(Empty())), QOS)
    first.create_subscription(Empty, 'hand_b', lambda _: (order.append('b'),
                                                          out_c.publish(Empty())), QOS)
    second.create_subscription(Empty, 'hand_c', lambda _: order.append('c'), QOS)
    executor = SuiteExecutor(context=context)
    executor.add_node(first)
    executor.add_node(second)
    handlers = []
    wait = executor.wait_for_ready_callbacks

    def counted(*args, **kwargs):
        handlers.append(wait(*args, **kwargs))
        return handlers[-1]

    executor.wait_for_ready_callbacks = counted
    try:
        assert _matched(out_a, out_b, out_c)
        for _ in range(3):
            out_a.publish(Empty())
        deadline = time.monotonic() + 5.0
        executor.spin(until=lambda: order.count('c') == 3 or time.monotonic() > deadline)
        assert sorted(order) == ['a'] * 3 + ['b'] * 3 + ['c'] * 3
        assert len(handlers) == 1     # the wait that found the first 'a'; the rest handed on
    finally:
        executor.shutdown()
        for node in (source, first, second):
            node.destroy_node()


def test_hand_on_serves_at_most_its_limit(context):
    node = SuiteNode('hand_on_limit', context=context)
    out = node.create_publisher(Empty, 'hand_limit', QOS)
    got = []
    subscription = node.create_subscription(Empty, 'hand_limit', got.append, QOS)
    try:
        assert _matched(out)
        for _ in range(3):
            out.publish(Empty())
        assert hand_on([subscription], 2) == 2 and len(got) == 2
        assert hand_on([subscription], 2) == 1 and len(got) == 3
        assert hand_on([subscription], 2) == 0
    finally:
        node.destroy_node()
