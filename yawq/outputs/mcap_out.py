"""The annotated MCAP file ``<stem>.yawq.mcap``: the verdict of every sample as a
JSON message on ``/yawq/verdict`` and the summary once on ``/yawq/summary``,
stamped on the log's own clock, for Foxglove and PlotJuggler; for an MCAP input,
optionally with the input's own schemas, channels, messages, metadata and
attachments copied beside them.

Messages are JSON (``message_encoding = "json"``) with a ``jsonschema`` schema
that Foxglove's JSON-schema parser accepts (one type per property, objects
with properties, arrays with typed items; it rejects ``"null"`` and type
lists), and every message validates against its channel's schema: a value that
is undefined (NaN, infinity, null) is left out of the message, its key not
``required``. The summary message is the summary JSON in that form
(:func:`foxglove_form`).

The file is assembled here from :mod:`mcap`'s records and opcodes rather than
through ``mcap.writer.Writer``, whose ``add_message`` is a Python call per
message: the JSON text of a block of samples is formatted column by column
(numbers by orjson, one call per column, in their shortest round-trip form, so
``float(text)`` is the very value; fields of few values as words taken by code),
the 31-byte message record headers are one numpy structured array, and the two
are joined by Arrow into the records of a few chunks (no Python loop over
samples). Chunks are zstd-compressed and indexed (chunk and message indexes,
statistics, summary offsets, CRCs), like the library writer's. The file is the
same, byte for byte, for the same input.
Copied input chunks are copied byte for byte, compressed as they are, with
their message indexes; only the file offsets in their chunk indexes change.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import io
import json
import math
import os
import struct
import zlib
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import IO, Any, TypeVar

import numpy as np
import orjson
import pyarrow as pa
import pyarrow.compute as pc
import zstandard
from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import (
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.summary import Summary as McapSummary
from numpy.typing import NDArray

from .. import __version__
from ..arrowconv import from_numpy, from_strings, null, null_mask, numpy_dtype, to_f64, values
from ..arrowconv import text as as_text
from ..errors import InputError
from ..io.bulk.core import BulkUnavailableError
from ..io.bulk.mcap_index import decompress_records, read_chunk_header
from ..measures import STATES, State
from ..pipeline import Result
from .annotated import Clock, annotated_table, log_clock, meta_text, yawq_columns
from .files import json_safe, summary_json_text

VERDICT_TOPIC = "/yawq/verdict"
SUMMARY_TOPIC = "/yawq/summary"
VERDICT_SCHEMA_NAME = "yawq.Verdict"
SUMMARY_SCHEMA_NAME = "yawq.Summary"
#: the MCAP metadata record describing how the file was made
METADATA_NAME = "yawq.output"
#: verdict messages per chunk (about 3.4 MB of JSON before compression, 0.4 MB after:
#: fewer, larger chunks cost less per message to format and join)
MESSAGES_PER_CHUNK = 16384
#: chunks whose messages are formatted and joined together (the Python work per call
#: is spread over 64 Ki messages); each is compressed on its own
CHUNKS_PER_BLOCK = 4
#: threads that build chunks (format, join, compress) while the file is written
THREADS = min(4, os.cpu_count() or 1)
#: zstd level of the verdict chunks: level 1 compresses the JSON text within a few %
#: of level 3 (the library's default) in half the time
ZSTD_LEVEL = 1

MAGIC = b"\x89MCAP0\r\n"
#: a Message record's fixed part: opcode, record length, channel id, sequence,
#: log time, publish time (31 bytes, packed), then the data
_MESSAGE_HEAD = np.dtype(
    [("op", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"),
     ("log_time", "<u8"), ("publish_time", "<u8")]
)  # fmt: skip
_MESSAGE_FIXED = _MESSAGE_HEAD.itemsize - 9  # the record length counts what follows opcode+length
_INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])
_T = TypeVar("_T")


@dataclass(frozen=True)
class VerdictField:
    """One key of a ``/yawq/verdict`` message, from one annotated-table column."""

    column: str  # in the annotated table
    key: str  # in the JSON message
    description: str


#: the candidate fields, in message order; a message carries those whose column the
#: annotated table has (so a column added to the table, e.g. ``event``, is picked up here
#: by adding it to this list; its JSON type follows the column's Arrow type)
VERDICT_FIELDS = (
    VerdictField("time", "time", "s since the log's first sample; the message's log_time and "
                 "publish_time are the same instant in ns on the log's own clock"),
    VerdictField("state", "state", "under | neutral | over | undefined"),
    VerdictField("state", "state_code", "-1 under, 0 neutral, 1 over, 2 undefined"),
    VerdictField("q_s", "q_s", "Q_s: -1 under, 0 neutral, +1 over; absent where the sample is undefined"),
    VerdictField("q", "q", "Q = eps_d / eps_n; absent where undefined (NaN)"),
    VerdictField("eps_d", "eps_d", "dynamic normalised yaw impulse eps_d (eq. 1); absent where not finite"),
    VerdictField("eps_n", "eps_n", "neutral kinematic yaw impulse eps_n (eq. 15); absent where not finite"),
    VerdictField("q_reliable", "q_reliable", "false where |eps_n| is small or eps_d, eps_n differ in sign"),
    VerdictField("confidence", "confidence", "chance the noise did not flip the call (0.5-1); absent where undefined (NaN)"),
    VerdictField("bridged", "bridged", "true where the state comes from the minimum-segment rule: the sample itself was undefined (within the noise, or at a zero crossing of the yaw moment or slip sum) and takes the state around it"),
    VerdictField("segment", "segment", "index of the run of equal state the sample belongs to"),
    VerdictField("event", "event", "the event (manoeuvre: corner, reversal or step) the sample belongs to; -1 outside events"),
)  # fmt: skip


# -- JSON text of whole columns ----------------------------------------------------------


def _json_type(typ: pa.DataType) -> str:
    """The JSON-schema type of an Arrow column's values."""
    if pa.types.is_dictionary(typ):
        return _json_type(typ.value_type)
    if pa.types.is_boolean(typ):
        return "boolean"
    if pa.types.is_integer(typ):
        return "integer"
    if pa.types.is_floating(typ):
        return "number"
    if pa.types.is_string(typ) or pa.types.is_large_string(typ):
        return "string"
    raise TypeError(f"no JSON form for a column of type {typ}")


def _words(values: list[Any]) -> pa.Array:
    """The JSON text of each (distinct) value, null for None (binary)."""
    return from_strings(
        [None if v is None else json.dumps(v, ensure_ascii=False).encode() for v in values],
        pa.binary(),
    )


def _float_text(col: pa.Array) -> pa.Array:
    """Shortest round-trip text of each float (``float(text)`` gives the very value),
    null for nulls, NaN and ±inf (binary)."""
    finite = pc.is_finite(col)
    return pc.cast(pc.cast(pc.if_else(finite, col, null(col.type)), pa.string()), pa.binary())


def json_values(col: pa.Array | pa.ChunkedArray) -> pa.Array:
    """The JSON text of every value of a column (``null`` for nulls, NaN and ±inf),
    as a string array, computed by Arrow on the whole column (Arrow's float text:
    shortest round-trip, ``0`` for 0.0). The verdict messages are formatted by
    :func:`_payload_pieces` instead, which is faster for whole chunks."""
    if isinstance(col, pa.ChunkedArray):
        col = col.combine_chunks()
    typ = col.type
    if pa.types.is_floating(typ):
        text = _float_text(col)
    elif pa.types.is_boolean(typ):
        text = pc.take(_words([False, True]), pc.cast(col, pa.int8()))
    elif pa.types.is_integer(typ):
        text = pc.cast(pc.cast(col, pa.string()), pa.binary())
    else:
        _json_type(typ)  # a supported value type
        enc = col if pa.types.is_dictionary(typ) else pc.dictionary_encode(col)
        text = pc.take(_words(enc.dictionary.to_pylist()), enc.indices)
    return pc.fill_null(text.cast(pa.string()), as_text("null"))


# -- the verdict messages of a chunk ---------------------------------------------------------
#
# A message is the join of a few pieces per row (Arrow's binary_join_element_wise, null
# slots skipped), each field's text ending in a comma: ``{"time":`` (in the record header),
# the time, then ``"key":value,`` for each field present; the last comma of each message
# becomes its closing brace once joined. Numbers are formatted by orjson, a whole column
# per call (shortest round-trip floats), and split at its commas; fields of few values
# (state, Q_s, booleans, segment and event numbers within a chunk) are words taken by
# code, and neighbouring ones are one piece (every combination of their words), so that
# a message of the 12 fields is joined from 9 pieces.

#: the most words one coded piece has (neighbouring fields are merged up to it)
MAX_WORDS = 4096
_COMMA, _BRACE = ord(","), ord("}")


def _listed(x: NDArray[Any]) -> pa.Array:
    """``"v,"`` for each element of a 1-D numeric array (binary, no nulls): orjson's
    text of the whole array (floats shortest round-trip, NaN and ±inf ``null``) split
    at its commas, the closing bracket made the last value's comma."""
    n = len(x)
    if n == 0:
        return from_strings([], pa.binary())
    data = bytearray(orjson.dumps(np.ascontiguousarray(x), option=orjson.OPT_SERIALIZE_NUMPY))
    data[-1] = _COMMA
    commas = np.flatnonzero(np.frombuffer(data, np.uint8) == _COMMA)
    if len(commas) != n:  # numbers hold no comma: one per value
        raise AssertionError(f"orjson wrote {len(commas)} values for {n}")
    offsets = np.empty(n + 1, np.int32)
    offsets[0] = 1  # after the [
    offsets[1:] = commas + 1
    return pa.Array.from_buffers(pa.binary(), n, [None, pa.py_buffer(offsets), pa.py_buffer(data)])


def _masked(arr: pa.Array, valid: NDArray[np.bool_]) -> pa.Array:
    """``arr`` (binary, no nulls, offset 0) null where not ``valid``."""
    buffers = arr.buffers()
    return pa.Array.from_buffers(
        pa.binary(), len(arr), [_bits(valid), buffers[1], buffers[2]], int((~valid).sum())
    )


def _bits(valid: NDArray[np.bool_]) -> pa.Buffer:
    return pa.py_buffer(np.packbits(valid, bitorder="little"))


@dataclass(frozen=True)
class _Coded:
    """A piece of few words: row ``i`` is ``words[codes[i]]`` (binary, no nulls; ``""``
    where the field is left out)."""

    words: pa.Array
    codes: NDArray[np.int32]


def _coded(words: pa.Array, codes: NDArray[Any], prefix: bytes = b"") -> _Coded:
    """``prefix`` + each word (a null word: ``""``, the field left out)."""
    if prefix:
        words = pc.binary_join_element_wise(_scalar(prefix), words, _scalar(b""))
    return _Coded(pc.fill_null(words, _scalar(b"")), codes.astype(np.int32, copy=False))


def _then(a: _Coded, b: _Coded) -> _Coded | None:
    """One piece for ``a`` followed by ``b`` (each pair of their words), None when it
    would have more than :data:`MAX_WORDS` words."""
    na, nb = len(a.words), len(b.words)
    if na * nb > MAX_WORDS:
        return None
    left = pc.take(a.words, from_numpy(np.repeat(np.arange(na, dtype=np.int32), nb)))
    right = pc.take(b.words, from_numpy(np.tile(np.arange(nb, dtype=np.int32), na)))
    words = pc.binary_join_element_wise(left, right, _scalar(b""))
    return _Coded(words, a.codes * np.int32(nb) + b.codes)


@functools.lru_cache(maxsize=256)
def _scalar(text: bytes) -> pa.Scalar:
    """A binary scalar (made once: chunks are built from the same few)."""
    return as_text(text)


def _with_null(words: pa.Array, codes: NDArray[Any], col: pa.Array) -> tuple[pa.Array, Any]:
    """``words`` and one more, null (the field left out), coded where ``col`` is null."""
    if col.null_count == 0:
        return words, codes
    codes = np.where(null_mask(col), len(words), codes)
    return pa.concat_arrays([words, pa.nulls(1, pa.binary())]), codes


def _comma(words: pa.Array) -> pa.Array:
    """Each word followed by a comma (null stays null)."""
    return pc.binary_join_element_wise(words, _scalar(b","), _scalar(b""))


def _state_codes(state: pa.Array, key: bytes) -> _Coded:
    """``"state_code":`` + the :class:`~yawq.measures.State` value of each row of the
    annotated table's ``state`` column (a null state is undefined)."""
    codes = {s.label: int(s) for s in State}
    if not pa.types.is_dictionary(state.type):
        state = pc.dictionary_encode(state)
    undefined = int(State.UNDEFINED)
    labels = [*state.dictionary.to_pylist(), None]
    words = _comma(_words([codes.get(v or "", undefined) for v in labels]))
    index = values(state.indices).astype(np.int32)
    if state.null_count:
        index = np.where(null_mask(state), len(labels) - 1, index)
    return _coded(words, index, key)


def _field(col: pa.Array, f: VerdictField) -> _Coded | pa.Array:
    """One field of every message of a chunk: coded words, or (many values) the text of
    each value, ``"key":`` not included, null where left out."""
    key = json.dumps(f.key).encode() + b":"
    n, typ = len(col), col.type
    if f.key == "state_code":
        return _state_codes(col, key)
    if pa.types.is_floating(typ):
        x = to_f64(col)
        if f.key in _FEW_VALUES and n >= 64:
            enc = pc.dictionary_encode(from_numpy(x))
            if len(enc.dictionary) * 8 <= n:
                words = _comma(_float_text(enc.dictionary))  # as json_values writes them
                return _coded(words, values(enc.indices), key)
        valid = np.isfinite(x)
        text = _listed(x)
        return text if valid.all() else _masked(text, valid)
    if pa.types.is_boolean(typ):
        words, codes = _with_null(_comma(_words([False, True])), values(col).astype(np.int8), col)
        return _coded(words, codes, key)
    if pa.types.is_integer(typ):
        x = values(col).astype(np.int64)
        valid = ~null_mask(col)
        if valid.any():
            lo, hi = int(x[valid].min()), int(x[valid].max())
            if hi - lo < min(MAX_WORDS, max(64, n // 8)):
                words = _listed(np.arange(lo, hi + 1, dtype=np.int64))
                words, codes = _with_null(words, np.where(valid, x - lo, 0), col)
                return _coded(words, codes, key)
        text = _listed(x)
        return text if valid.all() else _masked(text, valid)
    _json_type(typ)  # text: the distinct values JSON-escaped once each
    enc = col if pa.types.is_dictionary(typ) else pc.dictionary_encode(col)
    words, codes = _with_null(_comma(_words(enc.dictionary.to_pylist())), values(enc.indices), enc)
    return _coded(words, codes, key)


#: verdict fields whose floats take few distinct values (Q_s: -1, 0, 1; confidence: 1
#: on a clean log), coded when a chunk has few
_FEW_VALUES = frozenset({"q_s", "confidence"})


@functools.lru_cache(maxsize=64)
def _repeated(text: bytes, n: int) -> pa.Array:
    """``text`` ``n`` times (binary; made once per chunk size: the chunks share it)."""
    offsets = np.arange(n + 1, dtype=np.int32) * len(text)
    return pa.Array.from_buffers(
        pa.binary(), n, [None, pa.py_buffer(offsets), pa.py_buffer(text * n)]
    )


def verdict_fields(table: pa.Table) -> list[VerdictField]:
    """The :data:`VERDICT_FIELDS` whose column ``table`` has, each with the name of that
    column (``yawq_q_s``: :func:`~yawq.outputs.annotated.yawq_columns`)."""
    names = yawq_columns(table)
    return [replace(f, column=names[f.column]) for f in VERDICT_FIELDS if f.column in names]


#: what a message holds for a null of these fields (the annotated table's null
#: convention; the messages keep theirs: -1 outside the events)
_NULL_AS = {"event": -1}


def _column(table: pa.Table, f: VerdictField) -> pa.Array:
    col = table.column(f.column).combine_chunks()
    if f.key in _NULL_AS and col.null_count:
        fill = np.full(1, _NULL_AS[f.key], dtype=numpy_dtype(col.type))
        col = pc.fill_null(col, from_numpy(fill)[0])
    return col


@dataclass(frozen=True)
class Payloads:
    """The messages of a chunk as :func:`_payload_pieces` makes them: each is ``lead``
    followed by the join of ``pieces`` (binary arrays and scalars, null slots skipped),
    whose last byte, a comma, is to become the closing brace."""

    lead: bytes
    pieces: list[Any]


def _payload_pieces(table: pa.Table, fields: Sequence[VerdictField]) -> Payloads:
    """The pieces of one JSON object per row of ``table``; a key whose value is null,
    NaN or infinite is left out. The first field (``time``) must be in every row."""
    n = table.num_rows
    parts: list[_Coded | pa.Array] = [_Coded(from_strings([b"{"]), np.zeros(n, np.int32))]

    def add(part: _Coded | pa.Array) -> None:
        last = parts[-1]
        if isinstance(part, _Coded) and isinstance(last, _Coded):
            merged = _then(last, part)
            if merged is not None:
                parts[-1] = merged
                return
        parts.append(part)

    for i, f in enumerate(fields):
        got = _field(_column(table, f), f)
        if isinstance(got, _Coded):
            add(got)
            continue
        if i == 0 and got.null_count:
            raise ValueError(f"the first verdict field {f.key!r} must be finite in every row")
        key = json.dumps(f.key).encode() + b":"
        if isinstance(parts[-1], _Coded):  # the key joins the words before it
            if got.null_count == 0:
                add(_Coded(from_strings([key]), np.zeros(n, np.int32)))
            else:
                add(_coded(from_strings([None, key]), _valid(got).astype(np.int32)))
        elif got.null_count == 0:
            parts.append(_scalar(key))
        else:  # the key null where the value is: the same validity bitmap
            keys = _repeated(key, n).buffers()
            parts.append(
                pa.Array.from_buffers(pa.binary(), n, [got.buffers()[0], *keys[1:]], got.null_count)
            )
        parts.append(got)
    lead = b""
    first = parts[0]
    if isinstance(first, _Coded) and len(first.words) == 1:
        lead = first.words[0].as_py()
        parts = parts[1:]
    return Payloads(lead, [_taken(p) if isinstance(p, _Coded) else p for p in parts])


def _taken(p: _Coded) -> pa.Array | pa.Scalar:
    """The words of each row (a scalar when there is one word)."""
    if len(p.words) == 1:
        return _scalar(p.words[0].as_py())
    return pc.take(p.words, from_numpy(p.codes))


def _closed(records: pa.Array) -> pa.Array:
    """``records`` (a kernel's new binary array, each ending in a comma) with the last
    byte of each made a closing brace, in place."""
    offsets = np.frombuffer(records.buffers()[1], np.int32, len(records) + 1, records.offset * 4)
    data = records.buffers()[2]
    if not data.is_mutable:
        raise AssertionError("the joined messages are not writable")
    ends = np.frombuffer(data, np.uint8)
    last = offsets[1:] - 1
    if not (ends[last] == _COMMA).all():
        raise AssertionError("a joined message does not end in a comma")
    ends[last] = _BRACE
    return records


def verdict_payloads(table: pa.Table, fields: Sequence[VerdictField]) -> pa.Array:
    """One JSON object per row of ``table`` (a string array); a key whose value is
    null, NaN or infinite is left out of that row's object."""
    p = _payload_pieces(table, fields)
    joined = pc.binary_join_element_wise(
        _scalar(p.lead), *p.pieces, _scalar(b""), null_handling="skip"
    )
    return _closed(joined).cast(pa.string())


def _nullable(table: pa.Table, f: VerdictField) -> bool:
    """Whether the field can be left out of a message: a float column (NaN, ±inf) or
    one with nulls; never the first field, ``time``."""
    if f.key in ("time", "state", "state_code", *_NULL_AS):
        return False
    col = table.column(f.column)
    return bool(pa.types.is_floating(col.type)) or col.null_count > 0


def verdict_schema(table: pa.Table, fields: Sequence[VerdictField]) -> dict[str, Any]:
    """The JSON schema of the ``/yawq/verdict`` messages written from ``table``: every
    field typed (one type each, as Foxglove's parser needs), those that are never
    left out ``required``."""
    props: dict[str, Any] = {}
    for f in fields:
        typ = "integer" if f.key == "state_code" else _json_type(table.schema.field(f.column).type)
        props[f.key] = {"type": typ, "description": f.description}
        if f.key == "state":
            props[f.key]["enum"] = list(STATES)
    return {
        "title": VERDICT_SCHEMA_NAME,
        "description": "yawq: Mavros' transient under/over-steer verdict of one sample; a "
        "field that is undefined for the sample (NaN) is absent from its message",
        "type": "object",
        "properties": props,
        "required": [f.key for f in fields if not _nullable(table, f)],
    }


def foxglove_form(value: Any) -> tuple[Any, dict[str, Any]]:
    """``value`` (the summary JSON) as Foxglove's JSON-schema parser can type it, and
    its schema: objects keep the members that can be typed (a null member is left
    out, as the verdict's undefined fields are), arrays their typed items (the union
    of all elements; integers among numbers are numbers). An array holding a null, an
    array or values of different types is left out: Foxglove types a field with one
    type, never ``null`` or a type list, and no arrays of arrays. The value returned
    validates against the schema returned."""
    form = _form(value)
    if form is None or form[1].get("type") != "object":
        return {}, {"type": "object", "properties": {}}
    return form


def _form(value: Any) -> tuple[Any, dict[str, Any]] | None:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return None
    if isinstance(value, bool):
        return value, {"type": "boolean"}
    if isinstance(value, int):
        return value, {"type": "integer"}
    if isinstance(value, float):
        return value, {"type": "number"}
    if isinstance(value, str):
        return value, {"type": "string"}
    if isinstance(value, dict):
        out: dict[str, Any] = {}
        props: dict[str, Any] = {}
        for k, v in value.items():
            got = _form(v)
            if got is not None:
                out[str(k)], props[str(k)] = got
        return out, {"type": "object", "properties": props}
    if isinstance(value, list | tuple):
        flat = _flat_records(value)
        if flat is not None:
            return flat
        forms = [_form(v) for v in value]
        items = [f for f in forms if f is not None]
        if len(items) < len(forms):
            return None
        item: dict[str, Any] | None = items[0][1] if items else _NO_ITEMS
        for _, s in items[1:]:
            item = None if item is None else _union(item, s)
        if item is None or item["type"] == "array":
            return None
        return [v for v, _ in items], {"type": "array", "items": item}
    return None


#: the items of an empty array (some type is needed; it unites with any other)
_NO_ITEMS: dict[str, Any] = {"type": "string"}

_SCALAR_TYPES = {bool: "boolean", int: "integer", float: "number", str: "string"}


def _flat_records(value: list[Any] | tuple[Any, ...]) -> tuple[Any, dict[str, Any]] | None:
    """:func:`_form` of a list of objects whose members are all scalars (the segments,
    the events' flat parts), in one pass over the members; None for any other list
    (or one holding a non-finite float), which :func:`_form` walks element by element."""
    if not value or not all(type(v) is dict for v in value):
        return None
    seen: dict[str, set[str]] = {}
    dropped = False
    for d in value:
        for k, v in d.items():
            t = _SCALAR_TYPES.get(type(v))
            if t is None:
                if v is not None:
                    return None  # a nested value: element by element
                dropped = True
                continue
            if t == "number" and not math.isfinite(v):
                return None
            seen.setdefault(k, set()).add(t)
    props: dict[str, Any] = {}
    for k, types in seen.items():
        if len(types) == 1:
            props[str(k)] = {"type": next(iter(types))}
        elif types == {"integer", "number"}:
            props[str(k)] = {"type": "number"}
        else:
            return None
    rows = [{k: v for k, v in d.items() if v is not None} for d in value] if dropped else value
    return list(rows), {"type": "array", "items": {"type": "object", "properties": props}}


def _union(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any] | None:
    """One schema for elements of schemas ``a`` and ``b`` (None: none)."""
    ta, tb = a["type"], b["type"]
    if ta == tb == "object":
        props = dict(a["properties"])
        for k, v in b["properties"].items():
            if k in props:
                u = _union(props[k], v)
                if u is None:
                    return None
                props[k] = u
            else:
                props[k] = v
        return {"type": "object", "properties": props}
    if ta == tb == "array":
        if a["items"] is _NO_ITEMS or b["items"] is _NO_ITEMS:  # an empty array: any items
            return b if a["items"] is _NO_ITEMS else a
        u = _union(a["items"], b["items"])
        return None if u is None else {"type": "array", "items": u}
    if ta == tb:
        return a
    if {ta, tb} == {"integer", "number"}:
        return {"type": "number"}
    return None


def schema_of(value: Any) -> dict[str, Any]:
    """The schema of :func:`foxglove_form` of ``value``."""
    return foxglove_form(value)[1]


# -- stamps -------------------------------------------------------------------------------


# -- the file -----------------------------------------------------------------------------


@dataclass(frozen=True)
class BuiltChunk:
    """A compressed Chunk record of one channel's messages and its MessageIndex record."""

    channel: int
    messages: int
    chunk: Chunk
    message_index: bytes


def build_chunk(
    channel: int, stamps: NDArray[np.uint64], payloads: pa.Array | Payloads, seq0: int
) -> BuiltChunk:
    """One chunk holding one message per payload (:func:`build_chunks`)."""
    (built,) = build_chunks(channel, stamps, payloads, seq0, max(len(stamps), 1))
    return built


def build_chunks(
    channel: int,
    stamps: NDArray[np.uint64],
    payloads: pa.Array | Payloads,
    seq0: int,
    per_chunk: int,
) -> list[BuiltChunk]:
    """Chunks of ``per_chunk`` messages holding one message per payload (stamps: log
    time = publish time, sequence numbers from ``seq0``), each zstd-compressed, with its
    message index. The payloads are a string or binary array, or the pieces that join
    into them (:func:`_payload_pieces`): the 31-byte record headers, followed by the
    pieces' lead, are joined in front of them in the same pass. Pure: chunks are
    built in parallel threads (Arrow, numpy, zlib and zstd release the GIL)."""
    if isinstance(payloads, pa.Array):
        lead, pieces, close = b"", [payloads.cast(pa.binary())], False
    else:
        lead, pieces, close = payloads.lead, list(payloads.pieces), True
    n = len(stamps)
    dtype = _MESSAGE_HEAD
    if lead:
        dtype = np.dtype([*_MESSAGE_HEAD.descr, ("lead", f"S{len(lead)}")])
    head = np.zeros(n, dtype)
    if lead:
        head["lead"] = lead
    head["op"] = Opcode.MESSAGE
    head["length"] = _MESSAGE_FIXED + len(lead) + _joined_sizes(pieces, n)
    head["channel"] = channel
    head["sequence"] = (np.arange(n, dtype=np.int64) + seq0) % (1 << 32)
    head["log_time"] = stamps
    head["publish_time"] = stamps
    records, offsets = _records(head, pieces)
    sizes = np.diff(offsets) - _MESSAGE_HEAD.itemsize
    if not np.array_equal(head["length"], _MESSAGE_FIXED + sizes):
        # a null piece held bytes after all: the headers again, from the joined sizes
        head["length"] = _MESSAGE_FIXED + sizes
        records, offsets = _records(head, pieces)
    if close:
        _closed(records)
    data = memoryview(records.buffers()[2])
    out = []
    for lo in range(0, n, per_chunk):
        hi = min(lo + per_chunk, n)
        raw = data[offsets[lo] : offsets[hi]]
        index = np.empty(hi - lo, _INDEX_ENTRY)
        index["log_time"] = stamps[lo:hi]
        index["offset"] = offsets[lo:hi] - offsets[lo]
        entries = index.tobytes()
        chunk = Chunk(
            compression="zstd",
            data=zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress(raw),
            message_start_time=int(stamps[lo:hi].min()),
            message_end_time=int(stamps[lo:hi].max()),
            uncompressed_crc=zlib.crc32(raw),
            uncompressed_size=len(raw),
        )
        head_mi = struct.pack(
            "<BQHI", Opcode.MESSAGE_INDEX, 2 + 4 + len(entries), channel, len(entries)
        )
        out.append(BuiltChunk(channel, hi - lo, chunk, head_mi + entries))
    return out


def _joined_sizes(pieces: Sequence[Any], n: int) -> NDArray[np.int64]:
    """The byte length of each row of the pieces' join with nulls skipped, from their
    offsets (a null slot holds no bytes in the arrays Arrow's kernels make; the join
    checks it)."""
    size = np.zeros(n, np.int64)
    for p in pieces:
        if isinstance(p, pa.Scalar):
            size += len(p.as_py())
            continue
        at = np.frombuffer(p.buffers()[1], np.int32, n + 1, p.offset * 4)
        if p.null_count:  # a null slot may hold bytes (NaN's text): they are skipped
            size += np.where(_valid(p), np.diff(at), 0)
        else:
            size += np.diff(at)
    return size


def _valid(arr: pa.Array) -> NDArray[np.bool_]:
    """True where ``arr`` is not null (from its validity bitmap)."""
    bits = np.frombuffer(arr.buffers()[0], np.uint8)
    return np.unpackbits(bits, bitorder="little")[arr.offset : arr.offset + len(arr)].astype(bool)


def _records(head: NDArray[Any], pieces: Sequence[Any]) -> tuple[pa.Array, NDArray[np.int32]]:
    """Each message record, the header ``head`` joined to its payload's pieces (one
    binary array), and its offsets."""
    n = len(head)
    heads = pa.FixedSizeBinaryArray.from_buffers(
        pa.binary(head.dtype.itemsize), n, [None, pa.py_buffer(head)]
    )
    records = pc.binary_join_element_wise(
        heads.cast(pa.binary()), *pieces, _scalar(b""), null_handling="skip"
    )
    return records, np.frombuffer(records.buffers()[1], np.int32, n + 1, records.offset * 4)


class _Assembler:
    """An MCAP file written record by record: data section, summary, footer."""

    def __init__(self, f: IO[bytes]) -> None:
        self.f = f
        self.pos = 0
        self.crc = 0
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.chunk_indexes: list[ChunkIndex] = []
        self.attachment_indexes: list[AttachmentIndex] = []
        self.metadata_indexes: list[MetadataIndex] = []
        self.counts: dict[int, int] = {}
        #: messages per channel of copied chunks, from their message indexes
        self.indexed_counts: dict[int, int] = {}
        self.unindexed_chunks = 0  # copied chunks without message indexes
        self.start_time: int | None = None
        self.end_time: int | None = None

    def write(self, data: bytes | memoryview) -> None:
        self.f.write(data)
        self.crc = zlib.crc32(data, self.crc)
        self.pos += len(data)

    def record(self, rec: Any) -> int:
        """Write one mcap record; returns its offset."""
        b = RecordBuilder()
        rec.write(b)
        at = self.pos
        self.write(b.end())  # type: ignore[no-untyped-call]  # mcap's RecordBuilder is untyped
        return at

    def start(self, profile: str = "") -> None:
        """The magic and the Header record (``profile``: the input's, when copied)."""
        self.write(MAGIC)
        self.record(Header(profile=profile, library=f"yawq {__version__}"))

    def add_schema(self, s: Schema) -> None:
        self.schemas[s.id] = s
        self.record(s)

    def add_channel(self, c: Channel) -> None:
        self.channels[c.id] = c
        self.counts.setdefault(c.id, 0)
        self.record(c)

    def _times(self, first: int, last: int) -> None:
        self.start_time = first if self.start_time is None else min(self.start_time, first)
        self.end_time = last if self.end_time is None else max(self.end_time, last)

    def add_chunk(self, built: BuiltChunk) -> None:
        """Write a chunk made by :func:`build_chunk`, its message index, and index it."""
        at = self.record(built.chunk)
        length = self.pos - at
        mi_at = self.pos
        self.write(built.message_index)
        self.chunk_indexes.append(
            ChunkIndex(
                message_start_time=built.chunk.message_start_time,
                message_end_time=built.chunk.message_end_time,
                chunk_start_offset=at,
                chunk_length=length,
                message_index_offsets={built.channel: mi_at},
                message_index_length=self.pos - mi_at,
                compression=built.chunk.compression,
                compressed_size=len(built.chunk.data),
                uncompressed_size=built.chunk.uncompressed_size,
            )
        )
        self.counts[built.channel] = self.counts.get(built.channel, 0) + built.messages
        self._times(built.chunk.message_start_time, built.chunk.message_end_time)

    def copy_chunk(self, src: IO[bytes], ci: ChunkIndex) -> None:
        """A chunk of another file and its message indexes, byte for byte."""
        src.seek(ci.chunk_start_offset)
        at = self.pos
        self.write(_read_exactly(src, ci.chunk_length))
        offsets: dict[int, int] = {}
        if ci.message_index_offsets:
            first = min(ci.message_index_offsets.values())
            src.seek(first)
            mi_at = self.pos
            region = _read_exactly(src, ci.message_index_length)
            self.write(region)
            offsets = {k: mi_at + (v - first) for k, v in ci.message_index_offsets.items()}
            for cid, n in _index_counts(region).items():
                self.indexed_counts[cid] = self.indexed_counts.get(cid, 0) + n
        else:
            self.unindexed_chunks += 1
        self.chunk_indexes.append(
            ChunkIndex(
                message_start_time=ci.message_start_time,
                message_end_time=ci.message_end_time,
                chunk_start_offset=at,
                chunk_length=ci.chunk_length,
                message_index_offsets=offsets,
                message_index_length=ci.message_index_length if offsets else 0,
                compression=ci.compression,
                compressed_size=ci.compressed_size,
                uncompressed_size=ci.uncompressed_size,
            )
        )
        self._times(ci.message_start_time, ci.message_end_time)

    def copy_attachment(self, src: IO[bytes], ai: AttachmentIndex) -> None:
        """An attachment record of another file, byte for byte (in blocks)."""
        src.seek(ai.offset)
        at, left = self.pos, ai.length
        while left > 0:
            block = _read_exactly(src, min(left, 16 << 20))
            self.write(block)
            left -= len(block)
        self.attachment_indexes.append(
            AttachmentIndex(
                offset=at,
                length=ai.length,
                log_time=ai.log_time,
                create_time=ai.create_time,
                data_size=ai.data_size,
                name=ai.name,
                media_type=ai.media_type,
            )
        )

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A Metadata record; text that is not UTF-8 (a log name's undecodable byte, as
        in ``source``) is written escaped (:func:`~yawq.outputs.annotated.meta_text`)."""
        name = meta_text(name)
        data = {meta_text(k): meta_text(v) for k, v in data.items()}
        at = self.record(Metadata(name=name, metadata=data))
        self.metadata_indexes.append(MetadataIndex(offset=at, length=self.pos - at, name=name))

    def finish(self, extra_counts: dict[int, int]) -> None:
        """DataEnd, the summary section (schemas, channels, statistics, indexes,
        offsets), the footer and the closing magic."""
        self.record(DataEnd(data_section_crc=self.crc))
        counts = {k: self.counts.get(k, 0) + extra_counts.get(k, 0) for k in self.channels}
        summary_start = self.pos
        b = RecordBuilder()
        groups: list[SummaryOffset] = []

        def group(opcode: int, records: Sequence[Any]) -> None:
            if not records:
                return
            start = b.count
            for r in records:
                r.write(b)
            groups.append(
                SummaryOffset(
                    group_opcode=opcode,
                    group_start=summary_start + start,
                    group_length=b.count - start,
                )
            )

        group(Opcode.SCHEMA, list(self.schemas.values()))
        group(Opcode.CHANNEL, list(self.channels.values()))
        stats = Statistics(
            message_count=sum(counts.values()),
            schema_count=len(self.schemas),
            channel_count=len(self.channels),
            attachment_count=len(self.attachment_indexes),
            metadata_count=len(self.metadata_indexes),
            chunk_count=len(self.chunk_indexes),
            message_start_time=self.start_time or 0,
            message_end_time=self.end_time or 0,
            channel_message_counts=counts,
        )
        group(Opcode.STATISTICS, [stats])
        group(Opcode.CHUNK_INDEX, self.chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, self.attachment_indexes)
        group(Opcode.METADATA_INDEX, self.metadata_indexes)
        offsets_start = summary_start + b.count
        for g in groups:
            g.write(b)
        summary = b.end()  # type: ignore[no-untyped-call]
        footer_head = struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, offsets_start)
        summary_crc = zlib.crc32(footer_head, zlib.crc32(summary))
        self.f.write(summary)
        self.pos += len(summary)
        self.record(
            Footer(
                summary_start=summary_start,
                summary_offset_start=offsets_start,
                summary_crc=summary_crc,
            )
        )
        self.f.write(MAGIC)


def _json_schema(sid: int, name: str, text: str) -> Schema:
    return Schema(id=sid, name=name, encoding="jsonschema", data=text.encode())


def _json_channel(cid: int, topic: str, sid: int) -> Channel:
    return Channel(id=cid, topic=topic, message_encoding="json", schema_id=sid, metadata={})


@contextlib.contextmanager
def _ahead(fn: Callable[[int], _T], starts: range) -> Iterator[Iterator[_T]]:
    """``fn`` of each start, in order, computed by :data:`THREADS` threads from the
    start of the ``with`` block, a few ahead of the caller (memory stays bounded: at
    most ``2 * THREADS`` results in flight); on leaving, what has not started is
    cancelled."""
    if THREADS <= 1 or len(starts) <= 1:
        yield map(fn, starts)
        return
    todo = iter(starts)
    pending: deque[Future[_T]] = deque()
    with ThreadPoolExecutor(max_workers=THREADS) as pool:

        def fill() -> None:
            for lo in todo:
                pending.append(pool.submit(fn, lo))
                if len(pending) >= 2 * THREADS:
                    return

        def results() -> Iterator[_T]:
            while pending:
                got = pending.popleft().result()
                fill()
                yield got

        fill()
        try:
            yield results()
        finally:
            for fut in pending:
                fut.cancel()


def _index_counts(region: bytes) -> dict[int, int]:
    """Messages per channel in a run of MessageIndex records (16 bytes per entry)."""
    counts: dict[int, int] = {}
    at = 0
    while at + 15 <= len(region) and region[at] == Opcode.MESSAGE_INDEX:
        length, channel, entries = struct.unpack_from("<QHI", region, at + 1)
        counts[channel] = counts.get(channel, 0) + entries // 16
        at += 9 + length
    return counts


def _read_exactly(src: IO[bytes], n: int) -> bytes:
    data = src.read(n)
    if len(data) != n:
        raise McapError("unexpected end of file")
    return data


# -- what yawq analyse calls -----------------------------------------------------------------


#: the largest channel or schema id (both are uint16)
MAX_ID = 0xFFFF


@dataclass(frozen=True)
class McapInput:
    """The input MCAP whose records are copied, with its index read, every Schema and
    Channel record it defines (summary and data section, chunks included) and the
    free ids the yawq schemas and channels take (verdict, summary)."""

    path: str
    summary: McapSummary
    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    yawq_schema_ids: tuple[int, int]
    yawq_channel_ids: tuple[int, int]
    #: the input's Header profile (``ros1``, ``ros2``, or "" when it has none), kept by
    #: the copy: its channels and schemas are still that profile's
    profile: str = ""


def open_input(path: str) -> McapInput:
    """Read the index of an MCAP input to copy, and the Schema and Channel records of its
    data section (a summary need not repeat them); an InputError when it has no usable
    index, when its records cannot be read, or when no ids are free for yawq's topics."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    try:
        with open(path, "rb") as f:
            reader = SeekingReader(f, validate_crcs=False)
            profile = reader.get_header().profile
            summary = reader.get_summary()
            if summary is not None:
                schemas, channels = _data_definitions(f, summary)
    except (OSError, McapError, ValueError, struct.error, KeyError) as exc:
        raise InputError(
            f"--mcap-copy-input: cannot read the file's index ({type(exc).__name__}: {exc})", path
        ) from None
    except (BulkUnavailableError, _RecordsError) as exc:
        raise InputError(
            f"--mcap-copy-input: cannot read the file's records ({exc})", path
        ) from None
    if summary is None or (not summary.chunk_indexes and _message_count(summary) > 0):
        raise InputError(
            "--mcap-copy-input needs an indexed, chunked MCAP (this one has no usable summary "
            "or chunk index, e.g. it is truncated); copy without it, or re-index the file "
            "(mcap recover)",
            path,
        )
    clash = sorted({c.topic for c in channels.values() if c.topic.startswith("/yawq/")})
    if clash:
        raise InputError(
            f"--mcap-copy-input: the input already has yawq topics ({', '.join(clash)}): "
            "is it an annotated MCAP? Analyse the original log",
            path,
        )
    used_channels = set(channels)
    for ci in summary.chunk_indexes:
        used_channels.update(ci.message_index_offsets)
    if summary.statistics is not None:
        used_channels.update(summary.statistics.channel_message_counts)
    used_schemas = set(schemas) | {c.schema_id for c in channels.values()}
    sid = free_ids(used_schemas, 2, 1, "schema", path)
    cid = free_ids(used_channels, 2, 0, "channel", path)
    return McapInput(path, summary, schemas, channels, (sid[0], sid[1]), (cid[0], cid[1]), profile)


def free_ids(used: set[int], n: int, lowest: int, what: str, path: str | None = None) -> list[int]:
    """``n`` ids of 0..65535 not in ``used`` and not below ``lowest``: the ones after the
    largest used (as a writer numbering on would take) when they fit, else the lowest
    free ones; an InputError when fewer than ``n`` are free."""
    start = max(max(used, default=0) + 1, lowest)
    if start + n - 1 <= MAX_ID:
        return list(range(start, start + n))
    taken = np.fromiter(used, dtype=np.int64, count=len(used))
    free = np.setdiff1d(np.arange(lowest, MAX_ID + 1, dtype=np.int64), taken)[:n]
    if free.size < n:
        raise InputError(
            f"--mcap-copy-input: no {what} id is free for the yawq topics (the input uses "
            f"{MAX_ID + 1 - lowest - free.size} of the {MAX_ID + 1 - lowest} {what} ids); "
            "copy without --mcap-copy-input",
            path,
        )
    return [int(i) for i in free]


class _RecordsError(Exception):
    """The data section's records do not fit together."""


_PREFIX = struct.Struct("<BQ")  # every record: opcode, body length


def _data_definitions(
    f: IO[bytes], summary: McapSummary
) -> tuple[dict[int, Schema], dict[int, Channel]]:
    """The Schema and Channel records of the summary and of the data section: those at
    top level and those inside chunks (decompressed; a chunk's Message records are
    skipped with numpy through its message indexes, only the records between them are
    parsed). The summary's definition wins where both have an id."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    indexes = {int(ci.chunk_start_offset): ci for ci in summary.chunk_indexes}
    dctx = zstandard.ZstdDecompressor()
    size = f.seek(0, io.SEEK_END)
    pos = len(MAGIC)
    while pos + _PREFIX.size <= size:
        f.seek(pos)
        op, length = _PREFIX.unpack(f.read(_PREFIX.size))
        if op == 0:  # reserved: zero bytes, not a record
            raise _RecordsError(f"zero bytes from byte {pos} on, where a record should start")
        # the data section ends at DataEnd (or the summary, the footer)
        if op in (Opcode.DATA_END, Opcode.FOOTER) or op in _SUMMARY_OPCODES:
            break
        if pos + _PREFIX.size + length > size:
            raise _RecordsError(f"the record at byte {pos} runs past the end of the file")
        if op in (Opcode.SCHEMA, Opcode.CHANNEL):
            _define(op, f.read(length), schemas, channels)
        elif op == Opcode.CHUNK:
            chunk = read_chunk_header(memoryview(f.read(length)))
            raw = decompress_records(chunk.data, chunk.compression, chunk.uncompressed_size, dctx)
            ci = indexes.get(pos)
            starts = None if ci is None else _message_offsets(f, ci)
            for at, end in _between_messages(raw, starts):
                _walk(raw, at, end, schemas, channels)
        pos += _PREFIX.size + length
    return {**schemas, **summary.schemas}, {**channels, **summary.channels}


#: records only the summary section holds (a data section ends before the first)
_SUMMARY_OPCODES = frozenset(
    {Opcode.CHUNK_INDEX, Opcode.ATTACHMENT_INDEX, Opcode.METADATA_INDEX, Opcode.STATISTICS,
     Opcode.SUMMARY_OFFSET}
)  # fmt: skip


def _define(
    op: int, body: bytes | memoryview, schemas: dict[int, Schema], channels: dict[int, Channel]
) -> None:
    stream = ReadDataStream(io.BytesIO(body))
    if op == Opcode.SCHEMA:
        s = Schema.read(stream)
        schemas.setdefault(s.id, s)
    else:
        c = Channel.read(stream)
        channels.setdefault(c.id, c)


def _walk(
    raw: bytes, at: int, end: int, schemas: dict[int, Schema], channels: dict[int, Channel]
) -> None:
    """The Schema and Channel records among the records of ``raw[at:end]``."""
    while at < end:
        if at + _PREFIX.size > end:
            raise _RecordsError("a chunk's records do not fit in it")
        op, length = _PREFIX.unpack_from(raw, at)
        if op == 0:  # reserved: a chunk of zero bytes is not walked 9 bytes at a time
            raise _RecordsError("a chunk's records give way to zero bytes")
        body_at = at + _PREFIX.size
        if body_at + length > end:
            raise _RecordsError("a chunk's records do not fit in it")
        if op in (Opcode.SCHEMA, Opcode.CHANNEL):
            _define(op, memoryview(raw)[body_at : body_at + length], schemas, channels)
        at = body_at + length


def _message_offsets(f: IO[bytes], ci: ChunkIndex) -> NDArray[np.int64] | None:
    """The offsets of a chunk's Message records from its MessageIndex records (None
    when it has none, or they do not read as such)."""
    if not ci.message_index_offsets or not ci.message_index_length:
        return None
    first = min(ci.message_index_offsets.values())
    f.seek(first)
    region = f.read(ci.message_index_length)
    parts: list[NDArray[np.int64]] = []
    at = 0
    while at + 15 <= len(region) and region[at] == Opcode.MESSAGE_INDEX:
        length, _channel, nbytes = struct.unpack_from("<QHI", region, at + 1)
        if nbytes % _INDEX_ENTRY.itemsize or at + 15 + nbytes > len(region):
            return None
        entries = np.frombuffer(region, _INDEX_ENTRY, nbytes // _INDEX_ENTRY.itemsize, at + 15)
        parts.append(entries["offset"].astype(np.int64))
        at += 9 + length
    if not parts:
        return None
    return np.unique(np.concatenate(parts))


def _between_messages(raw: bytes, starts: NDArray[np.int64] | None) -> list[tuple[int, int]]:
    """The byte ranges of ``raw`` (a chunk's records) outside its Message records at
    ``starts``; the whole of it when ``starts`` is None or does not point at messages."""
    whole = [(0, len(raw))]
    if starts is None or not starts.size:
        return whole
    if starts[0] < 0 or starts[-1] + _MESSAGE_HEAD.itemsize > len(raw):
        return whole
    view = np.frombuffer(raw, np.uint8)
    if (view[starts] != Opcode.MESSAGE).any():
        return whole
    lengths = np.ndarray((len(raw) - 8,), "<u8", raw, 1, (1,))[starts].astype(np.int64)
    ends = starts + _PREFIX.size + lengths
    if (ends > len(raw)).any() or (ends[:-1] > starts[1:]).any():
        return whole
    lo = np.concatenate([[0], ends])
    hi = np.concatenate([starts, [len(raw)]])
    gap = lo < hi
    return [(int(a), int(b)) for a, b in zip(lo[gap], hi[gap], strict=True)]


def _message_count(summary: McapSummary) -> int:
    return 0 if summary.statistics is None else summary.statistics.message_count


def write_annotated_mcap(
    path: Path,
    table: pa.Table,
    summary_json: dict[str, Any],
    clock: Clock,
    copy: McapInput | None = None,
    meta: dict[str, str] | None = None,
) -> None:
    """Write ``path``: ``/yawq/verdict`` (one message per row of the annotated
    ``table``), ``/yawq/summary`` (``summary_json`` once, at the first sample's
    stamp), and with ``copy`` the input's records; ``meta`` goes into the
    ``yawq.output`` metadata record."""
    fields = verdict_fields(table)
    time = to_f64(table.column(yawq_columns(table)["time"]))
    block = MESSAGES_PER_CHUNK * CHUNKS_PER_BLOCK
    cid = 1 if copy is None else copy.yawq_channel_ids[0]

    def verdict_chunks(lo: int) -> list[BuiltChunk]:
        part = table.slice(lo, block)
        pieces = _payload_pieces(part, fields)
        got = clock.stamps(time[lo : lo + part.num_rows])
        return build_chunks(cid, got, pieces, lo, MESSAGES_PER_CHUNK)

    # the threads format the first blocks while the file's start is written here
    with _ahead(verdict_chunks, range(0, table.num_rows, block)) as blocks, open(path, "wb") as f:
        out = _Assembler(f)
        out.start("" if copy is None else copy.profile)
        extra_counts: dict[int, int] = {}
        src: IO[bytes] | None = None
        try:
            if copy is not None:
                src = open(copy.path, "rb")  # noqa: SIM115 - closed in finally
                for _, s in sorted(copy.schemas.items()):  # every schema before a channel
                    out.add_schema(s)
                for _, c in sorted(copy.channels.items()):
                    out.add_channel(c)
                (sid, sid2), (_, cid2) = copy.yawq_schema_ids, copy.yawq_channel_ids
            else:
                sid, sid2, cid2 = 1, 2, 2
            vschema = json.dumps(verdict_schema(table, fields), ensure_ascii=False)
            out.add_schema(_json_schema(sid, VERDICT_SCHEMA_NAME, vschema))
            summary_value, summary_schema = foxglove_form(summary_json)
            sschema = json.dumps(summary_schema, ensure_ascii=False)
            out.add_schema(_json_schema(sid2, SUMMARY_SCHEMA_NAME, sschema))
            out.add_channel(_json_channel(cid, VERDICT_TOPIC, sid))
            out.add_channel(_json_channel(cid2, SUMMARY_TOPIC, sid2))
            first = clock.stamps(time[:1]) if len(time) else np.zeros(1, np.uint64)
            text = json_safe(json.dumps(summary_value, ensure_ascii=False, allow_nan=False))
            out.add_chunk(build_chunk(cid2, first, from_strings([text]), 0))
            for built in blocks:
                for one in built:
                    out.add_chunk(one)
            if copy is not None and src is not None:
                for ci in sorted(copy.summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
                    out.copy_chunk(src, ci)
                for ai in copy.summary.attachment_indexes:
                    out.copy_attachment(src, ai)
                _copy_metadata(src, copy.summary, out)
                extra_counts = _copied_counts(copy, out)
            out.add_metadata(
                METADATA_NAME,
                {
                    "yawq_version": __version__,
                    "clock": clock.kind,
                    "time_origin_ns": str(clock.origin_ns),
                    "verdict_fields": json.dumps([f.key for f in fields]),
                    "copied_input": "" if copy is None else copy.path,
                    **(meta or {}),
                },
            )
            out.finish(extra_counts)
        except (McapError, struct.error) as exc:
            where = copy.path if copy is not None else path
            raise InputError(f"--mcap-copy-input: cannot copy the input ({exc})", where) from None
        finally:
            if src is not None:
                src.close()


def _copied_counts(copy: McapInput, out: _Assembler) -> dict[int, int]:
    """Messages per copied channel: the input's statistics, else its message indexes."""
    stats = copy.summary.statistics
    if stats is not None:
        return dict(stats.channel_message_counts)
    if out.unindexed_chunks:
        raise InputError(
            "--mcap-copy-input: the input has neither statistics nor message indexes for "
            f"{out.unindexed_chunks} chunk(s), so its message counts are unknown",
            copy.path,
        )
    return dict(out.indexed_counts)


def _copy_metadata(src: IO[bytes], summary: McapSummary, out: _Assembler) -> None:
    """The input's metadata records (their name and key-value pairs)."""
    for mi in summary.metadata_indexes:
        src.seek(mi.offset)
        raw = _read_exactly(src, mi.length)
        if raw[0] != Opcode.METADATA:
            continue
        rec = Metadata.read(ReadDataStream(io.BytesIO(raw[9:])))
        out.add_metadata(rec.name, dict(rec.metadata))


def mcap_writer(
    table: pa.Table,
    summary_json: dict[str, Any],
    clock: Clock,
    copy: McapInput | None = None,
    meta: dict[str, str] | None = None,
) -> Callable[[Path], None]:
    """A writer for :func:`yawq.outputs.atomic.atomic_outputs` (``writer(tmp_path)``)."""

    def write(p: Path) -> None:
        write_annotated_mcap(p, table, summary_json, clock, copy, meta)

    return write


def result_mcap_writer(
    result: Result, summary_json: dict[str, Any], copy_from: str | None = None
) -> Callable[[Path], None]:
    """The ``<stem>.yawq.mcap`` writer of one analysis: the annotated table's verdict
    columns on the log's clock, the summary, and with ``copy_from`` (an MCAP input)
    its records. The input's index is read now, so that a problem with it is an
    error before anything is written. The ``yawq.output`` metadata records the
    source and the SHA-256 of the summary JSON file written beside it."""
    data = summary_json_text(summary_json).encode("utf-8")
    sha = hashlib.sha256(data).hexdigest()
    table = annotated_table(result, sha)
    sig = result.signals
    clock = log_clock(sig.time_origin, sig.provenance)
    copy = None if copy_from is None else open_input(copy_from)
    meta = {"source": sig.source, "summary_sha256": sha}
    return mcap_writer(table, summary_json, clock, copy, meta)
