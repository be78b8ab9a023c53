"""Parameter specs in the generate_parameter_library YAML format, read at run time.

The generator itself is not among the pinned wheels, so this module reads the same file
(one per node, ``<package>/config/<node>.yaml``)::

    state_estimator:                  # the node name
      max_step:                       # a parameter; a mapping without a `type` string
        type: double                  # is a namespace: `friction: {lateral: {type: ...}}`
        default_value: 0.5            # declares friction.lateral
        description: stamp gap (s) ...
        read_only: false
        validation:
          bounds<>: [0.0, 10.0]
          gt<>: [0.0]

Validators (generate_parameter_library's names and argument lists): ``bounds<>``,
``lt<>``, ``gt<>``, ``lt_eq<>``, ``gt_eq<>``, ``one_of<>``, ``fixed_size<>``,
``size_gt<>``, ``size_lt<>``, ``not_empty<>``, ``unique<>``, ``element_bounds<>``,
``lower_element_bounds<>``, ``upper_element_bounds<>``, ``subset_of<>``. A bad spec raises
:class:`SpecError` naming the file and the parameter.
"""

import importlib.util
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import yaml

TYPES = {
    'bool': bool, 'int': int, 'double': float, 'string': str,
    'bool_array': bool, 'int_array': int, 'double_array': float, 'string_array': str,
}
FIELD_KEYS = {'type', 'default_value', 'description', 'read_only', 'validation',
              'additional_constraints'}


class SpecError(ValueError):
    """A parameter spec that cannot be read: the message names the file and the field."""


def _number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _in(low, high):
    # NaN fails every comparison, so a NaN is never within bounds.
    return lambda v: low <= v <= high


def _scalar_check(test, text):
    def check(value, args):
        return None if test(*args)(value) else text.format(*args)
    return check


def _elements_check(test, text):
    def check(value, args):
        ok = test(*args)
        bad = [v for v in value if not ok(v)]
        return None if not bad else f'{text.format(*args)}, got {bad}'
    return check


def _size_check(test, text):
    def check(value, args):
        return None if test(len(value), *args) else f'{text.format(*args)}, got {len(value)}'
    return check


# name -> (number of arguments, applies to arrays, check(value, args) -> error or None)
VALIDATORS = {
    'bounds<>': (2, False, _scalar_check(_in, 'must be in [{0}, {1}]')),
    'lt<>': (1, False, _scalar_check(lambda h: (lambda v: v < h), 'must be below {0}')),
    'gt<>': (1, False, _scalar_check(lambda low: (lambda v: v > low), 'must be above {0}')),
    'lt_eq<>': (1, False, _scalar_check(lambda h: (lambda v: v <= h), 'must be at most {0}')),
    'gt_eq<>': (1, False, _scalar_check(lambda low: (lambda v: v >= low),
                                        'must be at least {0}')),
    'one_of<>': (1, False, lambda value, args: None if value in args[0]
                 else f'must be one of {", ".join(map(str, args[0]))}, got {value!r}'),
    'fixed_size<>': (1, True, _size_check(lambda n, k: n == k, 'needs {0} values')),
    'size_gt<>': (1, True, _size_check(lambda n, k: n > k, 'needs more than {0} values')),
    'size_lt<>': (1, True, _size_check(lambda n, k: n < k, 'needs fewer than {0} values')),
    'not_empty<>': (0, None, lambda value, args: None if len(value) else 'must not be empty'),
    'unique<>': (0, True, lambda value, args: None if len(set(value)) == len(value)
                 else 'values must be unique'),
    'element_bounds<>': (2, True, _elements_check(_in, 'every value must be in [{0}, {1}]')),
    'lower_element_bounds<>': (1, True, _elements_check(
        lambda low: (lambda v: v >= low), 'every value must be at least {0}')),
    'upper_element_bounds<>': (1, True, _elements_check(
        lambda h: (lambda v: v <= h), 'every value must be at most {0}')),
    'subset_of<>': (1, True, lambda value, args: None if set(value) <= set(args[0])
                    else f'values must be among {", ".join(map(str, args[0]))}'),
}

NUMERIC = {'bounds<>', 'lt<>', 'gt<>', 'lt_eq<>', 'gt_eq<>', 'fixed_size<>', 'size_gt<>',
           'size_lt<>', 'element_bounds<>', 'lower_element_bounds<>', 'upper_element_bounds<>'}


@dataclass(frozen=True)
class ParameterField:
    """One declared parameter: its dotted name, type, default and validation."""

    name: str
    type: str
    default: object
    description: str = ''
    read_only: bool = False
    validation: Mapping = field(default_factory=dict)

    @property
    def is_array(self) -> bool:
        return self.type.endswith('_array')

    def bounds(self) -> tuple[float, float] | None:
        """The closed range of a scalar (``bounds<>``), for the ROS descriptor."""
        args = self.validation.get('bounds<>')
        return None if args is None else (args[0], args[1])

    def choices(self) -> tuple | None:
        args = self.validation.get('one_of<>')
        return None if args is None else tuple(args[0])

    def constraints(self) -> str:
        """The validators as text: the descriptor's additional_constraints and the docs."""
        def text(value):
            return f'{value:g}' if isinstance(value, float) else str(value)

        parts = []
        for name, args in self.validation.items():
            if name in ('one_of<>', 'subset_of<>'):
                parts.append(f'{name[:-2].replace("_", " ")} {", ".join(map(text, args[0]))}')
            elif name in ('bounds<>', 'element_bounds<>'):
                parts.append(f'{name[:-2]} [{text(args[0])}, {text(args[1])}]')
            else:
                parts.append(f'{name[:-2]} {", ".join(map(text, args))}'.strip())
        return '; '.join(parts)

    def check(self, value) -> str | None:
        """The first reason ``value`` is not valid for this field, or None."""
        kind = TYPES[self.type]
        items = value if self.is_array else [value]
        if self.is_array and not isinstance(value, list | tuple):
            return f'expected a {self.type}, got {value!r}'
        for item in items:
            if kind is float and not _number(item) or kind is not float and (
                    not isinstance(item, kind) or kind is int and isinstance(item, bool)):
                return f'expected a {self.type}, got {value!r}'
        for name, args in self.validation.items():
            error = VALIDATORS[name][2](list(value) if self.is_array else value, args)
            if error:
                return error
        return None


def _coerce(kind: str, value):
    """A YAML default in the field's type (``1`` is a valid double default)."""
    if TYPES[kind] is float:
        if kind.endswith('_array'):
            if isinstance(value, list) and all(_number(v) for v in value):
                return [float(v) for v in value]
        elif _number(value):
            return float(value)
    return value


def _field(name: str, entry: Mapping, where: str) -> ParameterField:
    unknown = set(entry) - FIELD_KEYS
    if unknown:
        raise SpecError(f'{where}: {name}: unknown keys {sorted(unknown)}')
    kind = entry['type']
    if kind not in TYPES:
        raise SpecError(f'{where}: {name}: unknown type {kind!r} (one of {", ".join(TYPES)})')
    if 'default_value' not in entry:
        raise SpecError(f'{where}: {name}: no default_value')
    validation = dict(entry.get('validation') or {})
    for validator, args in validation.items():
        if validator not in VALIDATORS:
            raise SpecError(f'{where}: {name}: unknown validator {validator!r}')
        count, arrays, _ = VALIDATORS[validator]
        args = [] if args is None else args
        if not isinstance(args, list) or len(args) != count:
            raise SpecError(f'{where}: {name}: {validator} takes {count} arguments, got '
                            f'{args!r}')
        if arrays is not None and arrays != kind.endswith('_array'):
            raise SpecError(f'{where}: {name}: {validator} does not apply to a {kind}')
        if validator in NUMERIC and not all(_number(a) for a in args):
            # YAML reads 1.0e6 (no exponent sign) as a string.
            raise SpecError(f'{where}: {name}: {validator} needs numbers, got {args!r}')
        if validator in ('one_of<>', 'subset_of<>') and not (
                isinstance(args[0], list)
                and all(isinstance(c, TYPES[kind]) for c in args[0])):
            # YAML reads an unquoted off / on / yes / no as a bool.
            raise SpecError(f'{where}: {name}: {validator} needs a list of {kind} values, '
                            f'got {args!r}')
        validation[validator] = args
    spec = ParameterField(name, kind, _coerce(kind, entry['default_value']),
                          str(entry.get('description', '')).strip(),
                          bool(entry.get('read_only', False)), validation)
    error = spec.check(spec.default)
    if error:
        raise SpecError(f'{where}: {name}: default {spec.default!r}: {error}')
    return spec


def _fields(mapping: Mapping, prefix: str, where: str) -> list[ParameterField]:
    fields = []
    for key, entry in mapping.items():
        name = f'{prefix}{key}'
        if not isinstance(entry, Mapping):
            raise SpecError(f'{where}: {name}: expected a mapping, got {entry!r}')
        # A parameter named `type` (terrain.type) is a namespace entry whose value is a
        # mapping, not a type name.
        if isinstance(entry.get('type'), str):
            fields.append(_field(name, entry, where))
        else:
            fields.extend(_fields(entry, f'{name}.', where))
    return fields


@dataclass(frozen=True)
class ParameterSpec:
    """The parameters of one node, in the order of its spec file."""

    node: str
    fields: tuple[ParameterField, ...]

    def __getitem__(self, name: str) -> ParameterField:
        for spec in self.fields:
            if spec.name == name:
                return spec
        raise KeyError(name)

    def defaults(self) -> dict:
        return {spec.name: spec.default for spec in self.fields}

    @classmethod
    def from_yaml(cls, path: str | Path) -> 'ParameterSpec':
        with open(path, encoding='utf-8') as stream:
            document = yaml.safe_load(stream)
        if not isinstance(document, Mapping) or len(document) != 1:
            raise SpecError(f'{path}: expected one top-level key, the node name')
        (node, body), = document.items()
        if not isinstance(body, Mapping):
            raise SpecError(f'{path}: {node}: expected a mapping of parameters')
        return cls(node, tuple(_fields(body, '', str(path))))


def spec_path(package: str, node: str) -> Path:
    """``config/<node>.yaml`` of ``package``: beside its module in the source tree (tests,
    --symlink-install), else in its installed share folder (the ament index)."""
    source = Path(importlib.util.find_spec(package).origin).parents[1] / 'config'
    path = source / f'{node}.yaml'
    if path.is_file():
        return path
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(package)) / 'config' / f'{node}.yaml'


def load_spec(package: str, node: str) -> ParameterSpec:
    return ParameterSpec.from_yaml(spec_path(package, node))

