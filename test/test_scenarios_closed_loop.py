"""Closed loop, on ground truth (issue 5 item 5). Each scenario runs once per module
(conftest.py's ``run``) and several claims are checked on its summary.

The bridge and the four nodes in their own processes, started by run_scenario exactly as
a user runs it: the paper's asymmetric crossing and the same terrain at three times the
paper's speed. The run at three times the speed is repeated on the in-process transport,
and the two summaries must agree figure for figure (what makes a second run of the same
seed the same run; test_inprocess.py compares two more scenarios). That equivalence is
what lets the other runs here take the in-process transport (``IN_PROCESS``): the
baseline a claim is compared against (pure rolling). The slopes are
test_scenarios_slopes.py, the curved path test_scenarios_curved.py.

Durations are the shortest that still prove each claim: the full crossing of the
asymmetric terrain for the attitude errors; the rolling run only until the front-left
wheel is on the raised ground.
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


@BY_NOISE_SEED
def test_asymmetric_holds_the_platform_level_within_one_degree(run, noise_seed):
    s = run('asymmetric', *seeded(noise_seed))
    if noise_seed is None:
        assert_complete_ros_run(s)
    print(f"\nasymmetric, {noise_seed_ids(noise_seed)}: roll/pitch error max "
          f"{s['roll_error_max_deg']:.3f}/{s['pitch_error_max_deg']:.3f} deg, lift-off "
          f"{s['lift_off_max_s']:.2f} s")
    assert s['duration_s'] >= 37.0          # the whole terrain was crossed
    assert s['roll_error_max_deg'] <= 1.0, s['roll_error_max_deg']
    assert s['pitch_error_max_deg'] <= 1.0, s['pitch_error_max_deg']
    assert not s['tipped_over']
    assert s['lift_off_max_s'] <= 0.2, s['lift_off_longest_s']


@BY_NOISE_SEED
def test_asymmetric_rolling_exceeds_ten_degrees_or_tips_over(run, noise_seed):
    s = run('asymmetric_rolling', *seeded(noise_seed, '--duration', 16, *IN_PROCESS))
    assert s['samples'] > 0 and s['non_finite_messages'] == 0
    assert s['tipped_over'] or s['roll_abs_max_deg'] > 10.0, s['roll_abs_max_deg']


@BY_NOISE_SEED
def test_asymmetric_at_three_times_the_papers_speed(run, noise_seed):
    s = run('asymmetric', *seeded(noise_seed, '--speed', 0.25, '--duration', 14))
    if noise_seed is None:
        assert_complete_ros_run(s)
    print(f"\nasymmetric at 0.25 m/s, {noise_seed_ids(noise_seed)}: roll/pitch error max "
          f"{s['roll_error_max_deg']:.3f}/{s['pitch_error_max_deg']:.3f} deg")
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
