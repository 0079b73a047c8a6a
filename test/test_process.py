# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""run_nodes (ros/process.py), the one way a process runs its nodes: exit codes, tear-down."""

import pytest
from rclpy.node import Node
from rclpy.task import Future

from quadfloat_ros.errors import ExitCode
from quadfloat_ros.params import ConfigError
from quadfloat_ros.ros.process import run_nodes


class Finishing(Node):
    """A node finished at once with ``code`` (None: never); it records that it was closed."""

    def __init__(self, name: str, code: int | None, error: str | None = None) -> None:
        super().__init__(name)
        self.finished: Future = Future()
        if code is not None:
            self.finished.set_result(code)
        self.error: str | None = None
        self._error_at_close = error
        self.closed = False

    def close(self) -> None:
        self.closed = True
        self.error = self._error_at_close


class Plain(Node):
    """A node without a ``finished`` future; it records that it was closed."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.closed = False

    def close(self) -> None:
        self.closed = True


def _run(factories, **kwargs):
    lines: list[str] = []
    kwargs.setdefault('timeout_s', 30.0)  # a bounded wait, should a test go wrong
    code = run_nodes(factories, init_args=[], label='graph', log=lines.append, **kwargs)
    return code, lines


@pytest.mark.parametrize('add_as_built', [False, True])
def test_the_finishing_nodes_result_is_the_exit_code_and_every_node_is_closed(add_as_built):
    built: list[Node] = []

    def keep(node: Node) -> Node:
        built.append(node)
        return node

    code, lines = _run(
        [('plain', lambda: keep(Plain('plain'))), ('done', lambda: keep(Finishing('done', 7)))],
        add_as_built=add_as_built,
    )
    assert code == 7 and lines == []
    assert [n.closed for n in built] == [True, True]


def test_a_bad_parameter_names_the_node_exits_2_and_closes_the_ones_built():
    built: list[Finishing] = []

    def bad() -> Node:
        raise ConfigError('stop_at_s = -1: must be >= 0')

    code, lines = _run(
        [('first', lambda: built.append(Finishing('first', None)) or built[-1]), ('plant', bad)]
    )
    assert code == ExitCode.USAGE
    assert lines == ['plant: bad parameter: stop_at_s = -1: must be >= 0']
    assert built[0].closed


def test_a_failed_bring_up_and_an_error_at_close_are_failures():
    code, _ = _run([('done', lambda: Finishing('done', 0))], bring_up=lambda nodes: False)
    assert code == ExitCode.FAILURE
    code, _ = _run([('done', lambda: Finishing('done', 0, error='disk full'))])
    assert code == ExitCode.FAILURE


def test_nothing_finishing_within_the_timeout_is_a_failure_said_so():
    code, lines = _run([('waiting', lambda: Finishing('waiting', None))], timeout_s=0.2)
    assert code == ExitCode.FAILURE
    assert lines == ['graph did not finish within 0.2 s']


def test_an_error_while_building_stops_the_run_with_its_label():
    def broken() -> Node:
        raise RuntimeError('no such device')

    code, lines = _run([('bridge', broken)])
    assert code == ExitCode.FAILURE
    assert lines == ['graph stopped by an error: RuntimeError: no such device']
