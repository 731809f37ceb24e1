"""An MCAP input whose records ``--mcap-copy-input`` copies into the annotated file:
its index and every Schema and Channel record it defines, read before anything is
written (:func:`open_input`), the free ids for yawq's schemas and channels
(:func:`free_ids`), and what the copy takes besides the chunks (metadata, message
counts).
"""

from __future__ import annotations

import io
import struct
from dataclasses import dataclass
from typing import IO

import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import (
    Channel,
    ChunkIndex,
    Metadata,
    Schema,
)
from mcap.summary import Summary as McapSummary
from numpy.typing import NDArray

from ...errors import InputError
from ...io.bulk.core import BulkUnavailableError
from ...io.bulk.mcap_index import decompress_records, read_chunk_header
from .assembler import MAGIC, _Assembler, _read_exactly
from .chunks import _INDEX_ENTRY, _MESSAGE_HEAD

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
