"""What a campaign reports: one row per run, the aggregate per posture mode x family x
level, a text table and plots (docs/campaigns.md).

The aggregate gives, over the seeds (and speeds, controllers) of a cell: the success
rate; median and p95 of the max attitude error and of the path error (max cross-track);
median and p5 of the minimum force-angle margin over the whole run and of the stance
margin, the same minimum over the steps on four wheels from the settle time (what a
posture keeps; smaller is worse, so their bad tail is the 5th percentile).
"""

import csv
import math
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

LEGS = ('fl', 'fr', 'rl', 'rr')
GROUP = ('posture_mode', 'family', 'level')
AGGREGATE_COLUMNS = (
    *GROUP, 'runs', 'success_rate', 'attitude_error_max_deg_median',
    'attitude_error_max_deg_p95', 'margin_min_deg_median', 'margin_min_deg_p5',
    'stance_margin_min_deg_median', 'stance_margin_min_deg_p5', 'path_error_max_m_median',
    'path_error_max_m_p95', 'tipped_over', 'failed')


def summary_figures(summary: dict) -> dict:
    """The summary as flat scalar columns: per-leg lists become ``<name>_<leg>`` columns,
    the per-topic message counts are left out (they describe the transport, not the run)."""
    figures = {}
    for key, value in summary.items():
        if key == 'message_counts':
            continue
        if isinstance(value, list) and len(value) == len(LEGS) \
                and all(isinstance(v, (int, float)) for v in value):
            figures.update({f'{key}_{leg}': float(v) for leg, v in zip(LEGS, value,
                                                                        strict=True)})
        elif isinstance(value, list):
            figures[key] = ','.join(str(v) for v in value)
        else:
            figures[key] = value
    return figures


def succeeded(row: dict, goal_tolerance: float, max_unloaded_time: float) -> bool:
    """No tip-over, the goal within ``goal_tolerance`` m, no wheel unloaded longer than
    ``max_unloaded_time`` s (and the run finished)."""
    if row.get('error'):
        return False
    return (not row['tipped_over'] and row['final_position_error_m'] <= goal_tolerance
            and row['lift_off_max_s'] <= max_unloaded_time)


def attitude_error(row: dict) -> float:
    return max(row.get('roll_error_max_deg', math.nan), row.get('pitch_error_max_deg',
                                                                  math.nan))


def _percentile(values, q: float) -> float:
    values = [v for v in values if isinstance(v, (int, float)) and math.isfinite(v)]
    return float(np.percentile(values, q)) if values else math.nan


def aggregate(rows: list[dict]) -> list[dict]:
    """One row per posture mode x family x level, sorted."""
    cells = defaultdict(list)
    for row in rows:
        cells[tuple(row[key] for key in GROUP)].append(row)
    out = []
    for key in sorted(cells):
        group = cells[key]
        ok = [r for r in group if not r.get('error')]
        attitude = [attitude_error(r) for r in ok]
        margin = [r.get('stability_margin_min_deg', math.nan) for r in ok]
        stance = [r.get('stance_margin_min_deg', math.nan) for r in ok]
        path = [r.get('cross_track_max_m', math.nan) for r in ok]
        out.append({
            **dict(zip(GROUP, key, strict=True)), 'runs': len(group),
            'success_rate': sum(bool(r['success']) for r in group) / len(group),
            'attitude_error_max_deg_median': _percentile(attitude, 50),
            'attitude_error_max_deg_p95': _percentile(attitude, 95),
            'margin_min_deg_median': _percentile(margin, 50),
            'margin_min_deg_p5': _percentile(margin, 5),
            'stance_margin_min_deg_median': _percentile(stance, 50),
            'stance_margin_min_deg_p5': _percentile(stance, 5),
            'path_error_max_m_median': _percentile(path, 50),
            'path_error_max_m_p95': _percentile(path, 95),
            'tipped_over': sum(bool(r.get('tipped_over')) for r in ok),
            'failed': len(group) - len(ok)})
    return out


def format_table(cells: list[dict]) -> str:
    """The aggregate as a Markdown table (what the campaign prints and the README shows)."""
    header = ('mode', 'family', 'level', 'runs', 'success', 'att. err. med/p95 (deg)',
              'margin med/p5 (deg)', 'stance margin med/p5 (deg)', 'path err. med/p95 (cm)')
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    for c in cells:
        lines.append('| ' + ' | '.join((
            c['posture_mode'], c['family'], f'{c["level"]:g}', str(c['runs']),
            f'{100 * c["success_rate"]:.0f} %',
            f'{c["attitude_error_max_deg_median"]:.1f} / {c["attitude_error_max_deg_p95"]:.1f}',
            f'{c["margin_min_deg_median"]:.1f} / {c["margin_min_deg_p5"]:.1f}',
            f'{c["stance_margin_min_deg_median"]:.1f} / {c["stance_margin_min_deg_p5"]:.1f}',
            f'{100 * c["path_error_max_m_median"]:.1f} / '
            f'{100 * c["path_error_max_m_p95"]:.1f}')) + ' |')
    return '\n'.join(lines) + '\n'


def columns_of(rows: list[dict]) -> list[str]:
    """Every column of the rows, settings first, in first-seen order."""
    names = {}
    for row in rows:
        names.update(dict.fromkeys(row))
    return list(names)


def write_csv(rows: list[dict], path: Path, columns: list[str]) -> None:
    with open(path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.DictWriter(stream, columns, restval='')
        writer.writeheader()
        for row in rows:
            writer.writerow(row)


def write_parquet(rows: list[dict], path: Path, columns: list[str]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    data = {}
    for name in columns:
        values = [row.get(name) for row in rows]
        kinds = {type(v) for v in values if v is not None}
        if kinds <= {int, float} and float in kinds:
            values = [None if v is None else float(v) for v in values]
        elif len(kinds) > 1:
            values = [None if v is None else str(v) for v in values]
        data[name] = values
    pq.write_table(pa.table(data), path)


def plot_success(cells: list[dict], path: Path, title: str) -> Path:
    """Success rate against level, one panel per family, one line per posture mode."""
    families = sorted({c['family'] for c in cells})
    modes = sorted({c['posture_mode'] for c in cells})
    columns = min(3, len(families))
    rows = math.ceil(len(families) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 2.6 * rows),
                             sharex=True, sharey=True, squeeze=False)
    for ax, family in zip(axes.flat, families, strict=False):
        for mode in modes:
            points = sorted((c['level'], c['success_rate']) for c in cells
                            if c['family'] == family and c['posture_mode'] == mode)
            ax.plot(*zip(*points, strict=True), marker='o', label=mode)
        ax.set(title=family, ylim=(-0.05, 1.05))
        ax.grid(True, alpha=0.3)
    for ax in axes.flat[len(families):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel('level')
    for ax in axes[:, 0]:
        ax.set_ylabel('success rate')
    axes.flat[0].legend(fontsize='small')
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def plot_errors(rows: list[dict], path: Path, title: str) -> Path:
    """Distributions (box plots over all levels and seeds) of the max attitude error, the
    minimum force-angle margin and the path error, per family and posture mode."""
    ok = [r for r in rows if not r.get('error')]
    families = sorted({r['family'] for r in ok})
    modes = sorted({r['posture_mode'] for r in ok})
    figures = (('max attitude error (deg)', attitude_error),
               ('min force-angle margin (deg)',
                lambda r: r.get('stability_margin_min_deg', math.nan)),
               ('path error, max cross-track (cm)',
                lambda r: 100 * r.get('cross_track_max_m', math.nan)))
    fig, axes = plt.subplots(len(figures), 1, figsize=(7.5, 2.4 * len(figures)), sharex=True)
    width = 0.8 / max(1, len(modes))
    for ax, (label, value) in zip(axes, figures, strict=True):
        for m, mode in enumerate(modes):
            data = [[v for v in (value(r) for r in ok if r['family'] == f
                                 and r['posture_mode'] == mode) if math.isfinite(v)]
                    for f in families]
            positions = [k + (m - (len(modes) - 1) / 2) * width for k in range(len(families))]
            keep = [(p, d) for p, d in zip(positions, data, strict=True) if d]
            if keep:
                box = ax.boxplot([d for _, d in keep], positions=[p for p, _ in keep],
                                 widths=0.9 * width, patch_artist=True, manage_ticks=False)
                for patch in box['boxes']:
                    patch.set_facecolor(f'C{m}')
            ax.plot([], [], color=f'C{m}', lw=6, label=mode)
        ax.set_ylabel(label, fontsize='small')
        ax.grid(True, axis='y', alpha=0.3)
    axes[0].legend(fontsize='small', ncol=len(modes))
    axes[-1].set_xticks(range(len(families)), families)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
