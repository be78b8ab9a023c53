"""Declared, validated parameters: descriptors with ranges, all-or-nothing updates, and the
robot description every node declares read-only (docs/design.md, "Safety")."""

import math
from collections.abc import Callable

import numpy as np
from hylos_description.geometry import Geometry, robot_parameters
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.parameter import Parameter


def descriptor(description: str, *, low=None, high=None, read_only: bool = False,
               integer: bool = False, constraints: str = '') -> ParameterDescriptor:
    desc = ParameterDescriptor(description=description, read_only=read_only,
                               additional_constraints=constraints)
    if low is not None and high is not None:
        if integer:
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=0)]
        else:
            desc.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                            to_value=float(high), step=0.0)]
    return desc


def declare_geometry(node) -> Geometry:
    """Declare the shared ``/**`` robot description of hylos.yaml read-only and freeze it.

    Every node receives the same parameter file; defaults come from the installed
    hylos.yaml, so a node started without --params-file still gets the real robot.
    """
    values = {}
    for name, default in robot_parameters().items():
        if isinstance(default, list):
            default = [float(v) for v in default]
        elif isinstance(default, int | float) and not isinstance(default, bool):
            default = float(default)
        else:
            continue
        desc = descriptor(f'robot description (hylos_description hylos.yaml: {name}); read-only',
                          read_only=True)
        if node.has_parameter(name):
            values[name] = node.get_parameter(name).value
        else:
            values[name] = node.declare_parameter(name, default, desc).value
    return Geometry.from_parameters(values)


class ParameterTable:
    """Declared node parameters with validators; updates are all-or-nothing.

    ``add(name, default, description, validate=None, low=, high=)``: ``validate(value)``
    returns an error string or None. ``apply(values)`` is called with the full, validated
    mapping (name -> value) after every accepted change, so nodes cache plain Python /
    numpy values and never read parameters inside a message callback.
    """

    def __init__(self, node, apply: Callable[[dict], None]):
        self._node = node
        self._apply = apply
        self._validators = {}
        self.values = {}

    def add(self, name, default, description, validate=None, **range_):
        desc = descriptor(description, **range_)
        self._validators[name] = validate
        self.values[name] = self._node.declare_parameter(name, default, desc).value

    def start(self) -> None:
        problems = self.check(self.values)
        if problems:
            raise ValueError('invalid parameters: ' + '; '.join(problems))
        self._apply(dict(self.values))
        self._node.add_on_set_parameters_callback(self._on_set)

    def check(self, values: dict) -> list[str]:
        problems = []
        for name, value in values.items():
            validate = self._validators.get(name)
            if validate is not None:
                error = validate(value)
                if error:
                    problems.append(f'{name}: {error}')
        return problems

    def _on_set(self, parameters: list[Parameter]) -> SetParametersResult:
        candidate = dict(self.values)
        for parameter in parameters:
            if parameter.name in candidate:
                candidate[parameter.name] = parameter.value
        problems = self.check(candidate)
        if not problems:
            try:
                self._apply(dict(candidate))
            except ValueError as error:
                problems = [str(error)]
        if problems:
            reason = '; '.join(problems)
            self._node.get_logger().warning(f'parameter update refused: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        self.values = candidate
        return SetParametersResult(successful=True)


def finite_vector(length: int, *, positive: bool = False, nonnegative: bool = False):
    """Validator of a double array of a given length."""
    def validate(value):
        try:
            vector = np.array(value, dtype=float)
        except (TypeError, ValueError):
            return 'expected numbers'
        if vector.shape != (length,):
            return f'expected {length} values, got {vector.size}'
        if not np.isfinite(vector).all():
            return 'values must be finite'
        if positive and np.any(vector <= 0.0):
            return 'values must be positive'
        if nonnegative and np.any(vector < 0.0):
            return 'values must be non-negative'
        return None
    return validate


def one_of(*choices):
    def validate(value):
        return None if value in choices else f'expected one of {", ".join(choices)}'
    return validate


def finite_number(low=-math.inf, high=math.inf, *, open_low=False):
    def validate(value):
        try:
            number = float(value)
        except (TypeError, ValueError):
            return 'expected a number'
        if not math.isfinite(number):
            return 'must be finite'
        if number < low or (open_low and number <= low) or number > high:
            return f'must be in {"(" if open_low else "["}{low}, {high}]'
        return None
    return validate
