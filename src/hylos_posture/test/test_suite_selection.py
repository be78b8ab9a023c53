"""``suite --without NODE``: which nodes the one process runs (the teleop configuration
leaves the trajectory controller out, docs/teleop.md)."""

import pytest
from hylos_posture.nodes.suite import NODES, main, selected_nodes


def test_the_suite_runs_all_four_nodes_unless_told_otherwise():
    assert selected_nodes([]) == tuple(NODES.values())
    assert selected_nodes(['--ros-args', '--without', 'trajectory_controller']) == \
        tuple(NODES.values())    # after --ros-args it is rclpy's, not ours


def test_without_leaves_the_named_nodes_out():
    teleop = selected_nodes(['--without', 'trajectory_controller', '--ros-args', '-p',
                             'a:=1'])
    assert teleop == (NODES['state_estimator'], NODES['posture_controller'],
                      NODES['inverse_velocity_solver'])
    assert selected_nodes(['--without', 'trajectory_controller', '--without',
                           'posture_controller']) == (NODES['state_estimator'],
                                                      NODES['inverse_velocity_solver'])


def test_an_unknown_or_total_without_is_refused_with_the_reason(capsys):
    with pytest.raises(SystemExit) as error:
        selected_nodes(['--without', 'planner'])
    assert error.value.code == 2
    assert "invalid choice: 'planner'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        selected_nodes([arg for name in NODES for arg in ('--without', name)])
    assert 'leaves no node' in capsys.readouterr().err


def test_help_names_the_option_and_the_nodes(capsys):
    assert main(['suite', '--help']) == 0
    out = capsys.readouterr().out
    assert 'usage: suite [--without NODE ...]' in out
    assert 'trajectory_controller' in out
