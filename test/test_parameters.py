"""One spec per node (docs/parameters.md): each node declares exactly its spec (ranges,
read-only), refuses an invalid update with the reason and changes nothing; nodes.yaml
sets only spec parameters, with the spec's types and defaults; the docs' tables are the
specs'."""

from pathlib import Path

import hylos_common.parameter_docs as parameter_docs
import pytest
import rclpy
import yaml
from hylos_common.parameter_spec import TYPES, load_spec
from hylos_description.geometry import flatten, robot_parameters
from hylos_posture.nodes.inverse_velocity_solver import InverseVelocitySolver
from hylos_posture.nodes.posture_controller import PostureController
from hylos_posture.nodes.state_estimator import StateEstimator
from hylos_posture.nodes.trajectory_controller import TrajectoryController
from hylos_sim_bridge.sim_bridge import SimBridge
from hylos_sim_bridge.terrain import TERRAINS
from hylos_sim_bridge.world import DEFAULT_CFM
from rclpy.context import Context
from rclpy.parameter import Parameter

ROOT = Path(__file__).resolve().parents[1]
NODES_YAML = ROOT / 'src' / 'hylos_bringup' / 'config' / 'nodes.yaml'
DOCS = [ROOT / 'docs' / 'parameters.md']
# node class, its package, a value its spec refuses (name, value, words of the reason)
NODES = {
    'state_estimator': (StateEstimator, 'hylos_posture', ('max_step', 0.0, 'above 0')),
    'posture_controller': (PostureController, 'hylos_posture',
                           ('gains', [10.0] * 6 + [60.0], 'gains: every value')),
    'trajectory_controller': (TrajectoryController, 'hylos_posture',
                              ('mode', 'fast', 'one of open_loop, closed_loop')),
    'inverse_velocity_solver': (InverseVelocitySolver, 'hylos_posture',
                                ('contact_force_form', 'paper', 'twist, per_wheel')),
    'sim_bridge': (SimBridge, 'hylos_sim_bridge', ('step_timeout', 0.0, 'step_timeout')),
}


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.mark.parametrize('name', NODES)
def test_node_declares_its_spec_and_refuses_an_invalid_update(context, name):
    cls, package, (bad_name, bad_value, words) = NODES[name]
    spec = load_spec(package, name)
    node = cls(context=context)
    try:
        robot = set(robot_parameters())
        rclpy_own = {'use_sim_time', 'start_type_description_service'}
        own = {n for n in node._parameters if n not in robot | rclpy_own
               and not n.startswith('terrain.')}
        assert own == {f.name for f in spec.fields}
        for field in spec.fields:
            descriptor = node.describe_parameter(field.name)
            assert descriptor.read_only == field.read_only, field.name
            assert descriptor.description == field.description
            assert node.get_parameter(field.name).value == field.default, field.name
            bounds = field.bounds()
            ranges = descriptor.integer_range or descriptor.floating_point_range
            if bounds is None:
                assert not ranges, field.name
            else:
                assert (ranges[0].from_value, ranges[0].to_value) == bounds, field.name
        for key in robot & set(node._parameters):   # the trajectory controller has none
            assert node.describe_parameter(key).read_only, key
        before = dict(node.params.values)
        result = node.set_parameters([Parameter(bad_name, value=bad_value)])[0]
        assert not result.successful and words in result.reason
        assert node.params.values == before
        assert node.get_parameter(bad_name).value == before[bad_name]
    finally:
        node.destroy_node()


def test_the_bridge_takes_its_terrains_and_its_world_default_from_their_modules(context):
    assert load_spec('hylos_sim_bridge', 'sim_bridge')['physics_cfm'].default == DEFAULT_CFM
    node = SimBridge(context=context)
    try:
        terrain = node.describe_parameter('terrain.type')
        assert terrain.read_only
        assert terrain.additional_constraints == 'one of ' + ', '.join(TERRAINS)
    finally:
        node.destroy_node()


def test_nodes_yaml_sets_spec_parameters_with_their_types_and_defaults():
    """nodes.yaml says every value it lists is the node's default: hold it to that."""
    with open(NODES_YAML, encoding='utf-8') as stream:
        document = yaml.safe_load(stream)
    assert set(document) <= set(NODES)
    for node, section in document.items():
        spec = load_spec(NODES[node][1], node)
        names = {f.name for f in spec.fields}
        for name, value in flatten(section['ros__parameters']).items():
            assert name in names, f'{node}: {name} is not in its spec'
            field = spec[name]
            kind = TYPES[field.type]
            items = value if field.is_array else [value]
            assert all(isinstance(v, kind) and not (kind is not bool and isinstance(v, bool))
                       for v in items), f'{node}: {name}: {value!r} is not a {field.type}'
            assert field.check(value) is None
            assert value == field.default, f'{node}: {name}: {value!r} != default'


def test_parameter_docs_are_generated_from_the_specs(tmp_path):
    for path in DOCS:
        text = path.read_text(encoding='utf-8')
        assert '<!-- parameters:' in text
        assert parameter_docs.render(text) == text, (
            f'{path} is out of date: python -m hylos_common.parameter_docs {path}')
    assert parameter_docs.main(['--check', *map(str, DOCS)]) == 0
    stale = tmp_path / 'stale.md'
    stale.write_text('<!-- parameters:hylos_posture/state_estimator -->\n| old |\n'
                     '<!-- /parameters -->\n', encoding='utf-8')
    assert parameter_docs.main(['--check', str(stale)]) == 1
    assert '| old |' in stale.read_text(encoding='utf-8')
    assert parameter_docs.main([str(stale)]) == 0
    assert '`max_step` | double | 0.5 |' in stale.read_text(encoding='utf-8')
