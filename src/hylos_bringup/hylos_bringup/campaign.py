"""``campaign``: run every combination of a campaign file and report success against
terrain difficulty (docs/campaigns.md).

Each run is one scenario (a straight crossing of a terrain family) in its own process:
a local process pool by default (``--workers N``), or tasks on Ray (``--ray local`` starts
a Ray instance on this machine, ``--ray auto`` or ``--ray ADDRESS`` joins a cluster); Ray
does the scheduling, the CPU accounting and the retries of a lost worker. Finished runs
are kept under ``<output>/<name>/runs/<key>/`` by the content hash of their settings, so
running the same file again runs only what is missing. Every invocation writes
``<output>/<name>/<YYYYmmdd-HHMMSS>/``: ``runs.csv`` and ``runs.parquet`` (settings and
every summary figure, one row per run), ``aggregate.csv`` and ``aggregate.md`` (per
posture mode x family x level), ``success_vs_level.png`` and ``error_distributions.png``.
"""

import argparse
import json
import multiprocessing
import os
import signal
import sys
import time
import traceback
from pathlib import Path

from hylos_bringup import campaign_report as report
from hylos_bringup.campaign_file import (
    AXES,
    Campaign,
    load_campaign,
    run_key,
    run_name,
    run_settings,
    scenario_document,
)
from hylos_bringup.run_scenario import results_folder

RAY_RETRIES = 2       # a run whose worker process died is run again, this many times


def execute(settings: dict, runs_root: str, plots: bool = False) -> dict:
    """Run one campaign run in this process; its row (settings, figures, wall time, and
    ``error`` when it failed). Never raises: a failed run is a result."""
    from hylos_bringup.scenario import scenario_from_dict

    key = run_key(settings)
    row = {'key': key, 'name': run_name(settings),
           **{k: v for k, v in settings.items() if k != 'parameters'},
           'parameters': json.dumps(settings['parameters'], sort_keys=True)}
    start = time.monotonic()
    try:
        scenario = scenario_from_dict(row['name'], scenario_document(settings))
        output = Path(runs_root) / key
        if settings['transport'] == 'ros':
            from hylos_bringup.run_scenario import run
            folder = run(scenario, output, quiet=True)
        else:
            from hylos_bringup.inprocess import run
            folder = run(scenario, output, quiet=True, plots=plots)
        summary = json.loads((folder / 'summary.json').read_text())
        row.update(report.summary_figures(summary), folder=str(folder), error='')
    except Exception as error:  # noqa: BLE001 - any failure is this run's result
        last = traceback.format_exception_only(error)[-1].strip()
        row.update(error=last or type(error).__name__)
    row['wall_time_s'] = time.monotonic() - start
    return row


def _terminate_on_sigterm() -> None:
    """Pool workers: SIGTERM (the pool's terminate) unwinds like Ctrl-C, so a ROS run
    stops the node processes it started."""
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))


def _pool_execute(job):
    return execute(*job)


class CampaignProgress:
    """One line on stderr: finished / total, failures and the ETA from the runs so far."""

    def __init__(self, total: int, done: int, stream=sys.stderr):
        self.total, self.done, self.reused = total, done, done
        self.failed = 0
        self.stream = stream
        self.tty = stream.isatty()
        self.start = time.monotonic()

    def update(self, row: dict) -> None:
        self.done += 1
        self.failed += bool(row.get('error'))
        elapsed = time.monotonic() - self.start
        ran = self.done - self.reused
        eta = elapsed / ran * (self.total - self.done)
        width = 30
        bar = '#' * int(width * self.done / self.total)
        text = (f'[{bar:<{width}}] {self.done}/{self.total} runs, {self.failed} failed, '
                f'{_clock(elapsed)} elapsed, ETA {_clock(eta)}')
        if self.tty:
            self.stream.write('\r' + text + ('\n' if self.done == self.total else ''))
        else:
            self.stream.write(f'[campaign] {text}  ({row["name"]}'
                              + (f': {row["error"]}' if row.get('error') else '') + ')\n')
        self.stream.flush()


def _clock(seconds: float) -> str:
    minutes, seconds = divmod(int(round(seconds)), 60)
    return f'{minutes}m{seconds:02d}s'


def _store(runs_root: Path, row: dict) -> None:
    """The row is written last and atomically: a run without it did not finish."""
    folder = runs_root / row['key']
    folder.mkdir(parents=True, exist_ok=True)
    partial = folder / 'row.json.partial'
    partial.write_text(json.dumps(row, indent=1, default=str) + '\n')
    partial.replace(folder / 'row.json')


def finished_rows(runs_root: Path, keys) -> dict[str, dict]:
    rows = {}
    for key in keys:
        path = runs_root / key / 'row.json'
        if path.is_file():
            rows[key] = json.loads(path.read_text())
    return rows


def _run_pool(pending: list[dict], runs_root: Path, workers: int, plots: bool, on_row):
    # forkserver: each run a fresh process (maxtasksperchild=1) forked from a server that
    # has imported the transport's modules but started no simulator and no ROS context,
    # so no run pays the seconds of imports again.
    context = multiprocessing.get_context('forkserver')
    context.set_forkserver_preload(['hylos_bringup.inprocess', 'hylos_bringup.campaign'])
    pool = context.Pool(workers, initializer=_terminate_on_sigterm, maxtasksperchild=1)
    try:
        jobs = [(settings, str(runs_root), plots) for settings in pending]
        for row in pool.imap_unordered(_pool_execute, jobs):
            on_row(row)
        pool.close()
    except BaseException:
        pool.terminate()   # SIGTERM: a ROS run stops its node processes first
        raise
    finally:
        pool.join()


def _run_ray(pending: list[dict], runs_root: Path, address: str, workers: int, plots: bool,
             on_row):
    import ray

    if address == 'local':
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                 configure_logging=False)
    else:
        ray.init(address=address, log_to_driver=False, configure_logging=False)
    try:
        # max_calls=1: a fresh worker process for every run, as in the local pool.
        task = ray.remote(num_cpus=1, max_retries=RAY_RETRIES, max_calls=1)(execute)
        waiting = [task.remote(settings, str(runs_root), plots) for settings in pending]
        while waiting:
            done, waiting = ray.wait(waiting, num_returns=1)
            on_row(ray.get(done[0]))
    finally:
        ray.shutdown()


def run_campaign(campaign: Campaign, output: Path, workers: int = 1, ray: str | None = None,
                 plots: bool = False, quiet: bool = False) -> Path:
    """Run what is missing of ``campaign``; returns the report folder."""
    root = output / campaign.name
    runs_root = root / 'runs'
    runs_root.mkdir(parents=True, exist_ok=True)
    settings = run_settings(campaign)
    keys = [run_key(s) for s in settings]
    rows = finished_rows(runs_root, keys)
    pending = [s for s, k in zip(settings, keys, strict=True) if k not in rows]
    if not quiet:
        print(f'[campaign] {campaign.name}: {len(settings)} runs, {len(rows)} done already, '
              f'{len(pending)} to run ({"ray " + ray if ray else f"{workers} workers"}, '
              f'{campaign.transport} transport)', file=sys.stderr)
    progress = CampaignProgress(len(settings), len(rows),
                                stream=open(os.devnull, 'w') if quiet else sys.stderr)

    def on_row(row: dict) -> None:
        _store(runs_root, row)
        rows[row['key']] = row
        progress.update(row)

    if pending:
        if ray:
            _run_ray(pending, runs_root, ray, workers, plots, on_row)
        else:
            _run_pool(pending, runs_root, workers, plots, on_row)
    return write_report(campaign, [rows[k] for k in keys], root)


def write_report(campaign: Campaign, rows: list[dict], root: Path) -> Path:
    folder = results_folder(root.parent, root.name)
    for row in rows:
        row['success'] = report.succeeded(row, campaign.success.goal_tolerance,
                                          campaign.success.max_unloaded_time)
    columns = report.columns_of(rows)
    report.write_csv(rows, folder / 'runs.csv', columns)
    report.write_parquet(rows, folder / 'runs.parquet', columns)
    cells = report.aggregate(rows)
    report.write_csv(cells, folder / 'aggregate.csv', list(report.AGGREGATE_COLUMNS))
    (folder / 'aggregate.md').write_text(report.format_table(cells))
    report.plot_success(cells, folder / 'success_vs_level.png',
                        f'{campaign.name}: success rate against terrain level')
    report.plot_errors(rows, folder / 'error_distributions.png',
                       f'{campaign.name}: error distributions')
    return folder


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='campaign',
        description='Run every combination of a campaign file (' + ', '.join(AXES) + '), '
                    'each run in its own process, and write <output>/<name>/<time>/ with '
                    'runs.csv, runs.parquet, aggregate.csv/.md and plots. Finished runs are '
                    'kept by the hash of their settings: rerunning resumes.')
    parser.add_argument('campaign', help='campaign name (config/campaigns) or YAML file')
    parser.add_argument('--workers', type=int, default=1,
                        help='runs at a time on the local pool, or CPUs of --ray local')
    parser.add_argument('--ray', metavar='ADDRESS',
                        help="run on Ray: 'local' (a Ray instance on this machine), 'auto' "
                             '(the cluster this machine belongs to) or a cluster address')
    parser.add_argument('--output', default='campaigns',
                        help='root of the campaign folders (default: ./campaigns)')
    parser.add_argument('--plots', action='store_true', help='write the plots of every run')
    parser.add_argument('--quiet', action='store_true', help='no progress, no table')
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.workers < 1:
            raise ValueError(f'--workers must be at least 1, got {args.workers}')
        campaign = load_campaign(args.campaign)
        signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
        folder = run_campaign(campaign, Path(args.output), args.workers, args.ray,
                              args.plots, args.quiet)
    except (ValueError, OSError) as error:
        print(f'campaign: error: {error}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print('\ncampaign: interrupted; run it again to resume', file=sys.stderr)
        return 130
    if not args.quiet:
        print((folder / 'aggregate.md').read_text(), end='')
    print(f'{campaign.name}: report in {folder}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
