"""MCAP chunk and message indexes: the messages of some channels as batches of raw bytes.

The summary's ``ChunkIndex`` records say where each chunk and its
``MessageIndex`` records are; the message index gives the offset of every
message of a channel inside the decompressed chunk, so the payloads are
located with numpy (no record is parsed in Python per message). Record kinds
are the ``mcap`` library's :class:`~mcap.opcode.Opcode` names and the chunk
header is read with its :class:`~mcap.records.Chunk` record class; the fixed
fields of the ``Message`` and ``MessageIndex`` records, read with numpy, are
named below after the spec (https://mcap.dev/spec).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import IO, Any

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Chunk

from yawq.io.bulk.core import (
    I64,
    Array,
    Batch,
    BulkUnavailableError,
    ByteViews,
    Rows,
    batch_limit,
    cat,
)

#: Every record starts with its opcode (uint8) and body length (uint64).
RECORD_PREFIX = struct.Struct("<BQ")
#: ``Message``: channel_id (uint16), sequence (uint32), log_time, publish_time (uint64), data.
MESSAGE_FIXED = struct.Struct("<HIQQ")
#: ``MessageIndex``: channel_id (uint16), records length in bytes (uint32), then entries.
MESSAGE_INDEX_FIXED = struct.Struct("<HI")
#: One ``MessageIndex`` entry: (log_time, offset of the message record in the chunk).
INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])
#: ``Chunk`` fields before the compressed records: start/end time, size, crc, compression
#: length (the compression name, then the records length, follow).
CHUNK_FIXED = struct.Struct("<QQQII")

_MESSAGE_CHANNEL_AT = RECORD_PREFIX.size
_MESSAGE_LOG_TIME_AT = RECORD_PREFIX.size + struct.calcsize("<HI")
_MESSAGE_PUBLISH_AT = _MESSAGE_LOG_TIME_AT + 8
_MESSAGE_DATA_AT = RECORD_PREFIX.size + MESSAGE_FIXED.size
_INDEX_HEAD = RECORD_PREFIX.size + MESSAGE_INDEX_FIXED.size
_CHUNK_MIN = RECORD_PREFIX.size + CHUNK_FIXED.size + 8  # an empty compression name and data


@dataclass
class BadChunk:
    """An MCAP chunk whose decompressed records do not match their stored CRC."""

    offset: int  # of the chunk record in the file
    start_ns: int  # message log-time range the chunk declares
    end_ns: int
    stored: int
    computed: int
    #: topic -> (messages of that topic read before this chunk, messages of it in the chunk)
    messages: dict[str, tuple[int, int]]


class ChunkCrcError(BulkUnavailableError):
    """A chunk fails its CRC check (``mcap_batches`` without a ``damaged`` list)."""

    def __init__(self, bad: BadChunk) -> None:
        super().__init__(f"chunk at byte {bad.offset} fails its CRC check")
        self.bad = bad


def decompress_records(data: Any, compression: str, size: int, dctx: Any) -> bytes:
    """The records of a chunk: its ``data`` decompressed (``""``, zstd or lz4) to ``size`` bytes.

    Raises:
        BulkUnavailableError: another compression, or a size other than ``size``.
    """
    if compression == "":
        raw = bytes(data)
    elif compression == "zstd":
        raw = dctx.decompress(data, max_output_size=size)
    elif compression == "lz4":
        import lz4.frame

        raw = lz4.frame.decompress(bytes(data))
    else:
        raise BulkUnavailableError(f"chunk compression {compression!r} is not supported in bulk")
    if len(raw) != size:
        raise BulkUnavailableError("chunk size does not match its index")
    return raw


def mcap_batches(
    f: IO[bytes],
    chunk_indexes: Sequence[Any],
    channels: Mapping[str, Iterable[int]],
    *,
    check_crc: bool = False,
    unindexed: str = "fail",
    chunk_window: bool = False,
    batch_bytes: int | None = None,
    damaged: list[BadChunk] | None = None,
) -> Iterator[Batch]:
    """The messages of ``channels`` (topic -> channel ids) of an indexed MCAP file, in batches.

    Chunks are read in ``chunk_indexes`` order (``mcap`` ChunkIndex records or
    rosbags ChunkInfo tuples: both have the fields used), messages within a
    chunk in file order; ``Rows.keys`` are (offset in chunk, chunk offset in file).

    Args:
        check_crc: Verify each chunk's CRC (a stored CRC of 0 means none). A
            mismatch raises :class:`ChunkCrcError` (a :class:`BulkUnavailableError`)
            unless ``damaged`` is given: then the chunk is skipped and noted there.
        unindexed: What to do with a chunk without message indexes: ``fail``
            (raise :class:`BulkUnavailableError`; the ``mcap`` reader scans it) or
            ``skip`` (rosbags ignores it).
        chunk_window: Drop messages outside their chunk's time range (as rosbags does).
    """
    import zstandard

    dctx = zstandard.ZstdDecompressor()
    owner: dict[int, str] = {cid: topic for topic, ids in channels.items() for cid in ids}
    seen: dict[str, int] = {}  # messages per topic in the chunks used so far
    batch = _McapBatch()
    for ci in chunk_indexes:
        mio = ci.message_index_offsets
        if not mio:
            if unindexed == "skip":
                continue
            raise BulkUnavailableError("a chunk has no message index")
        present = sorted(cid for cid in mio if cid in owner)
        if not present:
            continue
        raw, entries, crc = _read_chunk(f, ci, present, check_crc, dctx)
        counts: dict[str, int] = {}
        for cid, offs in entries:
            counts[owner[cid]] = counts.get(owner[cid], 0) + offs.size
        if crc is not None:
            bad = BadChunk(
                int(ci.chunk_start_offset),
                int(ci.message_start_time),
                int(ci.message_end_time),
                *crc,
                {t: (seen.get(t, 0), n) for t, n in counts.items()},
            )
            if damaged is None:
                raise ChunkCrcError(bad)
            damaged.append(bad)
            continue
        for t, n in counts.items():
            seen[t] = seen.get(t, 0) + n
        batch.add(raw, ci, entries, owner)
        if batch.size >= batch_limit(batch_bytes):
            yield batch.flush(chunk_window)
            batch = _McapBatch()
    if batch.bufs:
        yield batch.flush(chunk_window)


class _ViewStream:
    """A stream over a memoryview whose reads are zero-copy slices (for ``Chunk.read``);
    ``short`` is set when a read finds fewer bytes than asked for."""

    def __init__(self, view: memoryview) -> None:
        self.view = view
        self.pos = 0
        self.short = False

    def read(self, n: int) -> memoryview:
        out = self.view[self.pos : self.pos + n]
        self.pos += len(out)
        self.short = self.short or len(out) != n
        return out


def read_chunk_header(view: memoryview) -> Chunk:
    """The ``Chunk`` record whose body is ``view`` (its ``data`` a zero-copy slice of it).

    Raises:
        BulkUnavailableError: the record does not fit in ``view``.
    """
    stream = _ViewStream(view)
    try:
        chunk: Chunk = Chunk.read(ReadDataStream(stream))  # type: ignore[arg-type]
    except MemoryError:
        raise
    except Exception:
        raise BulkUnavailableError("chunk record is inconsistent") from None
    if stream.short:
        raise BulkUnavailableError("chunk record is inconsistent")
    return chunk


def _read_chunk(
    f: IO[bytes], ci: Any, cids: list[int], check_crc: bool, dctx: Any
) -> tuple[bytes, list[tuple[int, I64]], tuple[int, int] | None]:
    """The decompressed records of a chunk, the message offsets of ``cids`` in it and,
    when ``check_crc`` and the records do not match the stored CRC, (stored, computed)."""
    start = int(ci.chunk_start_offset)
    chunk_length = int(ci.chunk_length)
    total = chunk_length + int(ci.message_index_length)
    f.seek(start)
    blob = f.read(total)
    if len(blob) != total or total < _CHUNK_MIN:
        raise BulkUnavailableError("file ends inside a chunk")
    if blob[0] != Opcode.CHUNK:
        raise BulkUnavailableError("chunk index does not point at a chunk")
    chunk = read_chunk_header(memoryview(blob)[RECORD_PREFIX.size : chunk_length])
    raw = decompress_records(chunk.data, chunk.compression, chunk.uncompressed_size, dctx)
    bad = None
    if check_crc and chunk.uncompressed_crc:
        computed = zlib.crc32(raw)
        if computed != chunk.uncompressed_crc:
            bad = (int(chunk.uncompressed_crc), int(computed))
    entries: list[tuple[int, I64]] = []
    for cid in cids:
        rel = int(ci.message_index_offsets[cid]) - start
        if rel < chunk_length or rel + _INDEX_HEAD > total:
            raise BulkUnavailableError("message index outside its chunk")
        opcode, _length = RECORD_PREFIX.unpack_from(blob, rel)
        channel, alen = MESSAGE_INDEX_FIXED.unpack_from(blob, rel + RECORD_PREFIX.size)
        if opcode != Opcode.MESSAGE_INDEX or channel != cid:
            raise BulkUnavailableError("damaged message index")
        if alen % INDEX_ENTRY.itemsize or rel + _INDEX_HEAD + alen > total:
            raise BulkUnavailableError("damaged message index")
        index = np.frombuffer(
            blob, INDEX_ENTRY, count=alen // INDEX_ENTRY.itemsize, offset=rel + _INDEX_HEAD
        )
        entries.append((cid, index["offset"].astype(np.int64)))
    return raw, entries, bad


class _McapBatch:
    """Decompressed chunks and, per topic, the message record offsets in them."""

    def __init__(self) -> None:
        self.bufs: list[bytes] = []
        self.size = 0
        self.chunks: list[tuple[int, int, int, int, int]] = []  # base, end, t0, t1, file offset
        self.pending: dict[str, list[tuple[Array, Array, Array]]] = {}

    def add(
        self, raw: bytes, ci: Any, entries: list[tuple[int, I64]], owner: dict[int, str]
    ) -> None:
        base = self.size
        self.bufs.append(raw)
        self.size += len(raw)
        k = len(self.chunks)
        self.chunks.append(
            (
                base,
                self.size,
                int(ci.message_start_time),
                int(ci.message_end_time),
                int(ci.chunk_start_offset),
            )
        )
        by_topic: dict[str, list[tuple[I64, int]]] = {}
        for cid, offs in entries:
            by_topic.setdefault(owner[cid], []).append((offs, cid))
        for topic, lst in by_topic.items():
            offs = cat([o for o, _ in lst])
            cids = cat([np.full(o.size, c, np.int64) for o, c in lst])
            order = np.argsort(offs, kind="stable")  # file order (indexes may be time-sorted)
            offs, cids = offs[order], cids[order]
            self.pending.setdefault(topic, []).append((offs, cids, np.full(offs.size, k)))

    def flush(self, chunk_window: bool) -> Batch:
        buf = self.bufs[0] if len(self.bufs) == 1 else b"".join(self.bufs)
        views = ByteViews(buf)
        table = np.array(self.chunks, dtype=np.int64).reshape(-1, 5)
        out: dict[str, Rows] = {}
        for topic, lst in self.pending.items():
            in_chunk = cat([x[0] for x in lst])
            chunk_ix = cat([x[2] for x in lst])
            out[topic] = _message_rows(
                views, in_chunk, cat([x[1] for x in lst]), chunk_ix, table, chunk_window
            )
        return buf, out


def _message_rows(
    views: ByteViews,
    in_chunk: Array,
    cids: Array,
    chunk_ix: Array,
    table: Array,
    chunk_window: bool,
) -> Rows:
    """The payloads and clocks of the ``Message`` records at ``in_chunk`` offsets of the
    chunks ``chunk_ix`` (rows of ``table``: base, end, t0, t1, file offset), checked."""
    o = in_chunk + table[chunk_ix, 0]
    end = table[chunk_ix, 1]
    if (o + _MESSAGE_DATA_AT > end).any():
        raise BulkUnavailableError("message index points past its chunk")
    if (views.get("u1")[o] != Opcode.MESSAGE).any():
        raise BulkUnavailableError("message index does not point at messages")
    reclen = views.get("<u8")[o + 1].astype(np.int64)
    if (reclen < MESSAGE_FIXED.size).any() or (o + RECORD_PREFIX.size + reclen > end).any():
        raise BulkUnavailableError("damaged message record")
    if (views.get("<u2")[o + _MESSAGE_CHANNEL_AT].astype(np.int64) != cids).any():
        raise BulkUnavailableError("message index channel mismatch")
    log_ns = views.get("<i8")[o + _MESSAGE_LOG_TIME_AT]
    publish = views.get("<i8")[o + _MESSAGE_PUBLISH_AT]
    starts = o + _MESSAGE_DATA_AT
    lengths = reclen - MESSAGE_FIXED.size
    if chunk_window:
        logu = log_ns.view(np.uint64)
        t0 = table[chunk_ix, 2].view(np.uint64)
        t1 = table[chunk_ix, 3].view(np.uint64)
        keep = (logu >= t0) & (logu <= t1)
        if not keep.all():
            starts, lengths, log_ns, publish = (
                starts[keep],
                lengths[keep],
                log_ns[keep],
                publish[keep],
            )
            in_chunk, chunk_ix = in_chunk[keep], chunk_ix[keep]
    return Rows(starts, lengths, log_ns, publish, (in_chunk, table[chunk_ix, 4]))


# ------------------------------------------------------ index-only statistics


def read_message_index(f: IO[bytes], offset: int, cid: int) -> Array | None:
    """The entries (``INDEX_ENTRY``) of the ``MessageIndex`` record of channel ``cid``
    at ``offset``, or None when no such record is there."""
    f.seek(offset)
    raw = f.read(_INDEX_HEAD)
    if len(raw) < _INDEX_HEAD:
        return None
    opcode, _length = RECORD_PREFIX.unpack_from(raw)
    channel, alen = MESSAGE_INDEX_FIXED.unpack_from(raw, RECORD_PREFIX.size)
    if opcode != Opcode.MESSAGE_INDEX or channel != cid or alen % INDEX_ENTRY.itemsize:
        return None
    return np.frombuffer(f.read(alen), INDEX_ENTRY)


def index_stats(f: IO[bytes], chunk_indexes: Sequence[Any], stats: dict[int, list[Any]]) -> bool:
    """Add [count, first, last] log time per channel id from the MessageIndex records of
    ``chunk_indexes`` (no message read) to ``stats``; False when a record is missing or
    damaged (``stats`` then holds the chunks read before it)."""
    for ci in chunk_indexes:
        for cid, offset in ci.message_index_offsets.items():
            entries = read_message_index(f, offset, cid)
            if entries is None:
                return False
            if entries.size == 0:
                continue
            lo, hi, k = int(entries["log_time"].min()), int(entries["log_time"].max()), entries.size
            entry = stats.get(cid)
            if entry is None:
                stats[cid] = [k, lo, hi]
            else:
                entry[0] += k
                entry[1], entry[2] = min(entry[1], lo), max(entry[2], hi)
    return True


def index_counts(f: IO[bytes], ci: Any, owner: Mapping[int, str]) -> dict[str, int]:
    """Messages per topic of ``owner``'s channels in a chunk, from its MessageIndex headers."""
    counts: dict[str, int] = {}
    for cid, offset in ci.message_index_offsets.items():
        if cid not in owner:
            continue
        f.seek(offset)
        head = f.read(_INDEX_HEAD)
        if len(head) == _INDEX_HEAD:
            opcode, _length = RECORD_PREFIX.unpack_from(head)
            channel, alen = MESSAGE_INDEX_FIXED.unpack_from(head, RECORD_PREFIX.size)
            if opcode == Opcode.MESSAGE_INDEX and channel == cid:
                counts[owner[cid]] = counts.get(owner[cid], 0) + alen // INDEX_ENTRY.itemsize
    return counts
