"""The curved path (sec. 5, Fig. 18): the paper drove its S-curve open loop and saw the
rover drift off it; closed-loop trajectory control follows it. Both in process (the
transports are one run: test_inprocess.py, test_scenarios_closed_loop.py), each once per
module (conftest.py's ``run``).
"""

import math

import pytest
from hylos_testing.runs import IN_PROCESS

pytestmark = pytest.mark.closed_loop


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
