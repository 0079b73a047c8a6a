# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The rosbag2 directory format: ``metadata.yaml``, offered QoS, message definitions.

From the libraries: ``rosbags``' typestore (definitions, RIHS01 hashes) and QoS format;
PyYAML.  Ours: the version-9 metadata mapping (rosbags builds it only inside
``Writer.close``; a *provisional* one, flagged by :data:`STATE_KEY`, must be on disk
from the start, and repair rebuilds one), and a QoS check that names a misspelt policy
(rosbags reads it as ``unknown``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
import functools
import os
from pathlib import Path
from typing import Any

import yaml

from .errors import BagArgumentError, UnknownMessageTypeError

BAG_FORMAT_VERSION = 9  #: rosbag2 metadata version written (Jazzy and Kilted write 9)
ROS_DISTRO = 'kilted'  #: ``ros_distro`` written; bags of other distributions get a warning
KNOWN_DISTROS = (ROS_DISTRO, 'rosbags')  #: written with this stack's typestore: no warning
METADATA_FILE = 'metadata.yaml'
STATE_KEY, STATE_RECORDING = 'quadfloat.bag_state', 'recording'  #: marks a provisional file
STORAGE_SUFFIX = {'mcap': '.mcap', 'sqlite3': '.db3'}
#: MCAP compresses chunks, SQLite each message (rosbag2's ``message`` mode).  No file
#: mode: it compresses at close, so a crash would leave a file the metadata calls compressed.
STORAGE_COMPRESSIONS: Mapping[str, tuple[str | None, ...]] = {
    'mcap': (None, 'zstd', 'lz4'),
    'sqlite3': (None, 'zstd'),
}


def dump_yaml(value: Any) -> str:
    """YAML as rosbag2 writes it (block style, keys in order, no trailing newline)."""
    return yaml.safe_dump(value, default_flow_style=False, sort_keys=False).strip()


def parse_yaml(text: str | None) -> dict[str, Any] | None:
    """A YAML mapping, or ``None`` for anything else."""
    try:
        info = yaml.safe_load(text) if text else None
    except yaml.YAMLError:
        return None
    return info if isinstance(info, dict) else None


@dataclass
class TopicRecord:
    """One topic of a bag as metadata.yaml describes it (``qos``: version-9 profiles)."""

    name: str
    msgtype: str
    serialization_format: str = 'cdr'
    qos: list[dict[str, Any]] = field(default_factory=list)
    type_hash: str = ''
    message_count: int = 0


@dataclass
class StorageFile:
    """One storage file: its topics, message count, first and last log time (ns), the
    metadata copy it keeps inside; and what repair found, did and dropped there."""

    name: str
    topics: list[TopicRecord] = field(default_factory=list)
    start: int = 0
    end: int = 0
    count: int = 0
    embedded: dict[str, Any] | None = None
    compression: str = ''
    problems: list[str] = field(default_factory=list)
    actions: list[str] = field(default_factory=list)
    dropped: list[str] = field(default_factory=list)
    changed: bool = False


@functools.lru_cache(maxsize=1)
def kilted_typestore() -> Any:
    """The (cached) ``rosbags`` typestore of ROS 2 Kilted."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_KILTED)


def type_definition(typestore: Any, msgtype: str, topic: str) -> tuple[str, str, str]:
    """``(text, 'ros2msg' or 'ros2idl', rihs01)`` a bag embeds for ``msgtype``."""
    from rosbags.typesys import TypesysError

    try:
        text, _ = typestore.generate_msgdef(msgtype, ros_version=2)
        rihs01 = typestore.hash_rihs01(msgtype)
    except (TypesysError, KeyError) as exc:
        raise UnknownMessageTypeError(
            f'topic {topic!r}: message type {msgtype!r} is unknown to the typestore (ROS 2 '
            f'{ROS_DISTRO} unless another was given); register its definition in the '
            f'typestore passed to BagWriter',
            topic=topic,
            msgtype=msgtype,
        ) from exc
    return text, 'ros2idl' if text.startswith('=' * 80 + '\nIDL: ') else 'ros2msg', rihs01


def normalize_qos(qos_profiles: Any, topic: str) -> tuple[list[dict[str, Any]], str]:
    """Offered-QoS profiles (``''``, YAML text or a list; names or version-8 numbers) in
    version-9 form: the list for metadata.yaml and its YAML text for the storage file."""
    from rosbags.interfaces import Qos
    from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos

    if qos_profiles is None or qos_profiles == '' or qos_profiles == []:
        return [], ''
    try:
        loaded = yaml.safe_load(qos_profiles) if isinstance(qos_profiles, str) else qos_profiles
        if not isinstance(loaded, list) or not all(isinstance(x, dict) for x in loaded):
            raise ValueError('not a list of mappings')
        if missing := {k for x in loaded for k in Qos._fields if k not in x}:
            raise ValueError(f'lacks key(s) {", ".join(sorted(missing))}')
        profiles = [dict(p) for p in dump_qos_v9(parse_qos(loaded))]
    except (yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError) as exc:
        raise BagArgumentError(
            f'topic {topic!r}: invalid offered QoS profiles {qos_profiles!r}: {exc}'
        ) from exc
    for given, norm in zip(loaded, profiles):
        for key in ('history', 'reliability', 'durability', 'liveliness'):
            if norm[key] == 'unknown' and str(given[key]).lower() not in ('unknown', '3'):
                raise BagArgumentError(
                    f'topic {topic!r}: offered QoS {key} {given[key]!r} is not a ROS 2 policy'
                )
    return profiles, dump_yaml(profiles)


def qos_or_empty(qos_profiles: Any, topic: str) -> list[dict[str, Any]]:
    """:func:`normalize_qos`'s profiles, or none when they are invalid (repair recovers)."""
    try:
        return normalize_qos(qos_profiles or '', topic)[0]
    except BagArgumentError:
        return []


def make_qos_yaml(
    *, reliability: str = 'reliable', durability: str = 'volatile', depth: int = 10
) -> str:
    """The offered-QoS YAML of one keep-last publisher (infinite times, automatic
    liveliness, as rclpy's defaults), as ``BagWriter.add_topic`` takes it."""
    never = {'sec': 0, 'nsec': 0}
    profile = {
        'history': 'keep_last',
        'depth': int(depth),
        'reliability': reliability,
        'durability': durability,
        'deadline': never,
        'lifespan': never,
        'liveliness': 'automatic',
        'liveliness_lease_duration': never,
        'avoid_ros_namespace_conventions': False,
    }
    return normalize_qos([profile], '')[1]


def check_compression(storage: str, compression: str | None) -> str | None:
    """``compression`` (``None`` for none) if ``storage`` can do it."""
    if storage not in STORAGE_COMPRESSIONS:
        raise BagArgumentError(
            f'storage {storage!r} is not supported; choose one of {sorted(STORAGE_COMPRESSIONS)}'
        )
    compression = None if compression in ('', 'none') else compression
    if compression not in STORAGE_COMPRESSIONS[storage]:
        raise BagArgumentError(
            f'compression {compression!r} is not available for storage '
            f'{storage!r}; choose one of {list(STORAGE_COMPRESSIONS[storage])}'
        )
    return compression


def build_metadata(
    *,
    storage: str,
    files: Sequence[StorageFile],
    topics: Sequence[TopicRecord],
    compression_format: str = '',
    compression_mode: str = '',
    custom_data: Mapping[str, str] | None = None,
    ros_distro: str = ROS_DISTRO,
) -> dict[str, Any]:
    """``rosbag2_bagfile_information`` with the keys rosbags' writer emits; start = the
    earliest message, duration = latest - earliest (0, 0 when empty)."""
    start = min((f.start for f in files if f.count), default=0)
    end = max((f.end for f in files if f.count), default=0)
    return {
        'version': BAG_FORMAT_VERSION,
        'storage_identifier': storage,
        'relative_file_paths': [f.name for f in files],
        'duration': {'nanoseconds': end - start},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(f.count for f in files),
        'topics_with_message_count': [
            {
                'topic_metadata': {
                    'name': t.name,
                    'type': t.msgtype,
                    'serialization_format': t.serialization_format,
                    'offered_qos_profiles': [dict(q) for q in t.qos],
                    'type_description_hash': t.type_hash,
                },
                'message_count': t.message_count,
            }
            for t in topics
        ],
        'compression_format': compression_format,
        'compression_mode': compression_mode,
        'files': [
            {
                'path': f.name,
                'starting_time': {'nanoseconds_since_epoch': f.start if f.count else 0},
                'duration': {'nanoseconds': f.end - f.start if f.count else 0},
                'message_count': f.count,
            }
            for f in files
        ],
        'custom_data': dict(custom_data) if custom_data else None,
        'ros_distro': ros_distro,
    }


def write_metadata_file(bag_dir: Path, info: Mapping[str, Any], *, durable: bool) -> None:
    """Replace ``bag_dir/metadata.yaml`` atomically; ``durable`` (at close) also fsyncs
    file and directory (a provisional file need only survive a crash, not a power cut)."""
    tmp = bag_dir / (METADATA_FILE + '.tmp')
    with open(tmp, 'w', encoding='utf-8') as out:
        out.write(dump_yaml({'rosbag2_bagfile_information': dict(info)}) + '\n')
        if durable:
            out.flush()
            os.fsync(out.fileno())
    os.replace(tmp, bag_dir / METADATA_FILE)
    if durable:
        fd = os.open(bag_dir, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def read_metadata_file(bag_dir: Path) -> tuple[dict[str, Any] | None, str]:
    """``(inner mapping, '')`` of ``bag_dir/metadata.yaml``, or ``(None, why not)``."""
    if not (path := bag_dir / METADATA_FILE).is_file():
        return None, 'metadata.yaml is missing'
    try:
        doc = yaml.safe_load(path.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        return None, f'metadata.yaml is unreadable ({exc.__class__.__name__}: {exc})'
    info = doc.get('rosbag2_bagfile_information') if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        return None, 'metadata.yaml has no rosbag2_bagfile_information mapping'
    return info, ''


def topics_from_metadata(info: Mapping[str, Any]) -> list[TopicRecord]:
    """The topics a (possibly provisional or foreign) metadata mapping lists, skipping
    entries without a name or type (this recovers, it does not validate)."""
    topics: list[TopicRecord] = []
    entries = info.get('topics_with_message_count')
    for entry in entries if isinstance(entries, list) else []:
        meta = entry.get('topic_metadata') if isinstance(entry, dict) else None
        if not isinstance(meta, dict) or not meta.get('name') or not meta.get('type'):
            continue
        name, fmt = str(meta['name']), str(meta.get('serialization_format') or 'cdr')
        qos = qos_or_empty(meta.get('offered_qos_profiles'), name)
        digest, count = str(meta.get('type_description_hash') or ''), entry.get('message_count')
        topics.append(TopicRecord(name, str(meta['type']), fmt, qos, digest, int(count or 0)))
    return topics
