"""Declared, validated parameters from a node's spec (hylos_common.parameter_spec):
descriptors with ranges, all-or-nothing updates, and the robot description every node
declares read-only (docs/design.md, "Safety")."""

from collections.abc import Callable

from hylos_description.geometry import Geometry, robot_parameters
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.parameter import Parameter

from hylos_common.parameter_spec import ParameterField, ParameterSpec


def descriptor(spec: ParameterField) -> ParameterDescriptor:
    """The ROS descriptor of a spec field: description, read-only, the ``bounds<>`` of a
    scalar as its range (rclpy enforces it too) and every validator as text."""
    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only,
                               additional_constraints=spec.constraints())
    bounds = spec.bounds()
    if bounds is not None:
        if spec.type == 'int':
            desc.integer_range = [IntegerRange(from_value=int(bounds[0]),
                                               to_value=int(bounds[1]), step=1)]
        else:
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(bounds[0]), to_value=float(bounds[1]), step=0.0)]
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
        desc = ParameterDescriptor(
            description=f'robot description (hylos_description hylos.yaml: {name})',
            read_only=True)
        if node.has_parameter(name):
            values[name] = node.get_parameter(name).value
        else:
            values[name] = node.declare_parameter(name, default, desc).value
    return Geometry.from_parameters(values)


class ParameterTable:
    """The parameters of a :class:`ParameterSpec`, declared on a node; updates are
    all-or-nothing.

    Every field is validated by its spec (type and validators), then the whole candidate
    mapping by ``check(values) -> list of problems`` (the node's cross-field rules, which
    the spec format cannot express), and only then is ``apply(values)`` called with the
    full mapping (name -> value). Nodes cache plain Python / numpy values there and never
    read parameters inside a message callback. A refused update changes nothing and its
    reason names the parameter.
    """

    def __init__(self, node, spec: ParameterSpec, apply: Callable[[dict], None],
                 check: Callable[[dict], list[str]] | None = None, extra=()):
        self._node = node
        self._apply = apply
        self._check = check
        self.fields = {f.name: f for f in (*spec.fields, *extra)}
        self.values = {name: node.declare_parameter(name, f.default, descriptor(f)).value
                       for name, f in self.fields.items()}

    def start(self) -> None:
        problems = self.check(self.values)
        if problems:
            raise ValueError('invalid parameters: ' + '; '.join(problems))
        self._apply(dict(self.values))
        self._node.add_on_set_parameters_callback(self._on_set)

    def check(self, values: dict) -> list[str]:
        problems = []
        for name, value in values.items():
            error = self.fields[name].check(value)
            if error:
                problems.append(f'{name}: {error}')
        if not problems and self._check is not None:
            problems = list(self._check(values))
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
