"""The verdict and summary messages as MCAP records: the 31-byte Message record
headers as one numpy structured array, joined by Arrow to the payloads, cut into
zstd-compressed Chunk records, each with its MessageIndex record (:func:`build_chunks`).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import zstandard
from mcap.opcode import Opcode
from mcap.records import (
    Chunk,
)
from numpy.typing import NDArray

from .encode import Payloads, _closed, _scalar, _valid

#: zstd settings of the verdict chunks: level 1 compresses the JSON text within a few %
#: of level 3 (the library's default) in half the time, and a 4 KiB hash table (2^12
#: entries) takes 15 % less time again for 2 % more bytes. Each frame carries zstd's
#: content checksum (XXH64 of the records), which every zstd decoder verifies; it takes
#: the place of the Chunk record's CRC-32 of the records (0: "not to be validated", as
#: the MCAP specification allows), which costs 3-4 times as much to compute. The data
#: section's CRC-32 (over the bytes on disk) is written as before.
_ZSTD_PARAMS = zstandard.ZstdCompressionParameters.from_level(
    1, window_log=20, hash_log=12, write_checksum=True
)
#: a Message record's fixed part: opcode, record length, channel id, sequence,
#: log time, publish time (31 bytes, packed), then the data
_MESSAGE_HEAD = np.dtype(
    [("op", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"),
     ("log_time", "<u8"), ("publish_time", "<u8")]
)  # fmt: skip
_MESSAGE_FIXED = _MESSAGE_HEAD.itemsize - 9  # the record length counts what follows opcode+length
_INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])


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
    built in parallel threads (Arrow, numpy and zstd release the GIL)."""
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
            data=zstandard.ZstdCompressor(compression_params=_ZSTD_PARAMS).compress(raw),
            message_start_time=int(stamps[lo:hi].min()),
            message_end_time=int(stamps[lo:hi].max()),
            uncompressed_crc=0,  # zstd's content checksum instead (_ZSTD_PARAMS)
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
