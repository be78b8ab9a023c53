"""Slope postures on ground truth (sec. 4.3, issue 8 item 1): on slope_0, slope_45 and
slope_90 (30 deg) the slope posture equalises the vertical loads where a baseline does
not, and holds in motion (advance, sideways drift, the least load of every wheel, the
attitude, no steering swing), with exact sensors and with a Hylos-class rover's sensor
noise. Each run happens once per module (conftest.py's ``run``); slope_0 runs through ROS
as a user runs it, the others in process (test_inprocess.py and
test_scenarios_closed_loop.py prove the two transports the same run).
"""

import pytest
from hylos_testing.runs import IN_PROCESS, assert_complete_ros_run

pytestmark = pytest.mark.closed_loop


# The posture the slope posture must beat. Across the slope (theta_s = 90 deg) psi' = 0
# (eq. 34), so pi_s *is* pi_n (eq. 35) and the nominal run differs only by noise: there the
# comparison is with the legs locked (pure rolling, the platform parallel to the slope).
BASELINE = {0: 'nominal', 45: 'nominal', 90: 'off'}
# The slope that runs through ROS; the other two run in process.
ROS_SLOPE = 0


def slope_run(run, theta):
    """The slope posture's run on slope_<theta>, and its checks of a ROS run."""
    if theta != ROS_SLOPE:
        return run(f'slope_{theta}', *IN_PROCESS)
    summary = run(f'slope_{theta}')
    assert_complete_ros_run(summary)
    return summary


@pytest.mark.parametrize('theta', [0, 45, 90])
def test_slope_posture_equalises_the_vertical_loads(run, theta):
    adaptive = slope_run(run, theta)
    baseline = run(f'slope_{theta}', '--posture-control', BASELINE[theta], *IN_PROCESS)
    assert baseline['samples'] == adaptive['samples'] and baseline['non_finite_messages'] == 0
    assert adaptive['load_max_deviation'] <= 0.10, adaptive['mean_loads_n']
    assert adaptive['load_spread'] < baseline['load_spread'], (
        adaptive['mean_loads_n'], baseline['mean_loads_n'])
    assert not adaptive['tipped_over'] and not baseline['tipped_over']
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


@pytest.mark.parametrize('speed', [0.03, 0.06])
@pytest.mark.parametrize('theta', [0, 45, 90])
def test_slope_posture_holds_in_motion(run, theta, speed):
    """Issue 8 item 1, judged on the whole motion phase (ground truth): the rover
    advances, does not drift sideways, no wheel loses its load even for a moment, the
    attitude holds, and the steering never swings from one side to the other. At 0.03 m/s
    the run of the load test; at 0.06 m/s in process (``IN_PROCESS``), cut 0.5 s after the
    shorter motion ends."""
    if speed == 0.03:
        s = slope_run(run, theta)
    else:
        s = run(f'slope_{theta}', '--speed', speed, '--duration', 7.5, *IN_PROCESS)
    _holds_in_motion(s, f'slope_{theta} at {speed} m/s')


@pytest.mark.parametrize('seed', [1, 2, 3])
def test_slope_posture_holds_in_motion_with_sensor_noise(run, seed):
    """slope_45 (the slope whose pi_s sits at the legs' limits) with a Hylos-class rover's
    sensor noise (``--sensor-noise``), in process, each of three noise seeds (the slope
    itself has none): every bound of the exact-sensor tests. Inclinometer noise alone once
    took pi_d from pi_s to the unreachable level platform at the limits (model.posture
    reachable_posture), 4 deg of pitch in motion."""
    s = run('slope_45', '--sensor-noise', '--seed', seed, *IN_PROCESS)
    assert not s['tipped_over'] and s['non_finite_messages'] == 0
    assert s['load_max_deviation'] <= 0.10, s['mean_loads_n']
    _holds_in_motion(s, f"slope_45 with sensor noise, seed {seed}, loads within "
                        f"{s['load_max_deviation']:.3f}")
