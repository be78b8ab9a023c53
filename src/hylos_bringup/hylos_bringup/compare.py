"""``compare``: a table of the figures of several runs, next to the paper's (sec. 4.5).

Each argument is a run folder (``results/<scenario>/<time>/``) or a scenario folder
(``results/<scenario>/``, its latest run is taken) holding a ``summary.json``.
"""

import argparse
import json
import sys
from pathlib import Path

# The paper's sec. 4.5 (Fig. 16): on the asymmetric terrain at 0.08 m/s, posture control
# keeps the maximum pitch and roll errors at 3 and 4 deg; pure rolling tips over sideways.
PAPER = {
    'asymmetric': {'roll_error_max_deg': 4.0, 'pitch_error_max_deg': 3.0,
                   'tipped_over': False},
    'asymmetric_rolling': {'tipped_over': True},
}

ROWS = (
    ('roll_error_max_deg', 'max roll error (deg)'),
    ('roll_error_rms_deg', 'RMS roll error (deg)'),
    ('pitch_error_max_deg', 'max pitch error (deg)'),
    ('pitch_error_rms_deg', 'RMS pitch error (deg)'),
    ('tipped_over', 'tipped over'),
    ('stability_margin_min_deg', 'min stability margin (deg)'),
    ('load_max_deviation', 'max load deviation from mean'),
    ('lift_off_max_s', 'longest wheel lift-off (s)'),
    ('wheel_slip_rms_mps', 'RMS wheel slip (m/s)'),
    ('cross_track_max_m', 'max cross-track error (m)'),
    ('cross_track_rms_m', 'RMS cross-track error (m)'),
    ('final_position_error_m', 'final position error (m)'),
    ('odometry_drift_m', 'odometry drift (m)'),
    ('real_time_factor', 'real-time factor'),
)


def find_summary(folder: str | Path) -> Path:
    """The summary.json of a run folder, or of the latest run in a scenario folder."""
    folder = Path(folder)
    if (folder / 'summary.json').is_file():
        return folder / 'summary.json'
    runs = sorted(p for p in folder.glob('*/summary.json')) if folder.is_dir() else []
    if not runs:
        raise FileNotFoundError(f'no summary.json in {folder} or its run folders')
    return runs[-1]


def _format(value) -> str:
    if value is None:
        return '-'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float):
        return f'{value:.3g}' if abs(value) < 1000 else f'{value:.0f}'
    return str(value)


def comparison_table(summaries: list[dict]) -> str:
    """Plain-text table: one row per figure, one column per run, then the paper's values
    for the runs whose scenario the paper reports."""
    headers = ['figure'] + [f'{s["scenario"]} ({s.get("posture_mode", "?")})' for s in summaries]
    papers = [s['scenario'] for s in summaries if s['scenario'] in PAPER]
    headers += [f'paper: {name}' for name in papers]
    rows = []
    for key, label in ROWS:
        row = [label] + [_format(s.get(key)) for s in summaries]
        row += [_format(PAPER[name].get(key)) for name in papers]
        rows.append(row)
    widths = [max(len(r[k]) for r in [headers, *rows]) for k in range(len(headers))]
    line = '  '.join('-' * w for w in widths)
    text = ['  '.join(h.ljust(w) for h, w in zip(headers, widths, strict=True)), line]
    text += ['  '.join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    return '\n'.join(text)


def verdicts(summaries: list[dict]) -> list[str]:
    """One line per run the paper reports: does this run reproduce (or beat) it?"""
    lines = []
    for s in summaries:
        paper = PAPER.get(s['scenario'])
        if paper is None:
            continue
        if 'roll_error_max_deg' in paper:
            ok = (s['roll_error_max_deg'] <= paper['roll_error_max_deg']
                  and s['pitch_error_max_deg'] <= paper['pitch_error_max_deg']
                  and not s['tipped_over'])
            lines.append(f'{s["scenario"]}: max roll/pitch error {s["roll_error_max_deg"]:.2f}/'
                         f'{s["pitch_error_max_deg"]:.2f} deg against the paper\'s 4/3 deg, '
                         f'{"no tip-over" if not s["tipped_over"] else "TIPPED OVER"}: '
                         f'{"reproduced" if ok else "NOT reproduced"}')
        else:
            ok = s['tipped_over'] or s['roll_abs_max_deg'] > 25.0
            lines.append(f'{s["scenario"]}: max |roll| {s["roll_abs_max_deg"]:.1f} deg, '
                         f'{"tipped over" if s["tipped_over"] else "did not tip over"} '
                         f'(the paper: lateral tip-over): '
                         f'{"reproduced" if ok else "NOT reproduced"}')
    return lines


def side_by_side(folders: list[Path], output: Path) -> Path:
    """The runs' still.png (``run_scenario --video``) in one row, each titled with its
    scenario, as a small PNG (the README's picture)."""
    from PIL import Image, ImageDraw
    stills = [Image.open(find_summary(f).parent / 'still.png').convert('RGB')
              for f in folders]
    width, height = sum(s.width for s in stills), max(s.height for s in stills)
    row = Image.new('RGB', (width, height), 'white')
    x = 0
    for folder, still in zip(folders, stills, strict=True):
        row.paste(still, (x, 0))
        name = find_summary(folder).parent.parent.name
        ImageDraw.Draw(row).text((x + 8, 6), name, fill=(20, 20, 20))
        x += still.width
    output.parent.mkdir(parents=True, exist_ok=True)
    row.quantize(colors=128).save(output, optimize=True)
    return output


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog='compare', description='Compare the summaries of scenario runs with the paper.')
    parser.add_argument('folders', nargs='+',
                        help='run folders (results/<scenario>/<time>) or scenario folders')
    parser.add_argument('--stills', metavar='PNG',
                        help="also write the runs' still.png side by side to this file")
    args = parser.parse_args(argv)
    try:
        summaries = [json.loads(find_summary(f).read_text()) for f in args.folders]
        if args.stills:
            print(f'stills: {side_by_side([Path(f) for f in args.folders], Path(args.stills))}')
    except (FileNotFoundError, json.JSONDecodeError) as error:
        print(f'compare: error: {error}', file=sys.stderr)
        return 1
    print(comparison_table(summaries))
    for line in verdicts(summaries):
        print(line)
    return 0


if __name__ == '__main__':
    sys.exit(main())
