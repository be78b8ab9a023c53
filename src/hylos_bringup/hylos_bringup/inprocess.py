"""``run_scenario --transport inprocess``: the whole closed loop in one Python process.

HylosWorld and the ROS-free cores of the four control nodes, stepped in the lock-step
order of the ROS pipeline (DESIGN.md section 5), with no DDS and no rclpy: at each t_k
the world is read; the estimator's posture goes to the posture controller, whose pi_dot
goes with the sensors and the cmd_vel of t_k-1 to the solver; the world applies the
command and steps to t_k+1; then (off the control chain, as the estimator defers it) the
odometry of t_k gives the trajectory controller's cmd_vel of t_k, used at t_k+1.

Every value reaches a core in the form the topic would have carried: angles travel as
the quaternions the messages hold (imu, contact_plane, odom, reference_path), stamps as
integer nanoseconds. So the same scenario and seed give the same ground truth as the ROS
transport, bit for bit (test/test_inprocess.py); a difference would be logic living in a
node adapter. Writes the same results folder (summary.json, timeseries.csv, plots),
without the bag.
"""

import math
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import yaml
from hylos_common.parameter_spec import load_spec
from hylos_description.geometry import LEGS, load_default_geometry
from hylos_description.rotations import quaternion_from_rpy, rpy_from_quaternion
from hylos_posture.model.kinematics import Configuration
from hylos_posture.nodes.common import plane_normal_from_quaternion, plane_quaternion
from hylos_posture.nodes.inverse_velocity_solver import (
    InverseVelocitySolverCore,
    JointCommand,
)
from hylos_posture.nodes.posture_controller import PostureControllerCore
from hylos_posture.nodes.state_estimator import StateEstimatorCore
from hylos_posture.nodes.trajectory_controller import (
    ReferencePath,
    TrajectoryControllerCore,
    path_arrays,
)
from hylos_sim_bridge.terrain import make_terrain
from hylos_sim_bridge.world import Friction, HylosWorld, SensorNoise

from hylos_bringup import analysis
from hylos_bringup.config import config_path
from hylos_bringup.reference_path import path_message
from hylos_bringup.run_scenario import TIP_HOLD, Progress, results_folder, write_results
from hylos_bringup.scenario import (
    Scenario,
    node_parameters,
    validate_terrain,
)

NANO = 1_000_000_000
SPEC_PACKAGES = {'sim_bridge': 'hylos_sim_bridge', 'state_estimator': 'hylos_posture',
                 'posture_controller': 'hylos_posture', 'trajectory_controller': 'hylos_posture',
                 'inverse_velocity_solver': 'hylos_posture'}
_STEER = np.arange(2, 16, 4)


def _flatten(tree: dict, prefix: str = '') -> dict:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f'{prefix}{key}.'))
        else:
            out[f'{prefix}{key}'] = value
    return out


def node_values(scenario: Scenario) -> dict[str, dict]:
    """Per node, the parameters its process gets: its spec's defaults, nodes.yaml, then
    the scenario's overrides (run_scenario's ``-p node:name:=value``), each checked
    against the spec as the node checks it (ValueError naming the bad one)."""
    document = yaml.safe_load(config_path('nodes.yaml').read_text(encoding='utf-8'))
    values = {}
    for node, overrides in node_parameters(scenario).items():
        spec = load_spec(SPEC_PACKAGES[node], node)
        values[node] = spec.defaults()
        values[node].update(_flatten((document.get(node) or {}).get('ros__parameters') or {}))
        values[node].update(overrides)
        for name, value in values[node].items():
            if name == 'use_sim_time' or name.startswith('terrain.'):
                continue   # rclpy's own; the terrain's, checked by make_terrain
            try:
                problem = spec[name].check(value)
            except KeyError:
                problem = 'no such parameter'
            if problem:
                raise ValueError(f'parameters.{node}.{name}: {problem}')
    return values


def _quaternion(values) -> SimpleNamespace:
    x, y, z, w = (float(v) for v in values)
    return SimpleNamespace(x=x, y=y, z=z, w=w)


def _plane_on_the_wire(normal: np.ndarray) -> np.ndarray:
    """The contact-plane normal as the controllers read it back from its quaternion."""
    received = plane_normal_from_quaternion(*(float(v) for v in plane_quaternion(
        np.asarray(normal, dtype=float))))
    return received / float(np.linalg.norm(received))


def reference_path(scenario: Scenario) -> ReferencePath:
    """The trajectory controller's path, decoded from the scenario's ``reference_path``
    message as the controller decodes it."""
    return ReferencePath.make(*path_arrays(path_message(scenario)))


class Pipeline:
    """The four cores, configured from the nodes' parameters, and one lock-step step."""

    def __init__(self, values: dict[str, dict], path: ReferencePath):
        geometry = load_default_geometry()
        p = values['state_estimator']
        self.estimator = StateEstimatorCore(geometry)
        self.estimator.rate_time_constant = float(p['posture_rate_time_constant'])
        self.estimator.contact_threshold = float(p['contact_force_threshold'])
        self.estimator.max_step = float(p['max_step'])
        self.estimator.reset([float(v) for v in p['initial_pose']])
        self.use_forces = bool(p['use_contact_forces'])
        p = values['posture_controller']
        self.posture = PostureControllerCore(geometry)
        self.posture.configure(p)
        p = values['trajectory_controller']
        self.trajectory = TrajectoryControllerCore()
        self.trajectory.mode = p['mode']
        self.trajectory.gains = np.array(p['gains'], dtype=float)
        self.trajectory.max_linear = float(p['max_linear_speed'])
        self.trajectory.max_yaw_rate = float(p['max_yaw_rate'])
        self.trajectory.constant_velocity = np.array(p['constant_velocity'], dtype=float)
        self.trajectory.set_path(path)
        p = values['inverse_velocity_solver']
        self.solver = InverseVelocitySolverCore(geometry)
        self.solver.configure(p)
        self.cmd_vel_timeout = int(float(p['cmd_vel_timeout']) * 1e9)
        self.cmd_vel = None            # (stamp ns, value) of the newest cmd_vel
        self.odometry_job = None

    def control(self, stamp: int, reading, imu_yaw: float) -> tuple[np.ndarray, np.ndarray,
                                                                     dict]:
        """(rates (16,), steering (4,), what the topics carried) for the sensors of t_k."""
        roll, pitch = reading.imu_roll_pitch
        imu = rpy_from_quaternion(quaternion_from_rpy(roll, pitch, imu_yaw))
        joints = np.asarray(reading.joint_position, dtype=float)
        forces = np.asarray(reading.contact_force, dtype=float) if self.use_forces else None
        out = self.estimator.posture(stamp, joints, imu[0], imu[1], forces)
        estimate = out.estimate
        posture = np.asarray(estimate.posture, dtype=float)
        normal = _plane_on_the_wire(estimate.plane_normal)
        try:
            target, rate = self.posture.command(posture, normal, None, stamp)
        except ValueError:
            target, rate = posture, np.zeros(7)
        if not (np.isfinite(target).all() and np.isfinite(rate).all()):
            target, rate = posture, np.zeros(7)
        cmd_vel = self._cmd_vel_before(stamp)
        solver_forces = None
        if self.solver.contact_force_gain > 0.0:
            solver_forces = np.asarray(reading.contact_force, dtype=float)
            if not rate.any() and np.array_equal(target, posture):
                solver_forces = None   # the posture controller holds (off): so do the legs
        legs = joints.reshape(4, 4)
        try:
            configuration = Configuration(roll=float(posture[0]), pitch=float(posture[1]),
                                          alpha=legs[:, 0], beta=legs[:, 1],
                                          gamma=legs[:, 2], normals=normal)
            command = self.solver.solve(
                configuration, normal, cmd_vel, rate,
                None if solver_forces is None else solver_forces @ normal, stamp,
                solver_forces)
        except (ValueError, np.linalg.LinAlgError) as error:
            command = JointCommand(np.zeros(12), legs[:, 2].copy(), False, str(error))
        if not (np.isfinite(command.u).all() and np.isfinite(command.gamma).all()):
            command = JointCommand(np.zeros(12), legs[:, 2].copy(), False, 'non-finite')
        rates = np.zeros(16)
        rates[[i for i in range(16) if i % 4 != 2]] = command.u
        velocity = np.asarray(reading.joint_velocity, dtype=float)
        gyro = np.asarray(reading.imu_angular_velocity, dtype=float)
        self.odometry_job = (stamp, out, joints, velocity, gyro)
        return rates, np.asarray(command.gamma, dtype=float), {
            'posture': posture, 'steer_cmd': command.gamma, 'cmd_vel': cmd_vel}

    def _cmd_vel_before(self, stamp: int) -> np.ndarray:
        """The solver's choice: the newest cmd_vel before t_k (that of t_k-1), zero when
        missing or older than cmd_vel_timeout."""
        if self.cmd_vel is None or stamp - self.cmd_vel[0] > self.cmd_vel_timeout:
            return np.zeros(3)
        return self.cmd_vel[1]

    def odometry(self) -> np.ndarray | None:
        """The deferred half of t_k: odometry, then the trajectory controller's cmd_vel of
        t_k. Returns the odom row (x, y, z, yaw) as the odom topic carries it."""
        stamp, out, joints, velocity, gyro = self.odometry_job
        try:
            odometry = self.estimator.odometry(out.estimate, joints, velocity, gyro)
        except (ValueError, np.linalg.LinAlgError):
            return None
        # One sum is finite exactly when every term is.
        if not math.isfinite(sum(odometry.position.tolist()) + sum(odometry.attitude.tolist())
                             + sum(odometry.linear_velocity.tolist())):
            return None
        # The pose as the odom message carries it: the attitude through its quaternion.
        yaw = rpy_from_quaternion(quaternion_from_rpy(*odometry.attitude.tolist()))[2]
        x, y, z = odometry.position.tolist()
        result = self.trajectory.command(stamp * 1e-9, np.array([x, y, yaw]))
        velocity = result.velocity.tolist()
        self.cmd_vel = (stamp, np.array(velocity if math.isfinite(sum(velocity))
                                        else [0.0, 0.0, 0.0]))
        return np.array([x, y, z, yaw])


def make_world(values: dict) -> tuple[HylosWorld, int, int, bool]:
    """The bridge's world, spawned: (world, physics steps per control step, control
    period ns, whether the imu carries the true yaw)."""
    p = values
    terrain = make_terrain(p['terrain.type'], {key[len('terrain.'):]: value
                                               for key, value in p.items()
                                               if key.startswith('terrain.')
                                               and key != 'terrain.type'})
    physics, control = float(p['physics_rate']), float(p['control_rate'])
    world = HylosWorld(
        load_default_geometry(), terrain, physics,
        Friction(p['friction.lateral'], p['friction.rolling'], p['friction.spinning']),
        SensorNoise(p['noise.attitude'], p['noise.gyro'], p['noise.accel'],
                    p['noise.encoder_resolution'], p['noise.joint_velocity'],
                    p['noise.contact_force']),
        int(p.get('seed', 0)), gui=bool(p.get('gui', False)), cfm=float(p['physics_cfm']),
        control_rate=control)
    world.spawn(float(p['start.x']), float(p['start.y']), float(p['start.yaw']))
    return (world, int(round(physics / control)), int(round(NANO / control)),
            bool(p.get('imu_yaw_known', False)))


def _record(series, t: float, reading, shown: dict, odom) -> None:
    """One step into the series of analysis.read_run, from the values the topics carry."""
    p, v = reading.position, reading.linear_velocity
    series['gt'].add(t, (float(p[0]), float(p[1]), float(p[2]),
                         *analysis._rpy(_quaternion(reading.orientation)),
                         float(v[0]), float(v[1])))
    joints = np.asarray(reading.joint_position, dtype=float).reshape(4, 4)
    series['joints'].add(t, joints.T.ravel())
    series['steer_cmd'].add(t, np.asarray(shown['steer_cmd'], dtype=float))
    for i, leg in enumerate(LEGS):
        series[f'force_{leg}'].add(t, np.asarray(reading.contact_force[i], dtype=float))
    series['slip'].add(t, np.abs(np.asarray(reading.wheel_slip, dtype=float)[:4]))
    series['posture'].add(t, shown['posture'])
    if odom is not None:
        series['odom'].add(t, odom)
        series['cmd_vel'].add(t, shown['next_cmd_vel'])


def run(scenario: Scenario, output: Path, quiet: bool = False, plots: bool = True) -> Path:
    """Run ``scenario`` in this process; returns its results folder."""
    validate_terrain(scenario)
    values = node_values(scenario)
    bridge = values['sim_bridge']
    folder = results_folder(output, scenario.name)
    world, substeps, period, imu_yaw_known = make_world(bridge)
    pipeline = Pipeline(values, reference_path(scenario))
    series = analysis.new_series()
    counts = dict.fromkeys(('joint_commands', 'ground_truth/odom', 'odom', 'cmd_vel'), 0)
    progress = Progress(scenario.duration) if not quiet else None
    start_ns = int(round(float(bridge.get('start_time', 0.0)) * NANO))
    end_sim = start_ns / NANO + scenario.duration
    tipped_at = None
    wall0 = time.monotonic()
    try:
        k = 0
        while True:
            stamp = start_ns + k * period
            t = stamp / NANO
            reading = world.read()
            yaw = float(reading.rpy[2]) if imu_yaw_known else 0.0
            rates, steer, shown = pipeline.control(stamp, reading, yaw)
            odom = pipeline.odometry()
            shown['next_cmd_vel'] = None if odom is None else pipeline.cmd_vel[1]
            _record(series, t, reading, shown, odom)
            counts['joint_commands'] += 1
            counts['ground_truth/odom'] += 1
            counts['odom'] += odom is not None
            counts['cmd_vel'] += odom is not None
            roll, pitch, _ = series['gt'].rows[-1][3:6]
            if tipped_at is None and max(abs(roll), abs(pitch)) > scenario.metrics.tip_angle:
                tipped_at = t
            wall = time.monotonic() - wall0
            if progress is not None:
                progress.update(t - start_ns / NANO, (t - start_ns / NANO) / wall
                                if wall > 0 else 0.0)
            if t >= end_sim - 1e-9 or (tipped_at is not None and t >= tipped_at + TIP_HOLD):
                break
            world.set_command(rates[0::4], rates[1::4], steer, rates[3::4])
            world.step(substeps)
            k += 1
    finally:
        world.close()
    wall = time.monotonic() - wall0
    rtf = (t - start_ns / NANO) / wall if wall > 0 else 0.0
    if progress is not None:
        progress.update(t - start_ns / NANO, rtf, force=True)
        progress.close()
    end_time = end_sim if tipped_at is None else min(end_sim, tipped_at + TIP_HOLD)
    columns = analysis.series_columns(series, end_time)
    checks = {'message_counts': counts, 'non_finite_messages': {}}
    write_results(scenario, folder, columns, checks, rtf, with_plots=plots)
    return folder
