"""Arrow ⇄ NumPy without pandas.

pyarrow imports pandas (~0.3 s and its memory) the first time one of its
conversions runs: ``pa.array`` of a NumPy array or a list, ``pa.scalar``,
``Array.to_numpy``, ``ChunkedArray.to_numpy``, ``np.asarray`` of an Arrow
array, and every compute function given a Python value (which becomes a
``pa.scalar``). ``pa.Array.from_buffers``, ``Array.buffers``, casts, ``take``
with an Arrow index and ``pa.table`` of Arrow arrays do not. These helpers
convert through the buffers, so that ``yawq analyse`` never loads pandas.

Arrow → NumPy (:func:`values`, :func:`null_mask`, :func:`to_f64`,
:func:`to_int64`, :func:`to_bool`) copies as ``to_numpy(zero_copy_only=False)``
does: an array of one chunk without nulls is a zero-copy **read-only** view of
the Arrow buffer (as from ``to_numpy``: a caller that writes into it must copy
it first); several chunks, nulls or bit-packed booleans give a new, writable
array. NumPy → Arrow (:func:`from_numpy`) wraps the NumPy buffer without a copy
(booleans and masks are bit-packed): the NumPy array must not be modified while
the Arrow array is in use.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, TypeAlias

import numpy as np
import pyarrow as pa
from numpy.typing import NDArray

from .arrays import F64, Mask

#: an Arrow array or chunked array
ArrowArray: TypeAlias = pa.Array | pa.ChunkedArray

#: NumPy dtype of each Arrow type whose values are a plain fixed-width buffer
_NUMPY_OF: dict[pa.DataType, np.dtype[Any]] = {
    pa.int8(): np.dtype(np.int8),
    pa.int16(): np.dtype(np.int16),
    pa.int32(): np.dtype(np.int32),
    pa.int64(): np.dtype(np.int64),
    pa.uint8(): np.dtype(np.uint8),
    pa.uint16(): np.dtype(np.uint16),
    pa.uint32(): np.dtype(np.uint32),
    pa.uint64(): np.dtype(np.uint64),
    pa.float16(): np.dtype(np.float16),
    pa.float32(): np.dtype(np.float32),
    pa.float64(): np.dtype(np.float64),
}
#: Arrow type of each NumPy dtype :func:`from_numpy` takes
_ARROW_OF: dict[np.dtype[Any], pa.DataType] = {v: k for k, v in _NUMPY_OF.items()}
_ARROW_OF[np.dtype(np.bool_)] = pa.bool_()


def numpy_dtype(typ: pa.DataType) -> np.dtype[Any]:
    """The NumPy dtype of the values of Arrow type ``typ`` (numeric, boolean; timestamp,
    duration, date and time as their integer storage; the null type as float64)."""
    if pa.types.is_null(typ):
        return np.dtype(np.float64)
    if pa.types.is_boolean(typ):
        return np.dtype(np.bool_)
    if typ in _NUMPY_OF:
        return _NUMPY_OF[typ]
    if pa.types.is_temporal(typ) and typ.bit_width in (32, 64):
        return np.dtype(np.int32 if typ.bit_width == 32 else np.int64)
    raise TypeError(f"no NumPy view of Arrow type {typ}")


def _bits(buf: pa.Buffer | None, offset: int, n: int, fill: bool) -> Mask:
    """``n`` bits from ``offset`` of an LSB-first bitmap as a new bool array (``fill``
    everywhere when there is no bitmap)."""
    if buf is None:
        return np.full(n, fill, dtype=np.bool_)
    first, last = offset // 8, (offset + n + 7) // 8
    packed = np.frombuffer(buf, dtype=np.uint8, count=last - first, offset=first)
    bits = np.unpackbits(packed, bitorder="little", count=offset % 8 + n)
    return bits[offset % 8 :].view(np.bool_)


def _chunks(arr: ArrowArray) -> list[pa.Array]:
    return list(arr.chunks) if isinstance(arr, pa.ChunkedArray) else [arr]


def _chunk_values(chunk: pa.Array, dtype: np.dtype[Any]) -> np.ndarray:
    """The value buffer of one chunk as NumPy: a read-only view of the Arrow buffer,
    or a new array for booleans (bit-packed) and arrays without a value buffer; null
    slots hold whatever the buffer holds there."""
    n, off = len(chunk), chunk.offset
    buf = None if pa.types.is_null(chunk.type) else chunk.buffers()[1]
    if dtype == np.bool_:
        return _bits(buf, off, n, False)
    if buf is None:  # a null-type array, or an empty one without a buffer
        return np.zeros(n, dtype)
    view = np.frombuffer(buf, dtype=dtype, count=n, offset=off * dtype.itemsize)
    view.flags.writeable = False  # Arrow's memory is immutable (and may be shared)
    return view


def values(arr: ArrowArray) -> np.ndarray:
    """The values of a numeric, boolean or temporal array as NumPy (temporal types as
    their int32 / int64 storage); what null slots hold is undefined (see
    :func:`null_mask`). Zero-copy and read-only for one chunk of a fixed-width type,
    else a new array."""
    dtype = numpy_dtype(arr.type)
    parts = [_chunk_values(c, dtype) for c in _chunks(arr)]
    if len(parts) == 1:
        return parts[0]
    return np.concatenate(parts) if parts else np.zeros(0, dtype)


def null_mask(arr: ArrowArray) -> Mask:
    """True where ``arr`` is null (a new array)."""
    if arr.null_count == 0:
        return np.zeros(len(arr), dtype=np.bool_)
    parts = []
    for c in _chunks(arr):
        if pa.types.is_null(c.type):
            parts.append(np.ones(len(c), dtype=np.bool_))
        elif c.null_count == 0:
            parts.append(np.zeros(len(c), dtype=np.bool_))
        else:
            parts.append(~_bits(c.buffers()[0], c.offset, len(c), True))
    return np.concatenate(parts)


def to_f64(arr: ArrowArray) -> F64:
    """A numeric array as float64, nulls → NaN (what ``arr.to_numpy(zero_copy_only=False)``
    gives for float64; integers are converted by NumPy, rounding to nearest)."""
    out = values(arr)
    if out.dtype != np.float64:
        out = out.astype(np.float64)
    if arr.null_count:
        if not out.flags.writeable:
            out = out.copy()
        out[null_mask(arr)] = np.nan
    return out


def to_int64(arr: ArrowArray) -> tuple[NDArray[np.int64], Mask]:
    """An integer (or temporal) array as int64 with nulls → 0, and its null mask."""
    out = values(arr)
    if out.dtype != np.int64:
        out = out.astype(np.int64)
    nulls = null_mask(arr)
    if arr.null_count:
        if not out.flags.writeable:
            out = out.copy()
        out[nulls] = 0
    return out, nulls


def to_bool(arr: ArrowArray, null: bool = False) -> Mask:
    """A boolean array as NumPy bool (a new array), nulls → ``null``."""
    if not pa.types.is_boolean(arr.type):
        raise TypeError(f"not a boolean array: {arr.type}")
    out = values(arr)
    if arr.null_count:
        out[null_mask(arr)] = null
    return out


def to_numpy(arr: ArrowArray) -> np.ndarray:
    """What ``arr.to_numpy(zero_copy_only=False)`` gives, for numeric arrays and for
    booleans without nulls: integers with nulls become float64 with NaN, floats keep
    their width with NaN at nulls. Other types go through ``to_numpy`` (pandas)."""
    typ = arr.type
    if typ in _NUMPY_OF and (arr.null_count == 0 or not pa.types.is_integer(typ)):
        out = values(arr)
        if arr.null_count:
            out = out.copy() if not out.flags.writeable else out
            out[null_mask(arr)] = np.nan
        return out
    if pa.types.is_integer(typ):
        return to_f64(arr)
    if pa.types.is_boolean(typ) and arr.null_count == 0:
        return values(arr)
    fallback: np.ndarray = arr.to_numpy(zero_copy_only=False)
    return fallback


def _bitmap(bits: Mask) -> pa.Buffer:
    return pa.py_buffer(np.packbits(bits, bitorder="little"))


def from_numpy(
    x: np.ndarray, mask: Mask | None = None, type: pa.DataType | None = None
) -> pa.Array:
    """A 1-D NumPy array (bool, integer, float) as an Arrow array: nulls where ``mask``
    is True (as ``pa.array(x, mask=mask)``; NaN stays a value). The Arrow array shares
    the NumPy buffer (a contiguous copy only for a strided ``x``); bools are bit-packed.
    ``type``: the Arrow type, of ``x``'s width (e.g. a timestamp for int64), by
    default that of ``x``'s dtype."""
    x = np.asarray(x)
    if x.ndim != 1:
        raise ValueError(f"from_numpy takes a 1-D array, not {x.ndim}-D")
    if x.dtype not in _ARROW_OF:
        raise TypeError(f"no Arrow type for NumPy dtype {x.dtype}")
    typ = _ARROW_OF[x.dtype] if type is None else type
    if numpy_dtype(typ).itemsize != x.dtype.itemsize or (typ == pa.bool_()) != (x.dtype == bool):
        raise TypeError(f"Arrow type {typ} does not fit NumPy dtype {x.dtype}")
    n = x.shape[0]
    if x.dtype == np.bool_:
        data = _bitmap(x)
    else:
        data = pa.py_buffer(np.ascontiguousarray(x))
    validity, nulls = None, 0
    if mask is not None:
        mask = np.asarray(mask, dtype=np.bool_)
        if mask.shape != x.shape:
            raise ValueError(f"mask of shape {mask.shape} for values of shape {x.shape}")
        nulls = int(np.count_nonzero(mask))
        if nulls:
            validity = _bitmap(~mask)
    return pa.Array.from_buffers(typ, n, [validity, data], null_count=nulls)


def from_strings(texts: Sequence[str | bytes | None], type: pa.DataType | None = None) -> pa.Array:
    """A string array of (few) Python strings, None → null, as ``pa.array(texts,
    pa.string())``; of bytes, a binary array (``type``: string or binary, by default
    string for ``str``, binary for ``bytes``)."""
    data = [b"" if s is None else s.encode("utf-8") if isinstance(s, str) else s for s in texts]
    if type is None:
        type = pa.binary() if any(isinstance(s, bytes) for s in texts) else pa.string()
    offsets = np.zeros(len(data) + 1, dtype=np.int32)
    np.cumsum([len(b) for b in data], out=offsets[1:])
    nulls = np.array([s is None for s in texts], dtype=np.bool_)
    n_null = int(np.count_nonzero(nulls))
    validity = _bitmap(~nulls) if n_null else None
    buffers = [validity, pa.py_buffer(offsets), pa.py_buffer(b"".join(data))]
    return pa.Array.from_buffers(type, len(data), buffers, null_count=n_null)


def text(value: str | bytes) -> pa.Scalar:
    """A string (``str``) or binary (``bytes``) scalar, for a compute function: a Python
    value there becomes a ``pa.scalar``, which imports pandas."""
    return from_strings([value])[0]


def null(type: pa.DataType) -> pa.Scalar:
    """A null scalar of ``type`` (for a compute function, instead of ``None``)."""
    return pa.nulls(1, type)[0]


def take(column: Any, index: NDArray[np.integer[Any]]) -> Any:
    """Rows ``index`` of an Arrow (chunked) array (taken by Arrow, with an Arrow index),
    else ``column.take(index)``, else ``np.asarray(column)[index]``."""
    if isinstance(column, pa.Array | pa.ChunkedArray):
        return column.take(from_numpy(np.asarray(index, dtype=np.int64)))
    if hasattr(column, "take"):
        return column.take(index)
    return np.asarray(column)[index]


def as_arrow(column: Any) -> ArrowArray:
    """A column for ``pa.table``: an Arrow (chunked) array as it is, a 1-D NumPy array
    of a type :func:`from_numpy` takes through its buffer, anything else through
    ``pa.array`` (which imports pandas: not for yawq's own columns)."""
    if isinstance(column, pa.Array | pa.ChunkedArray):
        return column
    if isinstance(column, np.ndarray) and column.ndim == 1 and column.dtype in _ARROW_OF:
        return from_numpy(column)
    out: pa.Array = pa.array(column)
    return out
