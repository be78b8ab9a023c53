"""Trajectory controller: the horizontal motion x_t = (x, y, theta) of the platform
(sec. 4.4, Fig. 14), published as ``cmd_vel``.

On each ``odom`` stamped t_k it samples the ``reference_path`` at t_k (pose stamps are
absolute stamp times; a path with all-zero stamps is timed at ``path_speed`` from its
arrival) and publishes ``cmd_vel`` and ``tracking_error`` stamped t_k:

- ``open_loop``: the paper's controller, the time derivative of the reference, turned into
  the yaw-aligned frame with the reference heading (it never reads odom, so it drifts
  like Fig. 18);
- ``closed_loop``: the same feed-forward plus feedback on the along-track, cross-track
  and heading errors of the omnidirectional base, which removes that drift.

Without a path it publishes the constant velocity of its parameters; after the last pose
it stops.

An odometry jump (a restarted estimator starts again from its initial pose) is not motion:
chasing it would drive the rover away. A pose farther from the previous one than the speed
limits allow (``odometry_jump``) stops the rover for that step, warns, and re-anchors the
remaining path to the new odometry (the rigid motion taking the last pose before the jump
onto the first one after it), so the path goes on from where the rover is.
"""

import bisect
import functools
import math
import sys
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import TwistStamped
from hylos_common.diagnostics import Diagnostics
from hylos_common.messages import QOS, JointStateWriter, stamp_ns
from hylos_common.node import SuiteNode, run_nodes
from hylos_common.parameter_spec import load_spec
from hylos_common.parameters import ParameterTable
from hylos_common.stamp_join import answered_before
from hylos_description.rotations import rpy_from_quaternion
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import JointState

from hylos_posture.nodes.common import SilentInputs, StampWindow

# Named values of ``tracking_error`` (sensor_msgs/JointState, position field).
ERROR_NAMES = ('along_track', 'cross_track', 'heading', 'distance', 'progress')


# An odometry step beyond what the speed limits allow in the elapsed stamp time by more
# than these (m, rad) is a jump. The elapsed time counts at most JUMP_MAX_GAP: after a gap
# the rover stood (the solver stops without posture_rate), it did not travel.
JUMP_DISTANCE = 0.1
JUMP_YAW = 0.3
JUMP_MAX_GAP = 0.05
# m: an odometric or path position beyond this is a broken estimator or a typo.
ODOM_BOUND = 1e6


def wrap_angle(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def odometry_jump(previous: np.ndarray, pose: np.ndarray, dt: float, max_linear: float,
                  max_yaw_rate: float) -> bool:
    """Whether going from ``previous`` to ``pose`` (x, y, yaw) in ``dt`` s of stamp time
    is faster than twice the speed limits, beyond JUMP_DISTANCE / JUMP_YAW."""
    dt = min(max(dt, 0.0), JUMP_MAX_GAP)
    step = math.hypot(pose[0] - previous[0], pose[1] - previous[1])
    turn = abs(wrap_angle(pose[2] - previous[2]))
    return (step > JUMP_DISTANCE + 2.0 * max_linear * dt
            or turn > JUMP_YAW + 2.0 * max_yaw_rate * dt)


def path_arrays(msg: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times (n,) s, xy (n, 2), yaw (n,)) of a nav_msgs/Path, in one pass over the
    poses (a 10^5-pose path in well under a second); ValueError on a non-finite value or a
    non-unit quaternion."""
    rows = np.array([(p.header.stamp.sec, p.header.stamp.nanosec, p.pose.position.x,
                      p.pose.position.y, p.pose.orientation.x, p.pose.orientation.y,
                      p.pose.orientation.z, p.pose.orientation.w) for p in msg.poses],
                    dtype=float).reshape(-1, 8)
    if not np.isfinite(rows).all():
        raise ValueError('non-finite pose')
    q = rows[:, 4:]
    norm = np.linalg.norm(q, axis=1)
    if np.any(np.abs(norm - 1.0) > 1e-3):
        raise ValueError(f'quaternion of pose {int(np.argmax(np.abs(norm - 1.0)))} is not '
                         'of unit norm')
    x, y, z, w = (q / norm[:, None]).T
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return rows[:, 0] + 1e-9 * rows[:, 1], rows[:, 2:4].copy(), yaw


@dataclass(frozen=True, eq=False)
class ReferencePath:
    """A timed reference x_t(t): times (n,) in seconds of stamp time, xy (n,2), yaw (n,)
    unwrapped so that interpolation turns the short way."""

    times: np.ndarray
    xy: np.ndarray
    yaw: np.ndarray

    @classmethod
    def make(cls, times, xy, yaw) -> 'ReferencePath':
        times = np.asarray(times, dtype=float)
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        yaw = np.unwrap(np.asarray(yaw, dtype=float))
        if times.ndim != 1 or len(times) == 0 or len(xy) != len(times) or len(yaw) != len(times):
            raise ValueError('a path needs matching times, positions and headings')
        if not (np.isfinite(times).all() and np.isfinite(xy).all() and np.isfinite(yaw).all()):
            raise ValueError('path values must be finite')
        if np.any(np.diff(times) <= 0.0):
            raise ValueError('pose stamps must increase strictly')
        return cls(times, xy, yaw)

    @classmethod
    def timed(cls, start: float, xy, yaw, speed: float, yaw_rate: float) -> 'ReferencePath':
        """Time an untimed path: each segment takes the longer of distance / speed and
        heading change / yaw_rate."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        yaw = np.unwrap(np.asarray(yaw, dtype=float))
        durations = np.maximum(np.linalg.norm(np.diff(xy, axis=0), axis=1) / speed,
                               np.abs(np.diff(yaw)) / yaw_rate)
        durations = np.maximum(durations, 1e-3)
        return cls.make(start + np.concatenate(([0.0], np.cumsum(durations))), xy, yaw)

    def moved(self, previous: np.ndarray, current: np.ndarray) -> 'ReferencePath':
        """This path under the rigid motion of the plane that takes the pose ``previous``
        (x, y, yaw) onto ``current``: the same timing, re-anchored."""
        turn = current[2] - previous[2]
        c, s = math.cos(turn), math.sin(turn)
        xy = (self.xy - previous[:2]) @ np.array([[c, s], [-s, c]]) + current[:2]
        return ReferencePath(self.times, xy, self.yaw + turn)

    def same_as(self, other: 'ReferencePath | None') -> bool:
        return (other is not None and other.times.shape == self.times.shape
                and np.array_equal(other.times, self.times)
                and np.array_equal(other.xy, self.xy) and np.array_equal(other.yaw, self.yaw))

    def sample(self, t: float):
        """(position (2,), yaw, velocity (2,), yaw_rate) of the reference at t; it holds the
        first pose before the start and the last one after the end."""
        x, y, yaw, vx, vy, yaw_rate = self.sample_floats(t)
        return np.array([x, y]), yaw, np.array([vx, vy]), yaw_rate

    def sample_floats(self, t: float) -> tuple[float, float, float, float, float, float]:
        """:meth:`sample` as (x, y, yaw, vx, vy, yaw_rate) floats: the controller samples
        once per odom, where numpy scalars cost several times the arithmetic."""
        times, xy, yaw = self._lists
        if t <= times[0] or len(times) == 1:
            return (*xy[0], yaw[0], 0.0, 0.0, 0.0)
        if t >= times[-1]:
            return (*xy[-1], yaw[-1], 0.0, 0.0, 0.0)
        j = bisect.bisect_right(times, t) - 1
        span = times[j + 1] - times[j]
        s = (t - times[j]) / span
        (x0, y0), (x1, y1) = xy[j], xy[j + 1]
        dx, dy, dyaw = x1 - x0, y1 - y0, yaw[j + 1] - yaw[j]
        return x0 + s * dx, y0 + s * dy, yaw[j] + s * dyaw, dx / span, dy / span, dyaw / span

    @property
    def span(self) -> tuple[float, float]:
        """(first, last) pose stamp time (s)."""
        times = self._lists[0]
        return times[0], times[-1]

    @functools.cached_property
    def _lists(self) -> tuple[list, list, list]:
        return self.times.tolist(), self.xy.tolist(), self.yaw.tolist()


@dataclass(frozen=True)
class TrajectoryCommand:
    """cmd_vel (vx, vy in the yaw-aligned frame, yaw rate) and the tracking errors."""

    velocity: np.ndarray            # (3,)
    errors: np.ndarray              # along, cross, heading, distance, progress
    state: str                      # idle | waiting | tracking | finished


class TrajectoryControllerCore:
    """Reference sampling and the open / closed loop laws, without ROS."""

    def __init__(self):
        self.mode = 'closed_loop'
        self.gains = np.array([1.0, 2.0, 2.0])        # along, cross (1/s), heading (1/s)
        self.max_linear = 0.5
        self.max_yaw_rate = 1.0
        self.constant_velocity = np.zeros(3)
        self.path: ReferencePath | None = None
        self._received: ReferencePath | None = None   # the path as it came, not re-anchored

    def set_path(self, path: ReferencePath | None) -> bool:
        """Take a new reference; False (tracking goes on) if it is the current one, or
        that one as it was before a re-anchoring (a late repeat of the same message)."""
        if path is not None and (path.same_as(self.path) or path.same_as(self._received)):
            return False
        self.path = self._received = path
        return True

    def re_anchor(self, previous: np.ndarray, current: np.ndarray) -> None:
        """Move the path with the odometry's jump from ``previous`` to ``current``."""
        if self.path is not None:
            self.path = self.path.moved(previous, current)

    def command(self, t: float, pose: np.ndarray | None = None) -> TrajectoryCommand:
        """The command at stamp time t (s) given the odometric pose (x, y, yaw)."""
        path = self.path
        if path is None:
            return TrajectoryCommand(self.constant_velocity.copy(), np.zeros(5), 'idle')
        x_ref, y_ref, yaw_ref, vx_ref, vy_ref, w_ref = path.sample_floats(t)
        start, end = path.span
        duration = end - start
        progress = 1.0 if duration <= 0.0 else min(max((t - start) / duration, 0.0), 1.0)
        state = 'waiting' if t < start else 'finished' if t >= end else 'tracking'
        errors = np.zeros(5)
        errors[4] = progress
        if pose is not None:
            x, y, heading = (float(v) for v in pose[:3])
            c, s = math.cos(yaw_ref), math.sin(yaw_ref)
            dx, dy = x_ref - x, y_ref - y
            along, cross = c * dx + s * dy, -s * dx + c * dy
            heading_error = wrap_angle(yaw_ref - heading)
            errors[:4] = (along, cross, heading_error, math.hypot(dx, dy))
        if state != 'tracking':
            return TrajectoryCommand(np.zeros(3), errors, state)
        if self.mode == 'closed_loop' and pose is not None:
            # While the reference stands still only the along-track error is held: a
            # cross-track or heading correction at rest is a crab or a spin on the spot
            # that the steering must swing round for (the wheels hold below the solver's
            # hold_speed), and on a slope the posture's roll correction alone moves G
            # sideways by centimetres before the motion starts.
            moving = vx_ref != 0.0 or vy_ref != 0.0 or w_ref != 0.0
            gain_along, gain_cross, gain_heading = self.gains.tolist()
            along = gain_along * along
            cross = gain_cross * cross if moving else 0.0
            vx = vx_ref + (c * along - s * cross)
            vy = vy_ref + (s * along + c * cross)
            yaw_rate = w_ref + (gain_heading * heading_error if moving else 0.0)
        else:
            vx, vy, yaw_rate, heading = vx_ref, vy_ref, w_ref, yaw_ref
        c, s = math.cos(heading), math.sin(heading)
        forward, sideways = c * vx + s * vy, -s * vx + c * vy
        speed = math.hypot(forward, sideways)
        if speed > self.max_linear:
            scale = self.max_linear / speed
            forward, sideways = forward * scale, sideways * scale
        yaw_rate = min(max(yaw_rate, -self.max_yaw_rate), self.max_yaw_rate)
        return TrajectoryCommand(np.array([forward, sideways, yaw_rate]), errors, state)


class TrajectoryController(SuiteNode):
    """ROS adapter of :class:`TrajectoryControllerCore`."""

    def __init__(self, **kwargs):
        super().__init__('trajectory_controller', **kwargs)
        self.diagnostics = Diagnostics(self)
        self.core = TrajectoryControllerCore()
        self.params = ParameterTable(self, load_spec('hylos_posture', 'trajectory_controller'),
                                     self._apply_parameters)
        self.params.start()

        self._window = StampWindow(self, self.diagnostics)
        self._last_stamp = None
        self._last_pose = None
        self._silent = SilentInputs(self, self.diagnostics, lambda: {'odom': self._last_stamp})
        self.on_clock_reset(self._restart_time)
        self._untimed = None
        self._cmd = TwistStamped()
        self._cmd.header.frame_id = 'base_footprint'
        self._errors = JointStateWriter(ERROR_NAMES, 'odom', velocity=False)
        self.cmd_pub = self.create_publisher(TwistStamped, 'cmd_vel', QOS)
        self.error_pub = self.create_publisher(JointState, 'tracking_error', QOS)
        self.create_subscription(Odometry, 'odom', self._on_odom, QOS)
        self.create_subscription(Path, 'reference_path', self._on_path, QOS)
        self.diagnostics.values['state'] = 'idle'

    def _apply_parameters(self, values: dict) -> None:
        core = self.core
        core.mode = values['mode']
        core.gains = np.array(values['gains'], dtype=float)
        core.max_linear = float(values['max_linear_speed'])
        core.max_yaw_rate = float(values['max_yaw_rate'])
        core.constant_velocity = np.array(values['constant_velocity'], dtype=float)
        self._path_speed = float(values['path_speed'])
        self._path_yaw_rate = float(values['path_yaw_rate'])
        self._odom_frame = values['odom_frame']

    def _restart_time(self) -> None:
        """Stamps start again: the next odom is answered, and not compared with the last
        pose for a jump (the estimator keeps its pose across the clock's jump)."""
        self._last_stamp = None
        self._last_pose = None
        self._silent.restart()
        if self._untimed is not None:
            self.core.set_path(None)   # timed again from the next odom stamp

    def _on_path(self, msg: Path) -> None:
        if msg.header.frame_id not in ('', self._odom_frame):
            self.diagnostics.reject('bad_path', f'frame {msg.header.frame_id!r}, expected '
                                    f'{self._odom_frame!r}')
            return
        if not msg.poses:
            self.core.set_path(None)
            self._untimed = None
            self.get_logger().info('empty reference_path: tracking cancelled')
            return
        try:
            times, xy, yaw = path_arrays(msg)
            if len(xy) and np.max(np.abs(xy)) > ODOM_BOUND:
                raise ValueError(f'a position beyond {ODOM_BOUND:g} m')
            if np.all(times == 0.0):
                untimed = (xy, np.unwrap(yaw))
                same = (self._untimed is not None and self.core.path is not None
                        and all(np.array_equal(a, b) for a, b in zip(
                            untimed, self._untimed, strict=True)))
                if same:
                    return
                self._untimed = untimed
                if self._last_stamp is None:  # timed from the first odom stamp
                    self.core.set_path(None)
                    return
                path = ReferencePath.timed(self._last_stamp * 1e-9, xy, yaw,
                                           self._path_speed, self._path_yaw_rate)
            else:
                path = ReferencePath.make(times, xy, yaw)
                self._untimed = None
        except ValueError as error:
            self.diagnostics.reject('bad_path', str(error))
            return
        if self.core.set_path(path):
            self.get_logger().info(f'tracking a path of {len(path.times)} poses, '
                                   f'{path.times[-1] - path.times[0]:.2f} s')

    def _republish(self) -> None:
        self.cmd_pub.publish(self._cmd)
        self.error_pub.publish(self._errors.msg)

    def _on_odom(self, msg: Odometry) -> None:
        stamp = stamp_ns(msg.header.stamp)
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        try:
            yaw = rpy_from_quaternion(np.array([o.x, o.y, o.z, o.w]))[2]
        except ValueError as error:
            self.diagnostics.reject('bad_odom', str(error))
            return
        pose = np.array([p.x, p.y, yaw])
        if not np.isfinite(pose).all():
            self.diagnostics.reject('bad_odom', 'non-finite pose')
            return
        if np.max(np.abs(pose[:2])) > ODOM_BOUND:
            self.diagnostics.reject('implausible_odom', f'position {pose[:2].tolist()} beyond '
                                    f'{ODOM_BOUND:g} m')
            return
        if self._window.ahead(stamp, 'odom'):
            return
        if answered_before(stamp, self._last_stamp, self._republish, self.diagnostics.reject,
                           'odom'):
            return
        if self._untimed is not None and self.core.path is None:
            self.core.set_path(ReferencePath.timed(stamp * 1e-9, *self._untimed,
                                                   self._path_speed, self._path_yaw_rate))
        jumped = self._last_pose is not None and odometry_jump(
            self._last_pose, pose, (stamp - self._last_stamp) * 1e-9, self.core.max_linear,
            self.core.max_yaw_rate)
        if jumped:
            self.diagnostics.event('odometry_jump', f'odom moved from {self._last_pose.round(3)}'
                                   f' to {pose.round(3)} (an estimator restart?): stopped '
                                   'for a step, path re-anchored to the new odometry')
            self.core.re_anchor(self._last_pose, pose)
        self._last_stamp = stamp
        self._last_pose = pose
        result = self.core.command(stamp * 1e-9, pose)
        velocity = result.velocity if np.isfinite(result.velocity).all() else np.zeros(3)
        if jumped:
            velocity = np.zeros(3)
        cmd = self._cmd
        cmd.header.stamp = msg.header.stamp
        cmd.twist.linear.x, cmd.twist.linear.y = float(velocity[0]), float(velocity[1])
        cmd.twist.angular.z = float(velocity[2])
        self.cmd_pub.publish(cmd)
        self._errors.position[:] = np.nan_to_num(result.errors)
        self.error_pub.publish(self._errors.stamped(msg.header.stamp))
        self.diagnostics.values['state'] = result.state
        self.diagnostics.values['cross_track'] = f'{result.errors[1]:.4f}'


def main(args=None) -> int:
    return run_nodes([TrajectoryController], args=args)


if __name__ == '__main__':
    sys.exit(main())
