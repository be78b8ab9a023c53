"""Slope postures on ground truth (sec. 4.3, issue 8 item 1): on slope_0, slope_45 and
slope_90 (30 deg) the slope posture equalises the vertical loads where a baseline does
not, and holds in motion (advance, sideways drift, the least load of every wheel, the
attitude, no steering swing), with a Hylos-class rover's sensor noise (the default), for
each of three noise seeds. Each run happens once per module (conftest.py's ``run``);
slope_0 runs through ROS as a user runs it, the others in process, and so do the extra
noise seeds (test_inprocess.py and test_scenarios_closed_loop.py prove the two transports
the same run).
"""

import pytest
from hylos_testing.runs import (
    BY_NOISE_SEED,
    IN_PROCESS,
    assert_complete_ros_run,
    noise_seed_ids,
    seeded,
)

pytestmark = pytest.mark.closed_loop


# The posture the slope posture must beat. Across the slope (theta_s = 90 deg) psi' = 0
# (eq. 34), so pi_s *is* pi_n (eq. 35) and the nominal run differs only by noise: there the
# comparison is with the legs locked (pure rolling, the platform parallel to the slope).
BASELINE = {0: 'nominal', 45: 'nominal', 90: 'off'}
# The slope that runs through ROS; the other two run in process.
ROS_SLOPE = 0


def slope_run(run, theta, noise_seed):
    """The slope posture's run on slope_<theta>, and its checks of a ROS run."""
    if theta != ROS_SLOPE or noise_seed is not None:
        return run(f'slope_{theta}', *seeded(noise_seed, *IN_PROCESS))
    summary = run(f'slope_{theta}')
    assert_complete_ros_run(summary)
    return summary


@BY_NOISE_SEED
@pytest.mark.parametrize('theta', [0, 45, 90])
def test_slope_posture_equalises_the_vertical_loads(run, theta, noise_seed):
    adaptive = slope_run(run, theta, noise_seed)
    assert adaptive['load_max_deviation'] <= 0.10, adaptive['mean_loads_n']
    assert not adaptive['tipped_over']
    if noise_seed is None:   # the baseline, what the claim is compared with: one seed
        baseline = run(f'slope_{theta}', '--posture-control', BASELINE[theta], *IN_PROCESS)
        assert baseline['samples'] == adaptive['samples']
        assert baseline['non_finite_messages'] == 0 and not baseline['tipped_over']
        assert adaptive['load_spread'] < baseline['load_spread'], (
            adaptive['mean_loads_n'], baseline['mean_loads_n'])
    # the slope posture keeps the platform's roll at zero (the loads' left-right balance)
    assert adaptive['roll_error_rms_deg'] < 1.0


def _holds_in_motion(s, label: str):
    """Issue 8 item 1's bounds over the motion phase (ground truth), its figures printed
    after ``label``."""
    print(f"\n{label}: advance {s['motion_advance_ratio']:.3f}, drift "
          f"{s['motion_sideways_drift_m']:.4f} m, min load ratio "
          f"{s['motion_load_ratio_min']:.3f}, roll/pitch error "
          f"{s['motion_roll_error_max_deg']:.3f}/{s['motion_pitch_error_max_deg']:.3f} deg, "
          f"steering swings {s['motion_steering_swings']}, |gamma| max "
          f"{s['motion_steering_abs_max_rad']:.3f} rad")
    assert s['motion_advance_ratio'] >= 0.9, s['motion_advance_m']
    assert s['motion_sideways_drift_m'] <= 0.02
    assert s['motion_load_ratio_min'] >= 0.4, s['motion_load_ratio_min_per_wheel']
    assert s['motion_roll_error_max_deg'] <= 1.0
    assert s['motion_pitch_error_max_deg'] <= 1.0
    assert s['motion_steering_swings'] == 0, s['motion_steering_abs_max_rad']


@BY_NOISE_SEED
@pytest.mark.parametrize('speed', [0.03, 0.06])
@pytest.mark.parametrize('theta', [0, 45, 90])
def test_slope_posture_holds_in_motion(run, theta, speed, noise_seed):
    """Issue 8 item 1, judged on the whole motion phase (ground truth): the rover
    advances, does not drift sideways, no wheel loses its load even for a moment, the
    attitude holds, and the steering never swings from one side to the other. At 0.03 m/s
    the run of the load test; at 0.06 m/s in process (``IN_PROCESS``), cut 0.5 s after the
    shorter motion ends. slope_45 is the slope whose pi_s sits at the legs' limits: the
    inclinometer's noise alone once took pi_d from pi_s to the unreachable level platform
    there (model.posture reachable_posture), 4 deg of pitch in motion. It is also where
    the lifted-wheel response (on by default) once kept a freshly spawned stance rocking
    between two corners until 4.7 s, into the motion: least load -0.08 of the mean, roll
    error 3.7 deg on the scenario's own noise (docs/nodes.md, "Lifted wheels")."""
    if speed == 0.03:
        s = slope_run(run, theta, noise_seed)
    else:
        s = run(f'slope_{theta}', *seeded(noise_seed, '--speed', speed, '--duration', 7.5,
                                          *IN_PROCESS))
    _holds_in_motion(s, f'slope_{theta} at {speed} m/s, {noise_seed_ids(noise_seed)}')

