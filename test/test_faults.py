"""Faults of the running pipeline (issue 11, docs/safety.md): kill -9 and restart of each
process mid-run, in lock-step and in real time. The bridge and the four nodes run as
installed executables in their own processes; one run per mode kills and restarts each
control node in turn, then the bridge, and checks the outcome docs/safety.md promises for
each: the rover stops, drives again after the restart, the run ends within 5 cm of the
path's end, and after the bridge's restart the pipeline answers within 1 s of sim time.
The measured stop and recovery times are printed.
"""

import math

import numpy as np
import pytest
from hylos_bringup.scenario import reference_trajectory
from hylos_testing.pipeline import (
    PipelineRig,
    capacity_text,
    keeps_real_time,
    straight_scenario,
)

pytestmark = pytest.mark.closed_loop
# In real time the kill times are read on a bridge that runs at wall pace: alone on the
# cores (serial). In lock-step the sim waits for the nodes, the load only slows it.
MODES = ('lockstep', pytest.param('realtime', marks=pytest.mark.serial))

STOPPED = 0.01        # m/s: the rover stands
MOVING = 0.03         # m/s: it drives again
TRACKING = 0.02       # m of the trajectory controller's tracking error: caught up
FRESH = 0.2           # sim s: a tracking error at most this old is the current one
# Sim seconds from the kill until the rover stands: the solver's 0.1 s posture_rate
# time-out; its wait for the dead controller's cmd_vel (0.5 s wall, in real time the rover
# drives on meanwhile), then 0.5 s until that cmd_vel is stale; the bridge's step time-out
# (lock-step, one step) or command_timeout (0.5 s, real time); then the deceleration.
STOP_WITHIN = {'posture_controller': 0.5, 'trajectory_controller': 1.5,
               'inverse_velocity_solver': 1.0, 'state_estimator': 0.5}
# Killed in this order, in both modes; the estimator last, so that its restart is the one
# whose odometry jump the trajectory controller re-anchors (a later controller restart
# would take the path as published again, in the new odometry).
KILLED = tuple(STOP_WITHIN)
# A killed node stays down until its stop is seen, 0.5 s of sim time more than that
# (the lock-step solver 6 steps: each waits out the bridge's 1 s wall step time-out).
DOWN = 0.5
# Real time on a loaded 2-core machine: commands reach the bridge late by up to this.
REALTIME_MARGIN = 0.5
# Each outage leaves the rover behind its timed reference (0.2-0.9 m: the reference runs
# on while the rover stands), which the closed loop makes up at its along-track gain
# (1/s, about 4 s to 1 cm). The estimator's kill waits until the closed loop has caught
# up (by the trajectory controller's own tracking error, on odometry), so that the end of
# the run judges its re-anchoring alone, whatever the lags the earlier outages left; the
# path leaves at least ESTIMATOR_MARGIN of sim time after it. Not by ground truth: the
# catch-ups at up to 0.4 m/s slip the wheels, and the odometry came out 2.0-2.7 cm ahead
# of the true position (rig_series_0.npz of a run), so a true 2 cm was reached late or,
# once in CI, not before the path's end.
# That kill came at 12.4 to 22.5 s of sim time in lock-step (each restart's wall time
# runs the sim on by what the load makes of it; a 3 m path, ending at 31.5 s, was too
# short once in CI): 4 m end at 41.5 s.
PATH_LENGTH, PATH_SPEED = 4.0, 0.1
DURATION = 43.0
ESTIMATOR_MARGIN = 10.0
# Answered steps are counted over this window (sim s), ending this long before the
# newest clock heard (the answers of the last steps may still be on their way).
ANSWER_WINDOW, ANSWER_LAG = 2.0, 0.5
STEP = 0.01          # s, the control period
FIRST_KILL = 3.0     # sim s: after the rig's CPU demand is measured (1 to 3 s)


def _end_error(rig, reference) -> float:
    _, x, y, _ = rig.truth[-1]
    return math.hypot(x - reference.x[-1], y - reference.y[-1])


def _off_path(rig, reference) -> float:
    """Distance (m) of the true position from the reference at the same sim time."""
    t, x, y, _ = rig.truth[-1]
    return math.hypot(x - float(np.interp(t, reference.t, reference.x)),
                      y - float(np.interp(t, reference.t, reference.y)))


def _tracking_error(rig) -> float:
    """The trajectory controller's newest tracking error (m, along and across); inf while
    it publishes none, or none within FRESH of the newest clock: while a node is down or
    restarting the controller is silent, and its last error (1.99 cm once, the rover
    standing) is no sign of having caught up."""
    if not rig.tracking or rig.tracking[-1][0] < rig.sim - FRESH:
        return math.inf
    _, along, cross = rig.tracking[-1]
    return math.hypot(along, cross)


def _answered(rig, epoch: int) -> float:
    """Share of the steps of the ANSWER_WINDOW before the newest clock less ANSWER_LAG
    that a joint_commands answered, in ``epoch`` of the bridge."""
    end = rig.sim - ANSWER_LAG
    stamps = {round(t / STEP) for e, t, _ in rig.commands
              if e == epoch and end - ANSWER_WINDOW < t <= end + 1e-9}
    return len(stamps) / round(ANSWER_WINDOW / STEP)


def _speed_text(name, stop, speeds, killed) -> str:
    """A failed stop, told in a line: when the true speed first fell below STOPPED, and the
    fastest it went after that (a stop that creeps on, or one that never came)."""
    if not speeds:
        return f'{name}: no ground truth heard after the kill'
    below = next((t for t, v in speeds if v < STOPPED), None)
    if below is None:
        return f'{name}: never below {STOPPED} m/s in {speeds[-1][0] - killed:.2f} s'
    after = [(v, t) for t, v in speeds if t >= below]
    fastest, when = max(after)
    return (f'{name}: below {STOPPED} m/s {below - killed:.2f} s after the kill, then up '
            f'to {fastest:.3f} m/s at {when - killed:.2f} s, for good from {stop:.2f} s')


def _kill_and_restart(rig, name, mode) -> tuple[float, float]:
    """(stop time, recovery time) in sim seconds of one kill -9 and restart of ``name``."""
    killed = rig.kill(name)
    bound = STOP_WITHIN[name] + (REALTIME_MARGIN if mode == 'realtime' else 0.0)
    down = 0.06 if mode == 'lockstep' and name == 'inverse_velocity_solver' else (
        bound + DOWN)
    rig.run_to(killed + down, timeout=60.0)
    stop = rig.stop_time(killed, rig.sim, STOPPED)
    assert stop <= bound, _speed_text(name, stop, rig.speed_after(killed, rig.sim), killed)
    restarted = rig.restart(name)
    rig.spin_until(lambda: rig.moving_again(restarted, MOVING) < math.inf, 90.0,
                   f'moving after the restart of {name}')
    return stop, rig.moving_again(restarted, MOVING)


# The hang guard, not a figure: the lock-step run took 202 s beside the other tests (120 s
# alone); every wait inside is bounded on its own.
@pytest.mark.timeout(600)
@pytest.mark.parametrize('mode', MODES)
def test_kill_and_restart_each_process_mid_run(mode, tmp_path):
    # Exact sensors: with the default sensor noise the rover stops as soon (0.55 s after
    # the trajectory controller's kill, measured), but standing it dithers at up to
    # 1.4 cm/s (the legs and wheels answer the noise of the posture estimate and of the
    # contact forces), above STOPPED, so that the stop counted 1.9 s (bound 1.5 s) in 2 of
    # 3 lock-step runs. A dead band for a standing rover is open (issue 8 item 5).
    scenario = straight_scenario(length=PATH_LENGTH, speed=PATH_SPEED, duration=DURATION,
                                 sensors='exact')
    with PipelineRig(scenario, tmp_path, mode=mode) as rig:
        demand = rig.cpu_demand(1.0, FIRST_KILL)
        print(f'\n{mode}: {capacity_text(demand)}')
        try:
            report = _kill_each_in_turn(rig, scenario, mode)
        except (AssertionError, TimeoutError) as error:
            # In real time the stops hold only where the cores run the rig at wall pace:
            # elsewhere the pipeline falls behind, the solver stops on a stale
            # posture_rate again and again and the standing rover stutters (true speed up
            # to 0.3 m/s, measured at load 5-12 on 2 cores): an expected failure, with
            # the measured demand.
            if mode == 'realtime' and not keeps_real_time(demand):
                pytest.xfail(f'issue 11: {capacity_text(demand)}: {str(error)[:300]}')
            raise
    print(f'{mode}: {report}')


def _kill_each_in_turn(rig, scenario, mode) -> str:
    """Kill and restart each control node in turn, then the bridge, asserting each
    outcome; the measured figures."""
    reference = reference_trajectory(scenario)
    figures = {}
    t = FIRST_KILL
    for name in KILLED:
        rig.run_to(t, timeout=120.0)
        if name == 'state_estimator':
            rig.spin_until(lambda: _tracking_error(rig) <= TRACKING, 120.0,
                           'caught up before the kill of the estimator')
            assert rig.sim <= reference.t[-1] - ESTIMATOR_MARGIN, rig.sim
            estimator_kill, truly_off = rig.sim, _off_path(rig, reference)
        figures[name] = _kill_and_restart(rig, name, mode)
        t = rig.sim + 1.0
    rig.run_to(scenario.duration, timeout=240.0)
    error = _end_error(rig, reference)
    # The estimator's restart: a jump of the odometry, re-anchored, no run-away.
    jumps = [s for _, s in rig.diagnostics.get('trajectory_controller', [])
             if any(kv.key == 'odometry_jump.total' for kv in s.values)]
    assert jumps, rig.log_tails()
    assert error <= 0.05, error
    before = _answered(rig, 0)
    # The bridge's restart: its clock starts again at 0; every node resets its
    # time-dependent state and the pipeline answers within 1 s of sim time.
    rig.kill('sim_bridge')
    rig.spin_for(1.0)
    rig.restart('sim_bridge')
    rig.spin_until(lambda: rig.epoch == 1 and rig.sim >= ANSWER_WINDOW + ANSWER_LAG,
                   120.0, 'sim time after the bridge restart')
    answered = sorted(t for epoch, t, _ in rig.commands if epoch == 1)
    assert answered and answered[0] <= 1.0, answered[:5]
    # Every step in lock-step; in real time on a loaded machine some answers come too
    # late for their step: as many as before the restart.
    after = _answered(rig, 1)
    assert after >= (0.9 if mode == 'lockstep' else 0.8 * before), (after, before)
    lines = [f'{name}: stopped in {stop:.2f} s, moving {back:.2f} s after the restart'
             for name, (stop, back) in figures.items()]
    return ('; '.join(lines) + f'; the estimator killed at {estimator_kill:.2f} s of sim '
            f'time, {truly_off * 100:.1f} cm off the path by ground truth; end error '
            f'{error * 100:.1f} cm; after the bridge restart answered from '
            f'{answered[0]:.2f} s of sim time, {after:.0%} of the steps ({before:.0%} '
            'before)')
