"""Teleop through the one twist interface (issue 14): the bridge, estimator, posture
controller and solver (no trajectory controller) on flat ground, a zero-stamped
TwistStamped on ``cmd_vel`` from a teleop publisher in its own process
(hylos_testing.teleop) at 20 Hz, then at 1 kHz, in both bridge modes; each phase drives
straight, crabs +y, rests, turns on the spot and rests. Ground truth judges the run
(docs/teleop.md gives the table).

The publisher switches its command on the sim clock it hears itself, and reports the sim
time of each switch: what was commanded is known in sim time whatever the machine's load
(the crab's distance is the speed times the sim time it was commanded, measured from its
start to the start of the spot turn; the turn's angle likewise, to the end of the phase).
The re-steering of each change of mode counts against the rover. Distances are taken
between samples the rover stands or drives straight at, so that a stretch of ground truth
this process missed under load cannot shorten them (:func:`figures`). Each case runs once
(module cache) and is judged by two tests: what teleop must never do (stall a step, flip a
wheel, drift), and the distance and angle of the issue.
"""

import json
import math
import sys
from pathlib import Path

import pytest
from hylos_bringup.ros_env import NodeProcess
from hylos_bringup.scenario import scenario_from_dict
from hylos_testing.pipeline import (
    PipelineRig,
    capacity_text,
    keeps_real_time,
)

CRAB_SPEED, TURN_RATE = 0.05, 0.3
FORWARD_SPEED = 0.05   # m/s from the start of each phase: every crab starts straight
FORWARD_TIME, REST_TIME = 0.5, 0.5
# s of crab and of spot turn. Each change of mode costs 0.2-0.27 s of its manoeuvre while
# the wheels re-steer at 4 rad/s (rolling at v cos e, model.locomotion): 95 % with margin
# takes the 8 s (96.6-97.5 % in lock-step, docs/teleop.md).
MANOEUVRE = 8.0
# Where the real-time figures are not asserted (short of cores), the waits are: 2.5 s each
# suffice for those (and keep the serial phase of the test suite short).
SHORT_MANOEUVRE = 2.5
STEADY_MARGIN = 0.2   # s
REST_STOP = 0.1       # s into a rest: the rover stands (it stops within 0.05 s)
RATES = (20.0, 1000.0)
# The real-time rig must keep wall pace (its cmd_vel waits are asserted): alone on the
# cores (serial); the lock-step one runs beside other tests, its figures are its own. The
# real-time figures are asserted where the machine has the cores to run the rig at wall
# pace (hylos_testing.pipeline.keeps_real_time, measured before it drives); elsewhere the
# nodes fall behind the bridge, each command takes effect late and the solver stops on a
# stale posture_rate (its 0.1 s rule): an expected failure, with the measured demand.
MODES = ('lockstep', pytest.param('realtime', marks=pytest.mark.serial))
TELEOP_NODES = ('state_estimator', 'posture_controller', 'inverse_velocity_solver')
STANDING = 3.0    # sim s the real-time rig stands while its CPU demand is measured (from 1 s)
SUPPORT = Path(__file__).resolve().parent / 'support'


def segments(manoeuvre: float) -> list:
    """One phase: straight, crab +y and spot turn for ``manoeuvre`` s each, rests."""
    return [[FORWARD_TIME, FORWARD_SPEED, 0.0, 0.0], [manoeuvre, 0.0, CRAB_SPEED, 0.0],
            [REST_TIME, 0.0, 0.0, 0.0], [manoeuvre, 0.0, 0.0, TURN_RATE],
            [REST_TIME, 0.0, 0.0, 0.0]]


def teleop_plan(manoeuvre: float) -> list:
    """The teleop process's plan: one phase of :func:`segments` per rate of RATES."""
    return [{'rate': rate, 'segments': segments(manoeuvre)} for rate in RATES]


def teleop_process(rig, plan: list) -> NodeProcess:
    """The publisher of ``plan`` (hylos_testing.teleop) in the rig's domain."""
    env = dict(rig.env)
    env['PYTHONPATH'] = f"{SUPPORT}:{env.get('PYTHONPATH', '')}"
    return NodeProcess('teleop', [sys.executable, '-m', 'hylos_testing.teleop',
                                  json.dumps(plan), '--timeout', '240'],
                       env, rig.log_dir / 'teleop.log').start()


def _last_before(series, t: float):
    """The last sample of ``series`` [(t, ...)] at or before t."""
    return [sample for sample in series if sample[0] <= t][-1]


def _first_after(series, t: float):
    """The first sample of ``series`` [(t, ...)] at or after t."""
    return next(sample for sample in series if sample[0] >= t)


def _longest_gap(series, t0: float, t1: float) -> float:
    """The longest stretch (sim s) of [t0, t1] without a sample of ``series``."""
    times = [t0, *(sample[0] for sample in series if t0 < sample[0] < t1), t1]
    return max(b - a for a, b in zip(times, times[1:], strict=False))


def figures(rig, changes: list, end: list) -> dict:
    """The issue table's figures of one phase, from ground truth: ``changes`` its five
    switches [sim, wall, vx, vy, yaw rate] (straight, crab, rest, turn, rest), ``end``
    [sim, wall] where it ended; the crab along the left of the heading it started with."""
    crab_start, rest_start, turn_start, turn_end = (changes[k][0] for k in (1, 2, 3, 4))
    truth, yaw = rig.truth, rig.yaw
    # The crab from a sample of the straight before it (which adds nothing to the left)
    # to one of the rest after it (the rover stands within 0.05 s; should a gap hide the
    # rest, the first sample of the spot turn is as good, within its centre drift). This
    # process may miss a stretch of ground truth when the machine's load starves it: the
    # bridge keeps the last 10 samples for a slow reader (DESIGN.md's QoS), and a 3 s
    # stop of this process lost 1.6 s of them (measured). The nearest sample to an
    # instant was up to 0.8 s of crab short then.
    _, x0, y0, _ = _last_before(truth, crab_start)
    _, x1, y1, _ = _first_after(truth, rest_start + REST_STOP)
    heading = _last_before(yaw, crab_start)[1]
    lateral = -(x1 - x0) * math.sin(heading) + (y1 - y0) * math.cos(heading)
    yaw_crab = [y for t, y in yaw if crab_start <= t <= turn_start]
    turned = 0.0
    # From the last heading before the turn (the rover stands there; after a gap of the
    # samples the first of the turn may come late).
    samples = ([y for t, y in yaw if t <= turn_start][-1:]
               + [y for t, y in yaw if turn_start < t <= end[0]])
    for a, b in zip(samples, samples[1:], strict=False):
        turned += math.remainder(b - a, 2.0 * math.pi)
    # The turn's centre drift from where the rover stood in the rest.
    centre = max(math.hypot(x - x1, y - y1) for t, x, y, _ in truth
                 if turn_start <= t <= end[0])
    # A branch flip swings a wheel by about pi within a step while the command is steady:
    # not in the second after each change of mode (the re-steering), nor in the last
    # STEADY_MARGIN before the next, nor at a standstill (docs/teleop.md).
    steady = [(crab_start + 1.0, rest_start - STEADY_MARGIN),
              (turn_start + 1.0, turn_end - STEADY_MARGIN)]
    flips = 0
    for t0, t1 in steady:
        steer = [g for t, g in rig.steering if t0 <= t <= t1 and len(g) == 4]
        flips += sum(1 for a, b in zip(steer, steer[1:], strict=False)
                     if max(abs(p - q) for p, q in zip(a, b, strict=True)) > 0.75 * math.pi)
    return {
        'crab_lateral': lateral, 'crab_expected': changes[1][3] * (rest_start - crab_start),
        'crab_yaw_drift_deg': math.degrees(max(abs(math.remainder(y - yaw_crab[0], math.tau))
                                               for y in yaw_crab)),
        'flips': flips,
        'turned': turned, 'turn_expected': changes[3][4] * (turn_end - turn_start),
        'centre_drift': centre,
        'sim_per_wall': (end[0] - changes[0][0]) / (end[1] - changes[0][1]),
        'truth_gap_s': _longest_gap(truth, changes[0][0], end[0]),
    }


def solver_counts(rig, key: str) -> list:
    """[(sim s, count)] of the solver's diagnostics value ``key``, in report order."""
    return [(t, int(value.value)) for name, reports in rig.diagnostics.items()
            if 'inverse_velocity_solver' in name for t, status in reports
            for value in status.values if value.key == key]


def count_between(series: list, t0: float, t1: float) -> int:
    """How much a cumulative count of ``series`` grew between its first report at or after
    t0 and its last at or before t1. The reports come once per diagnostics period (1 s of
    sim time): one before t0 could count the start-up's steps before the first teleop
    command reached the solver (14 in a CI run, the sim at 0.22 sim s per wall s), one
    after t1 the steps after the plan, where cmd_vel goes stale once the publisher has
    left."""
    after = [n for s, n in series if s >= t0]
    before = [n for s, n in series if s <= t1]
    return max(0, before[-1] - after[0]) if after and before else 0


def drive(mode: str, folder: Path, plan: list, short_plan: list | None = None) -> dict:
    """One rig in bridge ``mode`` driven through ``plan`` (phases of :func:`segments`) by
    the teleop process: {phase index: figures, 'wait_timeouts': n, 'cpu_per_sim_s'}. With
    ``short_plan``, the rig's CPU demand is measured first, with the rover standing
    (:meth:`PipelineRig.cpu_demand`), and where the cores cannot run the rig at wall pace
    (its figures are not asserted there) the short plan is driven instead
    (``cpu_per_sim_s``: None without)."""
    duration = STANDING + sum(s[0] for phase in plan for s in phase['segments']) + 10.0
    scenario = scenario_from_dict('teleop', {
        'duration': duration, 'seed': 1, 'terrain': {'type': 'flat'},
        'trajectory': {'shape': 'none'}, 'posture': {'mode': 'nominal'}})
    demand = None
    with PipelineRig(scenario, folder, mode=mode, nodes=TELEOP_NODES) as rig:
        if short_plan is not None:
            demand = rig.cpu_demand(1.0, STANDING)
            if not keeps_real_time(demand):
                plan = short_plan
        teleop = teleop_process(rig, plan)
        try:
            rig.spin_until(lambda: not teleop.running, duration * 8 + 60,
                           'the teleop plan driven')
        finally:
            teleop.stop()
        report = json.loads([line for line in Path(teleop.log_path).read_text().splitlines()
                             if line.startswith('{"changes"')][-1])
        changes, end = report['changes'][1:-1], report['changes'][-1]
        rig.run_to(end[0], timeout=30)
        runs = {}
        for k in range(len(plan)):
            phase = changes[5 * k:5 * k + 5]
            phase_end = changes[5 * k + 5] if k + 1 < len(plan) else end
            runs[k] = {**figures(rig, phase, phase_end), 'sent': report['sent'][k],
                       'publisher_gap_wall_s': report['gaps'][k][0],
                       'publisher_gap_sim_s': report['gaps'][k][1],
                       'cmd_vel_stale_steps': count_between(
                           solver_counts(rig, 'cmd_vel_stale_steps'), phase[1][0],
                           phase[4][0])}
        # Over the plan: before it, on sim time from 0, the solve of t_2 may wait once for
        # a teleop command taken for the answer to t_0 (docs/teleop.md, a CI run under
        # load: one timeout at start-up, none while driving).
        runs['wait_timeouts'] = count_between(solver_counts(rig, 'cmd_vel_wait_timeouts'),
                                              changes[0][0], end[0])
    runs['cpu_per_sim_s'] = demand
    return runs


@pytest.fixture(scope='module')
def teleop_run(tmp_path_factory):
    """run(mode) -> {rate: figures}: one rig per bridge mode, driven at 20 Hz for one
    phase, then at 1 kHz for the next (one start-up per mode)."""
    cache = {}

    def _run(mode: str) -> dict:
        if mode not in cache:
            runs = drive(mode, tmp_path_factory.mktemp(f'teleop_{mode}'),
                         teleop_plan(MANOEUVRE),
                         teleop_plan(SHORT_MANOEUVRE) if mode == 'realtime' else None)
            cache[mode] = {key: runs[key] for key in ('wait_timeouts', 'cpu_per_sim_s')}
            for k, rate in enumerate(RATES):
                cache[mode][rate] = runs[k]
                print(f'\nteleop {rate:g} Hz {mode}: {runs[k]}')
            if runs['cpu_per_sim_s'] is not None:
                print(f'teleop {mode}: {capacity_text(runs["cpu_per_sim_s"])}')
        return cache[mode]

    return _run


@pytest.mark.closed_loop
@pytest.mark.timeout(280)
@pytest.mark.parametrize('mode', MODES)
def test_teleop_at_20_hz_and_1_khz_never_stalls_a_step_or_drifts(teleop_run, mode):
    runs = teleop_run(mode)
    # A burst never stalls a step: the solver never waited out a cmd_vel while the plan
    # drove (the lock-step clock would have stood still meanwhile).
    assert runs['wait_timeouts'] == 0
    if mode == 'realtime':
        short_of_cores(runs)
    for rate in RATES:
        result = runs[rate]
        assert result['crab_lateral'] > 0.0 and result['turned'] > 0.0, (rate, result)
        assert result['crab_yaw_drift_deg'] <= 2.0, (rate, result)
        assert result['centre_drift'] <= 0.02, (rate, result)
        assert result['flips'] == 0, (rate, result)
        # The teleop commands kept the rover going: no step of the manoeuvres found
        # cmd_vel stale (its publisher's longest gap, printed, was well within the
        # solver's 0.5 s cmd_vel_timeout of sim time: 0.04-0.06 s, 0.35 s of wall time
        # at a load of 11).
        assert result['cmd_vel_stale_steps'] == 0, (rate, result)


def short_of_cores(runs: dict) -> None:
    """A real-time run's figures are the teleop rules' only where the cores run the rig at
    wall pace: elsewhere an expected failure (issue 14), with the measured demand."""
    if not keeps_real_time(runs['cpu_per_sim_s']):
        pytest.xfail(f'issue 14: {capacity_text(runs["cpu_per_sim_s"])}: the nodes fall '
                     'behind the bridge and the solver stops on a stale posture_rate')


@pytest.mark.closed_loop
@pytest.mark.timeout(280)
@pytest.mark.parametrize('mode', MODES)
@pytest.mark.parametrize('rate', RATES)
def test_teleop_crab_and_spot_turn_reach_95_percent(teleop_run, mode, rate):
    runs = teleop_run(mode)
    if mode == 'realtime':
        short_of_cores(runs)
    result = runs[rate]
    assert result['crab_lateral'] >= 0.95 * result['crab_expected'], result
    assert result['turned'] >= 0.95 * result['turn_expected'], result
