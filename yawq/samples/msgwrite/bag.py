"""ROS bags through rosbags' writers: a ROS 1 ``.bag`` (lz4 chunks or none) and a ROS 2
bag folder (sqlite3 or mcap storage, metadata records in metadata.yaml
``custom_data``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from yawq.io.messages import make_typestore, normalize_msgtype

from .build import TopicData, _messages, _order


def _write_ros1bag(
    tmp: Path, topics: list[TopicData], compression: str, extra: dict[str, str] | None
) -> None:
    from rosbags.rosbag1 import Writer

    store = make_typestore(1, extra)
    writer = Writer(tmp)
    if compression != "none":
        writer.set_compression(Writer.CompressionFormat.LZ4)
    with writer:
        _write_bag_topics(writer, store, topics, 1)


def _write_ros2bag(
    tmp: Path,
    fmt: str,
    topics: list[TopicData],
    metadata: dict[str, dict[str, str]] | None,
    compression: str,
    extra: dict[str, str] | None,
) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

    store = make_typestore(2, extra)
    plugin = StoragePlugin.MCAP if fmt == "ros2bag-mcap" else StoragePlugin.SQLITE3
    writer = Writer(tmp, version=9, storage_plugin=plugin)
    if plugin == StoragePlugin.MCAP and compression == "zstd":
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    elif plugin == StoragePlugin.MCAP and compression == "lz4":
        raise ValueError("ROS 2 mcap storage supports only zstd compression")
    for name, data in (metadata or {}).items():
        writer.set_custom_data(name, json.dumps({str(k): str(v) for k, v in data.items()}))
    with writer:
        _write_bag_topics(writer, store, topics, 2)


def _write_bag_topics(writer: Any, store: Any, topics: list[TopicData], ros_version: int) -> None:
    """Add a connection per topic to an open rosbags writer and write every message."""
    serialize = store.serialize_ros1 if ros_version == 1 else store.serialize_cdr
    conns = []
    encoded: list[list[bytes]] = []
    for td in topics:
        mt = normalize_msgtype(td.msgtype)
        if mt not in store.fielddefs:
            raise ValueError(f"unknown message type {mt!r}")
        conns.append(writer.add_connection(td.topic, mt, typestore=store))
        encoded.append([bytes(serialize(m, mt)) for m in _messages(store, td, ros_version)])
    logs = [td.log_times() for td in topics]
    for k, i in _order(topics):
        writer.write(conns[k], int(logs[k][i]), encoded[k][i])
