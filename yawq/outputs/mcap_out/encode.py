"""The JSON text of the verdict messages, column by column: :func:`json_values` of a
whole column, and the pieces one message per row is joined from (numbers formatted by
orjson, a column per call, the measured quantities at float32 precision; fields of
few values as coded words), which
:func:`verdict_payloads` joins and :mod:`~yawq.outputs.mcap_out.chunks` joins straight
into message records.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import orjson
import pyarrow as pa
import pyarrow.compute as pc
from numpy.typing import NDArray

from ...arrowconv import from_numpy, from_strings, null, null_mask, numpy_dtype, to_f64, values
from ...arrowconv import text as as_text
from ...measures import State
from .schema import _NULL_AS, SINGLE_KEYS, VerdictField, _json_type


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
# slots skipped), each field's text ending in a comma: ``{`` and then ``"key":value,`` for
# each field present (the first piece of one word, e.g. ``{"state":`` where it is coded
# apart, in the record header); the last comma of each message becomes its closing brace
# once joined. Numbers are formatted by orjson, a whole column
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


#: float32's smallest normal magnitude, 2^-126: below it a float32 has fewer digits
_SINGLE_TINY = float(np.finfo(np.float32).tiny)


def _single(x: NDArray[np.float64]) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    """The float32 nearest each value (IEEE rounding), and where it does not hold the
    value to float32 precision: a finite value beyond float32's range (made ±inf) or
    a non-zero one below its normal range (:data:`_SINGLE_TINY`); those are written
    as float64 (:mod:`~yawq.outputs.mcap_out.schema`'s ``SINGLE_NOTE``)."""
    with np.errstate(over="ignore"):
        s = x.astype(np.float32)
    ax = np.abs(x)
    return s, (np.isinf(s) & np.isfinite(x)) | ((ax < _SINGLE_TINY) & (ax > 0))


def _listed_single(x: NDArray[np.float64]) -> pa.Array:
    """:func:`_listed` of each value at float32 precision (:func:`_single`): the
    shortest text of its float32, the float64's where that does not hold it."""
    s, beyond = _single(x)
    text = _listed(s)
    if beyond.any():
        text = pc.if_else(from_numpy(beyond), _listed(x), text)
    return text


def _float_words(words: pa.Array, single: bool) -> pa.Array:
    """:func:`_float_text` of a few float values (a dictionary), at float32 precision
    where ``single`` (:func:`_single`)."""
    if not single:
        return _float_text(words)
    s, beyond = _single(to_f64(words))
    return pc.if_else(from_numpy(beyond), _float_text(words), _float_text(from_numpy(s)))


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
        single = f.key in SINGLE_KEYS
        if f.key in _FEW_VALUES and n >= 64:
            enc = pc.dictionary_encode(from_numpy(x))
            if len(enc.dictionary) * 8 <= n:  # as json_values writes them (Arrow's text)
                words = _comma(_float_words(enc.dictionary, single))
                return _coded(words, values(enc.indices), key)
        valid = np.isfinite(x)
        text = _listed_single(x) if single else _listed(x)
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
    NaN or infinite is left out. The first field must be in every row where it is
    formatted per row (the messages' fields, led by ``state``, are never all left out:
    ``state_code`` is always there)."""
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


def _valid(arr: pa.Array) -> NDArray[np.bool_]:
    """True where ``arr`` is not null (from its validity bitmap)."""
    bits = np.frombuffer(arr.buffers()[0], np.uint8)
    return np.unpackbits(bits, bitorder="little")[arr.offset : arr.offset + len(arr)].astype(bool)
