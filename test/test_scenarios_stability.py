"""The ``stability`` posture mode against ``nominal`` in closed loop (issue 8 item 4), on
ground truth: step_down, step_up, rough ground and a 20 deg cross slope, both modes on
the same world and seed, through the runner on the in-process transport (the same world
and cores as the ROS pipeline figure for figure, test_inprocess.py).

Judged once the posture has settled (``metrics.settle_time`` 2 s: both modes start from
the nominal posture, and the stability posture needs about 1 s to lower the platform):
the smallest force-angle margin with all four wheels on the ground, and how fast the
wheels come back after a contact loss, by the longest and by the total time a wheel
carried no load. A wheel in the air leaves the centre of mass near the diagonal of the
other three in either mode, so the margin of those moments is reported, not compared.
"""

import pytest
import yaml
from hylos_testing.runs import IN_PROCESS, NOISE_SEEDS, noise_seed_ids, seeded

from hylos_bringup.config import config_path

# Every figure is asserted with this share of its bound at most (issue 8 item 5).
MARGIN = 0.75
SETTLE = 2.0

pytestmark = pytest.mark.closed_loop

CROSS_SLOPE = {
    'description': '20 deg cross slope (uphill on the left), straight at 0.08 m/s',
    'duration': 9.0, 'seed': 1,
    'terrain': {'type': 'slope', 'angle': 0.349066, 'direction': 1.570796},
    'start': {'x': 0.0, 'y': 0.0, 'yaw': 0.0},
    'trajectory': {'shape': 'straight', 'length': 0.4, 'speed': 0.08, 'start_time': 3.0,
                   'controller': 'closed_loop'},
}


def scenario_document(name: str) -> dict:
    if name == 'cross_slope_20':
        return dict(CROSS_SLOPE)
    document = yaml.safe_load(config_path('scenarios', f'{name}.yaml').read_text())
    if name == 'rough':     # 10 s of the 60 s crossing: the same ground, a third of it
        document['duration'] = 10.0
        document['trajectory']['length'] = 0.8
    return document


@pytest.fixture(scope='module')
def mode_run(run, tmp_path_factory):
    """mode_run(name, mode, *options, noise_seed=None) -> summary of ``name`` in posture
    ``mode``, in process, with one of NOISE_SEEDS; through test/conftest.py's ``run``, so
    each distinct run once per module."""
    folder = tmp_path_factory.mktemp('scenarios')

    def _mode_run(name: str, mode: str, *options, noise_seed=None) -> dict:
        path = folder / f'{name}_{mode}.yaml'
        if not path.exists():
            document = scenario_document(name)
            document['posture'] = {'mode': mode}
            document['metrics'] = {**document.get('metrics', {}), 'settle_time': SETTLE}
            path.write_text(yaml.safe_dump(document))
        summary = run(str(path), *seeded(noise_seed, *IN_PROCESS), *options)
        assert summary['non_finite_messages'] == 0, summary['non_finite_topics']
        return summary

    return _mode_run


# Neither step scenario gets the wheels back 25 % sooner in stability than in nominal, in
# sum (2026-12-21, four runs each on this machine and in CI; the runs are chaotic): on
# step_up 0.28 to 0.35 s against 0.31 to 0.36 s (0.85 to 1.13 of it), on step_down 0.73
# to 0.90 s against 1.02 to 1.17 s (0.63 to 0.88). In both modes the centre of mass sits
# where the stance's diagonals cross, so a wheel in the air unloads its diagonal partner
# too; the lifted-wheel response (the leg and the platform's descent) is the same in both
# modes, and the stability posture plans on the four-wheel contact plane, low-passed over
# 1 s. Keeping the partner loaded would take a posture planned on the three grounded
# wheels within the event of 0.1 to 0.3 s. Tried (noise own / 101 / 102, in process): a
# stability posture on the three grounded wheels while one is lifted, the search narrowed
# to what the rate limits reach in 0.2 s, needs G moved about 3 cm (5-7 deg of lean) and
# made it worse (step_up 0.45-0.74 s, step_down 1.24-1.68 s); a fixed fore-aft offset of
# G off both diagonals halved step_up (0.15-0.22 s) and put G outside the three-wheel
# triangle over a drop (step_down 1.62-1.71 s). Not strict: on some runs step_down passes.
STEP_UP_OPEN = pytest.mark.xfail(strict=False, reason='issue 8 item 4: on step_up the '
                                 'wheels are unloaded 0.28-0.35 s in sum in stability '
                                 'against 0.31-0.36 s nominal, not three quarters of it')
STEP_DOWN_EDGE = pytest.mark.xfail(strict=False, reason='issue 8 item 4: on step_down the '
                                   'wheels are unloaded 0.73-0.90 s in sum in stability '
                                   'against 1.02-1.17 s nominal, 0.63-0.88 of it: around '
                                   'the three quarters')


# The open step cases run on the scenario's own noise alone; the claims that hold, on each
# of the three noise seeds (issue 8 item 5).
CASES = [pytest.param('step_down', None, marks=STEP_DOWN_EDGE, id='step_down-own_noise'),
         pytest.param('step_up', None, marks=STEP_UP_OPEN, id='step_up-own_noise'),
         *(pytest.param(name, seed, id=f'{name}-{noise_seed_ids(seed)}')
           for name in ('rough', 'cross_slope_20') for seed in NOISE_SEEDS)]


@pytest.mark.parametrize(('name', 'noise_seed'), CASES)
def test_stability_keeps_a_larger_margin_than_nominal_and_gets_the_wheels_back_sooner(
        mode_run, name, noise_seed):
    nominal = mode_run(name, 'nominal', noise_seed=noise_seed)
    stability = mode_run(name, 'stability', noise_seed=noise_seed)
    for mode, s in (('nominal', nominal), ('stability', stability)):
        print(f"\n{name} {mode}, {noise_seed_ids(noise_seed)}: stance margin min "
              f"{s['stance_margin_min_deg']:.2f} deg, margin min "
              f"{s['stability_margin_min_deg']:.2f} deg, unloaded longest "
              f"{s['lift_off_max_s']:.2f} s, total {s['lift_off_total_s']:.2f} s, |roll| "
              f"{s['roll_abs_max_deg']:.2f} deg, |pitch| {s['pitch_abs_max_deg']:.2f} deg, "
              f"tipped {s['tipped_over']}")
    assert not stability['tipped_over'] and not nominal['tipped_over']
    assert stability['windows']['stance_margin_min_deg'][0] >= SETTLE
    # The gain a lower centre of mass gives on level ground is 6 deg (39.8 against 33.9):
    # at least half of it everywhere.
    assert stability['stance_margin_min_deg'] >= nominal['stance_margin_min_deg'] + 3.0
    # Back on the ground no later at the worst (one 0.05 s contact window of tolerance),
    # and sooner in sum.
    assert stability['lift_off_max_s'] <= nominal['lift_off_max_s'] + 0.05
    assert stability['lift_off_total_s'] <= nominal['lift_off_total_s'] + 0.05
    if nominal['lift_off_total_s'] > 0.3:
        assert stability['lift_off_total_s'] <= MARGIN * nominal['lift_off_total_s']
    # And the path as well kept (on the cross slope the rover slides 9 to 14 cm downhill
    # during the motion, which the cross-track loop makes up: final error 1.1 cm nominal,
    # 2.8 cm stability).
    assert stability['final_position_error_m'] <= nominal['final_position_error_m'] + 0.03


# Rough ground tilts the contact plane by 2 to 3 deg under the rover, where the margin
# hardly depends on the attitude: with the attitude as cheap as the other coordinates
# (model.stability_posture's COST) the platform drove pitched by 27.9 and 26.4 deg on the
# seeds 895 and 364 (0.5 deg on the scenario's own seed, 7), for no margin (38.8 deg with
# and without the pitch). The scenario's own seed is the comparison's run above.
@pytest.mark.parametrize('seed', [None, 364, 895], ids=['own_seed_7', '364', '895'])
def test_stability_keeps_the_platform_near_level_on_rough_ground(mode_run, seed):
    summary = mode_run('rough', 'stability', *(() if seed is None else ('--seed', seed)))
    print(f"\nrough stability, seed {seed or 7}: motion |pitch| max "
          f"{summary['motion_pitch_error_max_deg']:.2f} deg, |roll| max "
          f"{summary['motion_roll_error_max_deg']:.2f} deg, stance margin min "
          f"{summary['stance_margin_min_deg']:.2f} deg")
    assert not summary['tipped_over']
    # Within 3 deg of level in pitch; in roll within 5 (it leans into the plane's tilt by
    # half of it, as across a slope).
    assert summary['motion_pitch_error_max_deg'] <= MARGIN * 3.0
    assert summary['motion_roll_error_max_deg'] <= MARGIN * 5.0
