"""Geometry of the Hylos rover: the immutable model every computation reads (sec. 3.1).

One source of truth: the values live in this package's ``config/hylos.yaml`` under
``/**: ros__parameters`` (docs/design.md, "Geometry"). This module only validates and
freezes them; the model is handed a Geometry and never looks for the file itself. Legs are ordered
``fl, fr, rl, rr`` (the paper's i = 1..4) in every array.
"""

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from hylos_description.values import positive

LEGS = ('fl', 'fr', 'rl', 'rr')
JOINT_KINDS = ('alpha', 'beta', 'steer', 'wheel')
JOINT_NAMES = tuple(f'{leg}_{kind}' for leg in LEGS for kind in JOINT_KINDS)
POSTURE_NAMES = ('roll', 'pitch', 'z_g', 'e_fl', 'e_fr', 'e_rl', 'e_rr')

# Hip signs (s_x, s_y): +1 front / left, -1 rear / right.
SIGN_X = np.array([1.0, 1.0, -1.0, -1.0])
SIGN_Y = np.array([1.0, -1.0, 1.0, -1.0])


def _frozen(values, key: str, shape: tuple[int, ...]) -> np.ndarray:
    array = np.array(values, dtype=float)
    if array.shape != shape:
        raise ValueError(f'{key}: expected shape {shape}, got {array.shape}')
    if not np.all(np.isfinite(array)):
        raise ValueError(f'{key}: values must be finite, got {array.tolist()}')
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Geometry:
    """Dimensions, masses, nominal configuration and joint limits of the rover.

    Build it with :meth:`from_yaml` or :meth:`from_parameters`; the constructor validates
    every field and raises ``ValueError`` naming the offending key.
    """

    lx: float
    ly: float
    l1: float
    l2: float
    wheel_radius: float
    wheel_width: float
    mass_platform: float
    mass_link1: float
    mass_link2: float
    mass_wheel: float
    alpha_nominal: np.ndarray
    beta_nominal: np.ndarray
    alpha_min: np.ndarray
    alpha_max: np.ndarray
    beta_min: np.ndarray
    beta_max: np.ndarray
    steer_min: float
    steer_max: float
    leg_rate: float
    wheel_rate: float
    steer_rate: float
    leg_effort: float
    wheel_effort: float
    steer_effort: float
    hips: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        for key in ('lx', 'ly', 'l1', 'l2', 'wheel_radius', 'wheel_width', 'mass_platform',
                    'mass_link1', 'mass_link2', 'mass_wheel', 'leg_rate', 'wheel_rate',
                    'steer_rate', 'leg_effort', 'wheel_effort', 'steer_effort'):
            object.__setattr__(self, key, positive(getattr(self, key), key))
        for key in ('alpha_nominal', 'beta_nominal', 'alpha_min', 'alpha_max', 'beta_min',
                    'beta_max'):
            object.__setattr__(self, key, _frozen(getattr(self, key), key, (4,)))
        for key in ('steer_min', 'steer_max'):
            value = float(getattr(self, key))
            if not math.isfinite(value):
                raise ValueError(f'{key}: must be finite, got {value!r}')
            object.__setattr__(self, key, value)
        if not self.steer_min < 0.0 < self.steer_max:
            raise ValueError(f'steer_min, steer_max: need steer_min < 0 < steer_max, got '
                             f'{self.steer_min}, {self.steer_max}')
        for joint in ('alpha', 'beta'):
            low, high = getattr(self, f'{joint}_min'), getattr(self, f'{joint}_max')
            nominal = getattr(self, f'{joint}_nominal')
            if np.any(low >= high):
                raise ValueError(f'{joint}_min, {joint}_max: every min must be below its max')
            if np.any(nominal < low) or np.any(nominal > high):
                raise ValueError(f'{joint}_nominal: outside [{joint}_min, {joint}_max]')
        hips = np.column_stack((SIGN_X * self.lx / 2.0, SIGN_Y * self.ly / 2.0, np.zeros(4)))
        hips.setflags(write=False)
        object.__setattr__(self, 'hips', hips)

    @property
    def leg_mass(self) -> float:
        return self.mass_link1 + self.mass_link2 + self.mass_wheel

    @property
    def total_mass(self) -> float:
        return self.mass_platform + 4.0 * self.leg_mass

    @property
    def joint_rate_limits(self) -> np.ndarray:
        """Limits of the reduced command u = (alpha_dot, beta_dot, omega) per leg, (12,)."""
        return np.tile([self.leg_rate, self.leg_rate, self.wheel_rate], 4)

    @classmethod
    def from_parameters(cls, parameters: Mapping) -> 'Geometry':
        """Build from the nested ``ros__parameters`` mapping of hylos.yaml.

        Accepts both the nested form (``{'geometry': {'lx': ...}}``) and the flattened
        dotted names that rclpy reports (``{'geometry.lx': ...}``).
        """
        flat = flatten(parameters)
        spec = {
            'lx': 'geometry.lx', 'ly': 'geometry.ly', 'l1': 'geometry.l1',
            'l2': 'geometry.l2', 'wheel_radius': 'geometry.wheel_radius',
            'wheel_width': 'geometry.wheel_width',
            'mass_platform': 'mass.platform', 'mass_link1': 'mass.link1',
            'mass_link2': 'mass.link2', 'mass_wheel': 'mass.wheel',
            'alpha_nominal': 'nominal.alpha', 'beta_nominal': 'nominal.beta',
            'alpha_min': 'limits.alpha_min', 'alpha_max': 'limits.alpha_max',
            'beta_min': 'limits.beta_min', 'beta_max': 'limits.beta_max',
            'steer_min': 'limits.steer_min', 'steer_max': 'limits.steer_max',
            'leg_rate': 'limits.leg_rate', 'wheel_rate': 'limits.wheel_rate',
            'steer_rate': 'limits.steer_rate', 'leg_effort': 'limits.leg_effort',
            'wheel_effort': 'limits.wheel_effort', 'steer_effort': 'limits.steer_effort',
        }
        missing = [key for key in spec.values() if key not in flat]
        if missing:
            raise ValueError(f'missing geometry parameters: {", ".join(missing)}')
        return cls(**{name: flat[key] for name, key in spec.items()})

    @classmethod
    def from_yaml(cls, path: str | Path) -> 'Geometry':
        """Load the shared ``/**`` section of a ROS 2 parameter file such as hylos.yaml."""
        return cls.from_parameters(robot_parameters(path))


def flatten(mapping: Mapping, prefix: str = '') -> dict:
    """Nested parameter mappings as rclpy's dotted names: {'a': {'b': 1}} -> {'a.b': 1}."""
    flat = {}
    for key, value in mapping.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            flat.update(flatten(value, f'{name}.'))
        else:
            flat[name] = value
    return flat


def default_geometry_path() -> Path:
    """This package's hylos.yaml: the installed share folder, or the source tree beside
    this module when the package is used without being installed (tests)."""
    source = Path(__file__).resolve().parents[1] / 'config' / 'hylos.yaml'
    if source.is_file():
        return source
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        raise FileNotFoundError('hylos.yaml not found and ament_index_python missing') from None
    return Path(get_package_share_directory('hylos_description')) / 'config' / 'hylos.yaml'


def robot_parameters(path: str | Path | None = None) -> dict:
    """The flattened ``/**`` robot parameters of a parameter file (default: hylos.yaml)."""
    path = default_geometry_path() if path is None else path
    with open(path, encoding='utf-8') as stream:
        document = yaml.safe_load(stream)
    try:
        return flatten(document['/**']['ros__parameters'])
    except (KeyError, TypeError):
        raise ValueError(f'{path}: no "/**: ros__parameters" section') from None


def load_default_geometry() -> Geometry:
    return Geometry.from_yaml(default_geometry_path())
