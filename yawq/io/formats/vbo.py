"""Racelogic VBOX ``.vbo`` files: text in sections, read as a table.

::

    File created on 22/10/2026 @ 14:03:07      ← the logger's local date and time
    [header]                                  ← long channel names, one per line
    satellites
    time
    velocity kmh                              ← a unit may end the long name
    ...
    [channel units]                           ← units, one per line: for every column,
    deg                                          or for the last ones (module channels)
    [comments]                                ← free text (unit type, serial, ...)
    [column names]                            ← the short names, space-separated
    sats time lat long velocity heading height vert-vel steer ...
    [data]                                    ← rows, space-separated
    009 103531.60 +03119.09973 +00058.49277 036.000 090.00 +00152.58 ...

The rows are read by pandas' C parser (vectorised). ``time`` is UTC as
``HHMMSS.SS``; it becomes seconds since that UTC midnight, a drive past midnight
continuing (+24 h) instead of stepping back. ``lat`` and ``long`` are minutes of
arc, north and **west** positive (VBOX's convention), kept as written. Units: a
column's entry in ``[channel units]``, else the unit ending its ``[header]`` name,
else VBOX's documented unit of the standard channels (:data:`STANDARD_UNITS`).
The comments and the creation date go into the provenance (``logger``), as for
logger CSV exports.

Without a map naming them, ``time`` is the time and ``velocity`` (the speed over
ground |V|, km/h) the forward speed ``u`` (|V| cos β: 0.1 % less below 2.5° of
side-slip); other channels by their canonical names, else a map.
"""

from __future__ import annotations

import io
import json
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyarrow as pa

from yawq.errors import InputError
from yawq.io.formats.table import TableReader
from yawq.io.logger_csv import FIELD_UNIT, META_LOGGER
from yawq.io.mapping import ChannelMap, ChannelSpec
from yawq.io.protocol import LoadedLog
from yawq.io.tabular import read_text_file, table_to_signals

#: how a VBO file starts: its creation line, or (some exports) the header section
MAGIC = (b"File created on", b"[header]")
#: the units VBOX documents for its standard channels (short names, lower case)
STANDARD_UNITS: dict[str, str] = {
    "sats": "", "time": "s", "lat": "arcmin (north +)", "long": "arcmin (west +)",
    "velocity": "km/h", "heading": "deg", "height": "m", "vert-vel": "km/h",
    "vertvel": "km/h", "yawrate": "deg/s", "yaw_rate": "deg/s", "latacc": "g",
    "longacc": "g", "lat_acc": "g", "long_acc": "g", "x_accel": "g", "y_accel": "g",
    "z_accel": "g", "tsample": "s", "avitime": "ms", "distance": "m",
}  # fmt: skip
#: channels read from standard VBOX columns when no map names them: channel → column
DEFAULT_COLUMNS = {"time": "time", "u": "velocity"}
#: a unit word ending a [header] name → the unit (``velocity kmh``, ``lat accel g``)
HEADER_UNITS = {"kmh": "km/h", "km/h": "km/h", "mph": "mph", "m/s": "m/s", "g": "g",
                "deg": "deg", "deg/s": "deg/s", "m": "m", "knots": "knots"}  # fmt: skip
SECONDS_PER_DAY = 86_400.0


@dataclass
class VboLayout:
    """The sections of a VBO file before its data."""

    columns: list[str]
    units: list[str]
    data_start: int  # byte offset of the first data row
    data_line: int  # its line number (1-based)
    meta: dict[str, Any] = field(default_factory=dict)


def _text(raw: bytes) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:  # VBOX writes cp1252 (the ¬ of [laptiming])
        return raw.decode("cp1252", errors="replace")


def find_layout(raw: bytes, source: str) -> VboLayout:
    """The sections up to ``[data]``; a file without ``[column names]`` or ``[data]``
    is an error saying which is missing."""
    at = re.search(rb"^\[data\][ \t]*\r?$", raw, re.MULTILINE)
    if at is None:
        raise InputError("not a readable VBO file: no [data] section; truncated?", source)
    head = _text(raw[: at.start()])
    end = raw.find(b"\n", at.start())
    data_start = len(raw) if end < 0 else end + 1
    sections: dict[str, list[str]] = {}
    current: list[str] | None = None
    first = ""
    for line in head.splitlines():
        s = line.strip()
        if s.startswith("[") and s.endswith("]"):
            current = sections.setdefault(s[1:-1].strip().lower(), [])
        elif current is not None:
            if s:
                current.append(s)
        elif s and not first:
            first = s
    names = sections.get("column names")
    if not names:
        raise InputError("not a readable VBO file: no [column names] section", source)
    columns = " ".join(names).split()
    if len(set(columns)) != len(columns):
        dup = next(c for c in columns if columns.count(c) > 1)
        raise InputError(f"not a readable VBO file: column {dup!r} is named twice", source)
    meta: dict[str, Any] = {"Format": "Racelogic VBO"}
    if first.lower().startswith("file created on"):
        meta["File created on"] = first[len("file created on") :].strip()
    if sections.get("comments"):
        meta["Comments"] = sections["comments"]
    units = _units(columns, sections.get("header", []), sections.get("channel units", []))
    return VboLayout(columns, units, data_start, head.count("\n") + 2, meta)


def _header_unit(name: str) -> str:
    words = name.split()
    return HEADER_UNITS.get(words[-1].lower(), "") if len(words) > 1 else ""


def _units(columns: list[str], header: list[str], written: list[str]) -> list[str]:
    """Each column's unit: ``[channel units]`` (one per column, or for the last ones),
    else the unit ending its ``[header]`` name, else VBOX's for a standard channel."""
    units = [STANDARD_UNITS.get(c.lower(), "") for c in columns]
    if len(header) == len(columns):
        units = [_header_unit(h) or u for h, u in zip(header, units, strict=True)]
    if 0 < len(written) <= len(columns):
        tail = len(columns) - len(written)
        for i, u in enumerate(written):
            if u.lower() not in ("(null)", "null", "-"):
                units[tail + i] = u
    return units


def _clock_seconds(hhmmss: np.ndarray) -> np.ndarray:
    """``HHMMSS.SS`` (UTC) as seconds since that midnight; a step back of more than
    12 h is the midnight passed (+24 h from there on)."""
    hours = np.floor(hhmmss / 10_000.0)
    minutes = np.floor(hhmmss / 100.0) - hours * 100.0
    seconds = hhmmss - hours * 10_000.0 - minutes * 100.0
    t = hours * 3600.0 + minutes * 60.0 + seconds
    wraps = np.concatenate([[0.0], np.cumsum(np.diff(t) < -SECONDS_PER_DAY / 2)])
    out: np.ndarray = t + wraps * SECONDS_PER_DAY
    return out


def _rows(body: bytes, layout: VboLayout, source: str) -> Any:
    """The data rows as a pandas frame of float64 columns; a damaged row is an error
    naming its line; a last row cut short (a truncated file) is dropped with a note."""
    import pandas as pd

    names = layout.columns
    kw: dict[str, Any] = {"sep": r"\s+", "header": None, "index_col": False, "engine": "c",
                          "comment": None, "skip_blank_lines": True,
                          "encoding": "latin-1"}  # fmt: skip
    try:
        frame = pd.read_csv(io.BytesIO(body), dtype=np.float64, **kw)
    except pd.errors.EmptyDataError:
        raise InputError("not a readable VBO file: no data rows after [data]", source) from None
    except pd.errors.ParserError as exc:
        msg = str(exc).strip().splitlines()[-1]
        got = re.search(r"Expected (\d+) fields in line (\d+)", msg)
        if got is not None and int(got.group(1)) < len(names):  # the first row is short
            raise InputError(
                f"damaged VBO data row at line {layout.data_line}: {got.group(1)} values for "
                f"{len(names)} columns",
                source,
            ) from None
        where = f" at line {int(got.group(2)) + layout.data_line - 1}" if got else ""
        raise InputError(f"damaged VBO data row{where} ({msg})", source) from None
    except (ValueError, TypeError):
        text = pd.read_csv(io.BytesIO(body), dtype=str, keep_default_na=False, **kw)
        for i, col in enumerate(names[: text.shape[1]]):
            cells = text[i]
            bad = pd.to_numeric(cells, errors="coerce").isna() & (cells != "")
            if bad.any():
                k = int(np.argmax(bad.to_numpy()))
                raise InputError(
                    f"VBO column '{col}' holds {cells.iloc[k]!r} at line "
                    f"{layout.data_line + k}, not a number",
                    source,
                ) from None
        raise InputError("not a readable VBO file: its data rows are not numbers", source) from None
    if frame.empty:
        raise InputError("not a readable VBO file: no data rows after [data]", source)
    if frame.shape[1] > len(names):  # the first row is long (pandas takes its count)
        extra = frame.iloc[:, len(names) :].notna().to_numpy().any(axis=1)
        k = int(np.argmax(extra))
        have = int(frame.iloc[k].notna().sum())
        raise InputError(
            f"damaged VBO data row at line {layout.data_line + k}: {have} values for "
            f"{len(names)} columns",
            source,
        )
    if frame.shape[1] < len(names):
        raise InputError(
            f"the VBO data rows have {frame.shape[1]} values for the {len(names)} columns of "
            "[column names]",
            source,
        )
    frame.columns = names
    short = frame.isna().to_numpy().any(axis=1)
    if short.any():
        k = int(np.argmax(short))
        if k < len(frame) - 1:
            have = int((~frame.iloc[k].isna()).sum())
            raise InputError(
                f"damaged VBO data row at line {layout.data_line + k}: {have} values for "
                f"{len(names)} columns",
                source,
            )
        frame = frame.iloc[:-1]
        layout.meta["Truncated"] = "the last data row was cut short and is dropped"
    return frame


def read_vbo_table(source: str, data: bytes | None = None) -> pa.Table:
    """A VBO file as a table: float64 columns with their units (field metadata ``unit``),
    ``time`` in s since UTC midnight, the header's metadata in ``yawq.logger``."""
    raw = read_text_file(source, data, "VBO")
    layout = find_layout(raw, source)
    frame = _rows(raw[layout.data_start :], layout, source)
    cols = {c: frame[c].to_numpy(np.float64) for c in layout.columns}
    units = dict(zip(layout.columns, layout.units, strict=True))
    if "time" in cols:
        cols["time"] = _clock_seconds(cols["time"])
        units["time"] = "s"
        layout.meta["time"] = "UTC seconds since midnight (HHMMSS.SS in the file)"
    fields = [
        pa.field(c, pa.float64(), metadata={FIELD_UNIT: units[c].encode()} if units[c] else None)
        for c in layout.columns
    ]
    schema = pa.schema(fields, metadata={META_LOGGER: json.dumps(layout.meta).encode()})
    return pa.table([pa.array(cols[c]) for c in layout.columns], schema=schema)


def with_vbox_defaults(cmap: ChannelMap, table: pa.Table) -> ChannelMap:
    """``cmap`` with ``time`` and ``u`` from VBOX's standard columns where the map does not
    name them and no column has the canonical name."""
    have = set(table.column_names)
    specs = dict(cmap.channels)
    for channel, column in DEFAULT_COLUMNS.items():
        if channel not in specs and column in have and (channel == column or channel not in have):
            specs[channel] = ChannelSpec(channel, column)
    return ChannelMap(specs, cmap.align, cmap.source, cmap.dbc)


class VboReader(TableReader):
    """Racelogic VBOX ``.vbo`` files."""

    name = "vbo"
    suffixes = (".vbo",)
    magic = MAGIC

    def table(self, path: str, data: bytes | None = None) -> tuple[pa.Table, dict[str, Any]]:
        return read_vbo_table(path, data), {}

    def read(
        self,
        path: str,
        channel_map: ChannelMap | None,
        *,
        fallback_map: ChannelMap | None = None,
        sort_time: bool = False,
        data: bytes | None = None,
        salvage: bool = False,
    ) -> LoadedLog:
        table, _ = self.table(path, data)
        cmap = channel_map or fallback_map or ChannelMap()
        signals = table_to_signals(table, path, with_vbox_defaults(cmap, table), sort_time)
        if "Truncated" in signals.provenance.get("logger", {}):
            signals.warnings.append("truncated: the last data row was cut short and is dropped")
        return LoadedLog(signals, self.name, None, None, {})


VBO = VboReader()
