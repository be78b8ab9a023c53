"""Teleop through the one twist interface (issue 14): the bridge, estimator, posture
controller and solver (no trajectory controller) on flat ground, a zero-stamped
TwistStamped on ``cmd_vel`` from a publisher at 20 Hz or 1 kHz, in both bridge modes: a
crab +y, then a spot turn. Ground truth judges the run (docs/teleop.md gives the table).

The phases follow the sim clock, so the commanded distance and angle are known in sim
time whatever the machine's load: crab from CRAB_START for CRAB_TIME, spot turn from
TURN_START for TURN_TIME; the re-steering time of each change of mode counts against the
rover.
"""

import math
import threading
import time

import pytest
from hylos_bringup.scenario import scenario_from_dict
from hylos_testing.pipeline import PipelineRig

CRAB_SPEED, TURN_RATE = 0.05, 0.3
CRAB_START, CRAB_TIME = 1.0, 8.0
TURN_START = CRAB_START + CRAB_TIME + 1.0
TURN_TIME = 5.0
END = TURN_START + TURN_TIME + 1.0
TELEOP_NODES = ('state_estimator', 'posture_controller', 'inverse_velocity_solver')


class Teleop:
    """A teleop publisher in its own thread at ``rate`` Hz of wall clock, zero stamps,
    its command chosen by the rig's sim clock."""

    def __init__(self, rig, rate: float):
        from geometry_msgs.msg import TwistStamped
        self.rig = rig
        self.period = 1.0 / rate
        self.publisher = rig.node.create_publisher(TwistStamped, 'cmd_vel', 10)
        self.message = TwistStamped()
        self.sent = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def command(self, sim: float) -> tuple[float, float]:
        if CRAB_START <= sim < CRAB_START + CRAB_TIME:
            return CRAB_SPEED, 0.0
        if TURN_START <= sim < TURN_START + TURN_TIME:
            return 0.0, TURN_RATE
        return 0.0, 0.0

    def _run(self) -> None:
        next_send = time.monotonic()
        deadline = next_send + 600.0
        while not self._stop.is_set() and time.monotonic() < deadline:
            vy, wz = self.command(self.rig.sim)
            self.message.twist.linear.y, self.message.twist.angular.z = vy, wz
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


def figures(rig, wall: float) -> dict:
    """The issue table's figures of one run from ground truth."""
    truth, yaw = rig.truth, rig.yaw
    crab0, crab1 = _at(truth, CRAB_START), _at(truth, TURN_START)
    yaw_crab = [y for t, y in yaw if CRAB_START <= t <= TURN_START]
    turn0 = _at(truth, TURN_START)
    turned = 0.0
    samples = [y for t, y in yaw if TURN_START <= t <= END]
    for a, b in zip(samples, samples[1:], strict=False):
        turned += math.remainder(b - a, 2.0 * math.pi)
    centre = max(math.hypot(x - turn0[1], y - turn0[2]) for t, x, y, _ in truth
                 if TURN_START <= t <= END)
    steer = [(t, g) for t, g in rig.steering if CRAB_START <= t <= END]
    flips = sum(1 for (_, a), (_, b) in zip(steer, steer[1:], strict=False)
                if max(abs(p - q) for p, q in zip(a, b, strict=True)) > math.pi / 2)
    return {
        'sim_per_wall': (truth[-1][0] - truth[0][0]) / wall,
        'crab_lateral': crab1[2] - crab0[2], 'crab_expected': CRAB_SPEED * CRAB_TIME,
        'crab_yaw_drift_deg': math.degrees(max(abs(y - yaw_crab[0]) for y in yaw_crab)),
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
        'duration': END + 1.0, 'seed': 1, 'terrain': {'type': 'flat'},
        'trajectory': {'shape': 'none'}, 'posture': {'mode': 'nominal'}})


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
@pytest.mark.parametrize('rate', [20.0, 1000.0])
def test_teleop_crab_and_spot_turn_at_any_rate(tmp_path, mode, rate):
    with PipelineRig(teleop_scenario(), tmp_path, mode=mode, nodes=TELEOP_NODES) as rig:
        with Teleop(rig, rate) as teleop:
            wall0, sim0 = time.monotonic(), rig.sim
            rig.run_to(END, timeout=END * 4 + 60)
            wall = time.monotonic() - wall0
        result = figures(rig, wall)
        result['sim_per_wall'] = (rig.sim - sim0) / wall
        print(f'teleop {rate:g} Hz {mode}: {result}, sent {teleop.sent}')
        assert result['crab_lateral'] >= 0.95 * result['crab_expected'], result
        assert result['crab_yaw_drift_deg'] <= 2.0, result
        assert result['flips'] == 0, result
        assert result['turned'] >= 0.95 * result['turn_expected'], result
        assert result['centre_drift'] <= 0.02, result
        # A burst never stalls a step: the solver never waited out a cmd_vel (the
        # lock-step clock would have stood still meanwhile).
        assert wait_timeouts(rig) == 0, result
        if mode == 'realtime':
            assert result['sim_per_wall'] == pytest.approx(1.0, abs=0.1), result
