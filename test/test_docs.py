"""One copy of every fact: README.md is the short form, docs/ the long one, and no long
block is written in both (docs/design.md, "Set-up, tests and CI").

Two checks, on whitespace-normalised text: no run of ``RUN`` consecutive non-trivial lines
of the README appears in a doc, and no README paragraph or table row longer than
``LONG`` characters appears in a doc (rewrapped or not). Trivial: blank lines, fences,
table header and separator lines, and the two set-up commands the README must show.
"""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted((ROOT / 'docs').glob('*.md'))
RUN = 6
LONG = 160
SETUP_COMMANDS = ('bash scripts/main.sh', 'bash scripts/test.sh')


def _normal(text: str) -> str:
    return ' '.join(text.split())


def _trivial(lines: list[str], k: int) -> bool:
    line = lines[k].strip()
    following = lines[k + 1].strip() if k + 1 < len(lines) else ''
    return (not line or line.startswith('```') or line.startswith(SETUP_COMMANDS)
            or re.fullmatch(r'\|?[\s:|-]+\|?', line) is not None              # separator
            or (line.startswith('|') and re.fullmatch(r'\|[\s:|-]+\|', following)))  # header


def _lines(text: str) -> list[str]:
    lines = text.splitlines()
    return [_normal(line) for k, line in enumerate(lines) if not _trivial(lines, k)]


def _paragraphs(text: str) -> list[str]:
    """Blocks between blank lines, and every table row on its own."""
    out, block = [], []
    lines = text.splitlines()
    for k, line in enumerate(lines + ['']):
        if k < len(lines) and not _trivial(lines, k) and not line.lstrip().startswith('|'):
            block.append(line)
            continue
        if block:
            out.append(_normal(' '.join(block)))
            block = []
        if k < len(lines) and line.lstrip().startswith('|') and not _trivial(lines, k):
            out.append(_normal(line))
    return out


def copied_blocks(readme: str, doc: str) -> list[str]:
    """What of ``readme`` is also written in ``doc``: runs of RUN lines, long paragraphs."""
    found = []
    doc_lines = _lines(doc)
    runs = {tuple(doc_lines[i:i + RUN]) for i in range(len(doc_lines) - RUN + 1)}
    ours = _lines(readme)
    for i in range(len(ours) - RUN + 1):
        if tuple(ours[i:i + RUN]) in runs:
            found.append('\n'.join(ours[i:i + RUN]))
    doc_text = _normal(doc)
    found += [p for p in _paragraphs(readme) if len(p) > LONG and p in doc_text]
    return found


@pytest.mark.parametrize('doc', DOCS, ids=lambda p: p.name)
def test_readme_copies_no_long_block_of_a_doc(doc):
    copies = copied_blocks((ROOT / 'README.md').read_text(), doc.read_text())
    assert not copies, f'README.md repeats docs/{doc.name}; link to it instead:\n' + \
        '\n---\n'.join(c[:300] for c in copies[:5])


def test_the_check_catches_a_copied_section_a_long_paragraph_and_a_table_row():
    nodes = (ROOT / 'docs' / 'nodes.md').read_text().splitlines()
    start = next(k for k, line in enumerate(nodes) if line.startswith('## Safety'))
    section = '\n'.join(nodes[start + 2:start + 2 + RUN + 2])
    assert copied_blocks(f'# readme\n\n{section}\n', '\n'.join(nodes))
    paragraph = 'word ' * (LONG // 5 + 5)
    rewrapped = '\n'.join(paragraph[i:i + 60] for i in range(0, len(paragraph), 60))
    assert copied_blocks(f'intro\n\n{rewrapped}\n\nend\n', f'# doc\n\n{paragraph}\n')
    row = '| `x` | ' + 'cell ' * 40 + '|'
    table = f'| a | b |\n|---|---|\n{row}\n'
    assert copied_blocks(table, f'| name | text |\n|---|---|\n{row}\n')
    # The two set-up commands and table headers are shared on purpose.
    fence = '```bash\n' + '\n'.join(f'{c}     # comment' for c in SETUP_COMMANDS) + '\n```\n'
    assert not copied_blocks(fence * 4, fence * 4)
    assert not copied_blocks('short line\n' * 10, 'other line\n' * 10)


CITED = re.compile(r'docs/([A-Za-z0-9_]+)\.md')


def cited_docs(root: Path) -> dict[str, list[str]]:
    """Each docs/<name>.md cited in the sources, configs, scripts and docs: where."""
    cited = {}
    for folder in ('src', 'test', 'bench', 'scripts', 'docs'):
        for path in sorted((root / folder).rglob('*')):
            if path.suffix not in ('.py', '.yaml', '.md', '.sh', '.xml') or not path.is_file():
                continue
            for name in CITED.findall(path.read_text(errors='replace')):
                cited.setdefault(name, []).append(str(path.relative_to(root)))
    for name in CITED.findall((root / 'README.md').read_text()):
        cited.setdefault(name, []).append('README.md')
    return cited


def test_every_cited_doc_exists():
    """The code cites the docs for its contract (a docstring's "docs/nodes.md, ..."): a
    renamed or merged doc must not leave a citation pointing nowhere (two pointed at a
    posture doc that never existed)."""
    missing = {name: where for name, where in cited_docs(ROOT).items()
               if not (ROOT / 'docs' / f'{name}.md').is_file()}
    assert not missing, missing
