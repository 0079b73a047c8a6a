# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Bag I/O of the stack: crash-safe rosbag2 writing, checked reading, repair (no rclpy)."""

from .errors import (
    BagArgumentError,
    BagError,
    BagExistsError,
    BagNotFoundError,
    BagPathError,
    BagWarning,
    BagWriteError,
    CorruptBagError,
    ForeignBagError,
    ForeignBagWarning,
    IncompleteBagWarning,
    InsufficientSpaceError,
    MissingTopicError,
    NotABagError,
    UnknownMessageTypeError,
)
from .metadata import check_compression, kilted_typestore, make_qos_yaml
from .reader import BagMessage, BagReader, TopicInfo, open_bag
from .repair import RepairReport, repair_bag
from .writer import DEFAULT_MIN_FREE_BYTES, BagSummary, BagWriter

__all__ = [
    'BagWriter',
    'BagSummary',
    'DEFAULT_MIN_FREE_BYTES',
    'open_bag',
    'BagReader',
    'BagMessage',
    'TopicInfo',
    'repair_bag',
    'RepairReport',
    'check_compression',
    'kilted_typestore',
    'make_qos_yaml',
    'BagError',
    'BagArgumentError',
    'BagExistsError',
    'BagNotFoundError',
    'BagPathError',
    'BagWriteError',
    'CorruptBagError',
    'ForeignBagError',
    'InsufficientSpaceError',
    'MissingTopicError',
    'NotABagError',
    'UnknownMessageTypeError',
    'BagWarning',
    'ForeignBagWarning',
    'IncompleteBagWarning',
]
