"""CSV exports of data loggers: a metadata block, a names row, a units row.

MoTeC i2 and AiM Race Studio write the same layout (AiM took MoTeC's)::

    "Format","AiM CSV File"            ← or "MoTeC CSV File"
    "Session","Fuji GP Sh"
    "Vehicle","SFJ"
    ...
    "Sample Rate","20"
    "Beacon Markers","145.982","266.988",...
                                       ← blank line
    "Time","GPS Speed","steering",...  ← names
    "s","km/h","deg",...               ← units
                                       ← blank line
    "0.000","10.5805","-21.9",...      ← data

Other tools write a names row and a units row only. Either way the units row is
the file's units: a mapped channel whose map gives no unit takes the file's
(:mod:`yawq.io.file_units`; one yawq does not know is an error naming it), and a
map's unit that differs overrides it with a note. The metadata are kept in the
provenance (``logger``), with the beacon markers (lap times, s) as numbers.

A generic CSV counts as having a units row when its second row holds no number
and at least one unit yawq knows, and its third row holds numbers.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
from dataclasses import dataclass, field
from typing import Any

import pyarrow as pa
import pyarrow.csv as pacsv

from ..errors import InputError
from .file_units import UNIT_ALIASES, normalized_unit, unit_in_force
from .mapping import ChannelSpec

#: the first cell of a MoTeC / AiM export and the formats it names
FORMAT_KEY = "Format"
#: schema metadata key of the export's metadata (JSON), and field metadata key of units
META_LOGGER = b"yawq.logger"
FIELD_UNIT = b"unit"
#: how many leading lines may be the metadata block, at most
MAX_META_LINES = 200


@dataclass
class LoggerExport:
    """The parts of an export: names, units (as written) and where the data start."""

    names: list[str]
    units: list[str]
    data_start: int  # byte offset of the first data row
    meta: dict[str, Any] = field(default_factory=dict)


def _rows(text: str) -> list[list[str]]:
    return list(csv.reader(io.StringIO(text)))


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _known_unit(cell: str) -> bool:
    return normalized_unit(cell) in UNIT_ALIASES


def find_export(raw: bytes) -> LoggerExport | None:
    """The layout of a logger export or a names + units CSV; None for a plain CSV."""
    head = raw[: 1 << 16]
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError:  # a cut multi-byte character at the end, or not UTF-8
        text = head.decode("utf-8", errors="replace")
    lines = text.splitlines(keepends=True)
    if not lines:
        return None
    first = next(iter(_rows(lines[0])), [])
    if len(first) > 1 and first[0].strip() == FORMAT_KEY and "CSV File" in first[1]:
        return _block_export(lines)  # "AiM CSV File", "MoTeC CSV File": not a column "Format"
    return _units_row(lines)


def _size(line: str) -> int:
    """The line's length in the file (a replaced undecodable byte counts as one)."""
    return len(line.encode("utf-8")) - 2 * line.count("\ufffd")


def _block_export(lines: list[str]) -> LoggerExport | None:
    meta: dict[str, Any] = {}
    offset = 0
    i = 0
    while i < min(len(lines), MAX_META_LINES) and lines[i].strip():
        row = next(iter(_rows(lines[i])), [])
        if row:
            values = [c for c in row[1:] if c != ""]
            meta[row[0].strip()] = values[0] if len(values) == 1 else values
        offset += _size(lines[i])
        i += 1
    while i < len(lines) and not lines[i].strip():  # blank lines before the names
        offset += _size(lines[i])
        i += 1
    if i + 1 >= len(lines):
        return None
    names = next(iter(_rows(lines[i])), [])
    units = next(iter(_rows(lines[i + 1])), [])
    offset += _size(lines[i]) + _size(lines[i + 1])
    markers = meta.get("Beacon Markers")
    if isinstance(markers, str):
        markers = [markers]
    if isinstance(markers, list):
        meta["Beacon Markers"] = [float(m) for m in markers if _is_number(m)]
    return LoggerExport(names, units, offset, meta)


def _units_row(lines: list[str]) -> LoggerExport | None:
    if len(lines) < 3:
        return None
    rows = [next(iter(_rows(line)), []) for line in lines[:3]]
    names, units, data = rows
    if not names or len(units) != len(names) or len(data) != len(names):
        return None
    cells = [c.strip() for c in units if c.strip()]
    if not cells or any(_is_number(c) for c in cells) or not any(_known_unit(c) for c in cells):
        return None
    if not any(_is_number(c) for c in data):
        return None
    offset = _size(lines[0]) + _size(lines[1])
    return LoggerExport(names, units, offset)


def read_export(raw: bytes, layout: LoggerExport, name: str) -> pa.Table:
    """The data rows as a table whose fields carry their units (field metadata
    ``unit``) and whose schema carries the metadata block (``yawq.logger``)."""
    body = raw[layout.data_start :]
    names = [n.strip() for n in layout.names]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise InputError(f"duplicate column name {dup!r} in the export's names row", name)
    try:
        table = pacsv.read_csv(
            io.BytesIO(body),
            read_options=pacsv.ReadOptions(column_names=names),
            parse_options=pacsv.ParseOptions(newlines_in_values=False, ignore_empty_lines=True),
            convert_options=pacsv.ConvertOptions(strings_can_be_null=True),
        )
    except (pa.ArrowInvalid, UnicodeDecodeError) as exc:
        msg = str(exc).splitlines()[0]
        raise InputError(f"not a readable logger CSV export ({msg})", name) from None
    fields = [
        f.with_metadata({FIELD_UNIT: u.strip().encode("utf-8")}) if u.strip() else f
        for f, u in zip(table.schema, layout.units + [""] * len(names), strict=False)
    ]
    meta = {META_LOGGER: json.dumps(layout.meta).encode("utf-8")} if layout.meta else None
    return table.cast(pa.schema(fields, metadata=meta))


def column_unit(table: pa.Table, column: str) -> str | None:
    """The unit a logger export wrote for ``column`` (None: none written)."""
    md = table.schema.field(column).metadata or {}
    unit = md.get(FIELD_UNIT)
    return None if unit is None else unit.decode("utf-8")


def logger_metadata(table: pa.Table) -> dict[str, Any] | None:
    """The export's metadata block (session, vehicle, date, beacon markers...)."""
    md = table.schema.metadata or {}
    raw = md.get(META_LOGGER)
    if raw is None:
        return None
    out: dict[str, Any] = json.loads(raw)
    return out


def with_file_unit(
    spec: ChannelSpec, table: pa.Table, warnings: list[str], source: str
) -> ChannelSpec:
    """``spec`` with the unit the file wrote for its column when the map gives none; a
    map's unit that differs from the file's wins, with a note in ``warnings``."""
    if spec.field not in table.column_names:
        return spec
    written = column_unit(table, spec.field)
    if written is None:
        return spec
    unit = unit_in_force(
        spec.name, spec.unit, written, source, warnings,
        what=f"column '{spec.field}'", where="the file's units row", whose="file",
    )  # fmt: skip
    return spec if unit == spec.unit else dataclasses.replace(spec, unit=unit)
