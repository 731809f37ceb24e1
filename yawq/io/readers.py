"""One entry point for every log format: :func:`read_log` → :class:`LoadedLog`.

The format comes from ``--format``, else the path (a folder a format claims,
the file suffix), else the file's first bytes. Each format is a
:class:`~yawq.io.protocol.LogReader` in :data:`REGISTRY`: tabular logs (CSV,
Parquet) map columns; message logs (MCAP, ROS 1 / ROS 2 bags) map topic fields
and are aligned on one time base. Adding a format is one module in
:mod:`yawq.io.formats` and one entry in :data:`yawq.io.catalog.READERS` (the
names alone, cheap to import, for the command line).
"""

from __future__ import annotations

import importlib
from pathlib import Path

from ..errors import InputError, UsageError
from .catalog import FORMATS, READERS
from .formats.table import TABLE_SET, holds_run_file
from .mapping import ChannelMap
from .memory import out_of_memory
from .protocol import Inventory, LoadedLog, LogReader, TableInventory


def _reader(name: str) -> LogReader:
    """The reader that :data:`~yawq.io.catalog.READERS` names for format ``name``."""
    module, _, attr = READERS[name].partition(":")
    reader: LogReader = getattr(importlib.import_module(module), attr)
    if reader.name != name:
        raise TypeError(f"{READERS[name]} is format {reader.name!r}, listed as {name!r}")
    return reader


#: Every format by its ``--format`` name; detection tries them in this order.
REGISTRY: dict[str, LogReader] = {name: _reader(name) for name in FORMATS}
#: The format of bytes that match no magic: text, when read from stdin or ASCII at the start.
TEXT_FORMAT = "csv"
#: Bytes read from the start of a file to match the formats' magic.
HEAD_BYTES = 16

__all__ = [
    "FORMATS",
    "REGISTRY",
    "Inventory",
    "LoadedLog",
    "LogReader",
    "TableInventory",
    "claimed_folder",
    "detect_format",
    "folder_suffixes",
    "get_reader",
    "is_table_run",
    "listed_suffixes",
    "read_log",
]


def get_reader(fmt: str) -> LogReader:
    """The reader of format ``fmt`` (a :data:`REGISTRY` name)."""
    reader = REGISTRY.get(fmt)
    if reader is None:
        raise UsageError(f"unknown --format '{fmt}' (use {' | '.join(REGISTRY)})")
    return reader


def listed_suffixes() -> tuple[str, ...]:
    """The main suffix of each format (``.csv .parquet .mcap ...``), as messages name them."""
    return tuple(r.suffixes[0] for r in REGISTRY.values() if r.suffixes)


def folder_suffixes() -> tuple[str, ...]:
    """The file endings (lower case) that a folder scan takes as logs: every format's."""
    return tuple(s for r in REGISTRY.values() for s in r.folder_suffixes)


def claimed_folder(path: str | Path) -> str | None:
    """The format that takes the folder ``path`` as one log (a ROS 2 bag), or None."""
    p = Path(path)
    return next((name for name, r in REGISTRY.items() if r.claims_folder(p)), None)


def detect_format(path: str, data: bytes | None = None) -> str:
    """A :data:`REGISTRY` name, from the folder, the file name or the first bytes."""
    p = Path(path)
    if data is None:
        if p.is_dir():
            claimed = claimed_folder(p)
            if claimed is not None:
                return claimed
            raise InputError(
                f"is a folder with no logs in it ({' '.join(listed_suffixes())}), "
                "and not a ROS 2 bag (no metadata.yaml)",
                path,
            )
        if not p.exists():
            raise InputError("file not found", path)
        suffix = p.suffix.lower()
        for name, reader in REGISTRY.items():
            if suffix in reader.suffixes:
                return name
        try:
            with p.open("rb") as fh:
                head = fh.read(HEAD_BYTES)
        except OSError as exc:
            raise InputError(f"cannot read ({exc.strerror})", path) from None
    else:
        head = data[:HEAD_BYTES]
    for name, reader in REGISTRY.items():
        if any(head.startswith(m) for m in reader.magic):
            return name
    if data is not None or head[:1].isascii():
        return TEXT_FORMAT
    raise InputError(f"unknown log format (use --format {'|'.join(REGISTRY)})", path)


def is_table_run(path: str | Path, channel_map: ChannelMap | None) -> bool:
    """Whether the folder ``path`` is one run of several tables: it holds a file that the
    map's ``file`` entries name (see :class:`~yawq.io.formats.table.TableSetReader`)."""
    return holds_run_file(Path(path), channel_map)


def read_log(
    path: str,
    fmt: str | None = None,
    channel_map: ChannelMap | None = None,
    sort_time: bool = False,
    data: bytes | None = None,
    fallback_map: ChannelMap | None = None,
    salvage: bool = False,
) -> LoadedLog:
    """Read one log (``data``: its bytes, e.g. from stdin, with ``path`` as its name).

    Without ``channel_map`` the log's embedded map (message logs, Parquet
    metadata) is used, else ``fallback_map`` (a sidecar file's), else
    canonical names. A folder holding files that the map's ``file`` entries name
    is one run of several tables. ``salvage``: an MCAP chunk that fails its CRC check is
    skipped with a warning (its samples undefined) instead of being an error. Running
    out of memory is an :class:`~yawq.io.memory.OutOfMemoryError` error naming the log.
    """
    with out_of_memory(path):
        if fmt is None and data is None and is_table_run(path, channel_map or fallback_map):
            return TABLE_SET.read(path, channel_map, fallback_map=fallback_map, sort_time=sort_time)
        fmt = fmt or detect_format(path, data)
        reader = get_reader(fmt)
        if data is not None and not reader.reads_bytes:
            raise UsageError(f"{fmt} logs cannot be read from stdin; give a file")
        return reader.read(
            path,
            channel_map,
            fallback_map=fallback_map,
            sort_time=sort_time,
            data=data,
            salvage=salvage,
        )
