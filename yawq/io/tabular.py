"""CSV and Parquet readers: a table of columns → :class:`~yawq.signals.Signals`.

Column names are matched after stripping surrounding spaces (some simulators
pad CSV headers). Non-canonical names, units and signs come from a channel
map; without one the canonical names (README, "Logs with canonical channels") in SI units are used.
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
from numpy.typing import NDArray

from ..arrowconv import from_strings, null_mask, to_bool, to_f64
from ..blocks import all_finite
from ..errors import InputError
from ..signals import Logged, Provenance, Series, Signals, align, check_time, logged_on_grid
from .clock_columns import split_seconds_hint, table_clock
from .logger_csv import column_unit, find_export, logger_metadata, read_export, with_file_unit
from .mapping import CHANNELS, ChannelMap, ChannelSpec
from .multirate import most_samples, multirate_reason, multirate_signals, rate_hz
from .timebase import origin_ns, row_desc, table_time

#: Parquet key-value metadata keys yawq reads and writes
META_VEHICLE = "yawq.vehicle"
META_MAP = "yawq.channels"
META_PREFIX = "yawq."
#: annotated-output metadata: what each of yawq's own columns holds → its name
#: (:mod:`yawq.outputs.annotated`); a Parquet file read back leaves those columns out
META_COLUMNS = "yawq.columns"
#: the prefix of yawq's own columns in the annotated output (:func:`free_name`)
YAWQ_PREFIX = "yawq_"


#: the first bytes of a CSV file that decide whether it is text at all (a NUL in them:
#: binary data), read before the rest, so a large binary file is refused unread
TEXT_PREFIX = 64 << 10


def refuse_binary(head: bytes, name: str, kind: str = "CSV") -> None:
    """An input error when ``head`` (a text file's first :data:`TEXT_PREFIX` bytes) holds
    a NUL byte, which text never does."""
    if b"\x00" in head:
        raise InputError(f"not a {kind} file (binary data)", name)


def read_text_file(source: str | Path, data: bytes | None = None, kind: str = "CSV") -> bytes:
    """A text log's bytes (or ``data``, e.g. stdin): a missing, unreadable, empty or
    binary file is a one-line error naming the ``kind`` of file expected; binary data is
    refused from the file's first bytes, before the rest is read."""
    name = str(source)
    try:
        if data is not None:
            raw = data
        else:
            with Path(source).open("rb") as fh:
                refuse_binary(fh.read(TEXT_PREFIX), name, kind)
                fh.seek(0)
                raw = fh.read()
    except FileNotFoundError:
        raise InputError("file not found", name) from None
    except IsADirectoryError:
        raise InputError(f"is a directory, not a {kind} file", name) from None
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror})", name) from None
    if not raw.strip():
        raise InputError("file is empty", name)
    refuse_binary(raw[:TEXT_PREFIX], name, kind)
    return raw


def read_csv_table(source: str | Path, data: bytes | None = None) -> pa.Table:
    """Read a CSV file (or ``data`` bytes, e.g. stdin) into an Arrow table; binary data is
    refused from the file's first bytes, before the rest is read."""
    name = str(source)
    raw = read_text_file(source, data)
    layout = find_export(raw)
    if layout is not None:  # a logger's export: metadata block, names and units rows
        return read_export(raw, layout, name)
    try:
        table = pacsv.read_csv(
            io.BytesIO(raw),
            parse_options=pacsv.ParseOptions(newlines_in_values=False),
            convert_options=pacsv.ConvertOptions(strings_can_be_null=True),
        )
    except (pa.ArrowInvalid, UnicodeDecodeError) as exc:
        msg = str(exc).splitlines()[0]
        raise InputError(f"not a readable CSV file ({msg})", name) from None
    try:
        names = table.column_names
    except UnicodeDecodeError:  # pyarrow checks cells, not the header, for UTF-8
        raise InputError("not a readable CSV file (the header is not UTF-8 text)", name) from None
    return table.rename_columns(_stripped_names(names, name))


def _stripped_names(names: list[str], source: str) -> list[str]:
    """Column names with surrounding spaces stripped; a name that occurs twice is an error
    (which of the two columns is the channel would be a guess)."""
    stripped = [c.strip() for c in names]
    if len(set(stripped)) == len(stripped):
        return stripped
    first: dict[str, int] = {}
    for i, c in enumerate(stripped):
        if c in first:
            j = first[c]
            how = (
                ""
                if names[i] == names[j]
                else f": {names[j]!r} and {names[i]!r} once spaces are stripped"
            )
            raise InputError(
                f"duplicate column name {c!r} (columns {j + 1} and {i + 1}{how}); "
                "column names must be unique",
                source,
            )
        first[c] = i
    return stripped  # not reached


#: how Parquet files are read: column chunks streamed through a 1 MB buffer instead of
#: pre-buffered whole — the same table, no slower, and the transient memory is a buffer,
#: not the file: at 10 M rows × 6 columns 532 MB above the start instead of 859 MB
PARQUET_READ: dict[str, Any] = {"pre_buffer": False, "buffer_size": 1 << 20}


def arrow_path(path: str | Path) -> str | bytes:
    """``path`` as ``pa.OSFile`` opens it: the text, or the file system's bytes
    (``os.fsencode``) for a name holding a byte that is not UTF-8 (a lone surrogate,
    which pyarrow cannot encode: ``pq.ParquetFile(str)`` fails on it)."""
    name = str(path)
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        return os.fsencode(name)
    return name


def read_parquet_table(
    source: str | Path, data: bytes | None = None
) -> tuple[pa.Table, dict[str, str]]:
    """Read a Parquet file into an Arrow table and its yawq key-value metadata."""
    name = str(source)
    try:
        if data is None and Path(source).is_dir():
            raise InputError("is a directory, not a Parquet file", name)
        if data is None and not Path(source).exists():
            raise InputError("file not found", name)
        # an open file, not the name: the name may not be UTF-8 (see arrow_path);
        # ParquetFile, not read_table: one file needs no dataset layer, whose
        # import (pyarrow.dataset, which loads pandas) costs ~0.17 s per run
        with pa.BufferReader(data) if data is not None else pa.OSFile(arrow_path(source)) as src:
            table = pq.ParquetFile(src, **PARQUET_READ).read()
        table.column_names  # noqa: B018 - decoded lazily, may not be UTF-8
    except InputError:
        raise
    except UnicodeDecodeError:
        raise InputError(
            "not a readable Parquet file (a column name is not UTF-8 text)", name
        ) from None
    except MemoryError:  # pyarrow's ArrowMemoryError too: not an unreadable file
        raise
    except (pa.ArrowException, OSError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"not a readable Parquet file ({msg})", name) from None
    meta = table.schema.metadata or {}
    kv = {}
    for k, v in meta.items():
        key = k.decode("utf-8", "replace")
        if key.startswith(META_PREFIX):
            kv[key] = v.decode("utf-8", "replace")
    table = table.rename_columns(_stripped_names(table.column_names, name))
    return table.replace_schema_metadata(None), kv


def embedded_json(meta: dict[str, str], key: str, source: str) -> dict[str, Any] | None:
    """Decode one JSON-valued metadata entry (vehicle, map) or None if absent."""
    if key not in meta:
        return None
    try:
        value = json.loads(meta[key])
    except json.JSONDecodeError:
        raise InputError(f"metadata '{key}' is not valid JSON", source) from None
    if not isinstance(value, dict):
        raise InputError(f"metadata '{key}' must be a JSON object", source)
    return value


def column_f64(table: pa.Table, col: str, source: str, what: str) -> np.ndarray:
    """A column as float64 (nulls → NaN); text that is not a number is an error."""
    arr = table.column(col)
    typ = arr.type
    if pa.types.is_timestamp(typ) or pa.types.is_duration(typ):
        return to_f64(arr.cast(pa.int64()))
    if pa.types.is_boolean(typ):
        raise InputError(
            f"column '{col}' ({what}) holds true/false, not numbers (type {typ})", source
        )
    if typ == pa.float64():  # no cast: it would import pyarrow.compute (~40 ms)
        return to_f64(arr)
    if pa.types.is_integer(typ) or pa.types.is_floating(typ) or pa.types.is_null(typ):
        return to_f64(arr.cast(pa.float64()))
    if pa.types.is_string(typ) or pa.types.is_large_string(typ):
        import pyarrow.compute as pc  # lazy: ~40 ms to import, for text columns only

        stripped = pc.utf8_trim_whitespace(arr)
        values = pd_to_numeric(stripped)
        bad = np.isnan(values) & ~null_mask(stripped)
        bad &= to_bool(pc.not_equal(stripped, from_strings([""])[0]), null=False)
        if bad.any():
            row = int(np.argmax(bad))
            text = stripped[row].as_py()
            raise InputError(
                f"column '{col}' ({what}) is not numeric: {text!r} at {row_desc(source, row)}",
                source,
            )
        return values
    raise InputError(f"column '{col}' ({what}) is not numeric (type {typ})", source)


def pd_to_numeric(arr: pa.ChunkedArray) -> np.ndarray:
    """Parse text to float64, unparseable → NaN (vectorised, via pandas)."""
    import pandas as pd

    series = pd.Series(arr.to_numpy(zero_copy_only=False), dtype=object)
    out: np.ndarray = pd.to_numeric(series, errors="coerce").to_numpy(
        dtype=np.float64, na_value=np.nan
    )
    return out


def _check_table_map(cmap: ChannelMap, source: str) -> None:
    """A map of topics or of several files is not one table's: an error saying so."""
    if cmap.is_message_map:
        topics = sorted({s.topic for s in cmap.channels.values() if s.topic})
        raise InputError(
            f"channel map names topics ({', '.join(topics)}) but this is a table; "
            'give columns as field = "name" without topic',
            source,
        )
    if cmap.files:
        raise InputError(
            f"channel map names files ({', '.join(cmap.files)}) of a run of several tables; "
            "give the folder that holds them, not one table",
            source,
        )


def _checked_time(
    t: np.ndarray, field: str, have: list[str], source: str, sort_time: bool
) -> tuple[NDArray[np.intp] | None, list[str]]:
    """:func:`~yawq.signals.check_time`, the error of whole seconds that repeat pointing
    to the nanoseconds column beside them (join the two, do not sort)."""
    try:
        index, time_warnings = check_time(t, source, sort_time)
    except InputError as e:  # whole seconds beside their nanoseconds: join, don't sort
        hint = split_seconds_hint(field, have)
        if hint is None or "repeated" not in e.problem:
            raise
        raise InputError(
            f"{e.problem.split('; rejected')[0]}: '{field}' holds whole seconds; "
            f"join it with its nanoseconds by mapping {hint} in [channels]",
            e.path,
        ) from None
    return index, time_warnings


def table_to_signals(
    table: pa.Table,
    source: str,
    cmap: ChannelMap,
    sort_time: bool = False,
) -> Signals:
    """Map a table's columns onto canonical channels (units, scale, sign), check time."""
    _check_table_map(cmap, source)
    have = table.column_names
    if table.num_rows == 0:
        raise InputError(f"no data rows (columns: {', '.join(have) or 'none'})", source)
    read = set(have)  # a clock joined from whole seconds and nanoseconds is not among them
    table, tspec = table_clock(table, cmap, source)
    if tspec.field not in table.column_names:
        inspect = "" if cmap.channels else f"; `yawq inspect {source}` proposes a channel map"
        raise InputError(_missing(tspec.field, "time", have) + inspect, source)
    have = table.column_names
    unit_notes: list[str] = []
    tspec = with_file_unit(tspec, table, unit_notes, source)
    tt = table_time(table, tspec, source, column_f64)
    used = {tspec.field}
    channels: dict[str, np.ndarray] = {}
    logged: dict[str, Logged] = {}
    if tspec.field in read:  # its own column, not one joined from seconds and nanoseconds
        logged[tspec.field] = Logged(table.column(tspec.field), tt.unit, "time")
    for name in CHANNELS:
        if name == "time":
            continue
        spec = with_file_unit(cmap.spec(name), table, unit_notes, source)
        if spec.field not in have:
            if name in cmap.channels:
                raise InputError(_missing(spec.field, name, have), source)
            continue
        values = column_f64(table, spec.field, source, name)
        if spec.time_offset:
            raise InputError(
                f"channels.{name}.time_offset needs the channel's own stamps: a run of "
                "tables (file = ...) or a message log, not one shared table",
                source,
            )
        channels[name] = spec.convert(values)
        used.add(spec.field)
        if spec.field not in logged:
            logged[spec.field] = Logged(table.column(spec.field), spec.logged_unit, name)
    logged = {c: logged[c] for c in have if c in logged}  # in the table's order
    passthrough = {c: table.column(c) for c in table.column_names if c not in used}
    units = {c: u for c in passthrough if (u := column_unit(table, c)) is not None}
    provenance: Provenance = {"reader": "table", "map": cmap.to_dict(), "columns": have}
    provenance["time"] = {"field": tspec.field, **tt.provenance()}
    if (logger := logger_metadata(table)) is not None:
        provenance["logger"] = logger
    warnings = list(tt.warnings) + unit_notes
    multirate = "map [align]" if cmap.align.given else multirate_reason(tt.t, channels)
    if multirate is not None:
        return multirate_signals(
            table, tt, tspec, channels, passthrough, units, source, cmap, sort_time,
            read, warnings, provenance, multirate,
        )  # fmt: skip
    sig = Signals(
        time=tt.t,
        channels=channels,
        source=source,
        time_origin=tt.origin,
        passthrough=passthrough,
        logged=logged,
        units=units,
        warnings=warnings,
        provenance=provenance,
    )
    index, time_warnings = _checked_time(tt.t, tspec.field, have, source, sort_time)
    if index is not None:
        sig = sig.take(index)
    sig.warnings.extend(time_warnings)
    return sig


def _table_clocks(
    tables: dict[str, pa.Table], cmap: ChannelMap, sort_time: bool, warnings: list[str]
) -> tuple[dict[str, tuple[np.ndarray, int]], dict[str, Any]]:
    """Each table's time stamps (int64 ns from its origin, and the origin) and their
    provenance; a table that gains its joined sec + nanosec clock column is replaced in
    ``tables``, the time base's warnings are added to ``warnings``."""
    times: dict[str, tuple[np.ndarray, int]] = {}
    prov_time: dict[str, Any] = {}
    for path, table in list(tables.items()):
        have = table.column_names
        if table.num_rows == 0:
            raise InputError(f"no data rows (columns: {', '.join(have) or 'none'})", path)
        table, tspec = table_clock(table, cmap, path)
        tspec = with_file_unit(tspec, table, warnings, path)
        tables[path] = table
        if tspec.field not in table.column_names:
            raise InputError(_missing(tspec.field, "time", have), path)
        tt = table_time(table, tspec, path, column_f64)
        if not all_finite(tt.t):
            bad = ~np.isfinite(tt.t)
            raise InputError(
                f"{int(bad.sum())} time stamp(s) are missing or not finite, "
                f"first at {row_desc(path, int(np.argmax(bad)))}",
                path,
            )
        back = np.diff(tt.t) < 0
        if back.any() and not sort_time:
            row = int(np.argmax(back)) + 1
            raise InputError(
                f"time stamps go backward: {int(back.sum())} backward step(s), first at "
                f"{row_desc(path, row)} (t = {tt.t[row]:.9g}); rejected "
                "(use --sort-time to sort them)",
                path,
            )
        zero = origin_ns(table, tspec, tt)
        times[path] = (np.round(tt.t * 1e9).astype(np.int64) + zero, zero)
        warnings += [f"{Path(path).name}: {w}" for w in tt.warnings]
        prov_time[path] = {"field": tspec.field, **tt.provenance()}
    return times, prov_time


def _holder(
    name: str,
    spec: ChannelSpec,
    tables: dict[str, pa.Table],
    named: dict[str, str],
    cmap: ChannelMap,
    source: str,
) -> str | None:
    """The table (its path) a channel's column comes from: the one its ``file`` entry
    names, else the one table that has the column (None: a channel the map does not name
    whose default column is in no table)."""
    if spec.file is not None:
        path = named[spec.file]
        if spec.field not in tables[path].column_names:
            raise InputError(_missing(spec.field, name, tables[path].column_names), path)
        return path
    holders = [p for p, tb in tables.items() if spec.field in tb.column_names]
    if not holders:
        if name in cmap.channels:
            listing = "; ".join(
                f"{Path(p).name}: {', '.join(tb.column_names[:20])}" for p, tb in tables.items()
            )
            raise InputError(
                f"column '{spec.field}' ({name}) is in none of the tables ({listing})",
                source,
            )
        return None
    if len(holders) > 1:
        which = ", ".join(Path(p).name for p in holders)
        raise InputError(
            f"column '{spec.field}' ({name}) is in several tables ({which}); "
            f'pick one with file = "..." in [channels.{name}]',
            source,
        )
    return holders[0]


def tables_to_signals(
    tables: dict[str, pa.Table],
    named: dict[str, str],
    source: str,
    cmap: ChannelMap,
    sort_time: bool = False,
) -> Signals:
    """One run from several tables (one per sensor, ``{path: table}``), each with its own
    time column (the map's ``time`` field) and rate: every mapped column becomes a series
    on the tables' common clock, aligned like message topics.

    A channel comes from the table its ``file`` entry names (``named``: entry → path of
    ``tables``), else from the one table that has its column; a column in several
    tables is an error.
    """
    if cmap.is_message_map:
        raise InputError("a run of tables takes no topics in its map; give file and field", source)
    tables = dict(tables)  # a table may gain its joined sec + nanosec clock column
    warnings: list[str] = []
    times, prov_time = _table_clocks(tables, cmap, sort_time, warnings)
    series: dict[str, Series] = {}
    origin_of: dict[str, str] = {}
    specs: dict[str, ChannelSpec] = {}
    for name in CHANNELS:
        if name == "time":
            continue
        spec = cmap.spec(name)
        path = _holder(name, spec, tables, named, cmap, source)
        if path is None:
            continue
        spec = with_file_unit(spec, tables[path], warnings, path)
        values = spec.convert(column_f64(tables[path], spec.field, path, name))
        finite = np.isfinite(values)
        if not finite.any():
            raise InputError(f"column '{spec.field}' ({name}) has no finite value", path)
        series[name] = Series(spec.shift_ns(times[path][0][finite]), values[finite])
        origin_of[name] = path
        specs[name] = spec
    if not series:
        raise InputError("no channel found in the tables", source)
    a = cmap.align
    base = a.base
    if a.rate_hz is None and base is None:
        base = most_samples(series)
    sig = align(series, source, a.rate_hz, base, a.max_gap_s)
    sig.warnings[:0] = warnings
    # a column name in several tables is named with its file: "imu.csv: value"
    where = {(s.field, origin_of[n]) for n, s in specs.items()}
    twice = {f for f, _ in where if sum(g == f for g, _ in where) > 1}
    sig.logged = logged_on_grid(sig.channels, {
        n: (f"{Path(origin_of[n]).name}: {s.field}" if s.field in twice else s.field,
            s.logged_unit, s.factor, s.offset)
        for n, s in specs.items()
    })  # fmt: skip
    sig.provenance.update({
        "reader": "tables",
        "map": cmap.to_dict(),
        "files": origin_of,
        "time": prov_time,
        "rates_hz": {k: rate_hz(s.t_ns) for k, s in series.items()},
        "columns": [f"{Path(p).name}: {c}" for p, tb in tables.items() for c in tb.column_names],
    })  # fmt: skip
    return sig


def free_name(name: str, taken: set[str] | frozenset[str], prefix: str = YAWQ_PREFIX) -> str:
    """``<prefix><name>`` (``<prefix><prefix><name>``, ...): the first that is not ``taken``
    (yawq's own columns beside input columns that keep their names)."""
    new = prefix + name
    while new in taken:
        new = prefix + new
    return new


def _missing(col: str, channel: str, have: list[str]) -> str:
    shown = ", ".join(have[:30]) + (", ..." if len(have) > 30 else "")
    return f"column '{col}' ({channel}) missing (have: {shown})"
