"""Campaign files: every combination of terrain families, levels, seeds, speeds, posture
modes and trajectory controllers (docs/campaigns.md).

A campaign is a YAML file in ``config/campaigns/`` (or any path). Loading validates every
field and raises ``ValueError`` with a one-line reason. :func:`run_settings` expands it
into one settings dict per run; :func:`run_key` is the content hash that names a run, so
an interrupted campaign resumes where it stopped and a changed setting runs again.
"""

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from hylos_description.values import finite, positive

from hylos_bringup.config import config_path, resolve_named_file
from hylos_bringup.scenario import (
    NODES,
    POSTURE_MODES,
    TRAJECTORY_MODES,
    Trajectory,
    scenario_from_dict,
    trajectory_end_time,
)

TRANSPORTS = ('inprocess', 'ros')
AXES = ('families', 'levels', 'seeds', 'speeds', 'posture_modes', 'trajectory_controllers')
SETTLE = 1.0          # s simulated after the planned motion ends, to judge the stop
_KEYS = {'description', *AXES, 'path_length', 'duration', 'settle_time', 'transport',
         'success', 'parameters'}


def campaign_dir() -> Path:
    return config_path('campaigns')


@dataclass(frozen=True)
class Success:
    """A run succeeds with no tip-over, the goal within ``goal_tolerance`` m and no wheel
    unloaded longer than ``max_unloaded_time`` s."""

    goal_tolerance: float = 0.10
    max_unloaded_time: float = 0.5


@dataclass(frozen=True)
class Campaign:
    name: str
    families: tuple[str, ...]
    levels: tuple[float, ...]
    seeds: tuple[int, ...]
    speeds: tuple[float, ...]
    posture_modes: tuple[str, ...]
    trajectory_controllers: tuple[str, ...] = ('closed_loop',)
    description: str = ''
    path_length: float = 1.6
    duration: float | None = None
    settle_time: float = 0.0     # s: the scenario's metrics.settle_time (0: from the start)
    transport: str = 'inprocess'
    success: Success = field(default_factory=Success)
    parameters: dict = field(default_factory=dict)

    @property
    def size(self) -> int:
        return math.prod(len(getattr(self, axis)) for axis in AXES)


def _list(document: dict, key: str, check) -> tuple:
    value = document.get(key)
    if value is None:
        raise ValueError(f'{key}: missing (a list)')
    values = value if isinstance(value, list) else [value]
    if not values:
        raise ValueError(f'{key}: empty list')
    checked = tuple(check(v, key) for v in values)
    if len(set(checked)) != len(checked):
        raise ValueError(f'{key}: repeated values in {values}')
    return checked


def _family(value, key):
    from hylos_sim_bridge.terrain_families import FAMILIES
    if value not in FAMILIES:
        raise ValueError(f'{key}: {value!r} is not one of {", ".join(FAMILIES)}')
    return value


def _level(value, key):
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not 0.0 <= value <= 1.0:
        raise ValueError(f'{key}: {value!r} is not a level in [0, 1]')
    return float(value)


def _seed(value, key):
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ValueError(f'{key}: {value!r} is not a non-negative integer')
    return value


def _speed(value, key):
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not 0.0 < value <= 0.5:
        raise ValueError(f'{key}: {value!r} is not a speed in (0, 0.5] m/s')
    return float(value)


def _choice(choices):
    def check(value, key):
        if value not in choices:
            raise ValueError(f'{key}: {value!r} is not one of {", ".join(choices)}')
        return value
    return check


def _positive(document: dict, key: str, default):
    value = document.get(key, default)
    return None if value is None else positive(value, key)


def _non_negative(document: dict, key: str, default: float) -> float:
    value = finite(document.get(key, default), key)
    if value < 0.0:
        raise ValueError(f'{key}: must be >= 0, got {value!r}')
    return value


def resolve_campaign_path(name_or_path: str) -> Path:
    """A campaign name from config/campaigns, or a path to a YAML file."""
    return resolve_named_file(name_or_path, campaign_dir(), 'campaign')


def load_campaign(name_or_path: str) -> Campaign:
    path = resolve_campaign_path(name_or_path)
    try:
        document = yaml.safe_load(path.read_text(encoding='utf-8'))
    except yaml.YAMLError as error:
        reason = str(error).replace('\n', ' ')
        raise ValueError(f'{path}: not valid YAML ({reason})') from None
    try:
        return campaign_from_dict(path.stem, document)
    except ValueError as error:
        raise ValueError(f'{path}: {error}') from None


def campaign_from_dict(name: str, document) -> Campaign:
    if not isinstance(document, dict):
        raise ValueError(f'expected a mapping of {", ".join(sorted(_KEYS))}')
    unknown = sorted(set(document) - _KEYS)
    if unknown:
        raise ValueError(f'unknown keys {", ".join(unknown)}')
    success_doc = document.get('success') or {}
    if not isinstance(success_doc, dict) or set(success_doc) - set(Success.__annotations__):
        raise ValueError(f'success: expected a mapping of '
                         f'{", ".join(Success.__annotations__)}')
    success = Success(**{key: _positive(success_doc, key, getattr(Success, key))
                         for key in Success.__annotations__})
    parameters = document.get('parameters') or {}
    if not isinstance(parameters, dict) or set(parameters) - set(NODES) \
            or not all(isinstance(v, dict) for v in parameters.values()):
        raise ValueError(f'parameters: expected a mapping of node name ({", ".join(NODES)}) '
                         f'to a mapping of parameters')
    campaign = Campaign(
        name=name, description=str(document.get('description', '')).strip(),
        families=_list(document, 'families', _family),
        levels=_list(document, 'levels', _level),
        seeds=_list(document, 'seeds', _seed),
        speeds=_list(document, 'speeds', _speed),
        posture_modes=_list(document, 'posture_modes',
                            _choice(tuple(m for m in POSTURE_MODES if m != 'commanded'))),
        trajectory_controllers=_list(document, 'trajectory_controllers',
                                     _choice(TRAJECTORY_MODES))
        if 'trajectory_controllers' in document else ('closed_loop',),
        path_length=_positive(document, 'path_length', 1.6),
        duration=_positive(document, 'duration', None),
        settle_time=_non_negative(document, 'settle_time', 0.0),
        transport=_choice(TRANSPORTS)(document.get('transport', 'inprocess'), 'transport'),
        success=success, parameters={k: dict(v) for k, v in parameters.items()})
    # Build one scenario now, so that a wrong node parameter fails before any run starts.
    scenario_from_dict(name, scenario_document(run_settings(campaign)[0]))
    return campaign


def run_settings(campaign: Campaign) -> list[dict]:
    """One dict per run, in a stable order: the values of the axes, and what every run
    shares (path length, duration, transport, node parameters)."""
    runs = []
    for family, level, seed, speed, mode, controller in itertools.product(
            *(getattr(campaign, axis) for axis in AXES)):
        duration = campaign.duration or (trajectory_end_time(Trajectory(
            length=campaign.path_length, speed=speed)) + SETTLE)
        settings = {'family': family, 'level': level, 'seed': seed, 'speed': speed,
                    'posture_mode': mode, 'trajectory_controller': controller,
                    'path_length': campaign.path_length, 'duration': round(duration, 6),
                    'transport': campaign.transport, 'parameters': campaign.parameters}
        if campaign.settle_time:   # absent when 0: the runs of older files keep their keys
            settings['settle_time'] = campaign.settle_time
        runs.append(settings)
    return runs


def run_key(settings: dict) -> str:
    """Content hash of a run's settings (16 hex digits)."""
    text = json.dumps(settings, sort_keys=True, separators=(',', ':'))
    return hashlib.sha256(text.encode('utf-8')).hexdigest()[:16]


def run_name(settings: dict) -> str:
    return (f'{settings["family"]}-L{settings["level"]:g}-s{settings["seed"]}'
            f'-{settings["posture_mode"]}-v{settings["speed"]:g}'
            f'-{settings["trajectory_controller"]}')


def scenario_document(settings: dict) -> dict:
    """The scenario of one run: a straight crossing of the family terrain from the origin.
    The terrain reaches a metre past the path, so the rover never leaves the grid."""
    return {
        'description': f'campaign run {run_name(settings)}',
        'duration': settings['duration'],
        'seed': settings['seed'],
        'terrain': {'type': 'family', 'family': settings['family'],
                    'level': settings['level'],
                    'length': settings['path_length'] + 1.0},
        'start': {'x': 0.0, 'y': 0.0, 'yaw': 0.0},
        'trajectory': {'shape': 'straight', 'length': settings['path_length'],
                       'speed': settings['speed'],
                       'controller': settings['trajectory_controller']},
        'posture': {'mode': settings['posture_mode']},
        'metrics': {'settle_time': settings.get('settle_time', 0.0)},
        'parameters': settings['parameters'],
    }
