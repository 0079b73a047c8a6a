# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Raw messages taken in batches, in arrival order, by a private node of one's own.

The recorder's way of receiving: :class:`RawTaker` spins a ``<name>_io`` node on its own
``SingleThreadedExecutor`` (public rclpy API), takes each subscription's backlog at once,
and returns batches sorted by receive time (ties by each subscription's ``order``).
"""

from __future__ import annotations

from collections.abc import Callable
import functools
from typing import Any, Protocol

from rclpy.context import Context
from rclpy.exceptions import InvalidHandle
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.subscription import MessageInfo, Subscription

__all__ = ['RawTaker', 'Taken']


class _Entry(Protocol):
    order: int
    sub: Subscription[Any] | None


#: One message taken: ``(receive time ns, order, entry, CDR bytes, message info)``.
Taken = tuple[int, int, Any, bytes, MessageInfo]


class RawTaker:
    """A private node, its executor, and the messages its subscriptions took."""

    def __init__(self, name: str, namespace: str, context: Context) -> None:
        """Create the node (no parameter services, no rosout) and its executor."""
        self.node = Node(
            name,
            namespace=namespace,
            context=context,
            use_global_arguments=False,
            start_parameter_services=False,
            enable_rosout=False,
        )
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self.node)
        self._batch: list[Taken] = []

    def callback(self, entry: _Entry) -> Callable[[bytes, MessageInfo], None]:
        """The callback of ``entry``'s raw subscription (``entry.sub``, set once created)."""
        return functools.partial(self._taken, entry)

    def _taken(self, entry: _Entry, data: bytes, info: MessageInfo) -> None:
        while True:
            received = int(info.get('received_timestamp') or 0)
            self._batch.append((received, entry.order, entry, data, info))
            if entry.sub is None:
                return
            try:
                with entry.sub.handle:
                    taken = entry.sub.handle.take_message(entry.sub.msg_type, True)
            except InvalidHandle:
                return  # re-created meanwhile
            if taken is None:
                return
            data, info = taken

    def take(self, wait_s: float) -> list[Taken]:
        """Wait up to ``wait_s`` for messages; return every one ready, in arrival order."""
        self._executor.spin_once(timeout_sec=wait_s)
        while self._batch:  # until a look at every subscription finds nothing more
            n = len(self._batch)
            self._executor.spin_once(timeout_sec=0)
            if len(self._batch) == n:
                break
        batch, self._batch = self._batch, []
        batch.sort(key=lambda item: (item[0], item[1]))
        return batch

    def close(self) -> None:
        """Stop the executor and destroy the node; never raises."""
        try:
            self._executor.shutdown()
            self.node.destroy_node()
        except Exception:
            pass
