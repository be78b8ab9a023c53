"""Markdown parameter tables generated from the node specs (hylos_common.parameter_spec).

A document asks for a table with a pair of marker comments naming the package and node::

    <!-- parameters:hylos_posture/state_estimator -->
    (generated: every line in between is rewritten)
    <!-- /parameters -->

``python -m hylos_common.parameter_docs docs/parameters.md`` rewrites the tables in place;
with ``--check`` it changes nothing and exits 1 when a document is out of date (a test
runs the check, so the docs cannot drift from the specs).
"""

import argparse
import re
import sys
from pathlib import Path

from hylos_common.parameter_spec import ParameterField, ParameterSpec, load_spec

BLOCK = re.compile(r'(<!-- parameters:(?P<package>\w+)/(?P<node>\w+) -->\n)(?P<body>.*?)'
                   r'(<!-- /parameters -->)', re.DOTALL)


def _value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return f'`{value}`' if value else "`''`"
    if isinstance(value, list):
        return '[' + ', '.join(_value(v) for v in value) + ']'
    return f'{value:g}' if isinstance(value, float) else str(value)


def _row(field: ParameterField) -> str:
    notes = [field.constraints()] if field.validation else []
    if field.read_only:
        notes.append('read-only')
    cells = (f'`{field.name}`', field.type, _value(field.default), '; '.join(notes),
             field.description)
    return '| ' + ' | '.join(cell.replace('|', '\\|') for cell in cells) + ' |'


def table(spec: ParameterSpec) -> str:
    lines = ['| name | type | default | constraints | description |', '|---|---|---|---|---|']
    return '\n'.join(lines + [_row(field) for field in spec.fields]) + '\n'


def render(text: str) -> str:
    """``text`` with every marked table regenerated from its package's spec."""
    return BLOCK.sub(lambda m: m.group(1) + table(load_spec(m['package'], m['node']))
                     + m.group(5), text)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('documents', nargs='+', type=Path)
    parser.add_argument('--check', action='store_true',
                        help='change nothing; exit 1 if a document is out of date')
    args = parser.parse_args(argv)
    stale = []
    for path in args.documents:
        text = path.read_text(encoding='utf-8')
        fresh = render(text)
        if fresh != text:
            stale.append(str(path))
            if not args.check:
                path.write_text(fresh, encoding='utf-8')
    if args.check and stale:
        print('parameter tables out of date (run python -m hylos_common.parameter_docs '
              f'{" ".join(stale)}): {", ".join(stale)}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
