"""The node base class, the executor and the process ``main`` of every Hylos executable
(the Jazzy demo_nodes_py idiom, docs/design.md "Pipeline")."""

import signal
import sys
from collections import deque
from collections.abc import Callable
from contextlib import ExitStack

import rclpy
from rclpy.clock import JumpThreshold
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription

from hylos_common.cli import print_usage, wants_help


class SuiteNode(Node):
    """A Node built for a short critical path.

    Its publishers and subscriptions go without rclpy's default QoS event handlers
    (incompatible QoS / type warnings) and it has no type-description service: each such
    entity is re-added to the executor's wait set on every wake-up, which costs more than
    our callbacks. :meth:`defer` runs work that nobody downstream waits for (odometry) when
    the :class:`LeanExecutor` has nothing else to do.
    """

    def __init__(self, node_name: str, **kwargs):
        overrides = list(kwargs.pop('parameter_overrides', None) or [])
        if not any(p.name == 'start_type_description_service' for p in overrides):
            overrides.append(Parameter('start_type_description_service', value=False))
        super().__init__(node_name, parameter_overrides=overrides, **kwargs)
        self._deferred = deque()
        self._jump_handles = []

    def on_clock_reset(self, reset: Callable[[], None]) -> None:
        """Call ``reset`` after the node's clock jumps backwards (a simulator or a bag
        restarted; docs/design.md, Pipeline and time, "Time faults"): stamps start again
        below the ones buffered, so every time-dependent state must start again too. rclpy
        calls it from the clock's update, in the executor's thread."""
        def on_jump(_jump) -> None:
            self.get_logger().warning('the clock jumped backwards: time-dependent state '
                                      'reset')
            reset()
        threshold = JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                                  on_clock_change=False)
        self._jump_handles.append(self.get_clock().create_jump_callback(
            threshold, post_callback=on_jump))

    def create_publisher(self, *args, **kwargs):
        kwargs.setdefault('event_callbacks', PublisherEventCallbacks(use_default_callbacks=False))
        return super().create_publisher(*args, **kwargs)

    def create_subscription(self, *args, **kwargs):
        kwargs.setdefault('event_callbacks',
                          SubscriptionEventCallbacks(use_default_callbacks=False))
        return super().create_subscription(*args, **kwargs)

    def defer(self, job: Callable[[], None]) -> None:
        """Run ``job`` once the executor is idle (at once under any other executor)."""
        if isinstance(self.executor, LeanExecutor):
            self._deferred.append(job)
        else:
            job()

    @property
    def has_deferred_work(self) -> bool:
        return bool(self._deferred)

    def run_deferred(self) -> None:
        """Run the deferred jobs now, in order (before anything that depends on them)."""
        while self._deferred:
            self._deferred.popleft()()


class LeanExecutor(SingleThreadedExecutor):
    """A single-threaded executor with less work per message than rclpy's.

    rclpy's executors rebuild the wait set from every entity (entering each handle) on each
    wake-up, wrap every callback in a Task and coroutine, and trigger their own guard
    condition twice per callback, which costs an extra empty wake-up: with the suite's
    small callbacks that overhead was most of the pipeline latency. This executor keeps one
    wait set (rebuilt only when the entities change), calls subscription, timer, service and
    client callbacks directly, and runs the nodes' deferred work (:meth:`SuiteNode.defer`)
    only when a zero-time wait finds nothing ready, so that with the four nodes in one
    process the whole control chain runs before the odometry. Nodes with waitables (actions,
    QoS event handlers) fall back to rclpy's SingleThreadedExecutor behaviour.
    """

    # The blocking wait wakes up this often so that SIGINT is seen without a message.
    WAKE_PERIOD = 0.1

    def __init__(self, *, context=None):
        super().__init__(context=context)
        self._wait_key = None
        self._wait_set = None

    def spin(self, until: Callable[[], bool] | None = None) -> None:
        """Spin until shut down, or until ``until()`` (checked at least every
        WAKE_PERIOD)."""
        while self._context.ok() and not self._is_shutdown and not (until and until()):
            idle = [node for node in self.get_nodes()
                    if getattr(node, 'has_deferred_work', False)]
            if not self.spin_round(0.0 if idle else self.WAKE_PERIOD) and idle:
                for node in idle:
                    node.run_deferred()

    def spin_once(self, timeout_sec: float | None = None) -> None:
        self.spin_round(timeout_sec)

    def spin_round(self, timeout_sec: float | None) -> bool:
        """Wait once (``timeout_sec``; None blocks) and run everything ready; True if any
        callback ran."""
        nodes = self.get_nodes()
        if any(True for node in nodes for _ in node.waitables):
            super().spin_once(timeout_sec)
            return True
        with ExitStack() as held:
            # shutdown() may destroy the executor's guard conditions from another thread:
            # hold them (and the context) for the wait, as rclpy does. Node entities must,
            # as with any executor, not be destroyed while the executor spins.
            try:
                held.enter_context(self._context.handle)
                held.enter_context(self._guard.handle)
                held.enter_context(self._sigint_gc.handle)
            except (AttributeError, InvalidHandle):
                return False   # shut down
            return self._round(nodes, timeout_sec)

    def _round(self, nodes, timeout_sec: float | None) -> bool:
        subscriptions = [e for node in nodes for e in node.subscriptions]
        timers = [e for node in nodes for e in node.timers]
        clients = [e for node in nodes for e in node.clients]
        services = [e for node in nodes for e in node.services]
        guards = [e for node in nodes for e in node.guards] + [self._guard, self._sigint_gc]
        key = tuple(map(len, (subscriptions, timers, clients, services, guards)))
        if key != self._wait_key:
            self._wait_set = _rclpy.WaitSet(key[0], key[4], key[1], key[2], key[3], 0,
                                            self._context.handle)
            self._wait_key = key
        wait_set = self._wait_set
        wait_set.clear_entities()
        for entity in subscriptions:
            wait_set.add_subscription(entity.handle)
        for entity in timers:
            wait_set.add_timer(entity.handle)
        for entity in clients:
            wait_set.add_client(entity.handle)
        for entity in services:
            wait_set.add_service(entity.handle)
        for entity in guards:
            wait_set.add_guard_condition(entity.handle)
        wait_set.wait(-1 if timeout_sec is None else int(timeout_sec * 1e9))
        if self._is_shutdown:
            return False
        if not self._context.ok():
            raise ExternalShutdownException()
        worked = False
        ready = wait_set.get_ready_entities('timer')
        for timer in timers:
            if timer.handle.pointer in ready and timer.handle.is_timer_ready():
                timer.handle.call_timer()
                timer.callback()
                worked = True
        ready = wait_set.get_ready_entities('subscription')
        for sub in subscriptions:
            if sub.handle.pointer in ready:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
                if taken is not None:
                    if sub._callback_type is Subscription.CallbackType.MessageOnly:
                        sub.callback(taken[0])
                    else:
                        sub.callback(*taken)
                    worked = True
        ready = wait_set.get_ready_entities('service')
        for service in services:
            if service.handle.pointer in ready:
                request, header = service.handle.service_take_request(service.srv_type.Request)
                if header is not None:
                    service.send_response(
                        service.callback(request, service.srv_type.Response()), header)
                    worked = True
        ready = wait_set.get_ready_entities('client')
        for client in clients:
            if client.handle.pointer in ready:
                header, response = client.handle.take_response(client.srv_type.Response)
                if header is not None:
                    try:
                        future = client.get_pending_request(header.request_id.sequence_number)
                    except KeyError:
                        continue  # cancelled
                    future._set_executor(self)
                    future.set_result(response)
                    worked = True
        return worked


def make_executor(context=None):
    """A :class:`LeanExecutor`. rclpy's experimental EventsExecutor dispatches messages
    even faster, but in this rclpy it neither serves the parameter services (run-time mode
    and gain changes) nor lets SIGINT through, so it is not used."""
    return LeanExecutor(context=context)


class _StopRequest:
    """The SIGINT / SIGTERM handler: it only notes the request, which the executor sees
    within its wake period. Raising KeyboardInterrupt from the handler instead lands at
    any bytecode, inside rclpy's calls too (``take_message``), and came out as a
    RuntimeError, exit code 1 and a traceback."""

    def __init__(self):
        self.signum = None

    def __call__(self, signum, frame) -> None:
        self.signum = signum

    def __bool__(self) -> bool:
        return self.signum is not None


def run_nodes(node_classes, args=None, description: str | None = None) -> int:
    """The Jazzy ``main()`` idiom for one or several nodes in one executor; the process
    exit code. ``--help`` prints ``description`` (default: the first node's module
    docstring) and starts nothing.

    rclpy's own signal handler would shut the context down before the nodes could say
    goodbye; the solver must publish a zero command on the way out (docs/design.md,
    Safety), so SIGINT and SIGTERM (once or several times) end the spin here,
    ``on_shutdown()`` runs while the context is still valid, and the exit code is 0.
    Invalid parameters at start give one fatal line and exit code 1.
    """
    if wants_help(None if args is None else args[1:]):
        print_usage(description or sys.modules[node_classes[0].__module__].__doc__)
        return 0
    stop = _StopRequest()
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    code = 0
    try:
        for cls in node_classes:
            if not stop:
                nodes.append(cls())
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        executor.spin(until=lambda: bool(stop))
    except ExternalShutdownException:
        pass
    except ValueError as error:
        if len(nodes) == len(node_classes):
            raise
        rclpy.logging.get_logger('run_nodes').fatal(f'bad parameters: {error}')
        code = 1
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        for node in nodes:
            on_shutdown = getattr(node, 'on_shutdown', None)
            if on_shutdown is not None and rclpy.ok():
                try:
                    on_shutdown()
                except Exception as error:  # noqa: BLE001 - best effort on the way out
                    node.get_logger().error(f'shutdown action failed: {error}')
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
