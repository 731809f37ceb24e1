"""The verdict and summary messages as MCAP records: the 31-byte Message record
headers (and the fixed part of each CDR message) as one numpy structured array,
joined by Arrow to the rest of the payloads, cut into
zstd-compressed Chunk records, each with its MessageIndex record (:func:`build_chunks`).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import zstandard
from mcap.opcode import Opcode
from mcap.records import (
    Chunk,
)
from numpy.typing import NDArray

from ...arrowconv import text
from .cdr import Bodies

#: zstd settings of the verdict chunks: level 1 (the library's default is 3), for speed;
#: the verdict messages compress to about 1.2 times the annotated Parquet's size. Each
#: frame carries zstd's content checksum (XXH64 of the records), which every zstd
#: decoder verifies; it takes the place of the Chunk record's CRC-32 of the records (0:
#: "not to be validated", as the MCAP specification allows), which costs 3-4 times as
#: much to compute. The data section's CRC-32 (over the bytes on disk) is written as
#: before.
_ZSTD_PARAMS = zstandard.ZstdCompressionParameters.from_level(1, window_log=20, write_checksum=True)
#: a Message record's fixed part: opcode, record length, channel id, sequence,
#: log time, publish time (31 bytes, packed), then the data
_MESSAGE_HEAD = np.dtype(
    [("op", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"),
     ("log_time", "<u8"), ("publish_time", "<u8")]
)  # fmt: skip
_INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])


@dataclass(frozen=True)
class BuiltChunk:
    """A compressed Chunk record of one channel's messages and its MessageIndex record."""

    channel: int
    messages: int
    chunk: Chunk
    message_index: bytes


def build_chunk(
    channel: int, stamps: NDArray[np.uint64], payloads: pa.Array | Bodies, seq0: int
) -> BuiltChunk:
    """One chunk holding one message per payload (:func:`build_chunks`)."""
    (built,) = build_chunks(channel, stamps, payloads, seq0, max(len(stamps), 1))
    return built


def build_chunks(
    channel: int,
    stamps: NDArray[np.uint64],
    payloads: pa.Array | Bodies,
    seq0: int,
    per_chunk: int,
) -> list[BuiltChunk]:
    """Chunks of ``per_chunk`` messages holding one message per payload (stamps: log
    time = publish time, sequence numbers from ``seq0``), each zstd-compressed, with its
    message index. The payloads are a string or binary array (no nulls), or the
    :class:`~yawq.outputs.mcap_out.cdr.Bodies` of CDR messages, whose fixed part is
    written with the 31-byte record headers (one structured array) and whose tail is
    joined after them by Arrow. Pure: chunks are built in parallel threads (Arrow,
    numpy and zstd release the GIL)."""
    if isinstance(payloads, pa.Array):
        fixed, tail = None, payloads.cast(pa.binary())
    else:
        fixed, tail = payloads.fixed, payloads.tail
    n = len(stamps)
    dtype = _MESSAGE_HEAD
    if fixed is not None:
        dtype = np.dtype([*_MESSAGE_HEAD.descr, ("body", fixed.dtype)])
    head = np.zeros(n, dtype)
    if fixed is not None:
        head["body"] = fixed
    head["op"] = Opcode.MESSAGE
    head["length"] = dtype.itemsize - 9  # what follows the opcode and length
    if tail is not None:
        if tail.null_count:
            raise ValueError("a message payload is null")
        head["length"] += np.diff(_offsets(tail)).astype(np.uint64)
    head["channel"] = channel
    head["sequence"] = (np.arange(n, dtype=np.int64) + seq0) % (1 << 32)
    head["log_time"] = stamps
    head["publish_time"] = stamps
    heads = pa.FixedSizeBinaryArray.from_buffers(
        pa.binary(dtype.itemsize), n, [None, pa.py_buffer(head)]
    ).cast(pa.binary())
    records = heads if tail is None else pc.binary_join_element_wise(heads, tail, text(b""))
    offsets = _offsets(records)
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


def _offsets(arr: pa.Array) -> NDArray[np.int32]:
    """The offsets of a binary array's values (``len(arr) + 1`` of them)."""
    return np.frombuffer(arr.buffers()[1], np.int32, len(arr) + 1, arr.offset * 4)
