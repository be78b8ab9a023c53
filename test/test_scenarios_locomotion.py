"""Locomotion modes on rough ground (issue 14 item 3): the ``crab`` and ``spot_turn``
scenarios, run by run_scenario on its in-process transport (the ROS pipeline's data flow
figure for figure, test_inprocess.py; test_teleop.py crabs and turns on the spot through
the nodes in their own processes), judged on ground truth by the summary's locomotion
figures (hylos_bringup.metrics.locomotion_figures); ``mixed_modes`` (all of them in one
path) likewise, each for three sensor-noise seeds; and those figures on a synthetic
run."""

import json
import math

import numpy as np
import pytest
from hylos_testing.runs import BY_NOISE_SEED, IN_PROCESS, noise_seed_ids, run_summary, seeded

from hylos_bringup import metrics

# The nominal posture's bounds on the asymmetric terrain (test_scenarios_closed_loop).
ATTITUDE_ERROR_DEG = 1.0


def _posture_held(s: dict) -> None:
    assert s['non_finite_messages'] == 0, s['non_finite_topics']
    assert not s['tipped_over']
    assert s['roll_error_max_deg'] <= ATTITUDE_ERROR_DEG, s['roll_error_max_deg']
    assert s['pitch_error_max_deg'] <= ATTITUDE_ERROR_DEG, s['pitch_error_max_deg']
    assert s['steering_flips'] == 0


@pytest.mark.closed_loop
@pytest.mark.timeout(300)
@BY_NOISE_SEED
def test_crab_goes_sideways_at_a_held_heading(tmp_path, noise_seed):
    s = run_summary('crab', tmp_path, *seeded(noise_seed, *IN_PROCESS))
    print(f"\ncrab, {noise_seed_ids(noise_seed)}: {s['crab_distance_m']:.4f} of "
          f"{s['crab_commanded_m']:.4f} m, yaw drift "
          f"{s['crab_yaw_drift_deg']:.2f} deg, flips {s['steering_flips']}")
    _posture_held(s)
    assert s['crab_ratio'] >= 0.95, s['crab_distance_m']
    assert s['crab_ratio'] <= 1.05, s['crab_distance_m']
    assert s['crab_yaw_drift_deg'] <= 2.0


@pytest.mark.closed_loop
@pytest.mark.timeout(300)
@BY_NOISE_SEED
def test_spot_turn_turns_about_a_held_centre(tmp_path, noise_seed):
    s = run_summary('spot_turn', tmp_path, *seeded(noise_seed, *IN_PROCESS))
    print(f"\nspot turn, {noise_seed_ids(noise_seed)}: {s['spot_turn_rad']:.3f} of "
          f"{s['spot_turn_commanded_rad']:.3f} rad, "
          f"centre drift {100 * s['spot_turn_centre_drift_m']:.2f} cm, "
          f"flips {s['steering_flips']}")
    _posture_held(s)
    assert s['spot_turn_ratio'] >= 0.95, s['spot_turn_rad']
    assert s['spot_turn_ratio'] <= 1.05, s['spot_turn_rad']
    assert s['spot_turn_centre_drift_m'] <= 0.02


def test_locomotion_figures_of_a_synthetic_crab_and_spot_turn():
    """A crab to +y at 0.05 m/s for 2 s that loses its first 0.2 s and yaws 1 deg, a
    pause, a spot turn of 0.3 rad/s for 2 s about a centre that wanders 1 cm, a pause; one
    wheel flips by pi in the crab's steady part, another while the rover pauses."""
    t = np.arange(0.0, 6.0001, 0.01)
    segments = ((0.0, 0.05, 0.0, 2.0), (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.3, 2.0),
                (0.0, 0.0, 0.0, 1.0))
    crab = (t >= 0.2) & (t < 2.0)
    y = np.cumsum(np.where(crab, 0.05, 0.0)) * 0.01
    yaw = np.where(t < 3.0, np.radians(1.0) * np.clip(t / 2.0, 0, 1), 0.0)
    turning = (t >= 3.0) & (t < 5.0)
    yaw = yaw + np.cumsum(np.where(turning, 0.3, 0.0)) * 0.01
    x = np.where(turning, 0.01 * np.sin(np.pi * (t - 3.0) / 2.0), 0.0)
    steer = np.zeros((len(t), 4))
    steer[(t >= 1.5), 0] = math.pi
    steer[(t >= 5.5), 1] = math.pi    # during the last pause: not counted
    f = metrics.locomotion_figures(t, np.column_stack((x, y)), yaw, steer, segments, 0.0)
    assert f['crab_commanded_m'] == pytest.approx(0.1)
    assert f['crab_distance_m'] == pytest.approx(0.09, abs=1e-3)
    assert f['crab_yaw_drift_deg'] == pytest.approx(1.0, abs=0.02)
    assert f['spot_turn_commanded_rad'] == pytest.approx(0.6)
    assert f['spot_turn_rad'] == pytest.approx(0.6, abs=0.01)
    assert f['spot_turn_centre_drift_m'] == pytest.approx(0.01, abs=1e-3)
    assert f['steering_flips'] == 1


@pytest.mark.closed_loop
@pytest.mark.timeout(300)
@BY_NOISE_SEED
def test_mixed_modes_blend_straight_arc_crab_and_spot_turn_in_one_path(tmp_path, noise_seed):
    """All the modes in one path (in process, without the plots)."""
    from hylos_bringup.scenario import load_scenario

    from hylos_bringup import inprocess
    scenario = load_scenario('mixed_modes').with_overrides(noise_seed=noise_seed)
    folder = inprocess.run(scenario, tmp_path, quiet=True, plots=False)
    s = json.loads((folder / 'summary.json').read_text())
    _posture_held(s)
    assert 0.95 <= s['crab_ratio'] <= 1.05, s['crab_distance_m']
    assert s['crab_yaw_drift_deg'] <= 2.0
    assert 0.95 <= s['spot_turn_ratio'] <= 1.05, s['spot_turn_rad']
    assert s['spot_turn_centre_drift_m'] <= 0.02
    assert s['cross_track_max_m'] <= 0.02 and s['final_position_error_m'] <= 0.02
