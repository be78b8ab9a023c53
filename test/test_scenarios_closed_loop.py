"""Closed loop, on ground truth (issue 5 item 5). Each scenario runs once per module
(cached) and several claims are checked on its summary.

The bridge and the four nodes in their own processes, started by run_scenario exactly as
a user runs it: the paper's asymmetric crossing, the same terrain at three times the
paper's speed, and one slope (``ROS_SLOPE``). The same run at three times the speed is
repeated on the in-process transport, and the two summaries must agree figure for figure
(what makes a second run of the same seed the same run; test_inprocess.py compares two
more scenarios). That equivalence is what lets every other run here take the in-process
transport (``IN_PROCESS``): the other slopes, the baselines a claim is compared against
(pure rolling, the baseline postures, open-loop trajectory control), the curved path.

Durations are the shortest that still prove each claim: the full crossing of the
asymmetric terrain for the attitude errors; the rolling run only until the front-left
wheel is on the raised ground; the slopes a few seconds after the posture converged.
"""

import json
import math
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RUNNER = ROOT / 'install' / 'hylos_bringup' / 'lib' / 'hylos_bringup' / 'run_scenario'

pytestmark = pytest.mark.closed_loop


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    """run(scenario, *options) -> summary dict; each distinct call runs once, in a results
    root of its own."""
    cache = {}
    root = tmp_path_factory.mktemp('results')

    def _run(scenario, *options):
        key = (scenario, *map(str, options))
        if key not in cache:
            out = root / f'run{len(cache)}'
            result = subprocess.run(
                [str(RUNNER), scenario, '--quiet', '--output', str(out), *map(str, options)],
                capture_output=True, text=True, timeout=280, stdin=subprocess.DEVNULL)
            assert result.returncode == 0, result.stderr + result.stdout
            folders = sorted((out / Path(scenario).stem).iterdir())
            summary = json.loads((folders[-1] / 'summary.json').read_text())
            summary['_folder'] = str(folders[-1])
            cache[key] = summary
        return cache[key]

    return _run


IN_PROCESS = ('--transport', 'inprocess')


def _no_nan_and_complete(summary):
    assert summary['non_finite_messages'] == 0, summary['non_finite_topics']
    counts = summary['message_counts']
    for topic in ('/joint_states', '/joint_commands', '/ground_truth/odom', '/posture',
                  '/posture_rate', '/cmd_vel', '/odom', '/contact_forces/fl'):
        assert counts.get(topic, 0) >= 0.9 * summary['samples'], topic
    folder = Path(summary['_folder'])
    for name in ('summary.json', 'timeseries.csv', 'attitude.png', 'trajectory.png',
                 'steering.png', 'contact_loads.png', 'bag/bag_0.mcap', 'bag/metadata.yaml'):
        assert (folder / name).is_file(), name


def test_asymmetric_holds_the_platform_level_within_one_degree(run):
    s = run('asymmetric')
    _no_nan_and_complete(s)
    assert s['duration_s'] >= 37.0          # the whole terrain was crossed
    assert s['roll_error_max_deg'] <= 1.0, s['roll_error_max_deg']
    assert s['pitch_error_max_deg'] <= 1.0, s['pitch_error_max_deg']
    assert not s['tipped_over']
    assert s['lift_off_max_s'] <= 0.2, s['lift_off_longest_s']


def test_asymmetric_rolling_exceeds_ten_degrees_or_tips_over(run):
    s = run('asymmetric_rolling', '--duration', 16, *IN_PROCESS)
    assert s['samples'] > 0 and s['non_finite_messages'] == 0
    assert s['tipped_over'] or s['roll_abs_max_deg'] > 10.0, s['roll_abs_max_deg']


def test_asymmetric_at_three_times_the_papers_speed(run):
    s = run('asymmetric', '--speed', 0.25, '--duration', 14)
    _no_nan_and_complete(s)
    assert s['roll_error_max_deg'] <= 2.5 and s['pitch_error_max_deg'] <= 2.5, (
        s['roll_error_max_deg'], s['pitch_error_max_deg'])
    assert not s['tipped_over']


# What depends on the wall clock or the transport, not on the run: the real-time factor,
# the message counts (how often t_0 was repeated while the suite was discovered, the
# wall-clock timers), the finite check of the bag (the in-process run records none).
TRANSPORT_KEYS = ('real_time_factor', 'message_counts', 'non_finite_messages',
                  'non_finite_topics', '_folder')


def test_same_seed_gives_the_same_summary_through_ros_and_in_process(run):
    """Every figure of summary.json, not only the ground truth (issue 11 item 9: the slip
    was placed by arrival time): the ROS run of a seed is the in-process run of that seed,
    which depends on nothing but the seed."""
    ros = run('asymmetric', '--speed', 0.25, '--duration', 14)
    local = run('asymmetric', '--speed', 0.25, '--duration', 14, *IN_PROCESS)
    keys = (set(ros) | set(local)) - set(TRANSPORT_KEYS)
    assert len(keys) >= 30 and {'wheel_slip_rms_mps', 'odometry_drift_m'} <= keys
    differing = {key: (ros.get(key), local.get(key)) for key in sorted(keys)
                 if ros.get(key) != local.get(key)}
    assert not differing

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
    _no_nan_and_complete(summary)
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


def test_curved_path_closed_loop_follows_and_open_loop_drifts(run):
    closed = run('curved_path', '--trajectory', 'closed_loop', *IN_PROCESS)
    opened = run('curved_path', '--trajectory', 'open_loop', *IN_PROCESS)
    assert opened['samples'] == closed['samples'] > 0
    assert closed['non_finite_messages'] == opened['non_finite_messages'] == 0
    print(f"\ncurved_path cross-track RMS closed {closed['cross_track_rms_m']:.4f} m, "
          f"open {opened['cross_track_rms_m']:.4f} m; final error closed "
          f"{closed['final_position_error_m']:.4f} m, "
          f"open {opened['final_position_error_m']:.4f} m")
    assert closed['cross_track_rms_m'] <= 0.02
    assert closed['final_position_error_m'] <= 0.05
    assert opened['final_position_error_m'] > closed['final_position_error_m'] + 0.01
    assert opened['cross_track_rms_m'] > closed['cross_track_rms_m']
    assert math.isfinite(closed['roll_error_max_deg']) and not closed['tipped_over']
