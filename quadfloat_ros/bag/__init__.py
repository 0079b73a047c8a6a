# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Bag I/O of the stack: crash-safe rosbag2 writing, checked reading, repair.

Standard rosbag2 directories (metadata version 9, MCAP or SQLite) that ``ros2 bag``,
``rosbags``, ``mcap``, Foxglove and PlotJuggler read: written by :class:`BagWriter`,
read with :func:`open_bag`, repaired by :func:`repair_bag`.  Built on ``mcap`` and
``rosbags``; what is ours and why is in each module's docstring.  No rclpy import.
"""

# ruff: noqa: F401 (the package's public names, re-exported)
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
