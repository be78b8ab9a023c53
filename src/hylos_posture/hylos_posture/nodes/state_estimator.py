"""State estimator: encoders + inclinometer (+ leg force sensors) -> posture, contact plane,
kinematic odometry and stability margin (sec. 4.3-4.4; docs/design.md: Conventions, Topic
contract, Pipeline and time).

On each ``joint_states`` stamped t_k, paired with the ``imu`` and the four
``contact_forces/*`` of the same stamp, it publishes, all stamped t_k and in this order:
``contact_plane``, ``posture`` (pi and a filtered pi_dot), then, once the executor is
idle, ``stability_margin`` (named values, see STABILITY_NAMES) and ``odom``.
"""

import math
import sys
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import PoseStamped, WrenchStamped
from hylos_common.diagnostics import ERROR, WARN, Diagnostics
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
from hylos_common.tf import TfWriter, create_tf_publisher, set_transform
from hylos_description.geometry import JOINT_NAMES, LEGS, POSTURE_NAMES, Geometry
from hylos_description.rotations import (
    quaternion_from_rpy,
    rotation_matrix,
    rpy_from_quaternion,
)
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, JointState

from hylos_posture.model.kinematics import Configuration
from hylos_posture.model.plausibility import InputBounds
from hylos_posture.model.posture import PostureEstimate, direct_kinematics, longitudinal_slope
from hylos_posture.model.rotations import euler_rates
from hylos_posture.model.stability import force_angle_margin
from hylos_posture.model.statics import GRAVITY, centre_of_mass
from hylos_posture.model.velocity import platform_velocity_from_joint_rates
from hylos_posture.nodes.common import (
    SilentInputs,
    StampWindow,
    plane_quaternion,
    store_contact_force,
)

# Named values of the ``stability_margin`` topic (sensor_msgs/JointState, position field).
STABILITY_NAMES = (
    'force_angle_margin',                      # rad, min over the support edges; <= 0 tips
    'slope_angle', 'slope_direction',          # eta_s, theta_s of the contact plane (rad)
    'longitudinal_slope',                      # psi' of eq. 34 (rad)
    *(f'in_contact_{leg}' for leg in LEGS),    # 1 in contact, 0 lifted
    *(f'normal_force_{leg}' for leg in LEGS),  # N along the contact normal
)


@dataclass(frozen=True)
class PostureOutput:
    """The posture side of one estimate (what the control chain waits for)."""

    estimate: PostureEstimate
    posture_rate: np.ndarray       # (7,) filtered d pi / dt
    in_contact: np.ndarray         # (4,) bool
    normal_forces: np.ndarray      # (4,) N along the contact normal, 0 without sensors


@dataclass(frozen=True)
class OdometryOutput:
    position: np.ndarray           # (3,) odom position of G
    attitude: np.ndarray           # (3,) roll, pitch, odometric yaw
    linear_velocity: np.ndarray    # (3,) of G in base_link
    angular_velocity: np.ndarray   # (3,) gyro, base_link
    odometry_residual: float       # m/s, misfit of the rolling constraints


@dataclass(frozen=True)
class EstimatorOutput(PostureOutput, OdometryOutput):
    """Everything the estimator knows at one stamp."""

    margin: float = 0.0            # force-angle stability margin (rad)


class StateEstimatorCore:
    """The estimator without ROS: direct kinematics, pi_dot filter, contact flags and
    stability margin (:meth:`posture`), then kinematic odometry (:meth:`odometry`).

    Odometry (end of sec. 4.4): the least-squares platform twist that explains the
    measured joint rates under rolling without slip, with the angular rates taken from the
    gyro (phi_dot = T_phi^-1 omega), integrated in 3D by the trapezoid rule.
    """

    def __init__(self, geometry: Geometry, rate_time_constant: float = 0.03,
                 contact_threshold: float = 3.0, max_step: float = 0.5):
        self.geometry = geometry
        self.rate_time_constant = rate_time_constant
        self.contact_threshold = contact_threshold
        self.max_step = max_step
        self.reset()

    def reset(self, initial_pose=(0.0, 0.0, 0.0)) -> None:
        """Forget the history; the odometry restarts at ``initial_pose`` (x, y, yaw) in
        odom, with G at z = 0 (DESIGN.md section 3: odom starts at the robot's start)."""
        self.restart_time()
        x, y, yaw = (float(v) for v in initial_pose)
        self.position = np.array([x, y, 0.0])
        self.yaw = yaw

    def restart_time(self) -> None:
        """Forget the previous stamp (pi_dot filter, integration step), keep the pose:
        the next estimate integrates nothing across the clock's jump."""
        self._stamp = None
        self._posture = None
        self._posture_rate = np.zeros(7)
        self._dt = None
        self._world_velocity = np.zeros(3)
        self._yaw_rate = 0.0

    def update(self, stamp: int, joint_position: np.ndarray, joint_velocity: np.ndarray,
               roll: float, pitch: float, gyro: np.ndarray,
               forces: np.ndarray | None = None) -> EstimatorOutput:
        """Both steps at once: see :meth:`posture` and :meth:`odometry`."""
        posture = self.posture(stamp, joint_position, roll, pitch, forces)
        odometry = self.odometry(posture.estimate, joint_position, joint_velocity, gyro)
        return EstimatorOutput(**vars(posture), **vars(odometry),
                               margin=self.margin(posture, joint_position))

    def posture(self, stamp: int, joint_position: np.ndarray, roll: float, pitch: float,
                forces: np.ndarray | None = None) -> PostureOutput:
        """pi from the 16 joint values (JOINT_NAMES order) and the inclinometer's roll and
        pitch (direct kinematics), its rate, and the contact state from the forces (4,3,
        base_link, ground on wheel)."""
        legs = joint_position.reshape(4, 4)
        alpha, beta, gamma = legs[:, 0], legs[:, 1], legs[:, 2]
        estimate = direct_kinematics(self.geometry, roll, pitch, alpha, beta, gamma)
        posture = np.asarray(estimate.posture, dtype=float)
        dt = None if self._stamp is None else (stamp - self._stamp) * 1e-9
        self._dt = None if dt is None or dt > self.max_step else dt
        if self._dt is None:
            self._posture_rate = np.zeros(7)
        else:
            blend = dt / (self.rate_time_constant + dt)
            self._posture_rate += blend * ((posture - self._posture) / dt - self._posture_rate)
        self._stamp, self._posture = stamp, posture
        if forces is None:
            normal_forces = np.zeros(4)
            in_contact = np.ones(4, dtype=bool)
        else:
            normal_forces = np.einsum('ij,ij->i', forces, estimate.normals)
            in_contact = normal_forces > self.contact_threshold
        return PostureOutput(estimate, self._posture_rate.copy(), in_contact, normal_forces)

    def odometry(self, estimate: PostureEstimate, joint_position: np.ndarray,
                 joint_velocity: np.ndarray, gyro: np.ndarray) -> OdometryOutput:
        """Integrate the platform velocity over the step that :meth:`posture` just took."""
        roll, pitch = float(estimate.posture[0]), float(estimate.posture[1])
        legs = joint_position.reshape(4, 4)
        try:  # angular rates from the gyro (eq. 4); rho_dot from the joint rates
            phi_dot = euler_rates(roll, pitch, gyro)
        except ValueError:
            phi_dot = np.zeros(3)
        # Every leg's normal is the plane's: one normal to check.
        configuration = Configuration(roll=roll, pitch=pitch, alpha=legs[:, 0],
                                      beta=legs[:, 1], gamma=legs[:, 2],
                                      normals=estimate.plane_normal)
        x_dot, residual = platform_velocity_from_joint_rates(self.geometry, configuration,
                                                             joint_velocity, phi_dot=phi_dot)
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        vx, vy, vz = x_dot[:3].tolist()
        world_velocity = np.array([cy * vx - sy * vy, sy * vx + cy * vy, vz])
        if self._dt is not None:
            self.position = self.position + 0.5 * self._dt * (world_velocity +
                                                              self._world_velocity)
            self.yaw += 0.5 * self._dt * (phi_dot[2] + self._yaw_rate)
        self._world_velocity, self._yaw_rate = world_velocity, float(phi_dot[2])
        return OdometryOutput(self.position.copy(), np.array([roll, pitch, self.yaw]),
                              rotation_matrix(roll, pitch).T @ x_dot[:3],
                              np.asarray(gyro, dtype=float), float(residual))

    def margin(self, out: PostureOutput, joint_position: np.ndarray) -> float:
        """Force-angle margin (Papadopoulos and Rey 2000) of gravity on the whole-robot COM
        over the polygon of the wheels in contact; 0 with fewer than three."""
        if np.count_nonzero(out.in_contact) < 3:
            return 0.0
        legs = joint_position.reshape(4, 4)
        roll, pitch = float(out.estimate.posture[0]), float(out.estimate.posture[1])
        com = centre_of_mass(self.geometry, legs[:, 0], legs[:, 1])
        weight = rotation_matrix(roll, pitch).T @ np.array(
            [0.0, 0.0, -self.geometry.total_mass * GRAVITY])
        result = force_angle_margin(out.estimate.contact_points[out.in_contact], com, weight)
        return float(result.margin_rad)


class StateEstimator(SuiteNode):
    """ROS adapter of :class:`StateEstimatorCore` (lock-step join on the stamp)."""

    def __init__(self, **kwargs):
        super().__init__('state_estimator', **kwargs)
        self.geometry = declare_geometry(self)
        self.diagnostics = Diagnostics(self)
        self.core = StateEstimatorCore(self.geometry)
        self._odom = Odometry()
        self._tf = TfWriter([('odom', 'base_link')])
        self.params = ParameterTable(self, load_spec('hylos_posture', 'state_estimator'),
                                     self._apply_parameters)
        self.params.start()

        self._joints = JointIndex(JOINT_NAMES)
        self._bounds = InputBounds.from_geometry(self.geometry)
        self._window = StampWindow(self, self.diagnostics)
        self._imu = StampedBuffer()
        self._forces = [StampedBuffer() for _ in LEGS]
        self._join = StampJoin('joint_states', self._sensors_of, self.diagnostics.reject)
        self._silent = SilentInputs(self, self.diagnostics, self._newest_inputs)
        self.on_clock_reset(self._restart_time)

        self._posture_writer = JointStateWriter(POSTURE_NAMES, 'base_link')
        self._stability_writer = JointStateWriter(STABILITY_NAMES, 'base_link', velocity=False)
        self._plane = PoseStamped()
        self._plane.header.frame_id = 'base_link'

        self.posture_pub = self.create_publisher(JointState, 'posture', QOS)
        self.plane_pub = self.create_publisher(PoseStamped, 'contact_plane', QOS)
        self.odom_pub = self.create_publisher(Odometry, 'odom', QOS)
        self.tf_pub = create_tf_publisher(self)
        self.stability_pub = self.create_publisher(JointState, 'stability_margin', QOS)
        self.create_subscription(JointState, 'joint_states', self._on_joint_states, QOS)
        self.create_subscription(Imu, 'imu', self._on_imu, QOS)
        for i, leg in enumerate(LEGS):
            self.create_subscription(WrenchStamped, f'contact_forces/{leg}',
                                     lambda msg, i=i: self._on_force(i, msg), QOS)
        self.diagnostics.values['processed'] = 0

    def _apply_parameters(self, values: dict) -> None:
        self.core.rate_time_constant = float(values['posture_rate_time_constant'])
        self.core.contact_threshold = float(values['contact_force_threshold'])
        self.core.max_step = float(values['max_step'])
        self._tolerance = int(round(float(values['sync_tolerance']) * 1e9))
        self._use_forces = bool(values['use_contact_forces'])
        pose = [float(v) for v in values['initial_pose']]
        if pose != getattr(self, '_initial_pose', None):
            self._initial_pose = pose
            self.core.reset(pose)
        self._odom.header.frame_id = str(values['odom_frame'])
        self._odom.child_frame_id = str(values['base_frame'])
        self._publish_tf = bool(values['publish_tf'])
        transform = self._tf.msg.transforms[0]
        transform.header.frame_id = self._odom.header.frame_id
        transform.child_frame_id = self._odom.child_frame_id

    # -- inputs --------------------------------------------------------------------------

    def _on_joint_states(self, msg: JointState) -> None:
        stamp = stamp_ns(msg.header.stamp)
        try:
            position, velocity = self._joints.read(msg)
        except ValueError as error:
            self.diagnostics.reject('bad_joint_states', str(error))
            return
        if (reason := self._bounds.joints(position, velocity)) is not None:
            self.diagnostics.reject('implausible_joint_states', reason)
            return
        if self._window.ahead(stamp, 'joint_states'):
            return
        if self._join.add(stamp, (msg.header.stamp, position, velocity), self._republish):
            self._process()

    def _on_imu(self, msg: Imu) -> None:
        q = msg.orientation
        gyro = np.array([msg.angular_velocity.x, msg.angular_velocity.y,
                         msg.angular_velocity.z])
        try:
            rpy = rpy_from_quaternion(np.array([q.x, q.y, q.z, q.w]))
        except ValueError as error:
            self.diagnostics.reject('bad_imu', str(error))
            return
        if not all_finite(gyro, rpy):
            self.diagnostics.reject('bad_imu', 'non-finite angular velocity')
            return
        if (reason := self._bounds.imu(gyro)) is not None:
            self.diagnostics.reject('implausible_imu', reason)
            return
        stamp = stamp_ns(msg.header.stamp)
        if self._window.ahead(stamp, 'imu'):
            return
        if not self._imu.add(stamp, (rpy[0], rpy[1], gyro)):
            self.diagnostics.reject('out_of_order', 'imu stamp')
            return
        if self._join:
            self._process()

    def _on_force(self, leg: int, msg: WrenchStamped) -> None:
        if self._window.ahead(stamp_ns(msg.header.stamp), f'contact_forces/{LEGS[leg]}'):
            return
        if store_contact_force(self._forces[leg], LEGS[leg], msg, self.diagnostics,
                               self._bounds) and self._join:
            self._process()

    def _restart_time(self) -> None:
        self.run_deferred()
        self._join.reset()
        self._imu.clear()
        for buffer in self._forces:
            buffer.clear()
        self._silent.restart()
        self.core.restart_time()

    def _newest_inputs(self) -> dict:
        """Newest stamp of each sensor topic (the silent-input report)."""
        newest = {'joint_states': self._join.newest, 'imu': self._imu.newest_stamp}
        if self._use_forces:
            newest.update({f'contact_forces/{leg}': buffer.newest_stamp
                           for leg, buffer in zip(LEGS, self._forces, strict=True)})
        return newest

    def _republish(self) -> None:
        self.run_deferred()
        self.plane_pub.publish(self._plane)
        self.posture_pub.publish(self._posture_writer.msg)
        self.odom_pub.publish(self._odom)
        self.stability_pub.publish(self._stability_writer.msg)

    def _sensors_of(self, stamp: int):
        """(imu, forces or None) of ``stamp``, or None while one is missing."""
        imu = self._imu.find(stamp, self._tolerance)
        if imu is None:
            return None
        if not self._use_forces:
            return imu, None
        found = [buffer.find(stamp, self._tolerance) for buffer in self._forces]
        if any(force is None for force in found):
            return None
        return imu, np.array(found)

    def _process(self) -> None:
        """Estimate every pending stamp whose imu (and forces) are in, oldest first."""
        while (joined := self._join.pop_ready()) is not None:
            stamp, (stamp_msg, position, velocity), (imu, forces) = joined
            self._estimate(stamp, stamp_msg, position, velocity, imu, forces)

    def _estimate(self, stamp, stamp_msg, position, velocity, imu, forces) -> None:
        self.run_deferred()   # the odometry of the previous stamp integrates first
        roll, pitch, gyro = imu
        try:
            out = self.core.posture(stamp, position, roll, pitch, forces)
        except (ValueError, np.linalg.LinAlgError) as error:
            self.diagnostics.reject('estimation_failed', str(error))
            return
        estimate = out.estimate
        if not all_finite(estimate.posture, estimate.plane_normal, estimate.plane_centroid,
                          out.posture_rate):
            self.diagnostics.reject('estimation_failed', 'non-finite posture')
            return
        self._join.last_answered = stamp
        # The control chain first; odometry feeds only the trajectory controller.
        self._publish_plane(stamp_msg, estimate)
        writer = self._posture_writer
        writer.position[:] = estimate.posture
        writer.velocity[:] = out.posture_rate
        self.posture_pub.publish(writer.stamped(stamp_msg))
        # The stability margin and odometry feed only users and the trajectory controller
        # (one step later): they wait until the executor is idle.
        self.defer(lambda: self._monitor(stamp_msg, out, position, velocity, gyro))

    def _monitor(self, stamp_msg, out: PostureOutput, position, velocity, gyro) -> None:
        try:
            margin = self.core.margin(out, position)
        except ValueError as error:
            self.diagnostics.reject('margin_failed', str(error))
            margin = 0.0
        self._publish_stability(stamp_msg, out, margin)
        self._update_diagnostics(out, margin)
        try:
            odometry = self.core.odometry(out.estimate, position, velocity, gyro)
        except (ValueError, np.linalg.LinAlgError) as error:
            self.diagnostics.reject('odometry_failed', str(error))
            return
        self._publish_odom(stamp_msg, odometry)
        self.diagnostics.values['odometry_residual'] = f'{odometry.odometry_residual:.2e}'

    # -- outputs -------------------------------------------------------------------------

    def _publish_plane(self, stamp_msg, estimate) -> None:
        plane = self._plane
        plane.header.stamp = stamp_msg
        c = estimate.plane_centroid
        plane.pose.position.x, plane.pose.position.y, plane.pose.position.z = (
            float(c[0]), float(c[1]), float(c[2]))
        q = plane_quaternion(np.asarray(estimate.plane_normal, dtype=float))
        o = plane.pose.orientation
        o.x, o.y, o.z, o.w = float(q[0]), float(q[1]), float(q[2]), float(q[3])
        self.plane_pub.publish(plane)

    def _publish_odom(self, stamp_msg, out: OdometryOutput) -> None:
        if not all_finite(out.position, out.attitude, out.linear_velocity):
            self.diagnostics.reject('odometry_failed', 'non-finite odometry')
            return
        odom = self._odom
        odom.header.stamp = stamp_msg
        p = odom.pose.pose.position
        p.x, p.y, p.z = (float(v) for v in out.position)
        q = quaternion_from_rpy(*out.attitude)
        o = odom.pose.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in q)
        lin, ang = odom.twist.twist.linear, odom.twist.twist.angular
        lin.x, lin.y, lin.z = (float(v) for v in out.linear_velocity)
        ang.x, ang.y, ang.z = (float(v) for v in out.angular_velocity)
        self.odom_pub.publish(odom)
        if self._publish_tf:
            # Not on a lock-step repeat (_republish): tf2 warns of repeated stamps.
            set_transform(self._tf.msg.transforms[0], (p.x, p.y, p.z), (o.x, o.y, o.z, o.w))
            self.tf_pub.publish(self._tf.stamped(stamp_msg))

    def _publish_stability(self, stamp_msg, out: PostureOutput, margin: float) -> None:
        estimate = out.estimate
        eta, theta = float(estimate.eta_s), float(estimate.theta_s)
        values = np.concatenate(([margin, eta, theta, longitudinal_slope(eta, theta)],
                                 out.in_contact.astype(float), out.normal_forces))
        writer = self._stability_writer
        writer.position[:] = np.nan_to_num(values, nan=0.0, posinf=0.0, neginf=0.0)
        self.stability_pub.publish(writer.stamped(stamp_msg))

    def _update_diagnostics(self, out: PostureOutput, margin: float) -> None:
        diagnostics = self.diagnostics
        diagnostics.values['processed'] += 1
        diagnostics.values['force_angle_margin'] = f'{margin:.3f}'
        lifted = [leg for leg, c in zip(LEGS, out.in_contact, strict=True) if not c]
        diagnostics.condition('contact', WARN if lifted else None,
                              f'wheels out of contact: {", ".join(lifted)}')
        diagnostics.condition('margin', ERROR if margin <= 0.0 else None,
                              f'tipping: force-angle margin {margin:.3f} rad')


def main(args=None) -> int:
    return run_nodes([StateEstimator], args=args)


if __name__ == '__main__':
    sys.exit(main())
