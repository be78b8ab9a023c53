"""The bridge node in this process: command parsing, parameter validation (docs/design.md,
Safety), bad start-up parameters refused with a reason."""

import math

import pytest
import rclpy
from hylos_description.geometry import JOINT_NAMES
from hylos_sim_bridge.echo import command_message
from hylos_sim_bridge.sim_bridge import SimBridge, parse_command
from rclpy.parameter import Parameter


def test_parse_command_takes_names_in_any_order_and_ignores_the_unused_fields():
    msg = command_message(alpha_rate=0.1, beta_rate=-0.2, steer=0.3, wheel_rate=4.0)
    order = list(reversed(range(16)))
    msg.name = [JOINT_NAMES[i] for i in order]
    msg.velocity = [msg.velocity[i] for i in order]
    msg.position = [msg.position[i] for i in order]
    rates, steer, reason = parse_command(msg)
    assert reason == ''
    assert list(rates[0::4]) == [0.1] * 4 and list(rates[3::4]) == [4.0] * 4
    assert list(rates[2::4]) == [0.0] * 4 and list(steer) == [0.3] * 4


@pytest.mark.parametrize('spoil, reason', [
    (lambda m: setattr(m, 'name', ['fl_knee'] + list(m.name[1:])), 'unknown'),
    (lambda m: setattr(m, 'name', list(m.name[:15]) + ['fl_alpha']), 'missing'),
    (lambda m: setattr(m, 'velocity', list(m.velocity[:15])), 'wrong lengths'),
    (lambda m: setattr(m, 'position', []), 'wrong lengths'),
    (lambda m: m.velocity.__setitem__(3, math.nan), 'velocity'),
    (lambda m: m.velocity.__setitem__(0, math.inf), 'velocity'),
    (lambda m: m.position.__setitem__(6, math.nan), 'position'),
])
def test_parse_command_rejects_bad_messages_with_a_reason(spoil, reason):
    msg = command_message(wheel_rate=1.0)
    spoil(msg)
    rates, steer, why = parse_command(msg)
    assert rates is None and steer is None and reason in why


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def test_runtime_parameters_are_validated_and_start_up_ones_are_fixed(context):
    node = SimBridge(context=context)
    try:
        assert node.set_parameters([Parameter('step_timeout', value=0.3)])[0].successful
        assert node._timeouts['step_timeout'] == 0.3
        bad = node.set_parameters([Parameter('step_timeout', value=-1.0)])[0]
        assert not bad.successful and node._timeouts['step_timeout'] == 0.3
        fixed = node.set_parameters([Parameter('physics_rate', value=800.0)])[0]
        assert not fixed.successful and node.get_parameter('physics_rate').value == 400.0
        assert not node.set_parameters([Parameter('terrain.type', value='slope')])[0].successful
    finally:
        node.destroy_node()


@pytest.mark.parametrize('overrides, message', [
    ({'physics_rate': 250.0}, 'multiple'),
    ({'mode': 'fast'}, 'mode'),
    ({'terrain.type': 'slope', 'terrain.height': 0.1}, 'no parameter height'),
    ({'terrain.type': 'heightmap'}, 'file'),
    ({'geometry.l1': -0.2}, 'l1'),
    ({'gui': True}, 'display'),
])
def test_bad_start_up_parameters_are_refused_with_the_reason(context, overrides, message,
                                                            monkeypatch):
    monkeypatch.delenv('DISPLAY', raising=False)
    params = [Parameter(name, value=value) for name, value in overrides.items()]
    with pytest.raises(ValueError, match=message):
        SimBridge(context=context, parameter_overrides=params)


def test_the_bridge_never_runs_on_its_own_sim_time(context):
    node = SimBridge(context=context,
                     parameter_overrides=[Parameter('use_sim_time', value=True)])
    try:
        assert node.get_parameter('use_sim_time').value is False
        assert not node.get_clock().ros_time_is_active
    finally:
        node.destroy_node()
