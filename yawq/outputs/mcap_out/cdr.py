"""The ``/yawq/verdict`` messages in ROS 2's CDR encoding (``message_encoding =
"cdr"``, a ``ros2msg`` schema): :func:`verdict_layout` places the fields of a
message, :func:`message_definition` is its schema text and :func:`verdict_bodies`
the bytes of the messages of a block of rows, with no Python loop over rows.

A message is XCDR1 little-endian, as ROS 2 writes it: the 4-byte encapsulation header
``00 01 00 00``, then the fields, each aligned to its own size from the end of that
header. Every field but the state's label has a fixed size, so the fields are ordered
by size (the 8-, 4-, 2- and 1-byte ones: the measured quantities are float32,
:data:`FLOAT_NOTE`) and the label comes last, as a
CDR string (its byte count with the closing NUL as a uint32, aligned to 4, the bytes,
the NUL): a message is one row of a numpy structured array followed by one of four
labels.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
from numpy.typing import NDArray

from ...arrowconv import from_numpy, from_strings, null_mask, to_f64, values
from ...measures import State
from .schema import _NULL_AS, TIME_NOTE, VerdictField

#: the CDR encapsulation header of a little-endian XCDR1 message (ROS 2's)
ENCAPSULATION = b"\x00\x01\x00\x00"

#: how the measured quantities are written (in the message definition)
FLOAT_NOTE = (
    "The measured quantities are float32, the nearest to the value (within 2^-24, about "
    "6e-8, relative; +-inf beyond float32's range): the messages are for viewing, the "
    "annotated Parquet holds their float64 values"
)

#: the ros2msg type and numpy dtype of each Arrow value type a field can have
_INTEGERS = {
    pa.int8(): ("int8", "i1"),
    pa.int16(): ("int16", "<i2"),
    pa.int32(): ("int32", "<i4"),
    pa.int64(): ("int64", "<i8"),
    pa.uint8(): ("uint8", "u1"),
    pa.uint16(): ("uint16", "<u2"),
    pa.uint32(): ("uint32", "<u4"),
    pa.uint64(): ("uint64", "<u8"),
}


@dataclass(frozen=True)
class Slot:
    """One fixed-size field of a message: its key, column, ros2msg type, numpy dtype
    and byte offset in the message (the encapsulation header included)."""

    field: VerdictField
    ros: str
    dtype: np.dtype[np.generic]
    offset: int


@dataclass(frozen=True)
class Layout:
    """Where each field of a ``/yawq/verdict`` message is: the fixed-size ``slots`` (in
    message order) in one structured dtype ``fixed`` (the encapsulation header and
    the padding up to the label's length included), and the label's field ``label``
    (None: no string field), which follows."""

    slots: tuple[Slot, ...]
    fixed: np.dtype[np.void]
    label: VerdictField | None

    @property
    def keys(self) -> list[str]:
        """The fields' keys in message order."""
        keys = [s.field.key for s in self.slots]
        return keys if self.label is None else [*keys, self.label.key]


def _ros_type(table: pa.Table, f: VerdictField) -> tuple[str, str]:
    """The ros2msg type and numpy dtype of a field's values."""
    typ = table.schema.field(f.column).type
    if f.key == "state_code":
        return "int8", "i1"
    if pa.types.is_floating(typ):
        return "float32", "<f4"  # FLOAT_NOTE
    if pa.types.is_boolean(typ):
        return "bool", "u1"
    if typ in _INTEGERS:
        return _INTEGERS[typ]
    raise TypeError(f"no CDR form for the verdict field {f.key!r} of type {typ}")


def _is_label(table: pa.Table, f: VerdictField) -> bool:
    typ = table.schema.field(f.column).type
    if pa.types.is_dictionary(typ):
        typ = typ.value_type
    return f.key != "state_code" and (pa.types.is_string(typ) or pa.types.is_large_string(typ))


def _align(at: int, size: int) -> int:
    return -(-at // size) * size


def verdict_layout(table: pa.Table, fields: Sequence[VerdictField]) -> Layout:
    """The layout of the messages of ``table``'s ``fields``: the fixed-size ones by
    decreasing size (the order of ``fields`` among equals), each aligned to its size,
    then the one string field (the state's label)."""
    labels = [f for f in fields if _is_label(table, f)]
    if len(labels) > 1:
        raise ValueError(f"a verdict message holds one string field, not {len(labels)}")
    typed = [(f, *_ros_type(table, f)) for f in fields if not _is_label(table, f)]
    typed.sort(key=lambda t: -np.dtype(t[2]).itemsize)  # stable: equals keep their order
    slots, at = [], 0  # from the end of the encapsulation header
    for f, ros, code in typed:
        dt = np.dtype(code)
        at = _align(at, dt.itemsize)
        slots.append(Slot(f, ros, dt, len(ENCAPSULATION) + at))
        at += dt.itemsize
    if labels:
        at = _align(at, 4)  # the string's uint32 length, in the label's bytes
    fixed = np.dtype(
        {
            "names": ["encapsulation", *(s.field.key for s in slots)],
            "formats": ["S4", *(s.dtype for s in slots)],
            "offsets": [0, *(s.offset for s in slots)],
            "itemsize": len(ENCAPSULATION) + at,
        }
    )
    return Layout(tuple(slots), fixed, labels[0] if labels else None)


def message_definition(layout: Layout) -> str:
    """The ros2msg text of the messages (each field's description a comment above
    it; the state codes as constants)."""
    lines = [
        "# yawq: Mavros' transient under/over-steer verdict of one sample.",
        f"# {TIME_NOTE}.",
        "# A value that is undefined for the sample is NaN.",
        f"# {FLOAT_NOTE}.",
        "",
        *(f"int8 {s.name}={int(s)}" for s in State),
    ]
    fields = [(s.field, s.ros) for s in layout.slots]
    if layout.label is not None:
        fields.append((layout.label, "string"))
    for f, ros in fields:
        lines += ["", f"# {f.description}", f"{ros} {f.key}"]
    return "\n".join(lines) + "\n"


def _state_index(state: pa.Array) -> tuple[list[str], NDArray[np.intp]]:
    """The labels of the annotated table's ``state`` column (its dictionary, then
    ``undefined``) and each row's index into them: a null state is that last one."""
    enc = state if pa.types.is_dictionary(state.type) else pc.dictionary_encode(state)
    labels = [v or State.UNDEFINED.label for v in enc.dictionary.to_pylist()]
    index = values(enc.indices).astype(np.intp)
    if enc.null_count:
        index = np.where(null_mask(enc), len(labels), index)
    return [*labels, State.UNDEFINED.label], index


def _state_codes(state: pa.Array) -> NDArray[np.int8]:
    """The :class:`~yawq.measures.State` value of each row of the annotated table's
    ``state`` column (a null or unknown state is undefined)."""
    labels, index = _state_index(state)
    codes = {s.label: int(s) for s in State}
    lookup = np.array([codes.get(v, int(State.UNDEFINED)) for v in labels], np.int8)
    return lookup[index]


def _labels(state: pa.Array) -> pa.Array:
    """The CDR string of each row's label (binary): its length with the NUL as a
    little-endian uint32, its UTF-8 bytes, the NUL; a null state is ``undefined``."""
    labels, index = _state_index(state)
    words = from_strings([_cdr_string(t) for t in labels], pa.binary())
    return pc.take(words, from_numpy(index.astype(np.int32)))


def _cdr_string(text: str) -> bytes:
    """A CDR string: the byte count with the closing NUL (uint32), the bytes, the NUL."""
    data = text.encode()
    return struct.pack("<I", len(data) + 1) + data + b"\0"


def _slot_values(col: pa.Array, slot: Slot) -> NDArray[np.generic]:
    """A column's values as the slot's dtype: floats as the nearest float32 (IEEE
    rounding; beyond its range, ±inf) with nulls as NaN; integers and booleans, which
    have no NaN, with nulls as the field's stated fill (``event``: -1)."""
    key = slot.field.key
    if key == "state_code":
        return _state_codes(col)
    if slot.ros == "float32":
        with np.errstate(over="ignore"):
            return to_f64(col).astype(np.float32)
    got = values(col)
    if col.null_count:
        if key not in _NULL_AS:
            raise ValueError(f"the verdict field {key!r} has nulls and no stated fill")
        got = np.where(null_mask(col), _NULL_AS[key], got)
    return got.astype(slot.dtype, copy=False)


@dataclass(frozen=True)
class Bodies:
    """The data of the messages of a block of rows: row ``i`` is ``fixed[i]`` (a
    structured array) followed by ``tail[i]`` (binary, no nulls; None: nothing)."""

    fixed: NDArray[np.void]
    tail: pa.Array | None


def verdict_bodies(part: pa.Table, layout: Layout) -> Bodies:
    """The message data of every row of ``part`` (a slice of the annotated table)."""
    fixed = np.zeros(part.num_rows, layout.fixed)
    fixed["encapsulation"] = ENCAPSULATION
    for slot in layout.slots:
        col = part.column(slot.field.column).combine_chunks()
        fixed[slot.field.key] = _slot_values(col, slot)
    tail = None
    if layout.label is not None:
        tail = _labels(part.column(layout.label.column).combine_chunks())
    return Bodies(fixed, tail)
