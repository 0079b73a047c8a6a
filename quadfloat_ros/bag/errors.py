# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Exceptions and warnings of the bag layer.

Ours: ``mcap``, ``rosbags`` and ``sqlite3`` raise their own exceptions, none naming the
bag or saying what to do.  Every failure here is a :class:`BagError` (a ``ValueError``)
with a one-line message naming the bag; the library's exception is its ``__cause__``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from quadfloat_ros.errors import QuadfloatError


def repair_hint(path: str | Path) -> str:
    return f'run `quadfloat bag repair {path}` to rebuild it in place'


class BagError(QuadfloatError, ValueError):
    """Any failure of the bag layer; ``path`` is the bag concerned (or ``None``), keyword
    details (``topic``, ``msgtype``, ``topics``) become attributes."""

    def __init__(self, message: str, *, path: str | Path | None = None, **details: Any) -> None:
        super().__init__(message)
        self.path: Path | None = Path(path) if path is not None else None
        self.__dict__.update(details)


class BagNotFoundError(BagError):
    """The path given does not exist."""


class NotABagError(BagError):
    """The path exists but holds no rosbag2 bag (random bytes, an empty directory...)."""


class ForeignBagError(BagError):
    """A ROS 1 bag, an unknown storage plugin or a newer metadata version."""


class CorruptBagError(BagError):
    """The bag is damaged beyond what can be read or repaired automatically."""


class UnknownMessageTypeError(BagError):
    """A message type (``msgtype``, on ``topic``) neither the typestore nor the bag defines."""

    topic: str | None = None
    msgtype: str = ''


class MissingTopicError(BagError):
    """Topics were requested (``topics``) that the bag does not contain."""

    topics: tuple[str, ...] = ()


class BagExistsError(BagError):
    """The output path exists already; bags are never overwritten."""


class BagPathError(BagError):
    """The output path cannot be created or written (permissions, a file in the way)."""


class InsufficientSpaceError(BagError):
    """Too little free disk space to start, or to go on, recording."""


class BagWriteError(BagError):
    """Writing to the bag failed (disk full, file too large, I/O error)."""


class BagArgumentError(BagError):
    """An argument is invalid (storage, compression, QoS text, topic, timestamp...)."""


class BagWarning(UserWarning):
    """Base class of the warnings of the bag layer."""


class ForeignBagWarning(BagWarning):
    """The bag comes from another ROS distribution or tool; it is read anyway."""


class IncompleteBagWarning(BagWarning):
    """The bag was not closed properly (crash, full disk); its intact part is read."""
