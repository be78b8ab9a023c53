"""Posture controller: pi_d from the mode, then pi_dot = K_pi (pi_d - pi) (eq. 36).

On each ``posture`` stamped t_k, joined with the ``contact_plane`` of t_k (the slope of
pi_s and the ground that bounds what the legs reach), it publishes ``posture_rate``
stamped t_k: velocity = pi_dot command, position = the (reachable) pi_d it aims at.
Modes: ``nominal`` (pi_n, sec. 4.2), ``slope`` (pi_s, sec. 4.3), ``stability`` (the
largest force-angle margin on the contact plane, model.stability_posture), ``commanded``
(the latest ``posture_setpoint``), ``off`` (pure rolling: legs held).
"""

import math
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
from hylos_posture.model.stability_posture import StabilityBounds, stability_posture
from hylos_posture.nodes.common import (
    SilentInputs,
    StampWindow,
    read_posture,
    store_contact_plane,
)

SPEC = load_spec('hylos_posture', 'posture_controller')
# The leg workspace hardly changes for a ground tilt below this (rad, normal components).
GROUND_TOLERANCE = 1e-3


class PostureControllerCore:
    """Desired posture and the proportional law of eq. 36, without ROS.

    pi_s costs several milliseconds (a secant search with the legs re-solved), so it is
    recomputed only when the slope angles move by more than ``slope_threshold`` rad;
    between updates pi_d is the exact pi_s of slope angles at most that far off. The
    stability posture (a grid search, 25 ms cold, 7 ms warm-started) likewise, when the
    world ground normal moves by more than ``stability_threshold``; that normal is
    low-passed with ``stability_time_constant`` first (stamped calls), so that the
    posture follows the slope of the ground, not the tilt of the contact plane while one
    wheel crosses an edge (leaning into that transient rolled the platform by 11 deg on
    ``step_down``, against 7 deg with the nominal posture).
    """

    def __init__(self, geometry: Geometry, gains=SPEC['gains'].default,
                 rate_limits=SPEC['rate_limits'].default):
        self.geometry = geometry
        nominal = np.asarray(nominal_posture(geometry), dtype=float)
        self._nominal_shape = (float(nominal[2]), float(np.mean(np.abs(nominal[3:]))))
        self.configure({**SPEC.defaults(), 'gains': gains, 'rate_limits': rate_limits})
        self._slope_cache = None
        self._stability_cache = None
        self._reachable_cache = None
        self._ground = None        # (stamp ns, low-passed world ground normal (3,))

    def configure(self, values: dict) -> None:
        """Take the node's parameters (posture_controller.yaml names); z_g and
        half_wheelbase 0 (their default) take those of the nominal legs of the geometry."""
        self.mode = values['mode']
        self.gains = np.array(values['gains'], dtype=float)
        self.rate_limits = np.array(values['rate_limits'], dtype=float)
        self.z_g = float(values['z_g']) or self._nominal_shape[0]
        self.half_wheelbase = float(values['half_wheelbase']) or self._nominal_shape[1]
        self.slope_threshold = float(values['slope_threshold'])
        self.stability_bounds = StabilityBounds(
            float(values['stability_min_clearance']), float(values['stability_max_tilt']),
            joint_margin=float(values['stability_joint_margin']),
            friction=float(values['friction_coefficient']))
        self.stability_threshold = float(values['stability_threshold'])
        self.stability_time_constant = float(values['stability_time_constant'])

    def restart_time(self) -> None:
        """Forget the ground filter's history (the clock jumped back)."""
        self._ground = None

    def filtered_ground(self, ground: np.ndarray, stamp: int | None) -> np.ndarray:
        """The world ground normal low-passed (first order, stability_time_constant s,
        renormalised) over the stamps; unfiltered without a stamp or after a gap of more
        than 10 time constants."""
        previous = self._ground
        if stamp is None or previous is None or not 0 < stamp - previous[0] <= \
                10e9 * self.stability_time_constant:
            filtered = ground
        else:
            dt = (stamp - previous[0]) * 1e-9
            blend = dt / (self.stability_time_constant + dt)
            filtered = previous[1] + blend * (ground - previous[1])
            filtered = filtered / math.sqrt(float(filtered @ filtered))
        if stamp is not None:
            self._ground = (stamp, filtered)
        return filtered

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

    def stability(self, ground: np.ndarray) -> np.ndarray:
        """The stability posture (model.stability_posture) on the plane of world normal
        ``ground``, warm-started from the last one and kept while the normal moves by less
        than ``stability_threshold``; pi_n where no posture meets the constraints."""
        key = (self.z_g, self.half_wheelbase, self.stability_bounds)
        tilt = ground.tolist()
        cache = self._stability_cache
        if cache is not None and cache[0] == key and max(
                abs(a - b) for a, b in zip(cache[1], tilt, strict=True)
        ) <= self.stability_threshold:
            return cache[2]
        start = cache[3] if cache is not None and cache[0] == key else None
        try:
            found = stability_posture(self.geometry, ground, self.nominal,
                                      self.stability_bounds, start)
            target, start = found.posture, found.coordinates
        except ValueError:
            target, start = self.nominal, None
        self._stability_cache = (key, tilt, target, start)
        return target

    def desired(self, posture: np.ndarray, plane_normal: np.ndarray,
                setpoint: np.ndarray | None = None, stamp: int | None = None) -> np.ndarray:
        """pi_d of the current mode, clipped to what the legs reach on the current contact
        plane; pi itself (no motion) in ``off`` mode or in ``commanded`` mode before any
        setpoint. ``stamp`` (ns) times the stability mode's ground filter."""
        ground = rotation_matrix(posture[0], posture[1]) @ plane_normal
        if self.mode == 'nominal':
            target = self.nominal
        elif self.mode == 'slope':
            target = self.slope(*slope_angles(plane_normal, posture[0], posture[1]))
        elif self.mode == 'stability':
            target = self.stability(self.filtered_ground(ground, stamp))
        elif self.mode == 'commanded' and setpoint is not None:
            target = setpoint
        else:
            return np.array(posture, dtype=float)
        return self.reachable(np.asarray(target, dtype=float), ground)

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
                setpoint: np.ndarray | None = None, stamp: int | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
        """(pi_d, pi_dot): pi_dot = K (pi_d - pi) clipped per coordinate; 0 when off."""
        if self.mode == 'off':
            return np.array(posture, dtype=float), np.zeros(7)
        target = self.desired(posture, plane_normal, setpoint, stamp)
        rate = np.asarray(posture_rate(target, posture, self.gains, self.rate_limits), float)
        return target, rate


class PostureController(SuiteNode):
    """ROS adapter of :class:`PostureControllerCore`."""

    def __init__(self, **kwargs):
        super().__init__('posture_controller', **kwargs)
        self.geometry = declare_geometry(self)
        self.diagnostics = Diagnostics(self)
        self.core = PostureControllerCore(self.geometry)
        self.params = ParameterTable(self, SPEC, self._apply_parameters)
        self.params.start()

        self._posture_index = JointIndex(POSTURE_NAMES)
        self._setpoint_index = JointIndex(POSTURE_NAMES)
        self._bounds = InputBounds.from_geometry(self.geometry)
        self._window = StampWindow(self, self.diagnostics)
        self._planes = StampedBuffer()
        self._join = StampJoin('posture', self._planes.find, self.diagnostics.reject)
        self._silent = SilentInputs(self, self.diagnostics, lambda: {
            'posture': self._join.newest, 'contact_plane': self._planes.newest_stamp})
        self.on_clock_reset(self._restart_time)
        self._setpoint = None
        self._writer = JointStateWriter(POSTURE_NAMES, 'base_link')
        self.rate_pub = self.create_publisher(JointState, 'posture_rate', QOS)
        self.create_subscription(JointState, 'posture', self._on_posture, QOS)
        self.create_subscription(PoseStamped, 'contact_plane', self._on_plane, QOS)
        self.create_subscription(JointState, 'posture_setpoint', self._on_setpoint, QOS)
        self.diagnostics.values['processed'] = 0

    def _apply_parameters(self, values: dict) -> None:
        self.core.configure(values)
        self.diagnostics.values['mode'] = self.core.mode

    def _restart_time(self) -> None:
        self.core.restart_time()
        self._planes.clear()
        self._join.reset()
        self._silent.restart()

    def _on_setpoint(self, msg: JointState) -> None:
        read = read_posture(msg, self._setpoint_index, self._bounds, self.diagnostics,
                            'setpoint')
        if read is not None:
            self._setpoint = read[0]

    def _on_plane(self, msg: PoseStamped) -> None:
        if self._window.ahead(stamp_ns(msg.header.stamp), 'contact_plane'):
            return
        if store_contact_plane(self._planes, msg, self.diagnostics) and self._join:
            self._process()

    def _on_posture(self, msg: JointState) -> None:
        stamp = stamp_ns(msg.header.stamp)
        read = read_posture(msg, self._posture_index, self._bounds, self.diagnostics, 'posture')
        if read is None:
            return
        posture = read[0]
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
            target, rate = self.core.command(posture, normal, self._setpoint, stamp)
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
