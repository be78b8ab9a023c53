"""Scenario files and their loading: every shipped scenario is valid and says what the
paper's experiment says; bad files fail with the offending key; the planned path has the
requested length, speed and shape."""

import math

import numpy as np
import pytest
import yaml
from hylos_bringup.analysis import contact_threshold
from hylos_bringup.run_scenario import ros_arguments
from hylos_bringup.scenario import (
    available_scenarios,
    load_scenario,
    node_parameters,
    reference_trajectory,
    scenario_from_dict,
    sensor_noise_parameters,
    trajectory_end_time,
    validate_terrain,
)

REQUIRED = ('asymmetric', 'asymmetric_rolling', 'slope_0', 'slope_45', 'slope_90',
            'curved_path', 'rough')


def test_every_required_scenario_ships_and_builds_its_terrain():
    assert set(REQUIRED) <= set(available_scenarios())
    for name in available_scenarios():
        scenario = load_scenario(name)
        validate_terrain(scenario)
        assert scenario.duration >= trajectory_end_time(scenario.trajectory) - 1e-9, name


def test_asymmetric_scenarios_are_the_papers_experiment():
    with_control, rolling = load_scenario('asymmetric'), load_scenario('asymmetric_rolling')
    for s in (with_control, rolling):
        assert s.terrain.kind == 'asymmetric'
        assert s.trajectory.shape == 'straight' and s.trajectory.speed == pytest.approx(0.08)
        assert s.start[2] == 0.0
    assert with_control.posture_mode == 'nominal' and rolling.posture_mode == 'off'
    assert with_control.terrain == rolling.terrain and with_control.seed == rolling.seed


@pytest.mark.parametrize('theta', [0, 45, 90])
def test_slope_scenarios_are_30_degrees_at_theta_s(theta):
    s = load_scenario(f'slope_{theta}')
    assert s.terrain.kind == 'slope' and s.posture_mode == 'slope'
    assert math.degrees(s.terrain.options['angle']) == pytest.approx(30.0, abs=1e-3)
    assert math.degrees(s.terrain.options['direction'] - s.start[2]) == pytest.approx(
        theta, abs=1e-3)
    assert s.metrics.settle_time > 0.0


def test_curved_and_rough_scenarios():
    curved, rough = load_scenario('curved_path'), load_scenario('rough')
    assert curved.trajectory.shape == 's_curve' and curved.terrain.kind == 'rough'
    assert 0.08 <= curved.trajectory.speed <= 0.1
    assert rough.duration == 60.0 and rough.trajectory.controller == 'closed_loop'


def test_unknown_scenario_and_bad_fields_name_the_problem(tmp_path):
    with pytest.raises(ValueError, match='unknown scenario'):
        load_scenario('no_such_scenario')
    with pytest.raises(ValueError, match='does not exist'):
        load_scenario(str(tmp_path / 'missing.yaml'))
    with pytest.raises(ValueError, match='unknown keys speeed'):
        scenario_from_dict('x', {'trajectory': {'speeed': 0.1}})
    with pytest.raises(ValueError, match='terrain.type'):
        scenario_from_dict('x', {'terrain': {'type': 'lava'}})
    with pytest.raises(ValueError, match='needs a file'):
        scenario_from_dict('x', {'terrain': {'type': 'heightmap'}})
    with pytest.raises(ValueError, match='duration'):
        scenario_from_dict('x', {'duration': -1})
    with pytest.raises(ValueError, match='posture.mode'):
        scenario_from_dict('x', {'posture': {'mode': 'upside_down'}})
    with pytest.raises(ValueError, match='parameters: unknown keys'):
        scenario_from_dict('x', {'parameters': {'no_node': {}}})


def test_terrain_errors_surface_before_a_run(tmp_path):
    bad = tmp_path / 'bad.npy'
    bad.write_bytes(b'not a numpy file')
    scenario = load_scenario('asymmetric').with_overrides(terrain_file=bad)
    with pytest.raises(ValueError, match='heightmap'):
        validate_terrain(scenario)
    good = tmp_path / 'good.npy'
    np.save(good, np.zeros((20, 30)))
    validate_terrain(load_scenario('asymmetric').with_overrides(terrain_file=good,
                                                                cell_size=0.05))
    with pytest.raises(ValueError, match='no parameter'):
        validate_terrain(scenario_from_dict('x', {'terrain': {'type': 'flat', 'bumps': 3}}))


def test_overrides_replace_only_what_they_name():
    base = load_scenario('curved_path')
    s = base.with_overrides(posture_control='off', trajectory='open_loop', speed=0.2,
                            duration=5.0, seed=9, gui=True)
    assert (s.posture_mode, s.trajectory.controller, s.trajectory.speed) == (
        'off', 'open_loop', 0.2)
    assert (s.duration, s.seed, s.gui) == (5.0, 9, True)
    assert s.terrain == base.terrain and s.trajectory.shape == base.trajectory.shape
    with pytest.raises(ValueError):
        base.with_overrides(speed=0.0)


def test_sensors_are_noisy_by_default_and_a_scenarios_own_noise_wins():
    """Issue 8 item 5: every scenario runs with a Hylos-class rover's sensor noise unless
    it (or ``--sensors exact``) asks for exact readings; a noise the scenario sets itself
    is kept."""
    base = load_scenario('step_up')
    assert base.sensors == 'noisy'
    bridge = node_parameters(base)['sim_bridge']
    assert {key: bridge[key] for key in sensor_noise_parameters()} == sensor_noise_parameters()
    assert bridge['noise.attitude'] == pytest.approx(0.0017)
    assert set(sensor_noise_parameters()) == {
        'noise.attitude', 'noise.gyro', 'noise.accel', 'noise.encoder_resolution',
        'noise.joint_velocity', 'noise.contact_force'}
    exact = base.with_overrides(sensors='exact')
    assert exact.parameters == base.parameters
    assert not any(key.startswith('noise.') for key in node_parameters(exact)['sim_bridge'])
    own = scenario_from_dict('n', {'parameters': {'sim_bridge': {'noise.gyro': 0.05}}})
    assert node_parameters(own)['sim_bridge']['noise.gyro'] == 0.05
    assert scenario_from_dict('n', {'sensors': 'exact'}).sensors == 'exact'
    with pytest.raises(ValueError, match='sensors'):
        scenario_from_dict('n', {'sensors': 'perfect'})
    with pytest.raises(ValueError, match='sensors'):
        base.with_overrides(sensors='perfect')


def test_the_contact_threshold_stands_above_the_force_sensors_noise():
    """A wheel in the air reads its sensor's noise (1.6 sigma in norm): with the default
    noise the contact figures count a wheel as on the ground from 3 N, with exact sensors
    from metrics.contact_force."""
    base = load_scenario('step_up')
    assert contact_threshold(base) == pytest.approx(3.0 * sensor_noise_parameters()[
        'noise.contact_force'])
    assert contact_threshold(base.with_overrides(sensors='exact')) == 1.0
    strict = scenario_from_dict('n', {'metrics': {'contact_force': 6.0}})
    assert contact_threshold(strict) == 6.0


def test_a_noise_seed_draws_other_noise_on_the_same_terrain():
    """``noise_seed`` seeds the bridge (its sensor noise) and leaves the rough terrain to
    ``seed``; without it both follow ``seed``."""
    base = load_scenario('curved_path')                       # rough terrain
    plain, other = node_parameters(base)['sim_bridge'], node_parameters(
        base.with_overrides(noise_seed=5))['sim_bridge']
    assert plain['seed'] == base.seed and other['seed'] == 5
    assert other['terrain.seed'] == plain['terrain.seed']
    document = {'seed': 2, 'noise_seed': 7, 'terrain': {'type': 'rough'}}
    bridge = node_parameters(scenario_from_dict('n', document))['sim_bridge']
    assert (bridge['seed'], bridge['terrain.seed']) == (7, 2)
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match='noise_seed'):
            scenario_from_dict('n', {**document, 'noise_seed': bad})
        with pytest.raises(ValueError, match='noise_seed'):
            base.with_overrides(noise_seed=bad)


def test_node_parameters_reach_each_node_and_strings_are_quoted():
    params = node_parameters(load_scenario('asymmetric_rolling'))
    assert all(p['use_sim_time'] is True for p in params.values())
    assert params['posture_controller']['mode'] == 'off'
    assert params['sim_bridge']['mode'] == 'lockstep'
    args = ros_arguments('posture_controller', params['posture_controller'], 'nodes.yaml')
    assert args[:3] == ['--ros-args', '--params-file', 'nodes.yaml']
    # rcl reads an unquoted `off` as a boolean; a plain -p would lose to nodes.yaml's
    # posture_controller section
    assert 'posture_controller:mode:="off"' in args
    assert 'posture_controller:use_sim_time:=true' in args


def test_straight_reference_has_the_length_speed_and_timing_asked():
    s = load_scenario('asymmetric')
    ref = reference_trajectory(s)
    assert ref.x[-1] - ref.x[0] == pytest.approx(s.trajectory.length, abs=1e-9)
    assert np.allclose(ref.y, 0.0) and np.allclose(ref.yaw, 0.0)
    speed = np.diff(ref.x) / np.diff(ref.t)
    assert np.max(speed) == pytest.approx(s.trajectory.speed, rel=1e-6)
    assert np.all(ref.x[ref.t <= s.trajectory.start_time] == 0.0)
    assert ref.t[-1] == pytest.approx(trajectory_end_time(s.trajectory))


def test_s_curve_runs_at_the_speed_along_the_curve_and_heads_along_its_tangent():
    s = load_scenario('curved_path')
    ref = reference_trajectory(s)
    speed = np.hypot(np.diff(ref.x), np.diff(ref.y)) / np.diff(ref.t)
    cruise = (ref.t[1:] > s.trajectory.start_time + s.trajectory.ramp + 0.1) & (
        ref.t[1:] < ref.t[-1] - s.trajectory.ramp - 0.1)
    assert np.allclose(speed[cruise], s.trajectory.speed, rtol=0.02)
    assert np.max(np.abs(ref.y)) == pytest.approx(s.trajectory.amplitude, rel=0.01)
    heading = np.arctan2(np.diff(ref.y), np.diff(ref.x))
    moving = speed > 0.5 * s.trajectory.speed
    assert np.allclose(heading[moving], 0.5 * (ref.yaw[1:] + ref.yaw[:-1])[moving], atol=0.02)
    assert ref.x[-1] == pytest.approx(s.trajectory.length)


def test_exponent_numbers_in_parameters_stay_numbers():
    # YAML 1.1 (PyYAML) reads 1e-4 as the string '1e-4'
    s = scenario_from_dict('x', yaml.safe_load(
        'parameters:\n  inverse_velocity_solver: {contact_force_gain: 1e-4, mode: slope}\n'))
    solver = node_parameters(s)['inverse_velocity_solver']
    assert solver['contact_force_gain'] == pytest.approx(1e-4) and solver['mode'] == 'slope'
