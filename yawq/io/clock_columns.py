"""The clock of a table: the map's time column, a seconds + nanoseconds pair, or the
stamps a ROS CSV export writes.

ROS tools export topics as CSV with their own clock columns:

- ``rostopic echo -p`` (ROS 1): ``%time``, the time the message was recorded [ns],
  and ``field.header.stamp``, the message's own header stamp [ns];
- ROS 2 exports (``ros2 topic echo --csv``, rosbag2 → CSV converters, PlotJuggler):
  ``header.stamp.sec`` + ``header.stamp.nanosec``, two integers;
- older ROS 1 converters: ``…header.stamp.secs`` + ``…header.stamp.nsecs``.

A map that names no time column reads these, the header stamp before the record
time (the header is when the sensor measured, as for message logs). A pair is
joined in integers (``sec·10⁹ + nanosec``), so no nanosecond is lost to float64
at epoch scale. Any other pair is mapped as ``time = { sec = "s", nanosec = "ns" }``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pyarrow as pa

from ..errors import InputError
from .mapping import ChannelMap, ChannelSpec

#: (seconds column, nanoseconds column or None for one column already in ns), in the
#: order they are tried when the map names no time column
ROS_CLOCKS: tuple[tuple[str, str | None], ...] = (
    ("field.header.stamp", None),
    ("header.stamp.sec", "header.stamp.nanosec"),
    ("field.header.stamp.sec", "field.header.stamp.nanosec"),
    ("field.header.stamp.secs", "field.header.stamp.nsecs"),
    ("header.stamp.secs", "header.stamp.nsecs"),
    ("%time", None),
)

#: endings of a seconds column and of its nanoseconds sibling, for a hint
_SPLIT = (("sec", "nanosec"), ("secs", "nsecs"), ("_s", "_ns"), ("sec", "nsec"))


def table_clock(table: pa.Table, cmap: ChannelMap, source: str) -> tuple[pa.Table, ChannelSpec]:
    """The table (with a joined ``sec``/``nanosec`` column added when needed) and the
    time spec to read it by."""
    tspec = cmap.spec("time")
    have = table.column_names
    if tspec.nanosec is not None:
        return _joined(table, tspec.field, tspec.nanosec, source, tspec)
    if "time" in cmap.channels or tspec.field in have:
        return table, tspec
    for sec, nsec in ROS_CLOCKS:
        if sec in have and (nsec is None or nsec in have):
            if nsec is None:
                return table, dataclasses.replace(tspec, field=sec, unit="ns")
            return _joined(table, sec, nsec, source, tspec)
    return table, tspec


def _joined(
    table: pa.Table, sec: str, nsec: str, source: str, tspec: ChannelSpec
) -> tuple[pa.Table, ChannelSpec]:
    have = table.column_names
    for col in (sec, nsec):
        if col not in have:
            raise InputError(
                f"column '{col}' (time) missing (have: {', '.join(have[:20])})", source
            )
    s, ns = _whole(table, sec, source), _whole(table, nsec, source)
    bad = (ns < 0) | (ns >= 1_000_000_000)
    if bad.any():
        row = int(np.argmax(bad))
        raise InputError(
            f"column '{nsec}' (time, nanoseconds) must lie in 0 … 999999999: "
            f"{int(ns[row])} at row {row + 1}",
            source,
        )
    if np.abs(s).max(initial=0) > 9_000_000_000:  # int64 ns ends in 2262
        raise InputError(f"column '{sec}' (time, seconds) is beyond the year 2262", source)
    name = _free(f"{sec}+{nsec}", set(have))
    joined = pa.array(s * 1_000_000_000 + ns, pa.int64())
    spec = dataclasses.replace(tspec, field=name, unit="ns", nanosec=None)
    return table.append_column(name, joined), spec


def _whole(table: pa.Table, col: str, source: str) -> np.ndarray[Any, np.dtype[np.int64]]:
    """A column of whole numbers as int64 (integers, or floats without a fraction)."""
    arr = table.column(col)
    if arr.null_count:
        raise InputError(f"column '{col}' (time) has {arr.null_count} empty cell(s)", source)
    if pa.types.is_integer(arr.type):
        out: np.ndarray[Any, np.dtype[np.int64]] = arr.to_numpy().astype(np.int64)
        return out
    if pa.types.is_floating(arr.type):
        x = arr.to_numpy()
        if np.all(np.isfinite(x)) and np.all(x == np.round(x)):
            whole: np.ndarray[Any, np.dtype[np.int64]] = x.astype(np.int64)
            return whole
    raise InputError(f"column '{col}' (time) must hold whole numbers, it is {arr.type}", source)


def _free(name: str, taken: set[str]) -> str:
    while name in taken:
        name = "_" + name
    return name


def split_seconds_hint(column: str, have: list[str]) -> str | None:
    """For a time column of whole seconds with a nanoseconds sibling (``….sec`` beside
    ``….nanosec``): the map line that joins them."""
    for end_s, end_ns in _SPLIT:
        if column.endswith(end_s):
            sibling = column[: -len(end_s)] + end_ns
            if sibling in have:
                return f'time = {{ sec = "{column}", nanosec = "{sibling}" }}'
    return None
