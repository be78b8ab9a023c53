"""Closed loop off the paper's scenarios (issue 8 items 2, 3, 6), on ground truth: drops and
steps under one track, a start away from the origin, a settled start. The start away from
the origin runs the bridge and the four nodes in their own processes, started by
run_scenario as a user runs it (the runner sets the estimator's initial_pose); the steps
run through the runner on the in-process transport, the same world and cores figure for
figure (test_inprocess.py), in a fraction of the wall time.

The lifted-wheel bound is the robot's own: a wheel that loses the ground may stay unloaded
for the time its leg needs to extend by the step height at hylos.yaml's joint rate limit,
plus 0.15 s. The fastest extension of a nominal leg (link 1 level, link 2 vertical) keeps
link 2 vertical and turns link 1 by asin(h / L1), both joints at the rate limit:
t = asin(h / L1) / leg_rate (0.429 s for 0.12 m, 0.100 s for 0.03 m). The solver beats
the leg alone by bringing the platform down on the other three legs meanwhile
(docs/nodes.md, "Lifted wheels"); every noise seed, each on its own.
"""

import math

import pytest
import yaml
from hylos_bringup.analysis import read_timeseries
from hylos_description.geometry import load_default_geometry
from hylos_testing.runs import IN_PROCESS, NOISE_SEEDS, noise_seed_ids, run_summary, seeded

GEOMETRY = load_default_geometry()
# Every figure is asserted with this share of its bound at most (issue 8 item 5).
MARGIN = 0.75

pytestmark = pytest.mark.closed_loop


def extension_time(height: float) -> float:
    """s: the fastest extension of a nominal leg by ``height`` (module docstring)."""
    return math.asin(abs(height) / GEOMETRY.l1) / GEOMETRY.leg_rate


def test_extension_time_is_the_leg_at_its_rate_limit():
    assert extension_time(0.12) == pytest.approx(0.429, abs=1e-3)
    assert extension_time(-0.03) == pytest.approx(0.100, abs=1e-3)


@pytest.mark.parametrize('noise_seed', NOISE_SEEDS, ids=noise_seed_ids)
@pytest.mark.parametrize('scenario, height', [('step_down', 0.12), ('step_up', 0.03)])
def test_a_lifted_wheel_is_pushed_back_before_the_platform_tilts(tmp_path, scenario, height,
                                                                noise_seed):
    s = run_summary(scenario, tmp_path, *seeded(noise_seed, *IN_PROCESS))
    assert s['duration_s'] >= 10.0           # both left wheels crossed the edge
    print(f"\n{scenario}, {noise_seed_ids(noise_seed)}: |roll| "
          f"{s['roll_abs_max_deg']:.2f} deg, |pitch| "
          f"{s['pitch_abs_max_deg']:.2f} deg, unloaded {s['lift_off_max_s']:.2f} s "
          f"(limit {extension_time(height):.3f} + 0.15 s), margin min "
          f"{s['stability_margin_min_deg']:.2f} deg, recovery {s['margin_recovery_max_s']:.2f}"
          f" s over {s['contact_returns']} returns")
    assert not s['tipped_over']
    assert s['roll_abs_max_deg'] <= MARGIN * 3.0, s['roll_abs_max_deg']
    assert s['pitch_abs_max_deg'] <= MARGIN * 3.0, s['pitch_abs_max_deg']
    assert s['lift_off_max_s'] <= MARGIN * (extension_time(height) + 0.15), s[
        'lift_off_longest_s']
    assert s['margin_recovery_max_s'] <= MARGIN * 0.5, s['margin_recovery_max_s']


START_AWAY = {'x': 1.0, 'y': -0.5, 'yaw': 0.7}


def start_away_document(trajectory: dict) -> dict:
    """`asymmetric` from (1.0, -0.5, 0.7 rad), closed loop along ``trajectory``."""
    return {'duration': 10.5, 'seed': 1, 'terrain': {'type': 'asymmetric'},
            'start': START_AWAY, 'trajectory': {**trajectory, 'controller': 'closed_loop'},
            'posture': {'mode': 'nominal'}}


@pytest.fixture(scope='module', params=NOISE_SEEDS, ids=noise_seed_ids)
def start_away(tmp_path_factory, request):
    """One run from (1.0, -0.5, 0.7 rad) along a path drawn from there that turns onto
    the terrain's x axis: 0.15 m ahead, an arc of -0.7 rad, 0.4 m along +x, at 0.1 m/s
    (summary, time series), per noise seed: its own through ROS, the others in process.
    The left wheels stay off the raised ground's side edge, which a path straight on along
    0.7 rad climbs (the test after the next)."""
    root = tmp_path_factory.mktemp('start_away')
    document = start_away_document({'shape': 'segments', 'start_time': 1.0, 'segments': [
        {'vx': 0.1, 'duration': 1.5}, {'vx': 0.1, 'yaw_rate': -0.35, 'duration': 2.0},
        {'vx': 0.1, 'duration': 4.0}, {'duration': 1.0}]})
    path = root / 'asymmetric_start.yaml'
    path.write_text(yaml.safe_dump(document))
    summary = run_summary(path, root / 'results', *seeded(request.param))
    folder = sorted((root / 'results' / 'asymmetric_start').iterdir())[-1]
    return summary, read_timeseries(folder / 'timeseries.csv')


def test_odom_starts_at_the_start_pose_and_follows_the_terrain_path(start_away):
    """odom starts at the start pose (initial_pose), so the path, in terrain coordinates,
    is an odom path: odom runs along it to its end (with odom at the origin it ended
    1.2 m off)."""
    s, c = start_away
    assert (c['odom_x'][0], c['odom_y'][0], c['odom_yaw'][0]) == pytest.approx(
        (1.0, -0.5, 0.7), abs=1e-3)
    odom_end = math.hypot(c['odom_x'][-1] - c['ref_x'][-1], c['odom_y'][-1] - c['ref_y'][-1])
    assert odom_end <= MARGIN * 0.05, odom_end
    assert s['distance_travelled_m'] >= 0.7
    assert not s['tipped_over']


def test_a_start_away_from_the_origin_ends_at_the_paths_end(start_away):
    s, _ = start_away
    assert s['final_position_error_m'] <= MARGIN * 0.05, s['final_position_error_m']
    assert s['cross_track_max_m'] <= MARGIN * 0.02, s['cross_track_max_m']


@pytest.mark.xfail(strict=True, reason='issue 8 item 3: straight on along 0.7 rad the left '
                   "wheels climb the raised ground's 0.15 m side edge (67 deg at its "
                   'steepest, 2.5 wheel radii) and every wheel slips, which no encoder '
                   'sees: odometry drifts 10.2 cm, the rover ends 10.6 cm off')
def test_a_straight_path_across_the_side_edge_ends_at_the_paths_end(tmp_path):
    """In process: the same world and cores as the ROS run (test_inprocess.py)."""
    path = tmp_path / 'asymmetric_straight.yaml'
    path.write_text(yaml.safe_dump(start_away_document(
        {'shape': 'straight', 'length': 0.8, 'speed': 0.1})))
    s = run_summary(path, tmp_path / 'results', '--transport', 'inprocess')
    assert not s['tipped_over']
    assert s['final_position_error_m'] <= MARGIN * 0.05, s['final_position_error_m']
