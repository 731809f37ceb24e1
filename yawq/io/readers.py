"""One entry point for every log format: :func:`read_log` → :class:`LoadedLog`.

The format comes from ``--format``, else the file name, else the file's
first bytes. Tabular logs (CSV, Parquet) map columns; message logs (MCAP,
ROS 1 / ROS 2 bags) map topic fields and are aligned on one time base.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError, UsageError
from ..signals import Series, Signals, align
from .mapping import ChannelMap, parse_channel_map
from .raw import FieldRequest
from .tabular import (
    META_MAP,
    META_VEHICLE,
    embedded_json,
    read_csv_table,
    read_parquet_table,
    table_to_signals,
)

FORMATS = ("csv", "parquet", "mcap", "bag", "ros2")
_SUFFIX = {".csv": "csv", ".txt": "csv", ".parquet": "parquet", ".pq": "parquet",
           ".mcap": "mcap", ".bag": "bag", ".db3": "ros2"}  # fmt: skip
_MAGIC = {b"PAR1": "parquet", b"\x89MCAP": "mcap", b"#ROSBAG": "bag", b"SQLite format 3": "ros2"}


@dataclass
class LoadedLog:
    """Signals of one log plus what the log itself says about the vehicle and map."""

    signals: Signals
    format: str
    embedded_vehicle: dict[str, Any] | None = None
    embedded_map: dict[str, Any] | None = None
    metadata: dict[str, Any] = field(default_factory=dict)


def detect_format(path: str, data: bytes | None = None) -> str:
    """csv | parquet | mcap | bag | ros2, from the name or the first bytes."""
    p = Path(path)
    if data is None:
        if p.is_dir():
            if (p / "metadata.yaml").exists() or any(p.glob("*.db3")) or any(p.glob("*.mcap")):
                return "ros2"
            raise InputError(
                "is a folder with no logs in it (.csv .parquet .mcap .bag .db3), "
                "and not a ROS 2 bag (no metadata.yaml)",
                path,
            )
        if not p.exists():
            raise InputError("file not found", path)
        fmt = _SUFFIX.get(p.suffix.lower())
        if fmt:
            return fmt
        try:
            with p.open("rb") as fh:
                head = fh.read(16)
        except OSError as exc:
            raise InputError(f"cannot read ({exc.strerror})", path) from None
    else:
        head = data[:16]
    for magic, fmt in _MAGIC.items():
        if head.startswith(magic):
            return fmt
    if data is not None or head[:1].isascii():
        return "csv"
    raise InputError("unknown log format (use --format csv|parquet|mcap|bag|ros2)", path)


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
    canonical names. ``salvage``: an MCAP chunk that fails its CRC check is
    skipped with a warning (its samples undefined) instead of being an error.
    """
    if fmt is not None and fmt not in FORMATS:
        raise UsageError(f"unknown --format '{fmt}' (use {' | '.join(FORMATS)})")
    fmt = fmt or detect_format(path, data)
    if fmt in ("csv", "parquet"):
        if fmt == "csv":
            table, meta = read_csv_table(path, data), {}
        else:
            table, meta = read_parquet_table(path, data)
        vehicle = embedded_json(meta, META_VEHICLE, path)
        emb_map = embedded_json(meta, META_MAP, path)
        cmap = channel_map or _map_from(emb_map, path) or fallback_map or ChannelMap()
        signals = table_to_signals(table, path, cmap, sort_time)
        return LoadedLog(signals, fmt, vehicle, emb_map, meta)
    if data is not None:
        raise UsageError(f"{fmt} logs cannot be read from stdin; give a file")
    return _read_message_log(path, fmt, channel_map, fallback_map, salvage)


def _map_from(d: dict[str, Any] | None, source: str) -> ChannelMap | None:
    if not d:
        return None
    return parse_channel_map(d.get("channels", {}), d.get("align"), f"{source} (embedded map)")


def _message_backend(fmt: str) -> Any:
    if fmt == "mcap":
        from . import mcap_log

        return mcap_log.read_mcap, mcap_log.mcap_metadata
    from . import ros_bag

    return ros_bag.read_bag, ros_bag.bag_metadata


def _read_message_log(
    path: str,
    fmt: str,
    channel_map: ChannelMap | None,
    fallback_map: ChannelMap | None,
    salvage: bool = False,
) -> LoadedLog:
    reader, meta_reader = _message_backend(fmt)
    metadata: dict[str, Any] = meta_reader(path) if meta_reader else {}
    emb = metadata.get("yawq", {})
    vehicle = embedded_json(emb, "vehicle", path)
    emb_map = embedded_json(emb, "channels", path)
    cmap = channel_map or _map_from(emb_map, path) or fallback_map
    if cmap is None or not cmap.is_message_map:
        raise InputError(
            "a message log needs a channel map naming topics and fields "
            "(--map FILE, [channels] in the vehicle file or in a <log>.toml beside the log; "
            "`yawq inspect` suggests one)",
            path,
        )
    specs = {name: s for name, s in cmap.channels.items() if name != "time"}
    no_topic = [n for n, s in specs.items() if not s.topic]
    if no_topic:
        raise InputError(f"channel map entries without a topic: {', '.join(no_topic)}", cmap.source)
    requests = {
        name: FieldRequest(s.topic or "", s.field, s.time, s.type or "", s.channel_id)
        for name, s in specs.items()
    }
    warnings: list[str] = []
    extra = {"salvage": salvage} if fmt == "mcap" else {}  # bags: rosbags checks the CRCs
    raw = reader(path, list(requests.values()), warnings=warnings, **extra)
    series = {}
    clocks = {}
    for name, req in requests.items():
        rs = raw[req]
        series[name] = Series(rs.t_ns, rs.values * specs[name].factor)
        clocks[name] = rs.clock_used
    a = cmap.align
    signals = align(series, path, a.rate_hz, a.base, a.max_gap_s)
    signals.warnings[:0] = warnings
    signals.provenance["reader"] = fmt
    signals.provenance["map"] = cmap.to_dict()
    signals.provenance["clocks"] = clocks
    return LoadedLog(signals, fmt, vehicle, emb_map, metadata)
