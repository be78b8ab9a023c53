"""The parameter-spec loader: the generate_parameter_library format, every validator kind,
clear errors on a bad spec, and a ParameterTable declared and validated from a spec."""

import pytest
import rclpy
import yaml
from hylos_common.node import SuiteNode
from hylos_common.parameter_spec import VALIDATORS, ParameterSpec, SpecError
from hylos_common.parameters import ParameterTable
from rclpy.context import Context
from rclpy.parameter import Parameter


def load(tmp_path, body: dict) -> ParameterSpec:
    path = tmp_path / 'node.yaml'
    path.write_text(yaml.safe_dump({'node': body}, sort_keys=False), encoding='utf-8')
    return ParameterSpec.from_yaml(path)


def one(tmp_path, kind, default, validation=None, **extra) -> ParameterSpec:
    entry = {'type': kind, 'default_value': default, 'description': 'x', **extra}
    if validation is not None:
        entry['validation'] = validation
    return load(tmp_path, {'p': entry})['p']


def test_nested_names_types_and_defaults(tmp_path):
    spec = load(tmp_path, {
        'rate': {'type': 'double', 'default_value': 1, 'description': ' a rate ',
                 'read_only': True},
        'friction': {'lateral': {'type': 'double', 'default_value': 0.5}},
        'terrain': {'type': {'type': 'string', 'default_value': 'flat'}},
        'gains': {'type': 'double_array', 'default_value': [1, 2]},
    })
    assert [f.name for f in spec.fields] == ['rate', 'friction.lateral', 'terrain.type',
                                             'gains']
    assert spec.node == 'node'
    # A whole-number YAML default of a double is a double (rclpy types it by the value).
    assert spec['rate'].default == 1.0 and isinstance(spec['rate'].default, float)
    assert spec['gains'].default == [1.0, 2.0]
    assert spec['rate'].read_only and not spec['friction.lateral'].read_only
    assert spec['rate'].description == 'a rate'
    assert spec.defaults()['terrain.type'] == 'flat'


# validator, field type, arguments, a valid value, an invalid value, words of the reason
CASES = [
    ('bounds<>', 'double', [0.0, 1.0], 0.5, 1.5, 'in [0'),
    ('bounds<>', 'int', [0, 16], 16, 17, 'in [0'),
    ('lt<>', 'double', [1.0], 0.5, 1.0, 'below'),
    ('gt<>', 'double', [0.0], 0.1, 0.0, 'above'),
    ('lt_eq<>', 'double', [1.0], 1.0, 1.1, 'at most'),
    ('gt_eq<>', 'int', [2], 2, 1, 'at least'),
    ('one_of<>', 'string', [['a', 'b']], 'b', 'c', 'one of a, b'),
    ('fixed_size<>', 'double_array', [2], [1.0, 2.0], [1.0], 'needs 2'),
    ('size_gt<>', 'int_array', [1], [1, 2], [1], 'more than 1'),
    ('size_lt<>', 'string_array', [2], ['a'], ['a', 'b'], 'fewer than 2'),
    ('not_empty<>', 'string', [], 'a', '', 'empty'),
    ('not_empty<>', 'double_array', [], [1.0], [], 'empty'),
    ('unique<>', 'string_array', [], ['a', 'b'], ['a', 'a'], 'unique'),
    ('element_bounds<>', 'double_array', [0.0, 50.0], [0.0, 50.0], [1.0, 51.0], '51'),
    ('lower_element_bounds<>', 'double_array', [0.0], [0.0], [-1.0], 'at least'),
    ('upper_element_bounds<>', 'int_array', [3], [3], [4], 'at most'),
    ('subset_of<>', 'string_array', [['x', 'y']], ['y'], ['z'], 'among x, y'),
]


def test_every_validator_kind_is_covered():
    assert {case[0] for case in CASES} == set(VALIDATORS)


@pytest.mark.parametrize('validator, kind, args, good, bad, words', CASES)
def test_each_validator_accepts_and_refuses_with_a_reason(tmp_path, validator, kind, args,
                                                          good, bad, words):
    field = one(tmp_path, kind, good, {validator: args})
    assert field.check(good) is None
    assert words in field.check(bad)


def test_type_is_checked_and_nan_is_never_within_bounds(tmp_path):
    field = one(tmp_path, 'double', 0.5, {'bounds<>': [0.0, 1.0]})
    assert 'expected a double' in field.check('0.5')
    assert 'expected a double' in field.check(True)
    assert field.check(float('nan')) is not None
    array = one(tmp_path, 'double_array', [0.0], {'element_bounds<>': [-1.0, 1.0]})
    assert array.check([float('inf')]) is not None
    assert 'expected a double_array' in array.check(0.0)
    assert 'expected a int' in one(tmp_path, 'int', 1).check(1.0)


@pytest.mark.parametrize('entry, words', [
    ({'type': 'float', 'default_value': 1.0}, "unknown type 'float'"),
    ({'type': 'double'}, 'no default_value'),
    ({'type': 'double', 'default_value': 1.0, 'range': [0, 1]}, 'unknown keys'),
    ({'type': 'double', 'default_value': 1.0, 'validation': {'between<>': [0, 2]}},
     "unknown validator 'between<>'"),
    ({'type': 'double', 'default_value': 1.0, 'validation': {'bounds<>': [0.0]}},
     'takes 2 arguments'),
    ({'type': 'double', 'default_value': 1.0, 'validation': {'fixed_size<>': [2]}},
     'does not apply to a double'),
    ({'type': 'double', 'default_value': 1.0, 'validation': {'bounds<>': [0.0, '1.0e6']}},
     'needs numbers'),
    ({'type': 'string', 'default_value': 'on', 'validation': {'one_of<>': [['on', False]]}},
     'needs a list of string values'),
    ({'type': 'double', 'default_value': 2.0, 'validation': {'bounds<>': [0.0, 1.0]}},
     'default 2.0: must be in [0'),
    ({'type': 'int', 'default_value': 'x'}, "default 'x': expected a int"),
])
def test_a_bad_spec_names_the_file_the_parameter_and_the_problem(tmp_path, entry, words):
    with pytest.raises(SpecError, match='node.yaml: p: ') as error:
        load(tmp_path, {'p': entry})
    assert words in str(error.value)


def test_a_spec_needs_one_node_and_mappings(tmp_path):
    path = tmp_path / 'two.yaml'
    path.write_text('a: {}\nb: {}\n', encoding='utf-8')
    with pytest.raises(SpecError, match='one top-level key'):
        ParameterSpec.from_yaml(path)
    with pytest.raises(SpecError, match='p: expected a mapping'):
        load(tmp_path, {'p': 3})


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def test_table_declares_the_spec_and_refuses_an_invalid_update_with_the_reason(tmp_path,
                                                                             context):
    spec = load(tmp_path, {
        'rate': {'type': 'double', 'default_value': 1.0, 'description': 'a rate',
                 'validation': {'bounds<>': [0.5, 2.0], 'gt<>': [0.5]}},
        'count': {'type': 'int', 'default_value': 3, 'read_only': True,
                  'validation': {'bounds<>': [0, 16]}},
        'mode': {'type': 'string', 'default_value': 'a',
                 'validation': {'one_of<>': [['a', 'b']]}},
        'low': {'type': 'double', 'default_value': 0.0},
    })
    node = SuiteNode('table', context=context)
    applied = []
    table = ParameterTable(node, spec, applied.append,
                           lambda v: ['low: must stay below rate'] if v['low'] >= v['rate']
                           else [])
    table.start()
    try:
        descriptor = node.describe_parameter('rate')
        assert descriptor.description == 'a rate' and not descriptor.read_only
        assert descriptor.floating_point_range[0].from_value == 0.5
        assert descriptor.floating_point_range[0].to_value == 2.0
        assert 'gt 0.5' in descriptor.additional_constraints
        count = node.describe_parameter('count')
        assert count.read_only and count.integer_range[0].to_value == 16
        assert 'one of a, b' in node.describe_parameter('mode').additional_constraints
        assert applied == [{'rate': 1.0, 'count': 3, 'mode': 'a', 'low': 0.0}]

        # Within the descriptor's range but refused by the spec's gt<>: the reason names it.
        result = node.set_parameters([Parameter('rate', value=0.5)])[0]
        assert not result.successful and result.reason == 'rate: must be above 0.5'
        result = node.set_parameters_atomically([Parameter('mode', value='b'),
                                                 Parameter('low', value=5.0)])
        assert not result.successful and 'low: must stay below rate' in result.reason
        assert not node.set_parameters([Parameter('count', value=4)])[0].successful
        assert len(applied) == 1 and table.values['mode'] == 'a'
        assert node.get_parameter('mode').value == 'a' and node.get_parameter('low').value == 0
        assert node.set_parameters([Parameter('mode', value='b')])[0].successful
        assert applied[-1]['mode'] == 'b'
    finally:
        node.destroy_node()


def test_invalid_start_values_are_refused(tmp_path, context):
    spec = load(tmp_path, {'mode': {'type': 'string', 'default_value': 'a',
                                    'validation': {'one_of<>': [['a', 'b']]}}})
    node = SuiteNode('table', context=context,
                     parameter_overrides=[Parameter('mode', value='c')])
    try:
        with pytest.raises(ValueError, match='mode: must be one of a, b'):
            ParameterTable(node, spec, lambda values: None).start()
    finally:
        node.destroy_node()
