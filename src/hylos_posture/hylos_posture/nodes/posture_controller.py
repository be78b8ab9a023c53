"""Posture controller: pi_d from the mode, then pi_dot = K_pi (pi_d - pi) (eq. 36).

On each ``posture`` stamped t_k, joined with the ``contact_plane`` of t_k (the slope of
pi_s and the ground that bounds what the legs reach), it publishes ``posture_rate``
stamped t_k: velocity = pi_dot command, position = the (reachable) pi_d it aims at.
Modes: ``nominal`` (pi_n, sec. 4.2), ``slope`` (pi_s, sec. 4.3), ``commanded`` (the
latest ``posture_setpoint``), ``off`` (pure rolling: legs held).
"""

import sys

import numpy as np
from geometry_msgs.msg import PoseStamped
from hylos_common.diagnostics import WARN, Diagnostics
from hylos_common.messages import (
    QOS,
    JointIndex,
    JointStateWriter,
    all_finite,
    stamp_ns,
)
from hylos_common.node import SuiteNode, run_nodes
from hylos_common.parameter_spec import load_spec
from hylos_common.parameters import ParameterTable, declare_geometry
from hylos_common.stamp_join import StampedBuffer, StampJoin
from hylos_description.geometry import POSTURE_NAMES, SIGN_X, Geometry
from hylos_description.rotations import rotation_matrix
from sensor_msgs.msg import JointState

from hylos_posture.model.control import posture_rate
from hylos_posture.model.plausibility import InputBounds
from hylos_posture.model.posture import (
    nominal_posture,
    reachable_posture,
    slope_angles,
    slope_posture,
)
from hylos_posture.nodes.common import StampWindow, store_contact_plane

SPEC = load_spec('hylos_posture', 'posture_controller')
# The leg workspace hardly changes for a ground tilt below this (rad, normal components).
GROUND_TOLERANCE = 1e-3


class PostureControllerCore:
    """Desired posture and the proportional law of eq. 36, without ROS.

    pi_s costs several milliseconds (a secant search with the legs re-solved), so it is
    recomputed only when the slope angles move by more than ``slope_threshold`` rad;
    between updates pi_d is the exact pi_s of slope angles at most that far off.
    """

    def __init__(self, geometry: Geometry, gains=SPEC['gains'].default,
                 rate_limits=SPEC['rate_limits'].default):
        self.geometry = geometry
        self.mode = SPEC['mode'].default
        self.gains = np.array(gains, dtype=float)
        self.rate_limits = np.array(rate_limits, dtype=float)
        nominal = np.asarray(nominal_posture(geometry), dtype=float)
        self.z_g = float(nominal[2])
        self.half_wheelbase = float(np.mean(np.abs(nominal[3:])))
        self.slope_threshold = SPEC['slope_threshold'].default
        self._slope_cache = None
        self._reachable_cache = None

    @property
    def nominal(self) -> np.ndarray:
        """pi_n with the configured ground clearance and half wheelbase."""
        return np.concatenate(([0.0, 0.0, self.z_g], SIGN_X * self.half_wheelbase))

    def slope(self, eta: float, theta: float) -> np.ndarray:
        """pi_s (eq. 34-35 corrected, model.slope_posture) with the update hysteresis."""
        key = (self.z_g, self.half_wheelbase)
        cache = self._slope_cache
        if cache is not None and cache[0] == key:
            d_theta = abs((theta - cache[2] + np.pi) % (2.0 * np.pi) - np.pi)
            # theta_s is meaningless on level ground: compare the slope vectors there.
            if abs(eta - cache[1]) <= self.slope_threshold and (
                    d_theta * max(eta, cache[1]) <= self.slope_threshold):
                return cache[3]
        target = np.asarray(slope_posture(self.geometry, eta, theta, z_g=self.z_g,
                                          e_n=2.0 * self.half_wheelbase), dtype=float)
        self._slope_cache = (key, eta, theta, target)
        return target

    def desired(self, posture: np.ndarray, plane_normal: np.ndarray,
                setpoint: np.ndarray | None = None) -> np.ndarray:
        """pi_d of the current mode, clipped to what the legs reach on the current contact
        plane; pi itself (no motion) in ``off`` mode or in ``commanded`` mode before any
        setpoint."""
        if self.mode == 'nominal':
            target = self.nominal
        elif self.mode == 'slope':
            target = self.slope(*slope_angles(plane_normal, posture[0], posture[1]))
        elif self.mode == 'commanded' and setpoint is not None:
            target = setpoint
        else:
            return np.array(posture, dtype=float)
        return self.reachable(np.asarray(target, dtype=float),
                              rotation_matrix(posture[0], posture[1]) @ plane_normal)

    def reachable(self, target: np.ndarray, ground: np.ndarray) -> np.ndarray:
        """model.reachable_posture on the ground of world normal ``ground``, reused while
        the target is the same and the ground normal moved less than GROUND_TOLERANCE."""
        # Lists of floats: this check runs every cycle, the search rarely.
        key, tilt = target.tolist(), ground.tolist()
        cache = self._reachable_cache
        if (cache is None or cache[0] != key or max(
                abs(a - b) for a, b in zip(cache[1], tilt, strict=True)) > GROUND_TOLERANCE):
            cache = (key, tilt,
                     np.asarray(reachable_posture(self.geometry, target, ground), float))
            self._reachable_cache = cache
        return cache[2]

    def command(self, posture: np.ndarray, plane_normal: np.ndarray,
                setpoint: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(pi_d, pi_dot): pi_dot = K (pi_d - pi) clipped per coordinate; 0 when off."""
        if self.mode == 'off':
            return np.array(posture, dtype=float), np.zeros(7)
        target = self.desired(posture, plane_normal, setpoint)
        rate = np.asarray(posture_rate(target, posture, self.gains, self.rate_limits), float)
        return target, rate


class PostureController(SuiteNode):
    """ROS adapter of :class:`PostureControllerCore`."""

    def __init__(self, **kwargs):
        super().__init__('posture_controller', **kwargs)
        self.geometry = declare_geometry(self)
        self.diagnostics = Diagnostics(self)
        self.core = PostureControllerCore(self.geometry)
        # z_g, half_wheelbase = 0 (their spec default): those of the nominal legs, whatever
        # geometry hylos.yaml gives.
        self._nominal_shape = (self.core.z_g, self.core.half_wheelbase)
        self.params = ParameterTable(self, SPEC, self._apply_parameters)
        self.params.start()

        self._posture_index = JointIndex(POSTURE_NAMES)
        self._setpoint_index = JointIndex(POSTURE_NAMES)
        self._bounds = InputBounds.from_geometry(self.geometry)
        self._window = StampWindow(self, self.diagnostics)
        self._planes = StampedBuffer()
        self._join = StampJoin('posture', self._planes.find, self.diagnostics.reject)
        self.on_clock_reset(self._restart_time)
        self._setpoint = None
        self._writer = JointStateWriter(POSTURE_NAMES, 'base_link')
        self.rate_pub = self.create_publisher(JointState, 'posture_rate', QOS)
        self.create_subscription(JointState, 'posture', self._on_posture, QOS)
        self.create_subscription(PoseStamped, 'contact_plane', self._on_plane, QOS)
        self.create_subscription(JointState, 'posture_setpoint', self._on_setpoint, QOS)
        self.diagnostics.values['processed'] = 0

    def _apply_parameters(self, values: dict) -> None:
        core = self.core
        core.mode = values['mode']
        core.gains = np.array(values['gains'], dtype=float)
        core.rate_limits = np.array(values['rate_limits'], dtype=float)
        core.z_g = float(values['z_g']) or self._nominal_shape[0]
        core.half_wheelbase = float(values['half_wheelbase']) or self._nominal_shape[1]
        core.slope_threshold = float(values['slope_threshold'])
        self.diagnostics.values['mode'] = core.mode

    def _restart_time(self) -> None:
        self._planes.clear()
        self._join.reset()

    def _on_setpoint(self, msg: JointState) -> None:
        try:
            setpoint, _ = self._setpoint_index.read(msg, need_velocity=False)
        except ValueError as error:
            self.diagnostics.reject('bad_setpoint', str(error))
            return
        if (reason := self._bounds.posture(setpoint)) is not None:
            self.diagnostics.reject('implausible_setpoint', reason)
            return
        self._setpoint = setpoint

    def _on_plane(self, msg: PoseStamped) -> None:
        if self._window.ahead(stamp_ns(msg.header.stamp), 'contact_plane'):
            return
        if store_contact_plane(self._planes, msg, self.diagnostics) and self._join:
            self._process()

    def _on_posture(self, msg: JointState) -> None:
        stamp = stamp_ns(msg.header.stamp)
        try:
            posture, _ = self._posture_index.read(msg, need_velocity=False)
        except ValueError as error:
            self.diagnostics.reject('bad_posture', str(error))
            return
        if (reason := self._bounds.posture(posture)) is not None:
            self.diagnostics.reject('implausible_posture', reason)
            return
        if self._window.ahead(stamp, 'posture'):
            return
        if self._join.add(stamp, (msg.header.stamp, posture),
                          lambda: self.rate_pub.publish(self._writer.msg)):
            self._process()

    def _process(self) -> None:
        while (joined := self._join.pop_ready()) is not None:
            stamp, (stamp_msg, posture), normal = joined
            self._control(stamp, stamp_msg, posture, normal)

    def _control(self, stamp, stamp_msg, posture, normal) -> None:
        try:
            target, rate = self.core.command(posture, normal, self._setpoint)
        except ValueError as error:
            self.diagnostics.reject('control_failed', str(error))
            target, rate = posture, np.zeros(7)
        if not all_finite(target, rate):
            self.diagnostics.reject('control_failed', 'non-finite posture rate')
            target, rate = posture, np.zeros(7)
        self._join.last_answered = stamp
        writer = self._writer
        writer.position[:] = target
        writer.velocity[:] = rate
        self.rate_pub.publish(writer.stamped(stamp_msg))
        self.diagnostics.values['processed'] += 1
        saturated = bool(np.any(np.abs(rate) >= self.core.rate_limits * (1.0 - 1e-9)))
        self.diagnostics.values['saturated'] = saturated
        waiting = self.core.mode == 'commanded' and self._setpoint is None
        self.diagnostics.condition('setpoint', WARN if waiting else None,
                                   'commanded mode: no posture_setpoint yet, holding')


def main(args=None) -> int:
    return run_nodes([PostureController], args=args)


if __name__ == '__main__':
    sys.exit(main())
