"""The simulated Hylos: a pure PyBullet world (no rclpy) that the bridge node wraps.

:class:`HylosWorld` takes a ``BulletClient`` (DIRECT by default, GUI on request), loads
the terrain and the URDF of :mod:`hylos_description.urdf`, spawns the rover settled on
the ground, applies joint commands within the limits of hylos.yaml, steps the physics
and returns a :class:`Readings` of every sensor (docs/design.md: Conventions, Topic contract).
"""

import contextlib
import ctypes
import functools
import math
import os
import sys
import tempfile
from collections import deque
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pybullet
from hylos_description.geometry import JOINT_NAMES, LEGS, Geometry, load_default_geometry
from hylos_description.rotations import (
    quaternion_from_rpy,
    rotation_matrix,
    rpy_from_matrix,
    rpy_from_quaternion,
)
from hylos_description.urdf import robot_urdf
from pybullet_utils.bullet_client import BulletClient

from hylos_sim_bridge.terrain import Terrain, flat

GRAVITY = 9.81
# Steering servo: rate = k (gamma_d - gamma), saturated at the steering rate limit.
STEER_GAIN = 50.0
# Share of the remaining travel a leg joint may cover in one physics step near a limit.
LIMIT_APPROACH = 0.5
SETTLE_TIME = 0.25
# Leg servo: rate = commanded rate + LEG_GAIN (reference - angle), 1/s and rad.
LEG_GAIN = 20.0
LEG_WINDUP = 0.02
SPAWN_CLEARANCE = 0.001
# Constraint force mixing of the whole world: 1e-4 gives each wheel about 0.23 mm of
# sinkage under its 29 N share (about 1.3e5 N/m, a hard tyre). It also softens the joint
# motors, which the leg servo's position loop makes up for.
DEFAULT_CFM = 1e-4


@dataclass(frozen=True)
class Friction:
    """Coefficients of the wheel-ground contact (Bullet's lateral, rolling, spinning)."""

    lateral: float = 1.0
    rolling: float = 0.0
    spinning: float = 0.0

    def __post_init__(self):
        for key in ('lateral', 'rolling', 'spinning'):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'friction.{key} must be finite and >= 0, got {value!r}')


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of the sensor errors; all zero gives exact readings."""

    attitude: float = 0.0          # roll and pitch of the inclinometer, rad
    gyro: float = 0.0              # rad/s
    accel: float = 0.0             # m/s^2
    encoder_resolution: float = 0.0  # joint positions rounded to this step, rad (0: off)
    joint_velocity: float = 0.0    # rad/s
    contact_force: float = 0.0     # N, per component

    def __post_init__(self):
        for key in ('attitude', 'gyro', 'accel', 'encoder_resolution', 'joint_velocity',
                    'contact_force'):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'noise.{key} must be finite and >= 0, got {value!r}')


@dataclass(frozen=True, eq=False)
class Readings:
    """Everything the robot senses at one instant, plus the ground truth.

    Vectors with a leg axis are (4, ...) in the order fl, fr, rl, rr; joints are (16,)
    in JOINT_NAMES order (``joint_effort``: the motor torques of the last physics step).
    The IMU reads roll and pitch, the body rate in base_link and the specific force
    R^T (a + g) in base_link, a being the mean acceleration of G since the previous
    reading. ``contact_force`` is the force the ground applies on each
    wheel (sum over its contact points of the normal and both friction forces) in
    base_link, ``contact_torque`` its moment about the wheel centre, in base_link.
    Everything that samples the contact (forces, torques, ``wheel_slip``, the contact
    flags) covers the physics steps of the last control period: forces, torques and slip
    are their means over those steps, ``wheel_in_contact`` and ``body_in_contact`` are
    true when the contact existed in any of them.
    """

    time: float
    joint_position: np.ndarray
    joint_velocity: np.ndarray
    joint_effort: np.ndarray
    imu_roll_pitch: np.ndarray
    imu_angular_velocity: np.ndarray
    imu_linear_acceleration: np.ndarray
    contact_force: np.ndarray
    contact_torque: np.ndarray
    wheel_in_contact: np.ndarray
    body_in_contact: bool
    position: np.ndarray
    orientation: np.ndarray
    linear_velocity: np.ndarray
    angular_velocity: np.ndarray
    wheel_slip: np.ndarray

    @property
    def rpy(self) -> np.ndarray:
        """True (roll, pitch, yaw) of base_link in odom."""
        return rpy_from_quaternion(self.orientation)


@contextlib.contextmanager
def _c_stdout_to_devnull():
    """PyBullet's C code prints ``argv[0]=`` on every DIRECT connection, to the process's
    standard output: in a campaign's progress bar or a scenario's table one line per
    world. Its file descriptor points to /dev/null meanwhile, C's buffer flushed before it
    points back."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, 'wb') as null:
            os.dup2(null.fileno(), 1)
        try:
            yield
        finally:
            ctypes.CDLL(None).fflush(None)
            os.dup2(saved, 1)
    finally:
        os.close(saved)


def nominal_wheel_centres(geometry: Geometry, alpha=None, beta=None) -> np.ndarray:
    """Wheel centres r_i in base_link (eq. 20), (4, 3); nominal posture by default."""
    alpha = geometry.alpha_nominal if alpha is None else np.asarray(alpha, dtype=float)
    beta = geometry.beta_nominal if beta is None else np.asarray(beta, dtype=float)
    reach = np.column_stack((geometry.l1 * np.cos(alpha) + geometry.l2 * np.cos(alpha + beta),
                             np.zeros(4),
                             geometry.l1 * np.sin(alpha) + geometry.l2 * np.sin(alpha + beta)))
    return geometry.hips + reach


def leg_angles(geometry: Geometry, reach: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(alpha, beta), each (4,), that put each wheel centre at ``reach`` (4, 2): its
    (x, z) from the hip in base_link, the inverse of eq. 20 with the knee on the side of
    the nominal leg (sign of beta kept). Out of reach, the leg stretches towards it; the
    angles are clipped to the joint limits of hylos.yaml."""
    g = geometry
    reach = np.asarray(reach, dtype=float)
    dx, dz = reach[:, 0], reach[:, 1]
    cos_beta = (dx * dx + dz * dz - g.l1 ** 2 - g.l2 ** 2) / (2.0 * g.l1 * g.l2)
    beta = np.sign(g.beta_nominal) * np.arccos(np.clip(cos_beta, -1.0, 1.0))
    alpha = np.arctan2(dz, dx) - np.arctan2(g.l2 * np.sin(beta), g.l1 + g.l2 * np.cos(beta))
    # Rear legs live near alpha = pi (DESIGN.md section 3): unwrap towards the nominal.
    alpha = g.alpha_nominal + np.remainder(alpha - g.alpha_nominal + math.pi,
                                           2.0 * math.pi) - math.pi
    return (np.clip(alpha, g.alpha_min, g.alpha_max), np.clip(beta, g.beta_min, g.beta_max))


def _matrix(quaternion) -> np.ndarray:
    return np.array(pybullet.getMatrixFromQuaternion(quaternion)).reshape(3, 3)


def _rows_cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # np.cross checks and moves axes for tens of microseconds; this runs at every read.
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _rows_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a * b).sum(axis=-1, keepdims=True)


class HylosWorld:
    """PyBullet world with one Hylos rover on a terrain, stepped at ``physics_rate``.

    The rover is commanded like the real robot: rates for alpha, beta and the wheels,
    angles for the steering joints (:meth:`set_command`). :meth:`step` advances the
    physics; :meth:`read` returns the sensors at the current time. The contact is
    sampled after every physics step and read as the mean over the last
    round(physics_rate / control_rate) steps (one control period): a single step's
    contact forces swing by tens of newtons as the solver moves the load of the
    statically indeterminate stance between the diagonals, and a force loop closed on
    one-step samples turns that into a limit cycle.
    """

    def __init__(self, geometry: Geometry | None = None, terrain: Terrain | None = None,
                 physics_rate: float = 400.0, friction: Friction = Friction(),
                 noise: SensorNoise = SensorNoise(), seed: int = 0,
                 client: BulletClient | None = None, gui: bool = False,
                 cfm: float = DEFAULT_CFM, control_rate: float = 100.0):
        if not (math.isfinite(physics_rate) and 100.0 <= physics_rate <= 5000.0):
            raise ValueError(f'physics_rate must be in [100, 5000] Hz, got {physics_rate!r}')
        if not (math.isfinite(control_rate) and 0.0 < control_rate <= physics_rate):
            raise ValueError(f'control_rate must be in (0, physics_rate], got '
                             f'{control_rate!r}')
        if not (math.isfinite(cfm) and 0.0 <= cfm <= 0.01):
            raise ValueError(f'cfm must be in [0, 0.01], got {cfm!r}')
        self.geometry = geometry or load_default_geometry()
        self.terrain = terrain or flat()
        self.physics_rate = float(physics_rate)
        self.dt = 1.0 / self.physics_rate
        self.friction = friction
        self.noise = noise
        self._rng = np.random.default_rng(int(seed))
        if client is None and gui and sys.platform.startswith('linux') \
                and not os.environ.get('DISPLAY'):
            # PyBullet would exit the whole process on a failed GUI connection.
            raise ValueError('gui requested but no display (DISPLAY is not set)')
        if client is None and not gui:
            with _c_stdout_to_devnull():
                client = BulletClient(pybullet.DIRECT)
        self.client = client or BulletClient(pybullet.GUI)
        c = self.client
        # The calls made at every physics step, bound once: BulletClient builds a new
        # functools.partial on every attribute access.
        self._call = SimpleNamespace(**{
            name: functools.partial(getattr(pybullet, name), physicsClientId=c._client)
            for name in ('getJointStates', 'setJointMotorControlArray', 'stepSimulation',
                         'getContactPoints', 'getLinkStates', 'getBasePositionAndOrientation')})
        c.resetSimulation()
        c.setGravity(0.0, 0.0, -GRAVITY)
        # Bullet's sequential-impulse solver, not its MLCP (Dantzig): the MLCP bounds
        # friction by a lagged normal impulse and let wheels pull up to 8 times the
        # Coulomb limit. The global CFM makes the ground compliant (docs/sim.md): rigid,
        # a 20 um leg-length error put the whole load on one diagonal pair of wheels.
        c.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSubSteps=0,
                                    constraintSolverType=pybullet.CONSTRAINT_SOLVER_LCP_SI,
                                    globalCFM=cfm)
        self.terrain_id = self._load_terrain(self.terrain)
        self.robot = self._load_robot()
        # (contact points, wheel link states, base orientation) after each physics step.
        self._samples = deque(maxlen=max(1, round(self.physics_rate / control_rate)))
        self.steps = 0
        self._command_rates = np.zeros(16)
        self._steer_target = np.zeros(4)
        self._leg_reference = np.zeros(8)
        self._last_velocity = np.zeros(3)
        self._last_velocity_step = 0
        self._acceleration = np.zeros(3)
        self.spawn(0.0, 0.0, 0.0)

    # -- construction ---------------------------------------------------------------

    def _load_terrain(self, terrain: Terrain) -> int:
        c = self.client
        if terrain.is_plane:
            shape = c.createCollisionShape(pybullet.GEOM_PLANE,
                                           planeNormal=terrain.normal.tolist())
            body = c.createMultiBody(0.0, shape)
        else:
            heights = terrain.heights
            rows, cols = heights.shape
            # Bullet's grid index runs along x fastest (data[ix + iy * nx]).
            shape = c.createCollisionShape(
                pybullet.GEOM_HEIGHTFIELD,
                meshScale=[terrain.cell_size, terrain.cell_size, 1.0],
                heightfieldData=heights.ravel().tolist(),
                numHeightfieldRows=cols, numHeightfieldColumns=rows)
            # Bullet centres the grid on its bounding box: move it back to the grid's
            # place in odom.
            x_min, x_max, y_min, y_max = terrain.extent
            centre = [(x_min + x_max) / 2.0, (y_min + y_max) / 2.0,
                      (float(heights.min()) + float(heights.max())) / 2.0]
            body = c.createMultiBody(0.0, shape, basePosition=centre)
        c.changeDynamics(body, -1, lateralFriction=1.0, rollingFriction=0.0,
                         spinningFriction=0.0, restitution=0.0)
        return body

    def _load_robot(self) -> int:
        c = self.client
        handle, path = tempfile.mkstemp(suffix='.urdf', prefix='hylos_')
        try:
            with os.fdopen(handle, 'w', encoding='utf-8') as stream:
                stream.write(robot_urdf(self.geometry))
            flags = pybullet.URDF_USE_IMPLICIT_CYLINDER | pybullet.URDF_USE_INERTIA_FROM_FILE
            robot = c.loadURDF(path, [0.0, 0.0, 1.0], flags=flags)
        finally:
            os.unlink(path)
        index = {}
        for j in range(c.getNumJoints(robot)):
            info = c.getJointInfo(robot, j)
            index[info[1].decode()] = j
        missing = [name for name in JOINT_NAMES if name not in index]
        if missing:
            raise RuntimeError(f'URDF lacks joints {missing}')
        self.joint_index = [index[name] for name in JOINT_NAMES]
        self.wheel_links = [index[f'{leg}_wheel'] for leg in LEGS]
        # Leg index of each link, -1 for the platform (link -1, the last entry) and the
        # legs' other links.
        self._wheel_of_link = np.full(c.getNumJoints(robot) + 1, -1)
        self._wheel_of_link[self.wheel_links] = np.arange(4)
        c.changeDynamics(robot, -1, linearDamping=0.0, angularDamping=0.0)
        for link in self.wheel_links:
            c.changeDynamics(robot, link, lateralFriction=self.friction.lateral,
                             rollingFriction=self.friction.rolling,
                             spinningFriction=self.friction.spinning, restitution=0.0)
        g = self.geometry
        self._effort_list = [g.leg_effort, g.leg_effort, g.steer_effort, g.wheel_effort] * 4
        self._steer = np.arange(2, 16, 4)
        # The leg joints: alpha of fl, fr, rl, rr, then beta of each.
        self._legs = np.concatenate((np.arange(0, 16, 4), np.arange(1, 16, 4)))
        self._leg_min = np.concatenate((g.alpha_min, g.beta_min)).astype(float)
        self._leg_max = np.concatenate((g.alpha_max, g.beta_max)).astype(float)
        return robot

    # -- time -------------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulated seconds since the last spawn."""
        return self.steps * self.dt

    # -- spawning -----------------------------------------------------------------------

    def ground_heights(self, x, y) -> np.ndarray:
        """Terrain heights under (x, y) by ray tests against the simulated ground (the
        robot is ignored only while it is parked away, as during :meth:`spawn`)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        y = np.atleast_1d(np.asarray(y, dtype=float))
        top, bottom = 100.0, -100.0
        heights = self.terrain.height(x, y)
        for start in range(0, x.size, pybullet.MAX_RAY_INTERSECTION_BATCH_SIZE):
            sl = slice(start, start + pybullet.MAX_RAY_INTERSECTION_BATCH_SIZE)
            froms = [[a, b, top] for a, b in zip(x[sl], y[sl], strict=True)]
            tos = [[a, b, bottom] for a, b in zip(x[sl], y[sl], strict=True)]
            for k, hit in enumerate(self.client.rayTestBatch(froms, tos)):
                if hit[0] == self.terrain_id:
                    heights[start + k] = hit[3][2]
        return heights

    def _wheel_rest_heights(self, centres_xy: np.ndarray, yaw: float) -> np.ndarray:
        """Lowest centre height of each wheel disc that keeps it above the ground."""
        g = self.geometry
        along = np.linspace(-g.wheel_radius, g.wheel_radius, 13)
        across = np.array([-0.5, 0.0, 0.5]) * g.wheel_width
        heading = np.array([math.cos(yaw), math.sin(yaw)])
        side = np.array([-heading[1], heading[0]])
        s, w = np.meshgrid(along, across)
        s, w = s.ravel(), w.ravel()
        rests = np.empty(len(centres_xy))
        for i, (cx, cy) in enumerate(centres_xy):
            px = cx + s * heading[0] + w * side[0]
            py = cy + s * heading[1] + w * side[1]
            ground = self.ground_heights(px, py)
            rests[i] = np.max(ground + np.sqrt(np.maximum(g.wheel_radius ** 2 - s * s, 0.0)))
        return rests

    def spawn(self, x: float, y: float, yaw: float) -> None:
        """Place the rover at (x, y, yaw) at rest on the ground, every wheel touching:
        base_link (G) at (x, y) seen from above, so that the world pose of base_link is the
        start pose the odometry starts at (DESIGN.md section 3, docs/design.md).

        The platform is parallel to the plane that best fits the rest heights of the four
        wheel centres, with G at the nominal height above it (the nominal wheel centre
        offset along its normal, i.e. z_g over the contact plane) and the nominal half
        wheelbases; each leg is then set (:func:`leg_angles`) so that its wheel rests on
        the ground under it, SPAWN_CLEARANCE above. The physics settles for SETTLE_TIME
        with the legs held: the rover is neither dropped nor left on three wheels. Time
        restarts at 0.
        """
        for value, key in ((x, 'x'), (y, 'y'), (yaw, 'yaw')):
            if not math.isfinite(value):
                raise ValueError(f'spawn: {key} must be finite, got {value!r}')
        c, g = self.client, self.geometry
        c.resetBasePositionAndOrientation(self.robot, [x, y, 1.0e4], [0, 0, 0, 1])
        nominal = nominal_wheel_centres(g)
        local = nominal.copy()
        height = -float(np.mean(nominal[:, 2]))    # G above the wheel centres' plane
        roll = pitch = 0.0
        origin = np.array([x, y, 0.0])
        for _ in range(3):
            rotation = rotation_matrix(roll, pitch, yaw)
            centres = origin + local @ rotation.T
            rests = self._wheel_rest_heights(centres[:, :2], yaw) + SPAWN_CLEARANCE
            # Least-squares plane z = a + b x + c y through the rest heights.
            design = np.column_stack((np.ones(4), centres[:, :2]))
            a, b, cc = np.linalg.lstsq(design, rests, rcond=None)[0]
            normal = np.array([-b, -cc, 1.0]) / math.sqrt(1.0 + b * b + cc * cc)
            roll, pitch = _roll_pitch_from_normal(normal, yaw)
            rotation = rotation_matrix(roll, pitch, yaw)
            # G straight above (x, y): the foot of its normal lies uphill of it.
            foot = np.array([x, y]) - height * normal[:2]
            origin = np.array([*foot, a + b * foot[0] + cc * foot[1]]) + height * normal
            # Each wheel centre along the platform's z axis from its nominal place, down to
            # its own rest height: z_world(p + s e_z) = rest.
            base = origin + nominal @ rotation.T
            drop = (rests - base[:, 2]) / rotation[2, 2]
            alpha, beta = leg_angles(g, (nominal - g.hips)[:, [0, 2]]
                                     + np.column_stack((np.zeros(4), drop)))
            local = nominal_wheel_centres(g, alpha, beta)
        # The first touch: the lowest point of the platform where no wheel is below ground.
        centres = origin + local @ rotation.T
        rests = self._wheel_rest_heights(centres[:, :2], yaw) + SPAWN_CLEARANCE
        origin[2] += float(np.max(rests - centres[:, 2]))
        angles = np.zeros(16)
        angles[0::4], angles[1::4] = alpha, beta
        for joint, angle in zip(self.joint_index, angles, strict=True):
            c.resetJointState(self.robot, joint, float(angle), 0.0)
        self._leg_reference = angles[self._legs].copy()
        c.resetBasePositionAndOrientation(self.robot, origin.tolist(),
                                          quaternion_from_rpy(roll, pitch, yaw).tolist())
        c.resetBaseVelocity(self.robot, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        self.set_command(np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4))
        for _ in range(int(round(SETTLE_TIME * self.physics_rate))):
            self._step_once()
        self.steps = 0
        self._last_velocity = np.array(c.getBaseVelocity(self.robot)[0])
        self._last_velocity_step = 0
        self._acceleration = np.zeros(3)

    # -- actuation ----------------------------------------------------------------------

    def set_command(self, alpha_rate, beta_rate, steer_angle, wheel_rate) -> None:
        """Hold these until the next command: joint rates of alpha, beta and the wheels
        (rad/s), steering angles (rad), each (4,) in leg order, saturated to hylos.yaml's
        rate and angle limits. Non-finite values raise ValueError."""
        g = self.geometry
        values = [np.asarray(v, dtype=float) for v in (alpha_rate, beta_rate, steer_angle,
                                                        wheel_rate)]
        for value, key in zip(values, ('alpha_rate', 'beta_rate', 'steer_angle',
                                       'wheel_rate'), strict=True):
            if value.shape != (4,) or not np.all(np.isfinite(value)):
                raise ValueError(f'{key}: need 4 finite values, got {value.tolist()}')
        rates = np.zeros(16)
        rates[0::4] = np.clip(values[0], -g.leg_rate, g.leg_rate)
        rates[1::4] = np.clip(values[1], -g.leg_rate, g.leg_rate)
        rates[3::4] = np.clip(values[3], -g.wheel_rate, g.wheel_rate)
        self._command_rates = rates
        self._steer_target = np.clip(values[2], g.steer_min, g.steer_max)

    def _step_once(self) -> None:
        call, robot = self._call, self.robot
        q = np.array([state[0] for state in call.getJointStates(robot, self.joint_index)])
        rates = self._command_rates.copy()
        g = self.geometry
        steer, legs = self._steer, self._legs
        rates[steer] = np.minimum(np.maximum(STEER_GAIN * (self._steer_target - q[steer]),
                                             -g.steer_rate), g.steer_rate)
        q_legs = q[legs]
        # Leg servos track the integral of the commanded rate, as a motor drive with an
        # encoder loop does: without it the loaded joints creep through the solver's
        # compliance and the stance slowly twists. The reference stays near the joint
        # so that a stalled joint does not wind up.
        reference = np.minimum(np.maximum(self._leg_reference + rates[legs] * self.dt,
                                          q_legs - LEG_WINDUP), q_legs + LEG_WINDUP)
        self._leg_reference = reference
        leg_rates = np.minimum(np.maximum(rates[legs] + LEG_GAIN * (reference - q_legs),
                                          -g.leg_rate), g.leg_rate)
        # Slow leg joints down as they reach a limit so they stop on it, never past it.
        approach = LIMIT_APPROACH * self.physics_rate
        rates[legs] = np.minimum(np.maximum(leg_rates, approach * (self._leg_min - q_legs)),
                                 approach * (self._leg_max - q_legs))
        call.setJointMotorControlArray(robot, self.joint_index, pybullet.VELOCITY_CONTROL,
                                       targetVelocities=rates.tolist(),
                                       forces=self._effort_list)
        call.stepSimulation()
        self.steps += 1
        # Only the raw tuples here (about 12 us); read() reduces the period at once.
        self._samples.append((call.getContactPoints(bodyA=robot, bodyB=self.terrain_id),
                              call.getLinkStates(robot, self.wheel_links,
                                                 computeLinkVelocity=1),
                              call.getBasePositionAndOrientation(robot)[1]))

    def step(self, count: int = 1) -> None:
        """Advance the physics by ``count`` steps of 1 / physics_rate."""
        for _ in range(int(count)):
            self._step_once()

    # -- sensing ------------------------------------------------------------------------

    def base_position(self) -> np.ndarray:
        """Ground truth: the position of G in world, without a sensor reading (no noise
        drawn, so the seeded readings stay those of one read per control step)."""
        return np.array(self.client.getBasePositionAndOrientation(self.robot)[0])

    def read(self) -> Readings:
        """The sensors at :attr:`time` (noise drawn from the seeded generator)."""
        c, noise, rng = self.client, self.noise, self._rng
        states = c.getJointStates(self.robot, self.joint_index)
        q = np.array([s[0] for s in states])
        qd = np.array([s[1] for s in states])
        effort = np.array([s[3] for s in states])
        position, orientation = c.getBasePositionAndOrientation(self.robot)
        velocity, omega = c.getBaseVelocity(self.robot)
        position, velocity, omega = np.array(position), np.array(velocity), np.array(omega)
        rotation = _matrix(orientation)
        if self.steps != self._last_velocity_step:
            elapsed = (self.steps - self._last_velocity_step) * self.dt
            self._acceleration = (velocity - self._last_velocity) / elapsed
            self._last_velocity, self._last_velocity_step = velocity, self.steps

        forces, torques, slip, in_contact, body_contact = self._contacts()

        roll, pitch, _ = rpy_from_matrix(rotation)
        body_omega = rotation.T @ omega
        specific_force = rotation.T @ (self._acceleration + np.array([0.0, 0.0, GRAVITY]))
        joint_position = q.copy()
        joint_velocity = qd.copy()
        roll_pitch = np.array([roll, pitch])
        if noise.encoder_resolution > 0.0:
            step = noise.encoder_resolution
            joint_position = np.round(joint_position / step) * step
        if noise.joint_velocity > 0.0:
            joint_velocity = joint_velocity + rng.normal(0.0, noise.joint_velocity, 16)
        if noise.attitude > 0.0:
            roll_pitch = roll_pitch + rng.normal(0.0, noise.attitude, 2)
        gyro = body_omega + (rng.normal(0.0, noise.gyro, 3) if noise.gyro > 0.0 else 0.0)
        accel = specific_force + (rng.normal(0.0, noise.accel, 3)
                                  if noise.accel > 0.0 else 0.0)
        measured_forces = forces + (rng.normal(0.0, noise.contact_force, (4, 3))
                                    if noise.contact_force > 0.0 else 0.0)
        return Readings(
            time=self.time, joint_position=joint_position, joint_velocity=joint_velocity,
            joint_effort=effort, imu_roll_pitch=roll_pitch, imu_angular_velocity=gyro,
            imu_linear_acceleration=accel, contact_force=measured_forces,
            contact_torque=torques, wheel_in_contact=in_contact,
            body_in_contact=body_contact, position=position,
            orientation=np.array(orientation), linear_velocity=rotation.T @ velocity,
            angular_velocity=body_omega, wheel_slip=slip)

    def _contacts(self):
        """Means over the sampled physics steps, per wheel: force of the ground on it and
        its moment about the wheel centre, both in base_link, and the slip speed; the
        contact flags of the wheels and the body (any step)."""
        samples = self._samples    # never empty: spawn() has stepped
        count = len(samples)
        rows = [(j, point[3], point[9], *point[7], point[10], *point[11], point[12],
                 *point[13], *point[5])
                for j, (points, _, _) in enumerate(samples) for point in points]
        table = np.array(rows, dtype=float).reshape(-1, 17)
        wheel = self._wheel_of_link[table[:, 1].astype(int)]
        body_contact = bool(np.any(wheel < 0))
        table, wheel = table[wheel >= 0], wheel[wheel >= 0]
        group = table[:, 0].astype(int) * 4 + wheel
        normal_force, normal = table[:, 2:3], table[:, 3:6]
        # contactNormalOnB points from the ground (B) to the wheel (A): the force on A.
        force = normal_force * normal + table[:, 6:7] * table[:, 7:10] \
            + table[:, 10:11] * table[:, 11:14]
        # Per (step, wheel): link frame position (the wheel centre) and orientation,
        # linear and angular velocity, in odom.
        links = np.array([(*link[4], *link[5], *link[6], *link[7])
                          for _, step_links, _ in samples for link in step_links])
        moment = _rows_cross(table[:, 14:17] - links[group, 0:3], force)
        weighted_normal = np.maximum(normal_force, 1e-9) * normal
        # Sums per (step, wheel), in odom.
        one_hot = (group[:, None] == np.arange(4 * count)).astype(float)
        sums = (one_hot.T @ np.hstack((force, moment, weighted_normal))).reshape(count, 4, 9)
        # Into base_link with the attitude of each step: R^T v.
        rotations = np.array([pybullet.getMatrixFromQuaternion(quaternion)
                              for _, _, quaternion in samples]).reshape(count, 3, 3)
        local = np.einsum('sij,swki->swkj', rotations, sums[..., :6].reshape(count, 4, 2, 3))
        forces, torques = np.moveaxis(local.mean(axis=0), 1, 0)
        in_contact = one_hot.any(axis=0).reshape(count, 4).any(axis=0)
        slip = self._wheel_slip(sums[..., 6:], links).mean(axis=0)
        return forces, torques, slip, in_contact, body_contact

    def _wheel_slip(self, normals: np.ndarray, links: np.ndarray) -> np.ndarray:
        """Speed of each wheel's material rim point p = c - r m (docs/design.md, Conventions,
        m = the contact normal projected on the wheel plane) relative to the ground,
        tangent to it, (steps, 4), from the force-weighted normals (steps, 4, 3) in odom
        and the wheel link states of those steps (:meth:`_contacts`). A wheel in the air
        at a step (normal zero) uses the vertical."""
        length = np.sqrt(_rows_dot(normals, normals))
        n = np.where(length > 0.0, normals / np.where(length > 0.0, length, 1.0),
                     np.array([0.0, 0.0, 1.0]))
        x, y, z, w = links[:, 3:7].T
        # Column y of the wheel link's rotation matrix: the spin axis.
        spin_axis = np.column_stack((2.0 * (x * y - z * w), 1.0 - 2.0 * (x * x + z * z),
                                     2.0 * (y * z + x * w))).reshape(n.shape)
        m = n - _rows_dot(n, spin_axis) * spin_axis
        m_length = np.sqrt(_rows_dot(m, m))
        upright = m_length > 1e-9
        offset = -self.geometry.wheel_radius * m / np.where(upright, m_length, 1.0)
        velocity = links[:, 7:10].reshape(n.shape)
        omega = links[:, 10:13].reshape(n.shape)
        v = velocity + _rows_cross(omega, offset)
        tangent = v - _rows_dot(v, n) * n
        return np.where(upright, np.sqrt(_rows_dot(tangent, tangent)), 0.0)[..., 0]

    def close(self) -> None:
        """Disconnect the physics server (the world cannot be used afterwards)."""
        try:
            self.client.disconnect()
        except pybullet.error:
            pass


def _roll_pitch_from_normal(normal: np.ndarray, yaw: float) -> tuple[float, float]:
    """Roll and pitch of a platform at ``yaw`` whose z axis is ``normal`` (odom):
    Rz(yaw)^T n = Ry(pitch) Rx(roll) e_z = (cos r sin p, -sin r, cos r cos p)."""
    cy, sy = math.cos(yaw), math.sin(yaw)
    nx = cy * normal[0] + sy * normal[1]
    ny = -sy * normal[0] + cy * normal[1]
    roll = -math.asin(max(-1.0, min(1.0, ny)))
    pitch = math.atan2(nx, normal[2])
    return roll, pitch
