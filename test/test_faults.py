"""Faults of the running pipeline (issue 11, README "Safety"): kill -9 and restart of each
process mid-run, in lock-step and in real time. Each test runs the bridge and the four
nodes as installed executables in their own processes and checks the outcome the README's
safety table promises; the measured stop and recovery times are printed.
"""

import math

import pytest
from hylos_bringup.scenario import reference_trajectory
from hylos_testing.pipeline import PipelineRig, straight_scenario

pytestmark = pytest.mark.closed_loop

# A control node dead: the rover stands within this much sim time (the solver's 0.1 s
# posture_rate time-out, the bridge's step time-out, the deceleration).
STOP_WITHIN = 0.5     # s
STOPPED = 0.01        # m/s


def _end_error(rig, scenario) -> float:
    reference = reference_trajectory(scenario)
    _, x, y, _ = rig.truth[-1]
    return math.hypot(x - reference.x[-1], y - reference.y[-1])


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
def test_an_estimator_restart_does_not_make_the_rover_run_away(mode, tmp_path):
    """Issue 11 item 6: the restarted estimator starts its odometry again at the initial
    pose; the trajectory controller sees the jump, stops, re-anchors the rest of the path
    and the run ends where the path ends."""
    scenario = straight_scenario(length=1.0, speed=0.1, duration=16.0)
    with PipelineRig(scenario, tmp_path, mode=mode) as rig:
        rig.run_to(4.0)
        killed = rig.kill('state_estimator')
        rig.run_to(killed + 0.3)
        stop = rig.stop_time(killed, rig.sim, STOPPED)
        restarted = rig.restart('state_estimator')
        rig.spin_until(lambda: rig.moving_again(restarted) < math.inf, 60.0,
                       'moving after the estimator restart')
        recovery = rig.moving_again(restarted)
        rig.run_to(scenario.duration)
        error = _end_error(rig, scenario)
        jumps = [s for s in rig.diagnostics.get('trajectory_controller', [])
                 if 'odometry_jump' in s.message]
        print(f'\n{mode}: estimator killed at {killed:.2f} s, stopped in {stop:.2f} s, '
              f'moving {recovery:.2f} s of sim time after the restart, end error '
              f'{error * 100:.1f} cm')
        assert stop <= STOP_WITHIN, rig.speed_after(killed, killed + 0.3)
        assert jumps, rig.log_tails()
        assert error <= 0.05
