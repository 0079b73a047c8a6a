# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The README stays true: its parameter tables, nodes and topics match the code."""

from pathlib import Path
import re

from quadfloat_ros.nodes import NODES
from quadfloat_ros.params.doc import BEGIN, END, parameter_tables

README = (Path(__file__).resolve().parent.parent / 'README.md').read_text()
NODE_DIR = Path(__file__).resolve().parent.parent / 'quadfloat_ros' / 'nodes'


def test_parameter_tables_are_current():
    start, stop = README.index(BEGIN), README.index(END) + len(END)
    assert README[start:stop] == parameter_tables(), (
        'README parameters are stale: paste the output of `quadfloat params`'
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
    for topic in topics:
        assert f'`{topic}`' in README, f'topic {topic} missing from the README'
