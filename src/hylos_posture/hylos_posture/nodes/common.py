"""What the four control nodes share beyond :mod:`hylos_common`: the contact-plane
orientation, the checks of the posture, contact-plane and contact-force inputs, the
window that keeps a future stamp from being adopted as the newest, and the report of
inputs gone silent."""

import math
from collections.abc import Callable

import numpy as np
from hylos_common.diagnostics import WARN, Diagnostics
from hylos_common.messages import stamp_ns
from hylos_common.stamp_join import StampedBuffer

from hylos_posture.model.plausibility import InputBounds

# ns: a stamp further ahead of the node's clock is not believed (docs/design.md, Pipeline
# and time, "Time faults"). Wide enough for the clock to lag the sensors of its own step.
FUTURE_WINDOW = 1_000_000_000


class StampWindow:
    """Rejects stamps more than FUTURE_WINDOW ahead of the node's clock: adopted as "the
    newest", one such stamp would make every later, correct message out of order."""

    def __init__(self, node, diagnostics: Diagnostics):
        self._clock = node.get_clock()
        self._diagnostics = diagnostics

    def ahead(self, stamp: int, topic: str) -> bool:
        now = self._clock.now().nanoseconds
        if stamp - now <= FUTURE_WINDOW:
            return False
        self._diagnostics.reject('future_stamp', f'{topic} stamped {stamp * 1e-9:.3f} s, '
                                 f'clock at {now * 1e-9:.3f} s')
        return True


# ns of node clock: an input silent for longer is reported (diagnostics ``inputs``); 50
# control steps, half the report period.
INPUT_TIMEOUT = 500_000_000


class SilentInputs:
    """Diagnostics ``inputs``: WARN while an input topic has been silent for more than
    INPUT_TIMEOUT of node clock, or never heard since the first report after start or a
    clock reset (docs/safety.md, "Silent inputs"). ``newest()`` maps each watched topic to
    the stamp (ns) of its newest message taken, or None. Checked before each report, so
    it costs nothing per message; a lock-step clock stands still while the pipeline waits,
    so only a running clock counts."""

    def __init__(self, node, diagnostics: Diagnostics,
                 newest: Callable[[], dict[str, int | None]]):
        self._clock = node.get_clock()
        self._diagnostics = diagnostics
        self._newest = newest
        self._since = None
        diagnostics.on_report(self.check)

    def restart(self) -> None:
        """The clock went back: "never heard" counts from the next report."""
        self._since = None

    def check(self) -> None:
        now = self._clock.now().nanoseconds
        if self._since is None:
            self._since = now
        silent = [f'{topic} ({"never" if stamp is None else f"{(now - stamp) * 1e-9:.1f} s"})'
                  for topic, stamp in self._newest().items()
                  if now - (self._since if stamp is None else stamp) > INPUT_TIMEOUT]
        self._diagnostics.condition('inputs', WARN if silent else None,
                                    f'silent: {", ".join(silent)}')


def plane_quaternion(normal: np.ndarray) -> np.ndarray:
    """(x, y, z, w) of the smallest rotation taking z onto ``normal`` (the contact_plane
    orientation: its z axis is the plane normal)."""
    nx, ny, nz = (float(v) for v in normal)
    w = 1.0 + nz
    # Python floats: numpy on a 4-vector costs more than the arithmetic, every cycle.
    norm = math.sqrt(ny * ny + nx * nx + w * w)
    if norm < 1e-9:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.array([-ny / norm, nx / norm, 0.0, w / norm])


def plane_normal_from_quaternion(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Third column of the rotation of (x, y, z, w): the contact plane normal."""
    return np.array([2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)])


def store_contact_plane(buffer: StampedBuffer, msg, diagnostics: Diagnostics) -> bool:
    """Put the unit normal of a ``contact_plane`` PoseStamped in ``buffer`` by stamp; False
    (and a rejection in diagnostics) when its orientation is not a unit quaternion or it
    is out of order."""
    o = msg.pose.orientation
    normal = plane_normal_from_quaternion(o.x, o.y, o.z, o.w)
    norm = float(np.linalg.norm(normal))
    if not np.isfinite(normal).all() or abs(norm - 1.0) > 1e-3:
        diagnostics.reject('bad_contact_plane', 'orientation not a unit quaternion')
        return False
    if not buffer.add(stamp_ns(msg.header.stamp), normal / norm):
        diagnostics.reject('out_of_order', 'contact_plane stamp')
        return False
    return True


def store_contact_force(buffer: StampedBuffer, leg: str, msg, diagnostics: Diagnostics,
                        bounds: InputBounds) -> bool:
    """Put the force of a ``contact_forces/<leg>`` WrenchStamped in ``buffer`` by stamp;
    False (and a rejection in diagnostics) when it is non-finite, implausible or out of
    order."""
    f = msg.wrench.force
    force = np.array([f.x, f.y, f.z])
    if not np.isfinite(force).all():
        diagnostics.reject('bad_contact_force', f'{leg}: non-finite')
        return False
    if (reason := bounds.force(force)) is not None:
        diagnostics.reject('implausible_contact_force', f'{leg}: {reason}')
        return False
    if not buffer.add(stamp_ns(msg.header.stamp), force):
        diagnostics.reject('out_of_order', f'contact_forces/{leg} stamp')
        return False
    return True


def read_posture(msg, index, bounds: InputBounds, diagnostics: Diagnostics, name: str,
                 need_velocity: bool = False):
    """(posture, rate) of a JointState over POSTURE_NAMES (``posture``, ``posture_rate``,
    ``posture_setpoint``) read through ``index``, or None: rejected as ``bad_<name>`` when
    unreadable, as ``implausible_<name>`` outside ``bounds`` (docs/safety.md, "Bad
    input")."""
    try:
        posture, rate = index.read(msg, need_velocity=need_velocity)
    except ValueError as error:
        diagnostics.reject(f'bad_{name}', str(error))
        return None
    if (reason := bounds.posture(posture)) is not None:
        diagnostics.reject(f'implausible_{name}', reason)
        return None
    return posture, rate
