#!/usr/bin/env python3
# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Count what makes the package hard for a newcomer to read (before/after a tidy-up).

Prints, for ``quadfloat_ros/`` at the working tree: imports of ``_private`` names across
modules, module docstring lengths, error classes, empty ``__init__`` faces, imports
inside functions and literal exit codes in ``cli/``, the longest node ``__init__``, the
lines of ``nodes/`` that never mention rclpy, and the README's length.  ``--json`` for
a machine-readable line.
"""

from __future__ import annotations

import argparse
import ast
import json
from pathlib import Path
import statistics

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / 'quadfloat_ros'
ERROR_BASES = {'Exception', 'ValueError', 'RuntimeError', 'KeyError', 'TypeError', 'OSError'}


def _modules() -> list[Path]:
    return sorted(p for p in PKG.rglob('*.py') if '__pycache__' not in p.parts)


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix('')
    parts = list(rel.parts)
    if parts[-1] == '__init__':
        parts.pop()
    return '.'.join(parts)


def _resolve(module: str | None, level: int, here: Path) -> str:
    if level == 0:
        return module or ''
    base = _module_name(here).split('.')
    if here.name != '__init__.py':
        base = base[:-1]
    base = base[: len(base) - (level - 1)]
    return '.'.join([*base, module] if module else base)


def count() -> dict[str, object]:
    private_imports = 0
    docstring_lines: list[int] = []
    errors: list[tuple[str, str, str]] = []
    empty_inits = 0
    inits = 0
    for path in _modules():
        tree = ast.parse(path.read_text())
        doc = ast.get_docstring(tree, clean=False)
        if path.name == '__init__.py':
            inits += 1
            body = [n for n in tree.body if not isinstance(n, ast.Expr)]
            if not body:
                empty_inits += 1
        elif doc is not None:
            docstring_lines.append(len(doc.strip().splitlines()))
        here = _module_name(path)
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                target = _resolve(node.module, node.level, path)
                if target != here and target.startswith('quadfloat_ros'):
                    private_imports += sum(
                        1
                        for a in node.names
                        if a.name.startswith('_') and not a.name.startswith('__')
                    )
            elif isinstance(node, ast.ClassDef):
                bases = {
                    b.id if isinstance(b, ast.Name) else getattr(b, 'attr', '') for b in node.bases
                }
                if bases & ERROR_BASES or node.name.endswith(('Error', 'Exception')):
                    errors.append((node.name, str(path.relative_to(PKG)), ','.join(sorted(bases))))
    cli_main = PKG / 'cli' / 'main.py'
    inner_imports = 0
    if cli_main.exists():
        for fn in ast.walk(ast.parse(cli_main.read_text())):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                inner_imports += sum(
                    isinstance(n, (ast.Import, ast.ImportFrom)) for n in ast.walk(fn)
                )
    exit_two = 0
    for path in (PKG / 'cli').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.Return)
                and isinstance(node.value, ast.Constant)
                and node.value.value == 2
            ):
                exit_two += 1
            if (
                isinstance(node, ast.Call)
                and getattr(node.func, 'attr', getattr(node.func, 'id', ''))
                in {'exit', 'SystemExit'}
                and node.args
                and isinstance(node.args[0], ast.Constant)
                and node.args[0].value == 2
            ):
                exit_two += 1
    node_inits: dict[str, int] = {}
    no_rclpy_lines = 0
    for path in sorted((PKG / 'nodes').glob('*.py')):
        text = path.read_text()
        tree = ast.parse(text)
        if 'rclpy' not in text:
            no_rclpy_lines += len(text.splitlines())
        for cls in (n for n in tree.body if isinstance(n, ast.ClassDef)):
            for fn in cls.body:
                if isinstance(fn, ast.FunctionDef) and fn.name == '__init__':
                    node_inits[f'{path.stem}.{cls.name}'] = (
                        (fn.end_lineno or fn.lineno) - fn.lineno + 1
                    )
    names = [e[0] for e in errors]
    readme = ROOT / 'README.md'
    return {
        'private_imports_across_modules': private_imports,
        'module_docstring_median_lines': statistics.median(docstring_lines)
        if docstring_lines
        else 0,
        'module_docstrings_20_plus': sum(n >= 20 for n in docstring_lines),
        'module_docstrings_40_plus': sum(n >= 40 for n in docstring_lines),
        'modules_with_docstring': len(docstring_lines),
        'error_classes': len(errors),
        'error_files': len({e[1] for e in errors}),
        'error_classes_straight_valueerror': sum(e[2] == 'ValueError' for e in errors),
        'error_names_twice': sorted({n for n in names if names.count(n) > 1}),
        'inits_empty_or_docstring_only': f'{empty_inits} of {inits}',
        'cli_main_imports_inside_functions': inner_imports,
        'cli_literal_exit_2': exit_two,
        'node_init_lines_top4': dict(sorted(node_inits.items(), key=lambda kv: -kv[1])[:4]),
        'nodes_lines_without_rclpy': no_rclpy_lines,
        'readme_lines': len(readme.read_text().splitlines()) if readme.exists() else 0,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--json', action='store_true', help='one JSON line')
    args = ap.parse_args()
    counts = count()
    if args.json:
        print(json.dumps(counts))
    else:
        for key, value in counts.items():
            print(f'{key:40s} {value}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
