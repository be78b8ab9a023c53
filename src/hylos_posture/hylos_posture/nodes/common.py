"""What the four control nodes share: QoS, stamps, parameters, diagnostics, message I/O.

The nodes are thin adapters (DESIGN.md section 2): this module keeps the per-message work
small (cached name look-ups, preallocated messages, no parameter reads in callbacks) so
that the lock-step pipeline of section 5 stays well inside one control period.
"""

import array
import math
import signal
import time
from collections import deque
from collections.abc import Callable, Mapping
from contextlib import ExitStack

import numpy as np
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from sensor_msgs.msg import JointState

from hylos_posture.model.geometry import Geometry, default_config_path

# DESIGN.md section 4: reliable, keep-last 10, volatile on every suite topic.
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                 reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)


def stamp_ns(stamp) -> int:
    """A builtin_interfaces/Time as integer nanoseconds (exact, no float rounding)."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def set_stamp(stamp, ns: int) -> None:
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def float_array(values) -> array.array:
    """An array.array('d'): the form rclpy's sequence<double> setters accept without a copy
    loop."""
    out = array.array('d')
    out.frombytes(np.ascontiguousarray(values, dtype=float).tobytes())
    return out


def all_finite(*arrays) -> bool:
    return all(bool(np.isfinite(a).all()) for a in arrays)


def plane_quaternion(normal: np.ndarray) -> np.ndarray:
    """(x, y, z, w) of the smallest rotation taking z onto ``normal`` (the contact_plane
    orientation: its z axis is the plane normal)."""
    q = np.array([-normal[1], normal[0], 0.0, 1.0 + normal[2]])
    norm = np.linalg.norm(q)
    return np.array([1.0, 0.0, 0.0, 0.0]) if norm < 1e-9 else q / norm


def plane_normal_from_quaternion(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Third column of the rotation of (x, y, z, w): the contact plane normal."""
    return np.array([2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)])


class StampedBuffer:
    """The last few messages of one topic, ordered by stamp (the lock-step joins of
    DESIGN.md section 5 look inputs up by stamp, never by arrival order)."""

    def __init__(self, size: int = 8):
        self._items = deque(maxlen=size)

    def __len__(self) -> int:
        return len(self._items)

    def clear(self) -> None:
        self._items.clear()

    @property
    def newest_stamp(self) -> int | None:
        return self._items[-1][0] if self._items else None

    def add(self, stamp: int, value) -> bool:
        """Append; a repeat of the newest stamp is ignored (lock-step republishing), an
        older stamp returns False and is not stored."""
        if self._items and stamp <= self._items[-1][0]:
            return stamp == self._items[-1][0]
        self._items.append((stamp, value))
        return True

    def find(self, stamp: int, tolerance: int = 0):
        """The newest value whose stamp is within ``tolerance`` ns of ``stamp``, or None."""
        for item_stamp, value in reversed(self._items):
            if abs(item_stamp - stamp) <= tolerance:
                return value
            if item_stamp < stamp - tolerance:
                return None
        return None

    def newest_before(self, stamp: int):
        """(stamp, value) of the newest entry strictly older than ``stamp``, or None."""
        for item in reversed(self._items):
            if item[0] < stamp:
                return item
        return None


class JointIndex:
    """Maps a JointState's name list onto a fixed name order, caching the last layout."""

    def __init__(self, names):
        self.names = tuple(names)
        self._lookup = {name: i for i, name in enumerate(self.names)}
        self._layout = None
        self._index = None

    def index(self, names) -> np.ndarray:
        """Positions in the message of ``self.names``; ValueError naming missing joints."""
        if names != self._layout:
            positions = {name: i for i, name in enumerate(names)}
            if len(positions) != len(names):
                raise ValueError('duplicate joint names')
            missing = [name for name in self.names if name not in positions]
            if missing:
                raise ValueError(f'missing joints: {", ".join(missing)}')
            self._index = np.array([positions[name] for name in self.names], dtype=np.intp)
            self._layout = list(names)
        return self._index

    def read(self, msg, need_velocity: bool = True):
        """(position, velocity) in ``self.names`` order from a JointState; ValueError if
        fields are missing, of wrong length or not finite. velocity is None if not needed
        and absent."""
        index = self.index(msg.name)
        count = len(msg.name)
        if len(msg.position) != count:
            raise ValueError(f'{len(msg.position)} positions for {count} names')
        position = np.asarray(msg.position, dtype=float)[index]
        velocity = None
        if need_velocity or len(msg.velocity):
            if len(msg.velocity) != count:
                raise ValueError(f'{len(msg.velocity)} velocities for {count} names')
            velocity = np.asarray(msg.velocity, dtype=float)[index]
            if not np.isfinite(velocity).all():
                raise ValueError('non-finite velocity')
        if not np.isfinite(position).all():
            raise ValueError('non-finite position')
        return position, velocity


class JointStateWriter:
    """A preallocated JointState with fixed names: each publish writes only numbers."""

    def __init__(self, names, frame_id: str = '', velocity: bool = True, position: bool = True):
        self.msg = JointState()
        self.msg.header.frame_id = frame_id
        self.msg.name = list(names)
        count = len(names)
        self.position = self.velocity = None
        # The setters may copy: take the numpy views on the arrays the message holds.
        if position:
            self.msg.position = array.array('d', [0.0] * count)
            self.position = np.frombuffer(self.msg.position, dtype=float)
        if velocity:
            self.msg.velocity = array.array('d', [0.0] * count)
            self.velocity = np.frombuffer(self.msg.velocity, dtype=float)

    def stamped(self, stamp) -> JointState:
        """The message with ``stamp`` (a builtin_interfaces/Time, reused as is)."""
        self.msg.header.stamp = stamp
        return self.msg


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


def answered_before(stamp: int, last: int | None, republish: Callable[[], None],
                    diagnostics: 'Diagnostics', topic: str) -> bool:
    """Whether ``stamp`` (ns) was answered already. A repeat of the last answered stamp
    (the lock-step bridge republishing t_0 while it holds) gets the same answer again
    through ``republish``; an older stamp is rejected as out of order."""
    if last is None or stamp > last:
        return False
    if stamp == last:
        republish()
    else:
        diagnostics.reject('out_of_order', f'{topic} stamp {stamp} ns')
    return True


def store_contact_force(buffer: 'StampedBuffer', leg: str, msg, diagnostics: 'Diagnostics'
                        ) -> bool:
    """Put the force of a ``contact_forces/<leg>`` WrenchStamped in ``buffer`` by stamp;
    False (and a rejection in diagnostics) when it is non-finite or out of order."""
    f = msg.wrench.force
    force = np.array([f.x, f.y, f.z])
    if not np.isfinite(force).all():
        diagnostics.reject('bad_contact_force', f'{leg}: non-finite')
        return False
    if not buffer.add(stamp_ns(msg.header.stamp), force):
        diagnostics.reject('out_of_order', f'contact_forces/{leg} stamp')
        return False
    return True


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

    def spin(self) -> None:
        while self._context.ok() and not self._is_shutdown:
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


# ---------------------------------------------------------------------------------------
# Parameters


def descriptor(description: str, *, low=None, high=None, read_only: bool = False,
               integer: bool = False, constraints: str = '') -> ParameterDescriptor:
    desc = ParameterDescriptor(description=description, read_only=read_only,
                               additional_constraints=constraints)
    if low is not None and high is not None:
        if integer:
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=0)]
        else:
            desc.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                            to_value=float(high), step=0.0)]
    return desc


def _flatten(mapping: Mapping, prefix: str = '') -> dict:
    flat = {}
    for key, value in mapping.items():
        if isinstance(value, Mapping):
            flat.update(_flatten(value, f'{prefix}{key}.'))
        else:
            flat[f'{prefix}{key}'] = value
    return flat


def _shared_defaults() -> dict:
    with open(default_config_path(), encoding='utf-8') as stream:
        return _flatten(yaml.safe_load(stream)['/**']['ros__parameters'])


def declare_geometry(node) -> Geometry:
    """Declare the shared ``/**`` robot description of hylos.yaml read-only and freeze it.

    Every node receives the same parameter file; defaults come from the installed
    hylos.yaml, so a node started without --params-file still gets the real robot.
    """
    values = {}
    for name, default in _shared_defaults().items():
        if isinstance(default, list):
            default = [float(v) for v in default]
        elif isinstance(default, int | float) and not isinstance(default, bool):
            default = float(default)
        else:
            continue
        desc = descriptor(f'robot description from hylos.yaml /** ({name}); read-only',
                          read_only=True)
        if node.has_parameter(name):
            values[name] = node.get_parameter(name).value
        else:
            values[name] = node.declare_parameter(name, default, desc).value
    return Geometry.from_parameters(values)


class ParameterTable:
    """Declared node parameters with validators; updates are all-or-nothing.

    ``add(name, default, description, validate=None, low=, high=)``: ``validate(value)``
    returns an error string or None. ``apply(values)`` is called with the full, validated
    mapping (name -> value) after every accepted change, so nodes cache plain Python /
    numpy values and never read parameters inside a message callback.
    """

    def __init__(self, node, apply: Callable[[dict], None]):
        self._node = node
        self._apply = apply
        self._validators = {}
        self.values = {}

    def add(self, name, default, description, validate=None, **range_):
        desc = descriptor(description, **range_)
        self._validators[name] = validate
        self.values[name] = self._node.declare_parameter(name, default, desc).value

    def start(self) -> None:
        problems = self.check(self.values)
        if problems:
            raise ValueError('invalid parameters: ' + '; '.join(problems))
        self._apply(dict(self.values))
        self._node.add_on_set_parameters_callback(self._on_set)

    def check(self, values: dict) -> list[str]:
        problems = []
        for name, value in values.items():
            validate = self._validators.get(name)
            if validate is not None:
                error = validate(value)
                if error:
                    problems.append(f'{name}: {error}')
        return problems

    def _on_set(self, parameters: list[Parameter]) -> SetParametersResult:
        candidate = dict(self.values)
        for parameter in parameters:
            if parameter.name in candidate:
                candidate[parameter.name] = parameter.value
        problems = self.check(candidate)
        if not problems:
            try:
                self._apply(dict(candidate))
            except ValueError as error:
                problems = [str(error)]
        if problems:
            reason = '; '.join(problems)
            self._node.get_logger().warning(f'parameter update refused: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        self.values = candidate
        return SetParametersResult(successful=True)


def finite_vector(length: int, *, positive: bool = False, nonnegative: bool = False):
    """Validator of a double array of a given length."""
    def validate(value):
        try:
            vector = np.array(value, dtype=float)
        except (TypeError, ValueError):
            return 'expected numbers'
        if vector.shape != (length,):
            return f'expected {length} values, got {vector.size}'
        if not np.isfinite(vector).all():
            return 'values must be finite'
        if positive and np.any(vector <= 0.0):
            return 'values must be positive'
        if nonnegative and np.any(vector < 0.0):
            return 'values must be non-negative'
        return None
    return validate


def one_of(*choices):
    def validate(value):
        return None if value in choices else f'expected one of {", ".join(choices)}'
    return validate


def finite_number(low=-math.inf, high=math.inf, *, open_low=False):
    def validate(value):
        try:
            number = float(value)
        except (TypeError, ValueError):
            return 'expected a number'
        if not math.isfinite(number):
            return 'must be finite'
        if number < low or (open_low and number <= low) or number > high:
            return f'must be in {"(" if open_low else "["}{low}, {high}]'
        return None
    return validate


# ---------------------------------------------------------------------------------------
# Diagnostics


class Diagnostics:
    """A node's health, published on ``diagnostics`` at 1 Hz (node clock: sim time when
    use_sim_time is set), plus throttled log lines for rejected input (DESIGN.md sec. 6).
    """

    def __init__(self, node, hardware_id: str = 'hylos', period: float = 1.0,
                 log_period: float = 2.0):
        self._node = node
        self._publisher = node.create_publisher(DiagnosticArray, 'diagnostics', QOS)
        self._name = f'{node.get_name()}'
        self._hardware_id = hardware_id
        self._log_period = log_period
        self._last_log = {}
        self.rejected = {}
        self.last_rejection = ''
        self._window_rejections = 0
        self._conditions = {}
        self.values = {}
        self._timer = node.create_timer(period, self.publish)

    def reject(self, reason: str, detail: str = '') -> None:
        """Count a rejected message; log at most once per log period per reason."""
        self.rejected[reason] = self.rejected.get(reason, 0) + 1
        self._window_rejections += 1
        self.last_rejection = f'{reason}: {detail}' if detail else reason
        now = time.monotonic()
        if now - self._last_log.get(reason, -math.inf) >= self._log_period:
            self._last_log[reason] = now
            self._node.get_logger().warning(
                f'rejected ({self.rejected[reason]} so far) {self.last_rejection}')

    def condition(self, key: str, level: int | None, message: str = '') -> None:
        """Set (level, message) of a named condition, or clear it with level None."""
        if level is None:
            self._conditions.pop(key, None)
        else:
            self._conditions[key] = (level, message)

    def status(self) -> DiagnosticStatus:
        level, messages = OK, []
        for key, (cond_level, message) in sorted(self._conditions.items()):
            level = max(level, cond_level)
            messages.append(message or key)
        if self._window_rejections:
            level = max(level, WARN)
            messages.append(f'{self._window_rejections} rejected input(s): '
                            f'{self.last_rejection}')
        status = DiagnosticStatus(level=level, name=self._name,
                                  hardware_id=self._hardware_id,
                                  message='; '.join(messages) if messages else 'ok')
        values = [KeyValue(key=f'rejected.{k}', value=str(v)) for k, v in self.rejected.items()]
        values += [KeyValue(key=k, value=str(v)) for k, v in self.values.items()]
        status.values = values
        return status

    def publish(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.status = [self.status()]
        self._publisher.publish(msg)
        self._window_rejections = 0


# ---------------------------------------------------------------------------------------
# Processes


def make_executor(context=None):
    """A :class:`LeanExecutor`. rclpy's experimental EventsExecutor dispatches messages
    even faster, but in this rclpy it neither serves the parameter services (run-time mode
    and gain changes) nor lets SIGINT through, so it is not used."""
    return LeanExecutor(context=context)


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def run_nodes(node_classes, args=None) -> None:
    """The Jazzy ``main()`` idiom for one or several nodes in one executor.

    rclpy's own signal handler would shut the context down before the nodes could say
    goodbye; the solver must publish a zero command on the way out (DESIGN.md sec. 6), so
    SIGINT and SIGTERM raise KeyboardInterrupt here and ``on_shutdown()`` runs while the
    context is still valid.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, _raise_interrupt)
    signal.signal(signal.SIGTERM, _raise_interrupt)
    nodes = []
    try:
        nodes = [cls() for cls in node_classes]
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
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
