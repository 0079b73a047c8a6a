# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""A small client of the Foxglove WebSocket protocol, for the tests and the bench.

What the Foxglove app does first, with ``websockets``: connect, read ``serverInfo`` and
``advertise``, subscribe, split ``messageData`` frames, and decode the scene with the
protobuf schema the server sent (:func:`protobuf_class`).  Not part of the view itself.
"""

from __future__ import annotations

import base64
from dataclasses import dataclass
import json
import struct
import time
from typing import Any

from quadfloat_ros.view.channels import SUBPROTOCOL

__all__ = ['Message', 'FoxgloveClient', 'protobuf_class']

_MESSAGE_DATA = 1
_HEADER = struct.Struct('<BIQ')


@dataclass(frozen=True)
class Message:
    """One ``messageData`` frame: its channel's topic, log time (ns) and payload."""

    topic: str
    log_time_ns: int
    data: bytes


def protobuf_class(channel: dict[str, Any]) -> Any:
    """The protobuf message class of an advertised protobuf channel."""
    from google.protobuf import (  # type: ignore[import-untyped]
        descriptor_pb2,
        descriptor_pool,
        message_factory,
    )

    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel['schema']))
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel['schemaName']))


class FoxgloveClient:
    """A connection to a view; see the module docstring.

    :param url: e.g. ``ws://127.0.0.1:8765``.
    :param timeout_s: how long to keep trying to connect (the server may be starting).
    :raises TimeoutError: no connection within ``timeout_s``.
    """

    def __init__(self, url: str, timeout_s: float = 30.0) -> None:
        from websockets.sync.client import connect
        from websockets.typing import Subprotocol

        deadline = time.monotonic() + timeout_s
        while True:
            try:
                self.ws = connect(
                    url,
                    subprotocols=[Subprotocol(SUBPROTOCOL)],
                    open_timeout=2.0,
                    legacy=True,  # a connection object kept open, closed by close()
                )
                break
            except (OSError, TimeoutError):
                if time.monotonic() > deadline:
                    raise TimeoutError(
                        f'no Foxglove server at {url} within {timeout_s} s'
                    ) from None
                time.sleep(0.1)
        self.subprotocol = self.ws.subprotocol
        self.server_info: dict[str, Any] | None = None
        #: Advertised channels by id.
        self.channels: dict[int, dict[str, Any]] = {}
        self._subscribed: dict[int, int] = {}  # subscription id -> channel id
        self.status: list[dict[str, Any]] = []
        #: The server closed the connection.
        self.closed = False

    def topics(self) -> dict[str, dict[str, Any]]:
        """The advertised channels by topic."""
        return {c['topic']: c for c in self.channels.values()}

    def poll(self, timeout_s: float = 0.2) -> Message | None:
        """Read one frame (JSON ones update the state); return it if it is message data."""
        from websockets.exceptions import ConnectionClosed

        if self.closed:
            return None
        try:
            frame = self.ws.recv(timeout=timeout_s)
        except TimeoutError:
            return None
        except ConnectionClosed:
            self.closed = True  # the server stopped (the graph ended)
            return None
        if isinstance(frame, str):
            doc = json.loads(frame)
            op = doc.get('op')
            if op == 'serverInfo':
                self.server_info = doc
            elif op == 'advertise':
                for c in doc['channels']:
                    self.channels[int(c['id'])] = c
            elif op == 'unadvertise':
                for i in doc['channelIds']:
                    self.channels.pop(int(i), None)
            elif op == 'status':
                self.status.append(doc)
            return None
        if not frame or frame[0] != _MESSAGE_DATA:
            return None
        _, sub, log_time = _HEADER.unpack_from(frame)
        channel = self.channels.get(self._subscribed.get(sub, -1))
        if channel is None:
            return None
        return Message(channel['topic'], log_time, bytes(frame[_HEADER.size :]))

    def wait_for_topics(self, topics: list[str], timeout_s: float = 30.0) -> None:
        """Read until every topic in ``topics`` is advertised.

        :raises TimeoutError: some are still missing at the deadline (named).
        """
        deadline = time.monotonic() + timeout_s
        while not set(topics) <= set(self.topics()):
            if time.monotonic() > deadline or self.closed:
                missing = sorted(set(topics) - set(self.topics()))
                raise TimeoutError(f'not advertised within {timeout_s} s: {missing}')
            self.poll()

    def subscribe(self, topics: list[str] | None = None) -> None:
        """Subscribe the advertised channels of ``topics`` (None: every one)."""
        subs = []
        for cid, c in self.channels.items():
            if (topics is None or c['topic'] in topics) and cid not in self._subscribed.values():
                self._subscribed[cid] = cid
                subs.append({'id': cid, 'channelId': cid})
        if subs:
            self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))

    def close(self) -> None:
        """Close the connection."""
        self.ws.close()
