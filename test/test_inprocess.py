"""The in-process transport runs the ROS pipeline's exact data flow: on the same scenario
and seed, every figure of summary.json is identical to the ROS run's (the nodes are thin:
a difference would be logic living in a node adapter). One case starts away from the
origin, so the estimator's ``initial_pose`` takes the runner's path in both; one has the
default sensor noise, drawn once per control step in both (the bridge once drew an extra
reading at start-up). The asymmetric terrain's comparison is
test_scenarios_closed_loop's same-seed test."""

import json
from dataclasses import replace

import pytest
from hylos_bringup.run_scenario import run
from hylos_bringup.scenario import load_scenario

from hylos_bringup import inprocess

# Describe the transport, not the run.
TRANSPORT_FIELDS = {'real_time_factor', 'message_counts', 'non_finite_messages',
                    'non_finite_topics'}


@pytest.mark.closed_loop
@pytest.mark.timeout(900)
@pytest.mark.parametrize('name, duration, start, sensors', [
    ('slope_45', 5.5, None, 'noisy'), ('rough', 3.0, (0.3, -0.2, 0.4), 'exact')])
def test_inprocess_and_ros_give_identical_figures(tmp_path, name, duration, start, sensors):
    scenario = load_scenario(name).with_overrides(duration=duration, sensors=sensors)
    if start is not None:
        scenario = replace(scenario, start=start)
    ros = json.loads((run(scenario, tmp_path / 'ros', quiet=True)
                      / 'summary.json').read_text())
    folder = inprocess.run(scenario, tmp_path / 'inprocess', quiet=True)
    local = json.loads((folder / 'summary.json').read_text())
    assert local['samples'] == ros['samples'] == round(duration * 100) + 1
    assert local['non_finite_messages'] == 0
    differing = {key: (local.get(key), ros[key]) for key in sorted(set(ros) - TRANSPORT_FIELDS)
                 if local.get(key) != ros[key]}
    assert not differing
    assert {p.name for p in folder.glob('*.png')} >= {'attitude.png', 'trajectory.png'}
    assert (folder / 'timeseries.csv').is_file()


def test_the_solver_core_is_configured_as_the_node_configures_it():
    """The in-process solver takes every setting through the core's own ``configure``
    (the node's path), a scenario's overrides included: step_up lifts wheels."""
    scenario = load_scenario('step_up')
    values = inprocess.node_values(scenario)
    solver = inprocess.Pipeline(values, inprocess.reference_path(scenario)).solver
    assert solver.lift_load_fraction == 0.25
    assert solver.align_steering is values['inverse_velocity_solver']['steer_before_drive']
    assert solver.lift_delay == float(values['inverse_velocity_solver']['lift_delay'])
