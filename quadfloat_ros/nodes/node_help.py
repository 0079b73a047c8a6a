# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The help text of the node executables, in plain text for a terminal.

:func:`node_help` is the ``--help`` of every node executable: usage, then the topics and
parameters that :func:`~quadfloat_ros.nodes.interface.describe_node` reads from the
node's code.  :func:`node_list` is ``quadfloat node --help``: one line per node, from
the modules' docstrings, without importing them (no rclpy for ``--help``).
"""

from __future__ import annotations

import ast
from collections.abc import Mapping
import importlib.util
import re
import textwrap
import tokenize

from quadfloat_ros.nodes.interface import describe_node, node_class

__all__ = ['node_help', 'node_list', 'plain_text']

#: Width of the help text.
WIDTH = 99


# ----------------------------------------------------------------------------- text
_ROLES = re.compile(r':[a-z]+:`~?([^`]+)`')


def plain_text(rst: str) -> str:
    """Return reStructuredText inline markup as plain text.

    ``:class:`~a.b.C``` becomes ``C``, ``:func:`f``` ``f``, double and single
    backticks go.

    :param rst: a docstring line.
    :return: the text a terminal should show.
    """

    def role(m: re.Match[str]) -> str:
        target = m.group(1)
        return target.rsplit('.', 1)[-1] if m.group(0).count('~') else target

    text = _ROLES.sub(role, rst)
    return text.replace('``', '').replace('`', '')


# ----------------------------------------------------------------------------- help
def _wrapped(head: str, text: str, indent: int = 6) -> list[str]:
    return textwrap.wrap(
        f'{head}{text}', WIDTH, subsequent_indent=' ' * indent, break_on_hyphens=False
    ) or [head]


def node_help(name: str, summary: str = '') -> str:
    """Return the ``--help`` text of a node executable: usage, topics, parameters.

    :param name: the executable name (a key of :data:`quadfloat_ros.nodes.NODES`).
    :param summary: its one line (default: the module docstring's first line).
    :return: plain text (no final newline).
    """
    usage_line = f'usage: {name} [--ros-args --params-file FILE -p NAME:=VALUE -r __ns:=/NS ...]'
    try:
        info = describe_node(name, node_class(name), summary)
    except (OSError, TypeError, LookupError, SyntaxError) as exc:
        # An install without sources (.pyc only): the summary at least.
        return '\n'.join(
            [
                usage_line,
                '',
                plain_text(summary),
                '',
                f'(topics and parameters: the source of {name} is not readable here: {exc})',
            ]
        )
    lines = [
        usage_line,
        '',
        *_wrapped('', plain_text(info.summary), 0),
        '',
        'Topics (relative names follow the namespace, -r __ns:=/NS):',
    ]
    width = max([len(t.name or '') for t in info.topics] + [10])
    for t in info.topics:
        if t.name is None:
            lines.append(f'  {t.direction:<10}  (topics chosen at run time, see the parameters)')
            continue
        note = '  (in some configurations)' if t.conditional else ''
        lines.append(f'  {t.direction:<10}  {t.name:<{width}}  {t.msg_type or "any type"}{note}')
    lines += [
        '',
        "Parameters (defaults: the package's config/quadfloat.yaml; override with "
        '-p or --params-file):',
    ]
    for p in info.parameters:
        rules = [r for r in (p.range, 'changeable at run time' if p.run_time else '') if r]
        if p.default is None:
            head = f'  {p.name}' + (f' [{p.unit}]' if p.unit else '')
            rules.insert(0, 'required')
        else:
            head = f'  {p.name} = {p.default}' + (f' {p.unit}' if p.unit else '')
        head += f' ({", ".join(rules)})' if rules else ''
        lines += _wrapped(head + (': ' if p.meaning else ''), plain_text(p.meaning))
    return '\n'.join(lines)


def _docstring_summary(module: str) -> str:
    """First line of a module's docstring, read from its first string token only."""
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None:
        return ''
    with open(spec.origin, encoding='utf-8') as f:
        for token in tokenize.generate_tokens(f.readline):
            if token.type == tokenize.STRING:
                doc = str(ast.literal_eval(token.string)).strip()
                return doc.splitlines()[0] if doc else ''
            if token.type not in (
                tokenize.COMMENT,
                tokenize.NL,
                tokenize.NEWLINE,
                tokenize.ENCODING,
            ):
                return ''
    return ''


def node_list(nodes: Mapping[str, tuple[str, str]]) -> str:
    """Return one line per node executable: its name and what it does.

    Read from the modules' docstrings without importing them (no rclpy for ``--help``).

    :param nodes: :data:`quadfloat_ros.nodes.NODES`.
    :return: plain text lines.
    """
    width = max(len(n) for n in nodes)
    lines = []
    for name, (module, _) in nodes.items():
        summary = plain_text(_docstring_summary(module))
        if summary.startswith(f'{name}:'):
            summary = summary[len(name) + 1 :].strip()
        lines += _wrapped(f'  {name:<{width}}  ', summary, width + 4)
    return '\n'.join(lines)
