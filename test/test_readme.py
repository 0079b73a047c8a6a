# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The README and docs/ stay true: parameters, nodes, topics, commands and links match."""

from pathlib import Path
import re
import subprocess
import sys

import pytest

from quadfloat_ros.nodes import NODES
from quadfloat_ros.params.doc import BEGIN, END, PAGE, parameter_tables

ROOT = Path(__file__).resolve().parent.parent
README_PATH = ROOT / 'README.md'
README = README_PATH.read_text()
NODE_DIR = ROOT / 'quadfloat_ros' / 'nodes'
QUADFLOAT = Path(sys.executable).with_name('quadfloat')
#: The front door stays short: what it is, the commands, the graph, the topics, links.
README_MAX_LINES = 320
#: Every page a link of the README or of docs/ may point into.
PAGES = [
    README_PATH,
    *sorted((ROOT / 'docs').glob('*.md')),
    *sorted((ROOT / 'firmware').rglob('*.md')),
]
LINK = re.compile(r'\]\(([^)\s]+)\)')


def _anchor(heading: str) -> str:
    """Return GitHub's anchor of a markdown heading (lower case, punctuation dropped)."""
    text = heading.strip().lower()
    text = re.sub(r'[^\w\- ]', '', text)
    return text.replace(' ', '-')


def _anchors(page: Path) -> set[str]:
    text = re.sub(r'^```.*?^```', '', page.read_text(), flags=re.S | re.M)
    return {_anchor(m) for m in re.findall(r'^#+ (.*)$', text, flags=re.M)}


def _local_links(page: Path) -> list[tuple[Path, str]]:
    """Return every link of a page to a file of this repository, with its anchor."""
    links = []
    for target in LINK.findall(page.read_text()):
        if re.match(r'[a-z]+:', target):
            continue
        path, _, anchor = target.partition('#')
        links.append(((page.parent / path).resolve() if path else page, anchor))
    return links


def test_parameter_reference_is_current():
    text = PAGE.read_text()
    assert text.count(BEGIN) == 1 and text.count(END) == 1, f'{PAGE.name}: markers once each'
    start, stop = text.index(BEGIN), text.index(END) + len(END)
    assert text[start:stop] == parameter_tables(), (
        'docs/parameters.md is stale: run `.venv/bin/python -m quadfloat_ros.params.doc`'
    )


def test_the_readme_links_the_parameter_reference_instead_of_holding_it():
    assert BEGIN not in README and END not in README
    assert '(docs/parameters.md)' in README


def test_readme_is_a_front_door():
    lines = len(README.splitlines())
    assert lines < README_MAX_LINES, f'README.md has {lines} lines: move detail to docs/'


def test_every_docs_page_is_linked_from_the_readme():
    linked = {path for path, _ in _local_links(README_PATH)}
    for page in sorted((ROOT / 'docs').glob('*.md')):
        assert page in linked, f'{page.name} is not linked from the README'


@pytest.mark.parametrize('page', PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_link_resolves(page):
    for path, anchor in _local_links(page):
        assert path.exists(), f'{page.relative_to(ROOT)}: {path} does not exist'
        if anchor and path.suffix == '.md':
            assert anchor in _anchors(path), (
                f'{page.relative_to(ROOT)}: no heading #{anchor} in {path.relative_to(ROOT)}'
            )


def test_every_node_is_documented():
    for name in NODES:
        assert f'| `{name}` |' in README, f'node {name} missing from the README'


def test_every_topic_in_the_code_is_documented():
    topics = set()
    for source in NODE_DIR.glob('*.py'):
        topics |= set(
            re.findall(
                r"create_(?:lifecycle_publisher|publisher|subscription)\(\s*\w+,\s*'([^']+)'",
                source.read_text(),
            )
        )
    assert topics, 'no topics found: the pattern no longer matches the nodes'
    table = README[README.index('| topic |') :]
    for topic in topics:
        assert f'`{topic}`' in table, f'topic {topic} missing from the README topic table'


def _readme_commands() -> dict[str, set[str]]:
    """Return each ``quadfloat`` verb of the README's shell blocks with the flags it uses."""
    verbs: dict[str, set[str]] = {}
    for block in re.findall(r'^```sh\n(.*?)^```', README, flags=re.S | re.M):
        for line in block.splitlines():
            line = line.split('#', 1)[0]
            match = re.search(r'quadfloat ([a-z][\w-]*)(.*)', line)
            if match:
                verb, rest = match.groups()
                words = rest.split()
                if verb in ('bag', 'teensy') and words and not words[0].startswith('-'):
                    verb = f'{verb} {words[0]}'
                verbs.setdefault(verb, set()).update(re.findall(r'(?<!\S)(--?[a-z][\w-]*)', rest))
    return verbs


def test_the_readme_commands_exist_with_their_flags():
    verbs = _readme_commands()
    assert {'sim', 'bag play', 'bag record'} <= set(verbs), verbs
    for verb, flags in sorted(verbs.items()):
        out = subprocess.run(
            [str(QUADFLOAT), *verb.split(), '--help'],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        assert out.returncode == 0, f'quadfloat {verb} --help: {out.stderr}'
        for flag in flags:
            assert re.search(rf'(?<![\w-]){re.escape(flag)}(?![\w-])', out.stdout), (
                f'README: quadfloat {verb} has no {flag}'
            )
