"""Writing message logs (MCAP and ROS bags) for sample data and test fixtures.

:func:`write_message_log` writes one file (or bag folder) from
:class:`TopicData` columns. Messages are built with a rosbags typestore (ROS 2
Humble or ROS 1 Noetic, plus the non-standard vehicle types of
:data:`yawq.io.messages.EXTRA_DEFINITIONS` and any ``extra_definitions``), so
every type those stores know can be written; the yawq sample set uses
geometry_msgs TwistStamped, Twist, WrenchStamped, Vector3Stamped, nav_msgs
Odometry, sensor_msgs Imu, std_msgs Float64/Float32, ackermann_msgs
AckermannDriveStamped and autoware_auto_vehicle_msgs SteeringReport /
VelocityReport.

Formats (``fmt``):

* ``mcap-ros2``: CDR with ``ros2msg`` schemas (full concatenated definition);
* ``mcap-ros2idl``: CDR with ``ros2idl`` schemas (generated IDL, with
  ``#include`` lines as ROS 2 writes them);
* ``mcap-ros1``: ROS 1 serialization with ``ros1msg`` schemas;
* ``mcap-json``: JSON messages shaped like the ROS 2 message
  (``header.stamp.sec/nanosec``) with ``jsonschema`` schemas;
* ``mcap-protobuf``: protobuf messages whose descriptors are generated from the
  ROS definition (package ``pkg.msg``, same field names), so the same dotted
  paths work;
* ``ros1bag``: a ROS 1 ``.bag`` with message definitions in the connections;
* ``ros2bag-sqlite3`` / ``ros2bag-mcap``: a ROS 2 bag folder (metadata.yaml),
  definitions stored in the storage file.

Compression (``zstd`` | ``lz4`` | ``none``) applies to MCAP chunks; ROS 1
bags use lz4 for ``zstd`` or ``lz4`` (ROS 1 has no zstd); ROS 2 mcap storage
supports only zstd (``lz4`` is an error); ROS 2 sqlite3 bags are always
uncompressed. ``metadata`` becomes MCAP metadata records; in ROS 2 bags each
record is stored as a JSON object in metadata.yaml ``custom_data`` under its
name; ROS 1 bags cannot carry it (ValueError).

Writes are atomic: everything is written under a temporary name in the target
folder and renamed into place, replacing an existing file or bag.

The parts: :mod:`.build` (:class:`TopicData` and the messages built from it),
:mod:`.mcap` (MCAP schemas, encodings and the writer) and :mod:`.bag` (ROS 1 and
ROS 2 bags); this module checks the arguments and writes atomically.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .bag import _write_ros1bag, _write_ros2bag
from .build import TopicData, _check
from .mcap import _write_mcap, ros2idl

FORMATS = (
    "mcap-ros2",
    "mcap-ros2idl",
    "mcap-json",
    "mcap-ros1",
    "mcap-protobuf",
    "ros1bag",
    "ros2bag-sqlite3",
    "ros2bag-mcap",
)

# ------------------------------------------------------------ atomic output


@contextlib.contextmanager
def _atomic(path: Path) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; move it into place on success."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmpdir = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    tmp = tmpdir / path.name
    try:
        yield tmp
        if path.is_dir() and not path.is_symlink():
            old = tmpdir / (path.name + ".old")
            path.rename(old)
            tmp.rename(path)
        else:
            os.replace(tmp, path)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


# ------------------------------------------------------------------ writing


def write_message_log(
    path: str | Path,
    fmt: str,
    topics: list[TopicData],
    metadata: dict[str, dict[str, str]] | None = None,
    compression: str = "zstd",
    *,
    extra_definitions: dict[str, str] | None = None,
    chunk_size: int = 1024 * 1024,
) -> Path:
    """Write ``topics`` as a message log of format ``fmt`` at ``path`` (atomically).

    Args:
        path: Target file (``.mcap``, ``.bag``) or bag folder (``ros2bag-*``).
        fmt: One of :data:`FORMATS`.
        topics: One :class:`TopicData` per topic.
        metadata: ``{name: {key: value}}`` records (see module docstring).
        compression: ``zstd``, ``lz4`` or ``none`` (see module docstring).
        extra_definitions: More ``pkg/msg/Type`` -> ``.msg`` text definitions,
            for custom types (stored in the file like the built-in extras).
        chunk_size: MCAP chunk size in bytes (small values give many chunks).

    Returns:
        The path written.

    Raises:
        ValueError: unknown format/compression/type/field, or inconsistent columns.
    """
    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; expected one of {', '.join(FORMATS)}")
    if compression not in ("zstd", "lz4", "none"):
        raise ValueError(f"unknown compression {compression!r}; expected zstd, lz4 or none")
    if fmt == "ros1bag" and metadata:
        raise ValueError("ROS 1 bags cannot carry metadata records")
    _check(topics)
    target = Path(path)
    with _atomic(target) as tmp:
        if fmt.startswith("mcap-"):
            _write_mcap(tmp, fmt, topics, metadata, compression, extra_definitions, chunk_size)
        elif fmt == "ros1bag":
            _write_ros1bag(tmp, topics, compression, extra_definitions)
        else:
            _write_ros2bag(tmp, fmt, topics, metadata, compression, extra_definitions)
    return target


__all__ = ["FORMATS", "TopicData", "ros2idl", "write_message_log"]
