"""Teleop through the one twist interface (issue 14): the bridge, estimator, posture
controller and solver (no trajectory controller) on flat ground, a zero-stamped
TwistStamped on ``cmd_vel`` from a publisher at 20 Hz, then at 1 kHz, in both bridge
modes; each phase drives straight, crabs +y, then turns on the spot. Ground truth judges
the run (docs/teleop.md gives the table).

The phases follow the sim clock, so the commanded distance and angle are known in sim
time whatever the machine's load: crab from CRAB_START for CRAB_TIME, spot turn from
TURN_START for TURN_TIME; the re-steering time of each change of mode counts against the
rover. Each case runs once (module cache) and is judged by two tests: what teleop must
never do (stall a step, flip a wheel, drift), and the distance and angle of the issue.
"""

import math
import threading
import time

import pytest
from hylos_bringup.scenario import scenario_from_dict
from hylos_testing.pipeline import PipelineRig

CRAB_SPEED, TURN_RATE = 0.05, 0.3
FORWARD_SPEED = 0.05   # m/s from the start of each phase: every crab starts straight
CRAB_START, CRAB_TIME = 0.6, 2.5
TURN_START = CRAB_START + CRAB_TIME + 0.5
TURN_TIME = 2.5
END = TURN_START + TURN_TIME + 0.5
STEADY_MARGIN = 0.2   # s
RATES = (20.0, 1000.0)
MODES = ('lockstep', 'realtime')
TELEOP_NODES = ('state_estimator', 'posture_controller', 'inverse_velocity_solver')


class Teleop:
    """A teleop publisher in its own thread at ``rate`` Hz of wall clock, zero stamps,
    its command chosen by the rig's sim clock from ``offset`` (sim s) on."""

    def __init__(self, rig, rate: float, offset: float):
        from geometry_msgs.msg import TwistStamped
        self.rig = rig
        self.period = 1.0 / rate
        self.offset = offset
        self.publisher = rig.node.create_publisher(TwistStamped, 'cmd_vel', 10)
        self.message = TwistStamped()
        self.sent = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def command(self, sim: float) -> tuple[float, float, float]:
        """(vx, vy, yaw rate) at ``sim``."""
        phase = sim - self.offset
        if 0.0 <= phase < CRAB_START:
            return FORWARD_SPEED, 0.0, 0.0
        if CRAB_START <= phase < CRAB_START + CRAB_TIME:
            return 0.0, CRAB_SPEED, 0.0
        if TURN_START <= phase < TURN_START + TURN_TIME:
            return 0.0, 0.0, TURN_RATE
        return 0.0, 0.0, 0.0

    def _run(self) -> None:
        next_send = time.monotonic()
        deadline = next_send + 300.0
        while not self._stop.is_set() and time.monotonic() < deadline:
            twist = self.message.twist
            twist.linear.x, twist.linear.y, twist.angular.z = self.command(self.rig.sim)
            self.publisher.publish(self.message)
            self.sent += 1
            next_send += self.period
            self._stop.wait(max(0.0, next_send - time.monotonic()))

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(5.0)


def _at(series, t):
    """The sample of ``series`` [(t, ...)] nearest t."""
    return min(series, key=lambda sample: abs(sample[0] - t))


def figures(rig, offset: float) -> dict:
    """The issue table's figures of the phase from ``offset`` (sim s), from ground truth:
    the crab along the left of the heading it started with."""
    truth, yaw = rig.truth, rig.yaw
    crab_start, turn_start, end = offset + CRAB_START, offset + TURN_START, offset + END
    crab0, crab1 = _at(truth, crab_start), _at(truth, turn_start)
    heading = _at(yaw, crab_start)[1]
    lateral = (-(crab1[1] - crab0[1]) * math.sin(heading)
               + (crab1[2] - crab0[2]) * math.cos(heading))
    yaw_crab = [y for t, y in yaw if crab_start <= t <= turn_start]
    turn0 = _at(truth, turn_start)
    turned = 0.0
    samples = [y for t, y in yaw if turn_start <= t <= end]
    for a, b in zip(samples, samples[1:], strict=False):
        turned += math.remainder(b - a, 2.0 * math.pi)
    centre = max(math.hypot(x - turn0[1], y - turn0[2]) for t, x, y, _ in truth
                 if turn_start <= t <= end)
    # A branch flip swings a wheel by about pi within a step while the command is steady:
    # not in the second after each change of mode (the re-steering), nor in the last
    # STEADY_MARGIN before the next (the wall-clock publisher switches a little late or
    # early in sim time), nor at a standstill (docs/teleop.md).
    steady = [(crab_start + 1.0, crab_start + CRAB_TIME - STEADY_MARGIN),
              (turn_start + 1.0, turn_start + TURN_TIME - STEADY_MARGIN)]
    flips = 0
    for t0, t1 in steady:
        steer = [g for t, g in rig.steering if t0 <= t <= t1 and len(g) == 4]
        flips += sum(1 for a, b in zip(steer, steer[1:], strict=False)
                     if max(abs(p - q) for p, q in zip(a, b, strict=True)) > 0.75 * math.pi)
    return {
        'crab_lateral': lateral, 'crab_expected': CRAB_SPEED * CRAB_TIME,
        'crab_yaw_drift_deg': math.degrees(max(abs(math.remainder(y - yaw_crab[0], math.tau))
                                               for y in yaw_crab)),
        'flips': flips,
        'turned': turned, 'turn_expected': TURN_RATE * TURN_TIME,
        'centre_drift': centre,
    }


def wait_timeouts(rig) -> int:
    """cmd_vel waits the solver gave up on, from its diagnostics."""
    counts = [int(value.value) for name, statuses in rig.diagnostics.items()
              if 'inverse_velocity_solver' in name for status in statuses
              for value in status.values if value.key == 'cmd_vel_wait_timeouts']
    return max(counts, default=0)


def teleop_scenario():
    return scenario_from_dict('teleop', {
        'duration': len(RATES) * END + 1.0, 'seed': 1, 'terrain': {'type': 'flat'},
        'trajectory': {'shape': 'none'}, 'posture': {'mode': 'nominal'}})


@pytest.fixture(scope='module')
def teleop_run(tmp_path_factory):
    """run(mode) -> {rate: figures}: one rig per bridge mode, driven at 20 Hz for one
    phase (crab, spot turn), then at 1 kHz for the next (one start-up per mode)."""
    cache = {}

    def _run(mode: str) -> dict:
        if mode not in cache:
            folder = tmp_path_factory.mktemp(f'teleop_{mode}')
            cache[mode] = {}
            with PipelineRig(teleop_scenario(), folder, mode=mode, nodes=TELEOP_NODES) as rig:
                for k, rate in enumerate(RATES):
                    offset = k * END
                    with Teleop(rig, rate, offset) as teleop:
                        wall0, sim0 = time.monotonic(), rig.sim
                        rig.run_to(offset + END, timeout=END * 4 + 30)
                        wall = time.monotonic() - wall0
                    result = figures(rig, offset)
                    result['sim_per_wall'] = (rig.sim - sim0) / wall
                    result['sent'] = teleop.sent
                    print(f'\nteleop {rate:g} Hz {mode}: {result}')
                    cache[mode][rate] = result
                cache[mode]['wait_timeouts'] = wait_timeouts(rig)
        return cache[mode]

    return _run


@pytest.mark.closed_loop
@pytest.mark.timeout(120)
@pytest.mark.parametrize('mode', MODES)
def test_teleop_at_20_hz_and_1_khz_never_stalls_a_step_or_drifts(teleop_run, mode):
    runs = teleop_run(mode)
    # A burst never stalls a step: the solver never waited out a cmd_vel (the lock-step
    # clock would have stood still meanwhile).
    assert runs['wait_timeouts'] == 0
    if mode == 'realtime':
        # At wall pace the figures depend on the machine's load (docs/teleop.md: on a
        # loaded machine the bridge itself falls behind wall pace, and a crab even went
        # backwards); only the waits above are the teleop rules' own.
        return
    for rate in RATES:
        result = runs[rate]
        assert result['crab_lateral'] > 0.0 and result['turned'] > 0.0, (rate, result)
        assert result['crab_yaw_drift_deg'] <= 2.0, (rate, result)
        assert result['centre_drift'] <= 0.02, (rate, result)
        assert result['flips'] == 0, (rate, result)


@pytest.mark.xfail(strict=True, reason=(
    'issue 14: teleop does not make up the re-steering of each change of mode: the wheels '
    'roll at v cos e while they steer (0.2 s of the crab lost from straight ahead), and the '
    'phases of 2.5 s are too short for 95 %: lock-step 89-93 % of the crab and 87-88 % '
    'of the turn (docs/teleop.md)'))
@pytest.mark.closed_loop
@pytest.mark.timeout(120)
@pytest.mark.parametrize('mode', MODES)
@pytest.mark.parametrize('rate', RATES)
def test_teleop_crab_and_spot_turn_reach_95_percent(teleop_run, mode, rate):
    result = teleop_run(mode)[rate]
    assert result['crab_lateral'] >= 0.95 * result['crab_expected'], result
    assert result['turned'] >= 0.95 * result['turn_expected'], result
