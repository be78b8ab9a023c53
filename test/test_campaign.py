"""The ``campaign`` command end to end: every combination runs (local pool and Ray), an
interrupted campaign resumes with only the missing runs, the report has one row per run
and one aggregate cell per posture mode x family x level, and a bad file is one line of
error. Runs are short (a few tenths of a metre) to keep CI time small."""

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import yaml
from hylos_bringup.campaign_file import (
    campaign_dir,
    load_campaign,
    run_key,
    run_settings,
    scenario_document,
)
from hylos_bringup.scenario import scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGN = ROOT / 'install' / 'hylos_bringup' / 'lib' / 'hylos_bringup' / 'campaign'


def _file(tmp_path: Path, name: str, **changes) -> Path:
    document = {'families': ['ridges', 'steps'], 'levels': [0.0, 1.0], 'seeds': [3],
                'speeds': [0.2], 'posture_modes': ['nominal'], 'path_length': 0.2,
                'duration': 1.5, **changes}
    path = tmp_path / f'{name}.yaml'
    path.write_text(yaml.safe_dump(document))
    return path


def _run(*args, timeout=400, prefix=()):
    return subprocess.run([*prefix, str(CAMPAIGN), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, stdin=subprocess.DEVNULL)


def _report(result) -> Path:
    assert result.returncode == 0, result.stderr[-2000:]
    return Path(result.stdout.strip().splitlines()[-1].split(' report in ')[1])


def _check_report(folder: Path, runs: int, cells: int) -> list[dict]:
    table = pq.read_table(folder / 'runs.parquet').to_pylist()
    assert len(table) == runs
    assert all(not row['error'] for row in table), [row['error'] for row in table]
    for key in ('family', 'level', 'seed', 'speed', 'posture_mode', 'trajectory_controller',
                'success', 'roll_error_max_deg', 'stability_margin_min_deg',
                'cross_track_max_m', 'lift_off_max_s', 'final_position_error_m'):
        assert key in table[0], key
    csv_lines = (folder / 'runs.csv').read_text().strip().splitlines()
    assert len(csv_lines) == runs + 1
    assert len((folder / 'aggregate.csv').read_text().strip().splitlines()) == cells + 1
    for plot in ('success_vs_level.png', 'error_distributions.png'):
        assert (folder / plot).stat().st_size > 1000
    return table


@pytest.mark.timeout(900)
def test_four_runs_in_process_on_the_local_pool(tmp_path):
    path = _file(tmp_path, 'four')
    result = _run(path, '--workers', '2', '--output', tmp_path / 'out')
    table = _check_report(_report(result), runs=4, cells=4)
    assert '| nominal | ridges | 1 |' in result.stdout
    assert {(r['family'], r['level']) for r in table} == {
        ('ridges', 0.0), ('ridges', 1.0), ('steps', 0.0), ('steps', 1.0)}
    assert all(r['transport'] == 'inprocess' and r['samples'] == 151 for r in table)
    # Level 0 of every family is flat ground: nothing to correct.
    assert all(r['success'] and r['roll_error_max_deg'] < 0.5 for r in table
               if r['level'] == 0.0)


@pytest.mark.timeout(900)
def test_an_interrupted_campaign_runs_only_what_is_missing(tmp_path):
    path = _file(tmp_path, 'resume', families=['potholes'], levels=[0.0, 0.5, 1.0])
    runs_root = tmp_path / 'out' / 'resume' / 'runs'
    keys = [run_key(s) for s in run_settings(load_campaign(str(path)))]
    first = subprocess.Popen([str(CAMPAIGN), str(path), '--workers', '1', '--output',
                              str(tmp_path / 'out')], stdin=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and not list(runs_root.glob('*/row.json')):
            assert first.poll() is None, 'the campaign ended before it was interrupted'
            time.sleep(0.2)
    finally:
        os.killpg(first.pid, signal.SIGKILL)   # the campaign, its pool and its worker
        first.wait(timeout=30)
    done = [p.parent.name for p in runs_root.glob('*/row.json')]
    assert len(done) == 1 and done[0] in keys
    before = (runs_root / done[0] / 'row.json').stat().st_mtime_ns
    result = _run(path, '--workers', '1', '--output', tmp_path / 'out')
    assert '3 runs, 1 done already, 2 to run' in result.stderr
    _check_report(_report(result), runs=3, cells=3)
    assert (runs_root / done[0] / 'row.json').stat().st_mtime_ns == before
    assert sorted(p.parent.name for p in runs_root.glob('*/row.json')) == sorted(keys)
    again = _run(path, '--output', tmp_path / 'out')
    assert '3 runs, 3 done already, 0 to run' in again.stderr


@pytest.mark.timeout(900)
def test_ray_local_mode_in_a_network_namespace(tmp_path):
    """Ray binds to the machine's address unless it has none: it runs only inside a fresh
    network namespace with the loopback up (CI runs as root)."""
    path = _file(tmp_path, 'ray', families=['ridges'], levels=[0.0, 1.0])
    prefix = ('unshare', '-n', 'bash', '-c', 'ip link set lo up && exec "$@"', 'netns')
    result = _run(path, '--ray', 'local', '--workers', '2', '--output', tmp_path / 'out',
                  prefix=prefix, timeout=600)
    assert '(ray local, inprocess transport)' in result.stderr
    table = _check_report(_report(result), runs=2, cells=2)
    rows = [json.loads(p.read_text()) for p in
            (tmp_path / 'out' / 'ray' / 'runs').glob('*/row.json')]
    assert sorted(r['key'] for r in rows) == sorted(r['key'] for r in table)


@pytest.mark.parametrize('changes, reason', [
    ({'families': ['lava']}, "families: 'lava' is not one of"),
    ({'levels': [1.5]}, 'levels: 1.5 is not a level in [0, 1]'),
    ({'speeds': []}, 'speeds: empty list'),
    ({'colour': 'red'}, 'unknown keys colour'),
    ({'parameters': {'planner': {'speed': 1.0}}}, 'parameters: expected a mapping of node'),
    ({'settle_time': -1.0}, 'settle_time: must be >= 0'),
])
def test_a_bad_campaign_file_is_one_line_of_error(tmp_path, changes, reason):
    result = _run(_file(tmp_path, 'bad', **changes), '--output', tmp_path / 'out')
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('campaign: error: '), result.stderr
    assert reason in lines[0]
    assert not (tmp_path / 'out').exists()


def test_a_settle_time_judges_every_run_from_then_and_names_the_runs_apart(tmp_path):
    plain = load_campaign(str(_file(tmp_path, 'plain')))
    settled = load_campaign(str(_file(tmp_path, 'settled', settle_time=1.5)))
    assert plain.settle_time == 0.0 and settled.settle_time == 1.5
    plain_runs, settled_runs = run_settings(plain), run_settings(settled)
    assert 'settle_time' not in plain_runs[0]     # the keys of older files stay as they were
    assert {run_key(r) for r in plain_runs}.isdisjoint(run_key(r) for r in settled_runs)
    scenario = scenario_from_dict('run', scenario_document(settled_runs[0]))
    assert scenario.metrics.settle_time == 1.5
    assert scenario_from_dict('run', scenario_document(plain_runs[0])).metrics.settle_time == 0


def test_every_shipped_campaign_loads_by_name():
    """The files of config/campaigns are in the repository and valid (the README's
    ``campaign standard``: 6 families x 5 levels x 3 seeds x 3 modes)."""
    names = sorted(path.stem for path in campaign_dir().glob('*.yaml'))
    assert 'standard' in names
    for name in names:
        assert load_campaign(name).size > 0, name
    assert load_campaign('standard').size == 270
