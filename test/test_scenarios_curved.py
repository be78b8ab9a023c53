"""The curved path (sec. 5, Fig. 18): the paper drove its S-curve open loop and saw the
rover drift off it; closed-loop trajectory control follows it. Both in process (the
transports are one run: test_inprocess.py, test_scenarios_closed_loop.py), each once per
module (conftest.py's ``run``): the closed loop for each of three sensor-noise seeds, the
open loop it is compared with for one.
"""

import math

import pytest
from hylos_testing.runs import BY_NOISE_SEED, IN_PROCESS, noise_seed_ids, seeded

pytestmark = pytest.mark.closed_loop


@BY_NOISE_SEED
def test_curved_path_closed_loop_follows_and_open_loop_drifts(run, noise_seed):
    closed = run('curved_path', *seeded(noise_seed, '--trajectory', 'closed_loop',
                                        *IN_PROCESS))
    assert closed['samples'] > 0 and closed['non_finite_messages'] == 0
    print(f"\ncurved_path, {noise_seed_ids(noise_seed)}: closed loop cross-track RMS "
          f"{closed['cross_track_rms_m']:.4f} m, final error "
          f"{closed['final_position_error_m']:.4f} m")
    assert closed['cross_track_rms_m'] <= 0.02
    assert closed['final_position_error_m'] <= 0.05
    assert math.isfinite(closed['roll_error_max_deg']) and not closed['tipped_over']
    if noise_seed is None:   # the paper's open loop, what the claim is compared with
        opened = run('curved_path', '--trajectory', 'open_loop', *IN_PROCESS)
        assert opened['samples'] == closed['samples'] and opened['non_finite_messages'] == 0
        print(f"open loop cross-track RMS {opened['cross_track_rms_m']:.4f} m, final error "
              f"{opened['final_position_error_m']:.4f} m")
        assert opened['final_position_error_m'] > closed['final_position_error_m'] + 0.01
        assert opened['cross_track_rms_m'] > closed['cross_track_rms_m']
