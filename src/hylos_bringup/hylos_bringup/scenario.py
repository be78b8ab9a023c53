"""Scenario files: terrain, start pose, trajectory, posture mode and duration
(docs/design.md, Scenarios and reports).

A scenario is a YAML file in ``config/scenarios/`` (or any path). Loading validates every
field and raises ``ValueError`` naming the offending key, so a typo never starts a run.
:func:`node_parameters` turns a scenario into the ``-p name:=value`` overrides of each
node on top of nodes.yaml; :func:`reference_trajectory` samples the planned path.
"""

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml
from hylos_description.values import finite, positive

from hylos_bringup.config import config_path, resolve_named_file

TERRAINS = ('flat', 'slope', 'asymmetric', 'rough', 'step', 'pothole', 'heightmap',
            'family')
SHAPES = ('straight', 's_curve', 'segments', 'none')
SEGMENT_KEYS = ('vx', 'vy', 'yaw_rate', 'duration')
POSTURE_MODES = ('nominal', 'slope', 'stability', 'off', 'commanded')
# noisy: a Hylos-class rover's sensor noise (config/sensor_noise.yaml); exact: none.
SENSORS = ('noisy', 'exact')
TRAJECTORY_MODES = ('open_loop', 'closed_loop')
NODES = ('sim_bridge', 'state_estimator', 'posture_controller', 'trajectory_controller',
         'inverse_velocity_solver')
_TOP_KEYS = {'description', 'duration', 'seed', 'noise_seed', 'sensors', 'terrain', 'start',
             'trajectory', 'posture', 'metrics', 'parameters'}


def scenario_dir() -> Path:
    """config/scenarios in the source tree, else in the installed share folder."""
    return config_path('scenarios')


def available_scenarios() -> list[str]:
    return sorted(path.stem for path in scenario_dir().glob('*.yaml'))


@dataclass(frozen=True)
class Terrain:
    """Ground the bridge builds. ``options`` are passed to the bridge as ``terrain.<key>``."""

    kind: str = 'flat'
    file: str = ''
    cell_size: float = 0.02
    height_scale: float = 1.0
    options: dict = field(default_factory=dict)


def sensor_noise_parameters() -> dict[str, float]:
    """The sim_bridge noise parameters of a Hylos-class rover's sensors
    (config/sensor_noise.yaml)."""
    document = yaml.safe_load(config_path('sensor_noise.yaml').read_text(encoding='utf-8'))
    return {str(key): positive(value, f'sensor_noise.yaml: {key}')
            for key, value in document.items()}


@dataclass(frozen=True)
class Trajectory:
    """Planned horizontal motion: a shape of ``length`` metres run at ``speed`` m/s.

    ``straight`` runs along the start heading; ``s_curve`` is one period of a sine of
    ``amplitude`` metres across it over ``length`` metres along it (the heading follows the
    tangent), like the curved path of the paper's Fig. 17-18; ``none`` stands still.
    The motion starts at ``start_time`` (sim seconds) and ramps the speed over ``ramp``.
    ``segments`` is a list of twists held for a time, ``{vx, vy, yaw_rate, duration}``
    (m/s in the yaw-aligned frame, rad/s, s), integrated into the path from
    ``start_time`` on (no ramp): crab (vy, with or without vx, at a fixed heading), spot
    turn (yaw_rate alone), arcs (vx with yaw_rate) and pauses (all zero) in any order.
    """

    shape: str = 'straight'
    length: float = 1.0
    speed: float = 0.08
    amplitude: float = 0.0
    start_time: float = 1.0
    ramp: float = 0.5
    controller: str = 'open_loop'
    sample_period: float = 0.1
    segments: tuple = ()   # of (vx, vy, yaw_rate, duration), shape ``segments`` only


@dataclass(frozen=True)
class Metrics:
    """How the run is judged: errors count from ``settle_time``; tipped over beyond
    ``tip_angle`` (rad) of roll or pitch; a wheel is lifted while its contact force,
    averaged over ``contact_window`` s, is below ``contact_force`` N."""

    settle_time: float = 0.0
    tip_angle: float = math.radians(45.0)
    contact_force: float = 1.0
    contact_window: float = 0.05


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str = ''
    duration: float = 30.0
    seed: int = 0
    noise_seed: int | None = None      # the sensor noise's seed; None: ``seed``
    sensors: str = 'noisy'             # one of SENSORS
    terrain: Terrain = field(default_factory=Terrain)
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    trajectory: Trajectory = field(default_factory=Trajectory)
    posture_mode: str = 'nominal'
    metrics: Metrics = field(default_factory=Metrics)
    parameters: dict = field(default_factory=dict)
    gui: bool = False

    @property
    def sensor_seed(self) -> int:
        """The seed of the bridge's sensor noise: ``noise_seed``, else ``seed``."""
        return self.seed if self.noise_seed is None else self.noise_seed

    def with_overrides(self, *, posture_control=None, trajectory=None, terrain_file=None,
                       cell_size=None, height_scale=None, speed=None, duration=None,
                       seed=None, noise_seed=None, gui=None, sensors=None
                       ) -> 'Scenario':
        """The scenario with the run_scenario command-line options applied; ``sensors``
        (one of SENSORS) replaces the scenario's, ``noise_seed`` seeds the sensor noise
        alone (the same terrain, other draws)."""
        terrain, traj, changes = self.terrain, self.trajectory, {}
        if sensors is not None:
            changes['sensors'] = _choice(sensors, SENSORS, 'sensors')
        if terrain_file is not None:
            terrain = replace(terrain, kind='heightmap', file=str(terrain_file))
        if cell_size is not None:
            terrain = replace(terrain, cell_size=positive(cell_size, 'cell_size'))
        if height_scale is not None:
            terrain = replace(terrain, height_scale=positive(height_scale, 'height_scale'))
        if trajectory is not None:
            traj = replace(traj, controller=_choice(trajectory, TRAJECTORY_MODES, 'trajectory'))
        if speed is not None:
            traj = replace(traj, speed=positive(speed, 'speed'))
        if posture_control is not None:
            changes['posture_mode'] = _choice(posture_control, POSTURE_MODES, 'posture_control')
        if duration is not None:
            changes['duration'] = positive(duration, 'duration')
        if seed is not None:
            changes['seed'] = int(seed)
        if noise_seed is not None:
            changes['noise_seed'] = _seed(noise_seed, 'noise_seed')
        if gui is not None:
            changes['gui'] = bool(gui)
        return replace(self, terrain=terrain, trajectory=traj, **changes)


def _seed(value, key: str) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < 0:
        raise ValueError(f'{key}: expected a non-negative integer, got {value!r}')
    return value


def _choice(value, choices, key: str) -> str:
    if value not in choices:
        raise ValueError(f'{key}: {value!r} is not one of {", ".join(choices)}')
    return value


def _mapping(value, key: str, allowed: set[str] | None = None) -> dict:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ValueError(f'{key}: expected a mapping, got {value!r}')
    if allowed is not None:
        unknown = sorted(set(value) - allowed)
        if unknown:
            raise ValueError(f'{key}: unknown keys {", ".join(unknown)}')
    return value


def _segments(value) -> tuple:
    """trajectory.segments: a list of {vx, vy, yaw_rate, duration} (missing rates are 0)."""
    if not isinstance(value, list | tuple):
        raise ValueError(f'trajectory.segments: expected a list, got {value!r}')
    out = []
    for k, item in enumerate(value):
        key = f'trajectory.segments[{k}]'
        item = _mapping(item, key, set(SEGMENT_KEYS))
        rates = tuple(finite(item.get(name, 0.0), f'{key}.{name}') for name in SEGMENT_KEYS[:3])
        out.append((*rates, positive(item.get('duration'), f'{key}.duration')))
    return tuple(out)


def resolve_scenario_path(name_or_path: str) -> Path:
    """A scenario name from config/scenarios, or a path to a YAML file."""
    return resolve_named_file(name_or_path, scenario_dir(), 'scenario')


def load_scenario(name_or_path: str) -> Scenario:
    path = resolve_scenario_path(name_or_path)
    try:
        document = yaml.safe_load(path.read_text(encoding='utf-8'))
    except yaml.YAMLError as error:
        raise ValueError(f'{path}: not valid YAML ({error})') from None
    return scenario_from_dict(path.stem, document, base=path.parent)


def scenario_from_dict(name: str, document, base: Path | None = None) -> Scenario:
    document = _mapping(document, name, _TOP_KEYS)
    terrain_doc = dict(_mapping(document.get('terrain'), 'terrain'))
    kind = _choice(terrain_doc.pop('type', 'flat'), TERRAINS, 'terrain.type')
    terrain_file = str(terrain_doc.pop('file', ''))
    if terrain_file and base is not None and not Path(terrain_file).is_absolute():
        terrain_file = str(base / terrain_file)
    if kind == 'heightmap' and not terrain_file:
        raise ValueError('terrain.file: a heightmap terrain needs a file')
    terrain = Terrain(
        kind=kind, file=terrain_file,
        cell_size=positive(terrain_doc.pop('cell_size', 0.02), 'terrain.cell_size'),
        height_scale=positive(terrain_doc.pop('height_scale', 1.0), 'terrain.height_scale'),
        options=terrain_doc)
    start_doc = _mapping(document.get('start'), 'start', {'x', 'y', 'yaw'})
    start = tuple(finite(start_doc.get(key, 0.0), f'start.{key}') for key in ('x', 'y', 'yaw'))
    traj_doc = _mapping(document.get('trajectory'), 'trajectory', set(Trajectory.__annotations__))
    defaults = Trajectory()
    trajectory = Trajectory(
        shape=_choice(traj_doc.get('shape', defaults.shape), SHAPES, 'trajectory.shape'),
        length=finite(traj_doc.get('length', defaults.length), 'trajectory.length'),
        speed=positive(traj_doc.get('speed', defaults.speed), 'trajectory.speed'),
        amplitude=finite(traj_doc.get('amplitude', defaults.amplitude), 'trajectory.amplitude'),
        start_time=finite(traj_doc.get('start_time', defaults.start_time),
                           'trajectory.start_time'),
        ramp=finite(traj_doc.get('ramp', defaults.ramp), 'trajectory.ramp'),
        controller=_choice(traj_doc.get('controller', defaults.controller), TRAJECTORY_MODES,
                           'trajectory.controller'),
        sample_period=positive(traj_doc.get('sample_period', defaults.sample_period),
                                'trajectory.sample_period'),
        segments=_segments(traj_doc.get('segments', ())))
    if (trajectory.shape == 'segments') != bool(trajectory.segments):
        raise ValueError('trajectory.segments: needed by shape segments, and only there')
    if trajectory.shape not in ('none', 'segments') and trajectory.length <= 0.0:
        raise ValueError('trajectory.length: must be positive')
    if trajectory.ramp < 0.0 or trajectory.start_time < 0.0:
        raise ValueError('trajectory.ramp, trajectory.start_time: must not be negative')
    posture_doc = _mapping(document.get('posture'), 'posture', {'mode'})
    metrics_doc = _mapping(document.get('metrics'), 'metrics', {
        'settle_time', 'tip_angle_deg', 'contact_force', 'contact_window'})
    metrics = Metrics(
        settle_time=finite(metrics_doc.get('settle_time', 0.0), 'metrics.settle_time'),
        tip_angle=math.radians(positive(metrics_doc.get('tip_angle_deg', 45.0),
                                         'metrics.tip_angle_deg')),
        contact_force=positive(metrics_doc.get('contact_force', 1.0), 'metrics.contact_force'),
        contact_window=positive(metrics_doc.get('contact_window', 0.05),
                                 'metrics.contact_window'))
    parameters = _mapping(document.get('parameters'), 'parameters', set(NODES))
    for node, values in parameters.items():
        _mapping(values, f'parameters.{node}')
    seed = _seed(document.get('seed', 0), 'seed')
    noise_seed = document.get('noise_seed')
    return Scenario(
        name=name, description=str(document.get('description', '')).strip(),
        duration=positive(document.get('duration', 30.0), 'duration'), seed=seed,
        noise_seed=None if noise_seed is None else _seed(noise_seed, 'noise_seed'),
        sensors=_choice(document.get('sensors', 'noisy'), SENSORS, 'sensors'),
        terrain=terrain, start=start, trajectory=trajectory,
        posture_mode=_choice(posture_doc.get('mode', 'nominal'), POSTURE_MODES, 'posture.mode'),
        metrics=metrics, parameters={k: dict(v) for k, v in parameters.items()})


# --- the planned path -------------------------------------------------------------------

@dataclass(frozen=True)
class ReferenceTrajectory:
    """Samples of the planned motion in odom: time t (s), x, y (m), yaw (rad)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray

    def position_at(self, time: np.ndarray) -> np.ndarray:
        """(n, 2) planned position at the given times (held before start and after end)."""
        return np.column_stack((np.interp(time, self.t, self.x), np.interp(time, self.t, self.y)))


def _arc_length(trajectory: Trajectory, t: np.ndarray) -> np.ndarray:
    """Distance along the path at time t: speed ramps up over ``ramp``, cruises, ramps down."""
    v, ramp, total = trajectory.speed, trajectory.ramp, trajectory.length
    if ramp > 0.0 and v * ramp > total:
        ramp = total / v  # too short to cruise: triangular profile
    cruise = (total - v * ramp) / v
    tau = np.clip(t - trajectory.start_time, 0.0, None)
    up = np.where(tau < ramp, 0.5 * v * tau**2 / max(ramp, 1e-12),
                  0.5 * v * ramp + v * (tau - ramp))
    down_start = ramp + cruise
    tail = np.clip(tau - down_start, 0.0, ramp)
    decel = v * tail - 0.5 * v * tail**2 / max(ramp, 1e-12)
    s = np.where(tau <= down_start, up, 0.5 * v * ramp + v * cruise + decel)
    return np.minimum(s, total)


def _arc_table(trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """(shape parameter, arc length) on a dense grid: along an s_curve the speed is along
    the curve, not along its axis."""
    dense = np.linspace(0.0, max(trajectory.length, 1e-9), 2001)
    along, across = _shape(trajectory, dense)
    arc = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(along), np.diff(across)))))
    return dense, arc


def trajectory_end_time(trajectory: Trajectory) -> float:
    """Sim time at which the planned motion stops."""
    if trajectory.shape == 'none':
        return trajectory.start_time
    if trajectory.shape == 'segments':
        return trajectory.start_time + sum(segment[3] for segment in trajectory.segments)
    total = _arc_table(trajectory)[1][-1]
    ramp = min(trajectory.ramp, total / trajectory.speed)
    return trajectory.start_time + total / trajectory.speed + ramp


def _shape(trajectory: Trajectory, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Path-frame (along, across) coordinates at distance-like parameter s."""
    if trajectory.shape == 'straight':
        return s, np.zeros_like(s)
    if trajectory.shape == 's_curve':
        return s, trajectory.amplitude * np.sin(2.0 * math.pi * s / trajectory.length)
    return np.zeros_like(s), np.zeros_like(s)


def segment_times(trajectory: Trajectory) -> np.ndarray:
    """Start times (sim s) of the segments and the end of the last one."""
    durations = [segment[3] for segment in trajectory.segments]
    return trajectory.start_time + np.concatenate(([0.0], np.cumsum(durations)))


def _integrate_segments(scenario: Scenario, t: np.ndarray) -> ReferenceTrajectory:
    """The pose at times t under the segments' twists: exact arcs (a constant twist
    turns the yaw-aligned velocity at the yaw rate)."""
    traj = scenario.trajectory
    bounds = segment_times(traj)
    x, y, yaw = (np.full_like(t, value, dtype=float) for value in scenario.start)
    px, py, pyaw = scenario.start
    for (vx, vy, wz, _), t0, t1 in zip(traj.segments, bounds[:-1], bounds[1:], strict=True):
        tau = np.clip(t - t0, 0.0, t1 - t0)
        inside = t > t0
        # Integral of R(yaw0 + wz s) (vx, vy) ds over [0, tau], in closed form.
        if abs(wz) > 1e-12:
            c = (np.sin(pyaw + wz * tau) - math.sin(pyaw)) / wz
            d = (math.cos(pyaw) - np.cos(pyaw + wz * tau)) / wz
        else:
            c, d = tau * math.cos(pyaw), tau * math.sin(pyaw)
        x = np.where(inside, px + vx * c - vy * d, x)
        y = np.where(inside, py + vx * d + vy * c, y)
        yaw = np.where(inside, pyaw + wz * tau, yaw)
        end = t1 - t0
        if abs(wz) > 1e-12:
            c = (math.sin(pyaw + wz * end) - math.sin(pyaw)) / wz
            d = (math.cos(pyaw) - math.cos(pyaw + wz * end)) / wz
        else:
            c, d = end * math.cos(pyaw), end * math.sin(pyaw)
        px, py, pyaw = px + vx * c - vy * d, py + vx * d + vy * c, pyaw + wz * end
    return ReferenceTrajectory(t=t, x=x, y=y, yaw=yaw)


def reference_trajectory(scenario: Scenario) -> ReferenceTrajectory:
    """The planned path sampled every ``sample_period`` s from t = 0 to its end."""
    traj = scenario.trajectory
    end = trajectory_end_time(traj)
    t = np.arange(0.0, end + 0.5 * traj.sample_period, traj.sample_period)
    t[-1] = end
    if traj.shape == 'segments':
        t = np.unique(np.concatenate((t, segment_times(traj))))
        return _integrate_segments(scenario, t)
    dense, arc = _arc_table(traj)
    curve = replace(traj, length=float(arc[-1]))
    s = _arc_length(curve, t) if traj.shape != 'none' else np.zeros_like(t)
    param = np.interp(s, arc, dense)
    along, across = _shape(traj, param)
    if traj.shape == 's_curve':
        slope = trajectory_slope(traj, param)
        heading = np.arctan(slope)
    else:
        heading = np.zeros_like(t)
    x0, y0, yaw0 = scenario.start
    c, si = math.cos(yaw0), math.sin(yaw0)
    return ReferenceTrajectory(t=t, x=x0 + c * along - si * across,
                               y=y0 + si * along + c * across, yaw=yaw0 + heading)


def trajectory_slope(trajectory: Trajectory, param: np.ndarray) -> np.ndarray:
    """d(across)/d(along) of the s_curve."""
    k = 2.0 * math.pi / trajectory.length
    return trajectory.amplitude * k * np.cos(k * param)


def path_length(reference: ReferenceTrajectory) -> float:
    return float(np.sum(np.hypot(np.diff(reference.x), np.diff(reference.y))))


# --- what the processes are told ----------------------------------------------------------

def terrain_parameters(terrain: Terrain, seed: int) -> dict:
    """Arguments of ``hylos_sim_bridge.terrain.make_terrain`` for this terrain, typed like
    their defaults (a ROS parameter declared as a double refuses an integer)."""
    from hylos_sim_bridge.terrain import TERRAIN_DEFAULTS
    defaults = TERRAIN_DEFAULTS.get(terrain.kind, {})
    options = {key: float(value) if isinstance(defaults.get(key), float)
               and isinstance(value, int) and not isinstance(value, bool) else value
               for key, value in terrain.options.items()}
    if terrain.kind == 'heightmap':
        options.update(file=str(terrain.file), cell_size=terrain.cell_size,
                       height_scale=terrain.height_scale)
    elif terrain.kind in ('rough', 'family'):
        options.setdefault('seed', seed)
    return options


def validate_terrain(scenario: Scenario) -> None:
    """Build the terrain as the bridge will, so that an unreadable heightmap or a wrong
    terrain option fails before any process starts (ValueError with the reason)."""
    from hylos_sim_bridge.terrain import make_terrain
    try:
        make_terrain(scenario.terrain.kind, terrain_parameters(scenario.terrain, scenario.seed))
    except (OSError, ValueError, TypeError) as error:
        raise ValueError(f'terrain {scenario.terrain.kind!r}: {error}') from None


def node_parameters(scenario: Scenario) -> dict[str, dict]:
    """Per node, the parameters set on top of nodes.yaml (``-p name:=value``)."""
    params = {name: {'use_sim_time': True} for name in NODES}
    bridge = params['sim_bridge']
    # run_scenario's recorder and its tip-over watch, created once the recorder has heard
    # every sensor topic, subscribe to ground_truth/odom: t_0 is held until both listen.
    bridge.update({'mode': 'lockstep', 'startup_observers': 2,
                   'terrain.type': scenario.terrain.kind,
                   'seed': scenario.sensor_seed, 'gui': scenario.gui,
                   'start.x': scenario.start[0], 'start.y': scenario.start[1],
                   'start.yaw': scenario.start[2]})
    for key, value in terrain_parameters(scenario.terrain, scenario.seed).items():
        bridge[f'terrain.{key}'] = value
    if scenario.sensors == 'noisy':     # the scenario's own noise parameters, below, win
        bridge.update(sensor_noise_parameters())
    # odom starts at the start pose, so that the path, written in terrain (world)
    # coordinates, is a valid odom path (DESIGN.md section 3).
    params['state_estimator']['initial_pose'] = [float(v) for v in scenario.start]
    params['posture_controller']['mode'] = scenario.posture_mode
    params['trajectory_controller']['mode'] = scenario.trajectory.controller
    for node, values in scenario.parameters.items():
        params[node].update({key: _number_like(value) for key, value in values.items()})
    return params


_FLOAT = re.compile(r'^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$')


def _number_like(value):
    """YAML 1.1 reads ``1e-4`` (no dot) as a string; a parameter value meant a number."""
    if isinstance(value, str) and _FLOAT.match(value.strip()):
        return float(value)
    if isinstance(value, list):
        return [_number_like(v) for v in value]
    return value
