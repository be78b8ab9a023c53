"""A node's health on ``diagnostics`` and throttled log lines for rejected input
(docs/design.md, "Safety")."""

import math
import time
from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from hylos_common.messages import QOS, set_stamp

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)


class Diagnostics:
    """A node's health, published on ``diagnostics`` at 1 Hz (node clock: sim time when
    use_sim_time is set), plus throttled log lines for rejected input (docs/design.md, Safety).
    """

    def __init__(self, node, hardware_id: str = 'hylos', period: float | None = 1.0,
                 log_period: float = 2.0, name: str | None = None):
        """``period`` (s of node clock) drives the reports; with None the owner calls
        :meth:`publish` with its own stamps (the sim bridge, which is the clock)."""
        self._node = node
        self._publisher = node.create_publisher(DiagnosticArray, 'diagnostics', QOS)
        self._name = name or node.get_name()
        self._hardware_id = hardware_id
        self._log_period = log_period
        self._last_log = {}
        self.rejected = {}
        self.last_rejection = ''
        self._window_rejections = 0
        self._conditions = {}
        self.events = {}            # key -> (count since start, count in this period, last)
        self.values = {}
        self._checks = []
        self._timer = None if period is None else node.create_timer(period, self.publish)

    def on_report(self, check: Callable[[], None]) -> None:
        """Run ``check`` before each report: conditions that depend on time passing rather
        than on a message (an input gone silent)."""
        self._checks.append(check)

    def warn(self, kind: str, text: str) -> None:
        """A WARN log line, at most once per log period per ``kind``."""
        now = time.monotonic()
        if now - self._last_log.get(kind, -math.inf) >= self._log_period:
            self._last_log[kind] = now
            self._node.get_logger().warning(text)

    def reject(self, reason: str, detail: str = '') -> None:
        """Count a rejected message; log at most once per log period per reason."""
        self.rejected[reason] = self.rejected.get(reason, 0) + 1
        self._window_rejections += 1
        self.last_rejection = f'{reason}: {detail}' if detail else reason
        self.warn(reason, f'rejected ({self.rejected[reason]} so far) {self.last_rejection}')

    def event(self, key: str, detail: str = '') -> None:
        """Count a fault that was handled (a failed solve, a clipped command, an odometry
        jump): WARN for the period it happened in, with counts since start and in that
        period in the values, so that none is lost between two reports."""
        total, window, _ = self.events.get(key, (0, 0, ''))
        self.events[key] = (total + 1, window + 1, detail)
        self.warn(key, f'{key} ({total + 1} so far): {detail}')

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
        for key, (_, window, detail) in sorted(self.events.items()):
            if window:
                level = max(level, WARN)
                messages.append(f'{window} {key} in this period: {detail}')
        if self._window_rejections:
            level = max(level, WARN)
            messages.append(f'{self._window_rejections} rejected input(s): '
                            f'{self.last_rejection}')
        status = DiagnosticStatus(level=level, name=self._name,
                                  hardware_id=self._hardware_id,
                                  message='; '.join(messages) if messages else 'ok')
        values = [KeyValue(key=f'rejected.{k}', value=str(v)) for k, v in self.rejected.items()]
        for key, (total, window, _) in self.events.items():
            values += [KeyValue(key=f'{key}.total', value=str(total)),
                       KeyValue(key=f'{key}.last_period', value=str(window))]
        values += [KeyValue(key=k, value=str(v)) for k, v in self.values.items()]
        status.values = values
        return status

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def publish(self, stamp: int | None = None) -> None:
        """Report now, stamped ``stamp`` (ns) or the node clock's now; the period's
        rejection and event counts start again."""
        for check in self._checks:
            check()
        msg = DiagnosticArray()
        if stamp is None:
            msg.header.stamp = self._node.get_clock().now().to_msg()
        else:
            set_stamp(msg.header.stamp, stamp)
        msg.status = [self.status()]
        self._publisher.publish(msg)
        self._window_rejections = 0
        self.events = {key: (total, 0, detail)
                       for key, (total, _, detail) in self.events.items()}
