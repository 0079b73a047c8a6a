#!/usr/bin/env python3
# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Snapshot what a user sees, to show a refactoring changed none of it.

``behaviour_snapshot.py take DIR`` writes into DIR: the ``--help`` of every command and
subcommand of ``quadfloat`` (found by walking the help texts, not by importing the
parser, so two revisions with differently built parsers compare), the ``--help`` of
every node (``quadfloat node NAME --help``), ``quadfloat params``, and, unless
``--no-paper``, ``quadfloat paper --single-process`` with a SHA-256 of every figure.
``behaviour_snapshot.py diff A B`` compares two snapshots and exits 1 on a difference.

Run each side with that revision's own ``quadfloat`` (``--quadfloat PATH``).
"""

from __future__ import annotations

import argparse
import difflib
import hashlib
import os
from pathlib import Path
import re
import subprocess
import sys

FIGURE_SUFFIXES = ('.png', '.svg', '.pdf')


def _run(cmd: list[str], cwd: Path | None = None, timeout: float = 120.0) -> str:
    done = subprocess.run(
        cmd,
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
        check=False,
        env={**os.environ, 'COLUMNS': '100'},
    )
    return f'exit {done.returncode}\n{done.stdout}{done.stderr}'


def _subcommands(help_text: str) -> list[str]:
    """The names in a help text's ``{a,b,c}`` choice list or its COMMAND table."""
    names: list[str] = []
    m = re.search(r'positional arguments:\n(.*?)(?:\n\n|\Z)', help_text, re.S)
    if not m:
        return names
    for line in m.group(1).splitlines():
        item = re.match(r'^    (\S[\w-]*)', line)
        if item and not line.startswith('     '):
            names.append(item.group(1))
    return names


def take(out: Path, quadfloat: str, paper: bool) -> None:
    out.mkdir(parents=True, exist_ok=True)
    todo: list[list[str]] = [[]]
    seen = 0
    while todo:
        path = todo.pop(0)
        text = _run([quadfloat, *path, '--help'])
        (out / ('help_' + ('_'.join(path) or 'quadfloat') + '.txt')).write_text(text)
        seen += 1
        if path[:1] == ['node']:
            continue
        todo.extend([*path, name] for name in _subcommands(text))
    node_help = (out / 'help_node.txt').read_text().partition('\nnodes:\n')[2]
    for name in re.findall(r'^  (\w+) ', node_help, re.M):
        (out / f'node_{name}.txt').write_text(_run([quadfloat, 'node', name, '--help']))
        seen += 1
    (out / 'params.md').write_text(_run([quadfloat, 'params']))
    print(f'{seen} help texts and quadfloat params in {out}')
    if not paper:
        return
    paper_dir = out / 'paper'
    log = _run([quadfloat, 'paper', '--out', str(paper_dir), '--single-process'], timeout=900)
    (out / 'paper.log').write_text(log)
    lines = []
    for f in sorted(paper_dir.rglob('*')):
        if f.suffix in FIGURE_SUFFIXES:
            lines.append(
                f'{hashlib.sha256(f.read_bytes()).hexdigest()}  {f.relative_to(paper_dir)}'
            )
    (out / 'figures.sha256').write_text('\n'.join(lines) + '\n')
    print(f'{len(lines)} figures hashed; paper {log.splitlines()[0]}')


def diff(a: Path, b: Path) -> int:
    names = sorted({f.name for f in a.glob('*.*')} | {f.name for f in b.glob('*.*')})
    bad = 0
    for name in names:
        if name == 'paper.log':
            continue  # wall times
        fa, fb = a / name, b / name
        if not (fa.exists() and fb.exists()):
            print(f'only in {"B" if fa.exists() is False else "A"}: {name}')
            bad += 1
            continue
        ta, tb = fa.read_text().splitlines(), fb.read_text().splitlines()
        if ta != tb:
            bad += 1
            sys.stdout.writelines(
                line + '\n'
                for line in difflib.unified_diff(
                    ta, tb, f'A/{name}', f'B/{name}', n=1, lineterm=''
                )
            )
    print(f'{len(names)} files compared, {bad} differ')
    return 1 if bad else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest='verb', required=True)
    t = sub.add_parser('take', help='write a snapshot')
    t.add_argument('out', type=Path)
    t.add_argument('--quadfloat', default='.venv/bin/quadfloat', help='the quadfloat executable')
    t.add_argument('--no-paper', action='store_true', help='help texts and params only')
    d = sub.add_parser('diff', help='compare two snapshots')
    d.add_argument('a', type=Path)
    d.add_argument('b', type=Path)
    args = ap.parse_args()
    if args.verb == 'take':
        take(args.out, str(Path(args.quadfloat).absolute()), not args.no_paper)
        return 0
    return diff(args.a, args.b)


if __name__ == '__main__':
    raise SystemExit(main())
