"""The annotated Parquet file: the log as logged plus the verdict.

Every input column keeps its name, type and values (the clock too, in its own unit
and epoch); beside them yawq writes its own columns, named ``yawq_<what>``
(:func:`~yawq.io.tabular.free_name`: ``yawq_yawq_<what>`` where the input has that
name): the relative time, the conditioned SI signals the measures used and the
per-sample verdict. In yawq's columns an undefined value is an Arrow null (never
NaN, never -1). Every field carries its unit in its Arrow field metadata (``unit``),
each of yawq's a ``description``; the file metadata ``yawq.columns`` maps what each
of yawq's columns holds to its name, and ``yawq.channels`` is a channel map of the
file's own columns, so that the file analysed again gives the same signals
(docs/notes/annotated-parquet.md)."""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray

from ..arrowconv import as_arrow, from_numpy, from_strings
from ..channels import REGISTRY, UNITS
from ..io.tabular import META_COLUMNS, META_MAP, META_VEHICLE, arrow_path, free_name
from ..measures import STATES, state_index
from ..pipeline import Result
from ..report import settings
from ..signals import Logged, Provenance, Signals


def meta_text(text: str) -> str:
    """``text`` as file metadata (Parquet key-value, MCAP Metadata records) holds it:
    valid UTF-8, an undecodable byte of a file name (a lone surrogate) written
    ``\\udce9``, as JSON writes it."""
    return text.encode("utf-8", "backslashreplace").decode("utf-8")


def parquet_meta(obj: dict[str, Any]) -> dict[bytes, bytes]:
    """Parquet key-value metadata (UTF-8): strings as they are, anything else as JSON,
    through :func:`meta_text`."""
    return {
        k.encode(): meta_text(v if isinstance(v, str) else json.dumps(v)).encode("utf-8")
        for k, v in obj.items()
    }


#: Parquet metadata key linking an annotated file to the summary JSON written with it
META_SUMMARY_SHA256 = "yawq.summary_sha256"
#: field metadata keys: the unit of the values, what a yawq column holds, and the
#: canonical channel an input column is mapped to
FIELD_UNIT, FIELD_DESCRIPTION, FIELD_CHANNEL = b"unit", b"description", b"channel"


@dataclass(frozen=True)
class Clock:
    """How the samples are stamped on the log's clock: ``origin_ns`` + the sample's time."""

    origin_ns: int
    kind: str  # "log": the log's own clock | "relative": since the first sample

    def stamps(self, time_s: NDArray[np.float64]) -> NDArray[np.uint64]:
        """The stamp of each sample [ns]."""
        rel = np.rint(np.asarray(time_s, dtype=np.float64) * 1e9).astype(np.int64)
        return (rel + self.origin_ns).astype(np.uint64)


def log_clock(time_origin_s: float, provenance: Provenance) -> Clock:
    """The log's own clock: for a message log, the exact first instant of the aligned
    span (``provenance.align.span_ns``, on the clock its messages had); else the time
    origin in s (:attr:`yawq.signals.Signals.time_origin`, to float64 precision: about
    0.2 µs for epoch stamps). A log whose clock starts before 0 (MCAP stores no
    negative stamps) is stamped from 0 at its first sample instead."""
    span = (provenance.get("align") or {}).get("span_ns")
    origin = round(time_origin_s * 1e9)
    start = span[0] if isinstance(span, list | tuple) and span else None
    if isinstance(start, int) and abs(start - origin) <= 1000:  # not re-based since
        origin = start
    if origin < 0:
        return Clock(0, "relative")
    return Clock(origin, "log")


#: what each of yawq's verdict columns holds (its ``description``) and its unit
VERDICT: dict[str, tuple[str, str]] = {
    "eps_d": ("-", "dynamic normalised yaw impulse ε_d (eq. 1); null where it cannot be computed"),
    "eps_n": ("-", "neutral kinematic yaw impulse ε_n (eq. 15); null where it cannot be computed"),
    "q": ("-", "Q = ε_d / ε_n; null where ε_d or ε_n is"),
    "q_s": ("-", "Q_s: -1 under, 0 neutral, +1 over-steer; null where the state is undefined"),
    "q_reliable": ("-", "false where |ε_n| is small or ε_d, ε_n differ in sign"),
    "confidence": ("-", "chance the noise did not flip the call (0.5-1); null where undefined"),
    "state": ("-", "under | neutral | over | undefined (after the minimum-segment rule)"),
    "bridged": ("-", "true where the state comes from the minimum-segment rule, not the "
                     "sample's own verdict"),
    "segment": ("-", "index of the run of equal state the sample belongs to"),
    "event": ("-", "the event (corner, reversal or step) the sample belongs to; null outside "
                   "events"),
}  # fmt: skip


def _field(name: str, column: Any, unit: str, **more: str) -> tuple[pa.Field, Any]:
    meta = {FIELD_UNIT: unit.encode("utf-8")}
    meta.update({k.encode(): meta_text(v).encode("utf-8") for k, v in more.items()})
    arr = as_arrow(column)
    return pa.field(name, arr.type, metadata=meta), arr


def nullable(x: NDArray[Any]) -> pa.Array:
    """A float array with nulls where it is not finite (the values stay in the buffer,
    shared, not copied); an integer array as it is."""
    x = np.asarray(x)
    if x.dtype.kind != "f":
        return from_numpy(x)
    bad = ~np.isfinite(x)
    return from_numpy(x, mask=bad if bad.any() else None)


def _relative_time(time: NDArray[np.float64]) -> NDArray[np.float64]:
    """The analysis time (s since :attr:`Signals.time_origin`) with a first stamp of -0.0
    written +0.0 (stamps rise strictly: only the first can be zero)."""
    if time.size and time[0] == 0.0 and np.signbit(time[0]):
        time = time.copy()
        time[0] = 0.0
    return time


def input_columns(sig: Signals) -> dict[str, tuple[Any, str, str]]:
    """The input columns as logged, in the input's order: ``{name: (values, unit,
    channel)}`` (channel "" for one not mapped)."""
    cols: dict[str, tuple[Any, str, str]] = {}
    for name, lg in sig.logged.items():
        cols[name] = (_logged_values(lg), lg.unit, lg.channel)
    for name, values in sig.passthrough.items():
        if name not in cols:
            cols[name] = (values, sig.units.get(name, ""), "")
    order = sig.provenance.get("columns")
    if isinstance(order, list) and sig.provenance.get("reader") == "table":
        at = {c: i for i, c in enumerate(order)}
        cols = dict(sorted(cols.items(), key=lambda kv: at.get(kv[0], len(at))))
    return cols


def _logged_values(lg: Logged) -> Any:
    """An input column: as read (Arrow), or turned back from the grid's SI values with
    nulls where the channel had none (a gap)."""
    values = lg.column()
    return values if isinstance(values, pa.Array | pa.ChunkedArray) else nullable(values)


def annotated_table(result: Result, summary_sha256: str | None = None) -> pa.Table:
    """The annotated table of one analysis: the input columns as logged, then
    ``yawq_time``, the conditioned signals ``yawq_<channel>`` (SI), the axle forces
    where they were not logged, and the verdict ``yawq_eps_d``, ``yawq_eps_n``,
    ``yawq_q``, ``yawq_q_s``, ``yawq_q_reliable``, ``yawq_confidence``, ``yawq_state``
    (dictionary), ``yawq_bridged``, ``yawq_segment`` and ``yawq_event``.

    ``summary_sha256``: the SHA-256 (hex) of the summary JSON file written
    beside it, recorded as ``yawq.summary_sha256`` so that a reader can tell
    whether the two come from the same run."""
    sig = result.signals
    fields: list[pa.Field] = []
    arrays: list[Any] = []
    inputs = input_columns(sig)
    for name, (values, unit, channel) in inputs.items():
        extra = {"channel": channel} if channel else {}
        f, a = _field(name, values, unit, **extra)
        fields.append(f)
        arrays.append(a)
    taken = set(inputs)
    names: dict[str, str] = {}  # what → its column name

    def add(what: str, values: Any, unit: str, description: str) -> None:
        name = free_name(what, taken)
        taken.add(name)
        names[what] = name
        f, a = _field(name, values, unit, description=description)
        fields.append(f)
        arrays.append(a)

    clock = log_clock(sig.time_origin, sig.provenance)
    if not any(lg.channel == "time" for lg in sig.logged.values()):
        stamps = clock.stamps(sig.time).view(np.int64)
        add("clock_ns", stamps, "ns", f"stamp on the log's own clock ({clock.kind}); the input "
            "has no time column on this grid")  # fmt: skip
    add("time", _relative_time(sig.time), "s", "time yawq used: s from the first sample "
        "(a resampled log: from the start of the span all channels share)")  # fmt: skip
    for ch, values in sig.channels.items():
        c = REGISTRY[ch]
        add(ch, nullable(values), c.unit, f"{c.meaning} as yawq used it (SI, ISO 8855 signs, "
            "after unit conversion, derivation and the low-pass)")  # fmt: skip
    if result.forces.method != "logged":
        how = f"from {result.forces.method}"
        add("fy_front", nullable(result.forces.front), "N", f"front axle lateral force, {how}")
        add("fy_rear", nullable(result.forces.rear), "N", f"rear axle lateral force, {how}")
    # dictionary indices follow STATES: 0 under, 1 neutral, 2 over, 3 undefined
    state_idx = state_index(result.state)
    bridged = result.bridged
    event = None if result.events is None else result.events.sample_event
    verdict: dict[str, Any] = {
        "eps_d": nullable(result.eps_d),
        "eps_n": nullable(result.eps_n),
        "q": nullable(result.q),
        "q_s": nullable(result.q_s),
        "q_reliable": result.q_reliable,
        "confidence": nullable(result.confidence),
        "state": pa.DictionaryArray.from_arrays(from_numpy(state_idx), from_strings(STATES)),
        "bridged": bridged if bridged.size == state_idx.size else np.zeros(state_idx.size, bool),
        "segment": result.segment.astype(np.int32),
    }
    if event is not None:
        event = np.asarray(event, dtype=np.int32)
        outside = event < 0
        verdict["event"] = from_numpy(event, mask=outside if outside.any() else None)
    for what, values in verdict.items():
        unit, description = VERDICT[what]
        add(what, values, unit, description)
    sett = settings(result)
    meta: dict[str, Any] = {
        "yawq.settings": sett,
        META_VEHICLE: result.vehicle.to_dict(),
        "yawq.version": sett["yawq_version"],
        "yawq.source": sig.source,
        "yawq.epsilon": repr(result.options.epsilon),
        META_COLUMNS: names,
    }
    own_map = reanalysis_map(sig, inputs, names.get("clock_ns"))
    if own_map is not None:
        meta[META_MAP] = own_map
    if "v_source" in sig.provenance:  # logged | beta | estimated (yawq.lateral)
        meta["yawq.v_source"] = sig.provenance["v_source"]
    if summary_sha256 is not None:
        meta[META_SUMMARY_SHA256] = summary_sha256
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=parquet_meta(meta)))


def reanalysis_map(
    sig: Signals, inputs: dict[str, tuple[Any, str, str]], clock: str | None
) -> dict[str, Any] | None:
    """A channel map of the annotated file's own columns (``yawq.channels``): analysed
    again, it reads the channels the input gave. A table's map as it was (its columns
    keep their names; their units are in the field metadata); for a resampled log
    (message topics, MDF channels, a multi-rate table), the logged columns by their
    names with the unit, scale, sign and offset that make the SI channels, the clock
    ``yawq_clock_ns`` where the input has none on the grid, no topics and no
    ``[align]`` (the file is on one time base). None for signals without logged
    columns (built in Python)."""
    if not sig.logged:
        return None
    used = sig.provenance.get("map")
    on_rows = any(lg.channel == "time" for lg in sig.logged.values())
    if sig.provenance.get("reader") == "table" and on_rows and isinstance(used, dict):
        return used
    channels: dict[str, Any] = {}
    for name, lg in sig.logged.items():
        if name not in inputs or lg.channel in channels:
            continue
        if lg.channel == "time":
            channels["time"] = {"field": name, "unit": lg.unit}
            continue
        dim = REGISTRY[lg.channel].dimension
        entry: dict[str, Any] = {"field": name}
        factor = lg.factor
        if lg.unit in UNITS[dim]:
            entry["unit"] = lg.unit
            factor /= UNITS[dim][lg.unit]
        if factor != 1.0:
            entry["scale"] = factor
        if lg.offset:
            entry["offset"] = lg.offset
        channels[lg.channel] = entry
    if "time" not in channels and clock is not None:
        channels["time"] = {"field": clock, "unit": "ns"}
    return {"channels": channels, "align": {}}


def yawq_columns(table: pa.Table | pa.Schema) -> dict[str, str]:
    """What each of yawq's columns of an annotated table holds → its name (``yawq.columns``);
    for a file written before yawq's columns had their prefix, the plain names it has."""
    schema = table if isinstance(table, pa.Schema) else table.schema
    raw = (schema.metadata or {}).get(META_COLUMNS.encode())
    if raw is not None:
        try:
            names = json.loads(raw)
        except ValueError:
            names = None
        if isinstance(names, dict):
            return {str(k): str(v) for k, v in names.items() if v in schema.names}
    old = ("time", *REGISTRY, *VERDICT)
    return {n: n for n in old if n in schema.names}


#: Parquet writer settings: zstd; dictionary encoding only for text (state) columns:
#: trying dictionaries on float columns costs time for nothing; float columns byte-stream
#: split (their bytes grouped by significance before zstd): at 1 M samples of a track
#: log the annotated file is written in half the time and is a quarter smaller
#: (benchmarks/annotated_parquet.py)
def parquet_options(table: pa.Table) -> dict[str, Any]:
    """The ``pq.write_table`` keyword arguments yawq uses for ``table``."""
    text = [
        f.name for f in table.schema if pa.types.is_dictionary(f.type) or pa.types.is_string(f.type)
    ]
    floats = [f.name for f in table.schema if pa.types.is_floating(f.type)]
    return {"compression": "zstd", "use_dictionary": text, "use_byte_stream_split": floats}


def write_parquet(table: pa.Table, path: Path) -> None:
    """Parquet with :func:`parquet_options`; a path holding an undecodable byte of a
    file name (not UTF-8, which pyarrow wants) is opened by its bytes."""
    name = str(path)
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        with pa.OSFile(os.fsencode(name), "wb") as f:
            pq.write_table(table, f, **parquet_options(table))
        return
    pq.write_table(table, name, **parquet_options(table))


def summary_matches(annotated: str | Path, summary: str | Path) -> bool:
    """Whether an annotated Parquet file and a summary JSON file were written
    by the same run (the SHA-256 recorded in the one is the other's)."""
    with pa.OSFile(arrow_path(annotated)) as f:
        meta = pq.read_schema(f).metadata or {}
    want = meta.get(META_SUMMARY_SHA256.encode())
    have = hashlib.sha256(Path(summary).read_bytes()).hexdigest()
    return want is not None and want.decode() == have
