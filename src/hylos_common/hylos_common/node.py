"""The node base class, the executor and the process ``main`` of every Hylos executable
(the Jazzy demo_nodes_py idiom, docs/design.md "Pipeline")."""

import ctypes
import faulthandler
import inspect
import signal
import sys
from collections import deque
from collections.abc import Callable

import rclpy
from rclpy.clock import JumpThreshold
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import InvalidHandle
from rclpy.executors import (
    ExternalShutdownException,
    ShutdownException,
    SingleThreadedExecutor,
    TimeoutException,
)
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
    the :class:`SuiteExecutor` has nothing else to do.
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
        if isinstance(self.executor, SuiteExecutor):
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


class SuiteExecutor(SingleThreadedExecutor):
    """rclpy's SingleThreadedExecutor whose :meth:`spin` runs the nodes' deferred work
    (:meth:`SuiteNode.defer`) when a short wait finds nothing ready, so that with the four
    nodes in one process the whole control chain runs before the odometry. Every entity
    (guard conditions, waitables, callback groups, coroutines) is served as rclpy serves it
    (``wait_for_ready_callbacks``), and one more thing: after each callback the nodes'
    subscriptions are served at once with what they hold (:func:`hand_on`), without a new
    wait. A message that a node of this executor publishes to another one is there as soon
    as ``publish`` returns (Fast DDS delivers within a process inside the call), and the
    rest of a step's sensors has often come meanwhile; each wait rebuilds the wait set of
    every entity and wraps each message in a task (docs/performance.md, "hand-on").
    """

    # The blocking wait wakes up this often so that a stop request (SIGINT) is seen
    # without a message: Python runs signal handlers only between rclpy's C calls.
    WAKE_PERIOD = 0.1
    # Deferred work runs once nothing has come for this long (s): the rest of a burst from
    # another process (the sensors of a step) may still be on its way.
    IDLE_GRACE = 0.001
    # Messages served at most after one callback before the executor waits again (a step
    # hands on a dozen; a 1 kHz teleop burst or nodes feeding each other in a loop must not
    # starve the timers and services).
    HAND_ON_LIMIT = 100

    def spin(self, until: Callable[[], bool] | None = None) -> None:
        """Spin until shut down, or until ``until()`` (checked at least every
        WAKE_PERIOD)."""
        # The subscriptions to hand on are listed again when the executor's nodes change;
        # one a node creates later is served by the wait alone.
        nodes, subscriptions = None, []
        while self.context.ok() and not (until and until()):
            if (current := self.get_nodes()) != nodes:
                nodes, subscriptions = current, served_subscriptions(current)
            idle = [node for node in nodes if getattr(node, 'has_deferred_work', False)]
            try:
                handler, _, _ = self.wait_for_ready_callbacks(
                    timeout_sec=self.IDLE_GRACE if idle else self.WAKE_PERIOD)
            except TimeoutException:
                for node in idle:
                    node.run_deferred()
                continue
            except ShutdownException:
                return
            handler()
            if handler.exception() is not None:
                raise handler.exception()
            if subscriptions:
                hand_on(subscriptions, self.HAND_ON_LIMIT)


def served_subscriptions(nodes) -> list:
    """The subscriptions of ``nodes`` that :func:`hand_on` serves: all but those with a
    coroutine callback (rclpy's tasks run those)."""
    return [subscription for node in nodes for subscription in node.subscriptions
            if not inspect.iscoroutinefunction(subscription.callback)]


def hand_on(subscriptions, limit: int) -> int:
    """Take and serve what ``subscriptions`` hold now, in turn, until none holds anything
    or ``limit`` messages were served; how many were. rclpy's own take (the executor's
    ``_take_subscription``): the message, with its info for a callback that asks for it."""
    served = 0
    while served < limit:
        before = served
        for subscription in subscriptions:
            try:
                with subscription.handle:
                    taken = subscription.handle.take_message(subscription.msg_type,
                                                             subscription.raw)
            except InvalidHandle:    # destroyed since: the executor's wait no longer has it
                continue
            if taken is None:
                continue
            if subscription._callback_type is Subscription.CallbackType.MessageOnly:
                subscription.callback(taken[0])
            else:
                subscription.callback(*taken)
            served += 1
        if served == before:
            break
    return served


def make_executor(context=None) -> SuiteExecutor:
    """A :class:`SuiteExecutor`. rclpy's experimental EventsExecutor dispatches messages
    faster, but in this rclpy it neither serves the parameter services (run-time mode and
    gain changes) nor lets SIGINT through, so it is not used."""
    return SuiteExecutor(context=context)


# Wall seconds the teardown after the spin may take (measured: at most 0.9 s at a load of
# 13 on 2 cores); under `ros2 launch`'s 5 s SIGTERM escalation.
TEARDOWN_TIMEOUT = 4.0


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


class _TeardownBound:
    """Ends the process with its exit code if the teardown after the spin (the nodes'
    goodbyes, destroying them, shutting rclpy down) is still running after ``seconds``
    (docs/safety.md, Signals): once in about a thousand SIGINTs on a loaded machine, a
    process stayed inside the middleware's teardown for over 15 s after its zero command.
    Those calls hold the GIL, so no Python thread could end it: a POSIX timer calls
    ``_exit`` from a thread of libc's, and faulthandler first writes every thread's stack
    to stderr, to say where it stood. Where the C library has no ``timer_create`` (not
    Linux), there is no bound."""

    _SIGEV_THREAD = 2
    _CLOCK_MONOTONIC = 1

    class _SigEvent(ctypes.Structure):
        _fields_ = [('value', ctypes.c_void_p), ('signo', ctypes.c_int),
                    ('notify', ctypes.c_int), ('function', ctypes.c_void_p),
                    ('attributes', ctypes.c_void_p), ('pad', ctypes.c_int * 8)]

    class _TimerSpec(ctypes.Structure):
        _fields_ = [('interval', ctypes.c_long * 2), ('value', ctypes.c_long * 2)]

    def __init__(self, seconds: float, code: int):
        self._timer = None
        try:
            libc = ctypes.CDLL(None)
            event = self._SigEvent(value=code, notify=self._SIGEV_THREAD,
                                   function=ctypes.cast(libc._exit, ctypes.c_void_p).value)
            timer = ctypes.c_void_p()
            if libc.timer_create(self._CLOCK_MONOTONIC, ctypes.byref(event),
                                 ctypes.byref(timer)) != 0:
                return
            whole = int(seconds)
            spec = self._TimerSpec(value=(whole, int((seconds - whole) * 1e9)))
            if libc.timer_settime(timer, 0, ctypes.byref(spec), None) != 0:
                libc.timer_delete(timer)
                return
            self._libc, self._timer = libc, timer
            faulthandler.dump_traceback_later(0.9 * seconds)
        except (AttributeError, OSError):
            self._timer = None

    def cancel(self) -> None:
        if self._timer is not None:
            faulthandler.cancel_dump_traceback_later()
            self._libc.timer_delete(self._timer)
            self._timer = None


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
        # An exception on its way out must not end as exit code 0.
        bound = _TeardownBound(TEARDOWN_TIMEOUT, 1 if sys.exc_info()[1] else code)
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
        bound.cancel()
    return code
