# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Bag I/O of the stack: crash-safe rosbag2 writing, checked reading, repair.

Standard rosbag2 directories (metadata version 9, MCAP or SQLite) that ``ros2 bag``,
``rosbags``' ``AnyReader``, ``mcap``/``mcap_ros2``, Foxglove and PlotJuggler read.
The recorder hands every message to a :class:`BagWriter` as ``(topic, receive time
in ns, CDR bytes)``; the player and the analysis read with :func:`open_bag`;
``quadfloat bag repair`` calls :func:`repair_bag`.

Built on ``mcap`` (``mcap.Writer`` with its ``flush()``, ``StreamReader``,
``make_reader``) and ``rosbags`` (typestore, QoS and metadata format, SQLite schema,
``rosbags.rosbag2`` storage reader and writer, ``AnyReader``); what is ours and why is
in each module's docstring: :mod:`.writer`, :mod:`.reader`, :mod:`.inspect`,
:mod:`.repair`, :mod:`.metadata`, :mod:`.errors`.  No module of this package imports
rclpy.  Everything public is re-exported here.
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
