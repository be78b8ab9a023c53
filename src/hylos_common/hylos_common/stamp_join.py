"""The lock-step join by stamp (docs/design.md, "Pipeline, time and lock-step"), without ROS.

A node that reacts to one topic (the trigger: the estimator's ``joint_states``, the
posture controller's ``posture``, the solver's ``posture_rate``) answers stamp t_k once the
other inputs stamped t_k are in, whatever order they arrive in. Inputs are looked up by
stamp, never by arrival order.
"""

from collections import deque
from collections.abc import Callable
from typing import Any


class StampedBuffer:
    """The last few messages of one topic, ordered by stamp (the lock-step joins of
    docs/design.md, Pipeline and time: look inputs up by stamp, never by arrival order)."""

    def __init__(self, size: int = 8):
        self._items = deque(maxlen=size)

    def __len__(self) -> int:
        return len(self._items)

    def clear(self) -> None:
        self._items.clear()

    def discard(self, stamp: int) -> None:
        """Remove the entry of ``stamp``, if any (a newer command replacing it)."""
        self._items = deque((item for item in self._items if item[0] != stamp),
                            maxlen=self._items.maxlen)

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


def answered_before(stamp: int, last: int | None, republish: Callable[[], None],
                    reject: Callable[[str, str], None], topic: str) -> bool:
    """Whether ``stamp`` (ns) was answered already (``last``: the last answered stamp). A
    repeat of the last answered stamp (the lock-step bridge republishing t_0 while it
    holds) gets the same answer again through ``republish``; an older stamp is rejected
    as out of order."""
    if last is None or stamp > last:
        return False
    if stamp == last:
        republish()
    else:
        reject('out_of_order', f'{topic} stamp {stamp} ns')
    return True


class StampJoin:
    """Trigger messages waiting, by stamp, for the other inputs of the same stamp.

    ``lookup(stamp)`` returns the joined inputs of ``stamp`` or None while one is missing.
    Complete stamps are answered oldest first; a pending stamp older than one answered is
    skipped (its inputs never came), and so is the oldest when more than ``size`` wait.
    Skips and out-of-order triggers go to ``reject(reason, detail)`` (a node's
    ``Diagnostics.reject``): reasons ``unpaired`` and ``out_of_order``.
    """

    def __init__(self, topic: str, lookup: Callable[[int], Any], reject: Callable[[str, str],
                 None], size: int = 8):
        self.topic = topic
        self.lookup = lookup
        self.reject = reject
        self.size = size
        self.last_answered = None   # stamp (ns) of the last answer, set by the node
        self.newest = None          # stamp (ns) of the newest trigger queued
        self._pending = {}

    def __bool__(self) -> bool:
        return bool(self._pending)

    def add(self, stamp: int, item, republish: Callable[[], None]) -> bool:
        """Queue a trigger; False when ``stamp`` was answered before (see
        :func:`answered_before`)."""
        if answered_before(stamp, self.last_answered, republish, self.reject, self.topic):
            return False
        self._pending[stamp] = item
        self.newest = stamp if self.newest is None else max(self.newest, stamp)
        if len(self._pending) > self.size:
            oldest = min(self._pending)
            del self._pending[oldest]
            self.reject('unpaired', f'{self.topic} {oldest} ns: its inputs never came')
        return True

    def reset(self) -> None:
        """Forget the pending triggers, the newest and the last answer (the clock went
        back)."""
        self._pending.clear()
        self.last_answered = self.newest = None

    def first_ready(self) -> tuple[int, Any, Any] | None:
        """(stamp, trigger item, inputs) of the oldest pending stamp whose inputs are in,
        still pending; None if there is none."""
        for stamp in sorted(self._pending):
            inputs = self.lookup(stamp)
            if inputs is not None:
                return stamp, self._pending[stamp], inputs
        return None

    def take(self, stamp: int):
        """Remove and return the trigger item of ``stamp``; older pending stamps are
        skipped."""
        item = self._pending.pop(stamp)
        for older in [s for s in self._pending if s < stamp]:
            del self._pending[older]
            self.reject('unpaired', f'{self.topic} {older} ns skipped')
        return item

    def pop_ready(self) -> tuple[int, Any, Any] | None:
        """:meth:`first_ready`, taken."""
        ready = self.first_ready()
        if ready is not None:
            self.take(ready[0])
        return ready
