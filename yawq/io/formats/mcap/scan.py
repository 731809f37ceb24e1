"""Reading MCAP files record by record and checking their CRCs: the summary (index)
when it is usable, the linear scan of damaged or unindexed files, and what salvaging
damaged chunks drops (see :mod:`yawq.io.formats.mcap.log`)."""

from __future__ import annotations

import io
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, cast

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, get_chunk_data_stream

from yawq.errors import InputError
from yawq.io.bulk.mcap_index import RECORD_PREFIX, BadChunk
from yawq.io.formats.mcap.decoders import short
from yawq.io.raw import FieldRequest, RawSeries

MAGIC = b"\x89MCAP0\r\n"
FOOTER_SIZE = 1 + 8 + 8 + 8 + 4  # opcode, length, summary start, summary offset start, CRC
DATA_END_SIZE = 1 + 8 + 4  # opcode, length, data section CRC
#: Verify the chunk, summary and data-section CRCs the file stores (off: benchmarks only).
CHECK_CRCS = True
#: Bytes read at a time for the data-section CRC.
CRC_BLOCK = 16 << 20


@dataclass
class Scan:
    """Schemas, channels and metadata seen in a file, and any damage found."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    counts: dict[int, int] | None = None  # messages per channel id, from statistics
    damage: str | None = None  # why the index could not be used / where reading stopped
    linear: bool = False
    summary: Any = None  # the mcap Summary when the index is usable
    salvage: bool = False  # skip chunks that fail their CRC check instead of raising
    dropped: dict[int, BadChunk] = field(default_factory=dict)  # by chunk offset
    notes: list[str] = field(default_factory=list)  # CRC problems salvaged
    summary_start: int = 0  # from the footer, when the index is usable

    def drop(self, bad: BadChunk, p: Path) -> None:
        """Skip a chunk that fails its CRC check (salvage), else raise an InputError."""
        if not self.salvage:
            raise InputError(crc_problem(bad), p)
        old = self.dropped.get(bad.offset)
        if old is not None:
            bad.messages = {**old.messages, **bad.messages}
        self.dropped[bad.offset] = bad


def crc_problem(bad: BadChunk) -> str:
    return (
        f"chunk at byte offset {bad.offset} (log time {bad.start_ns}–{bad.end_ns} ns) fails its "
        f"CRC check (stored 0x{bad.stored:08x}, computed 0x{bad.computed:08x}): the file is "
        "damaged; --salvage analyses the rest"
    )


def _check_summary_crc(f: IO[bytes], size: int, scan: Scan, p: Path) -> bool:
    """False when the footer's summary CRC does not match (salvage: noted; else raised)."""
    f.seek(size - len(MAGIC) - FOOTER_SIZE)
    raw = f.read(FOOTER_SIZE)
    if len(raw) != FOOTER_SIZE or raw[0] != Opcode.FOOTER:
        return True
    footer = Footer.read(ReadDataStream(io.BytesIO(raw[RECORD_PREFIX.size :])))
    start, stored = footer.summary_start, footer.summary_crc
    end = size - len(MAGIC) - 4  # the CRC covers the summary up to the footer's own CRC field
    if not stored or not start or not 0 < start < end:
        return True
    f.seek(start)
    computed = _crc_range(f, end - start)
    if computed == stored:
        return True
    problem = (
        f"the summary section (byte {start} on) fails its CRC check (stored 0x{stored:08x}, "
        f"computed 0x{computed:08x}): the file is damaged"
    )
    if not scan.salvage:
        raise InputError(f"{problem}; --salvage reads it without the summary", p)
    scan.notes.append(f"{problem}; its index was not used (--salvage), the file was read linearly")
    return False


def _crc_range(f: IO[bytes], length: int, crc: int = 0) -> int:
    """CRC32 of the next ``length`` bytes of ``f`` (fewer if the file ends)."""
    while length > 0:
        block = f.read(min(length, CRC_BLOCK))
        if not block:
            break
        crc = zlib.crc32(block, crc)
        length -= len(block)
    return crc


def check_data_crc(f: IO[bytes], scan: Scan, p: Path, found: list[str]) -> None:
    """Verify the DataEnd ``data_section_crc`` of an indexed file (one pass over the data)."""
    start = scan.summary_start
    if not CHECK_CRCS or start < len(MAGIC) + DATA_END_SIZE:
        return
    f.seek(start - DATA_END_SIZE)
    rec = f.read(DATA_END_SIZE)
    if len(rec) != DATA_END_SIZE:
        return
    opcode, length = RECORD_PREFIX.unpack_from(rec)
    stored = DataEnd.read(ReadDataStream(io.BytesIO(rec[RECORD_PREFIX.size :]))).data_section_crc
    if opcode != Opcode.DATA_END or length < 4 or not stored:
        return
    f.seek(0)
    computed = _crc_range(f, start - DATA_END_SIZE)
    _judge_data_crc(stored, computed, scan, p, found)


def _judge_data_crc(stored: int, computed: int, scan: Scan, p: Path, found: list[str]) -> None:
    if stored == computed or scan.dropped:  # damaged chunks already explain a mismatch
        return
    problem = (
        f"the data section fails its CRC check (stored 0x{stored:08x}, computed "
        f"0x{computed:08x}) although every chunk read passes its own: the file is damaged "
        "outside the chunks read (record headers, indexes or other topics)"
    )
    if not scan.salvage:
        raise InputError(f"{problem}; --salvage analyses it anyway", p)
    found.append(f"{problem}; analysed anyway (--salvage)")


def drop_warning(scan: Scan) -> str | None:
    if not scan.dropped:
        return None
    bads = sorted(scan.dropped.values(), key=lambda b: b.offset)
    n = sum(k for b in bads for _pos, k in b.messages.values())
    t0 = min(b.start_ns for b in bads)
    t1 = max(b.end_ns for b in bads)
    where = ", ".join(str(b.offset) for b in bads[:5]) + (", ..." if len(bads) > 5 else "")
    return (
        f"{len(bads)} chunk(s) failed their CRC check and were skipped (--salvage): {n} "
        f"message(s) of the mapped topics dropped, log time {t0}–{t1} ns "
        f"({(t1 - t0) * 1e-9:.3f} s; chunks at byte {where}); those samples are undefined"
    )


def mark_holes(result: dict[FieldRequest, RawSeries], scan: Scan) -> None:
    """Put a NaN sample where each dropped chunk's messages were, in every affected series,
    so alignment leaves the stretch undefined instead of interpolating across it."""
    at: dict[str, list[int]] = {}
    for bad in scan.dropped.values():
        for topic, (pos, n) in bad.messages.items():
            if n:
                at.setdefault(topic, []).append(pos)
    for req, rs in result.items():
        where = np.unique(np.asarray(at.get(req.topic, []), dtype=np.int64))
        where = where[(where > 0) & (where < rs.t_ns.size)]  # at the ends the span just shrinks
        if not where.size:
            continue
        t = rs.t_ns.astype(np.int64)
        mid = t[where - 1] + (t[where] - t[where - 1]) // 2
        rs.t_ns = np.insert(t, where, mid)
        rs.values = np.insert(rs.values.astype(np.float64), where, np.nan)


def open_summary(f: IO[bytes], scan: Scan, p: Path) -> SeekingReader | None:
    """A SeekingReader when the file's footer and summary are readable (and pass the
    summary CRC, see :func:`_check_summary_crc`), else None."""
    size = f.seek(0, io.SEEK_END)
    f.seek(0)
    if size < 2 * len(MAGIC) + FOOTER_SIZE:  # too short to end in a footer
        scan.damage = "file is truncated (no footer)"
        return None
    try:
        reader = SeekingReader(f)
        f.seek(-len(MAGIC), io.SEEK_END)
        if f.read(len(MAGIC)) != MAGIC:
            scan.damage = "file is truncated (no footer)"
            return None
        summary = reader.get_summary()
    except MemoryError:
        raise
    except Exception as exc:
        scan.damage = f"summary section is damaged ({short(exc)})"
        return None
    if summary is None or not summary.chunk_indexes or not summary.channels:
        return None  # valid file without index: read linearly, no warning
    if CHECK_CRCS and not _check_summary_crc(f, size, scan, p):
        return None
    f.seek(size - len(MAGIC) - FOOTER_SIZE + RECORD_PREFIX.size)
    scan.summary_start = Footer.read(ReadDataStream(f)).summary_start
    scan.summary = summary
    scan.schemas = dict(summary.schemas)
    scan.channels = dict(summary.channels)
    if summary.statistics is not None:
        scan.counts = dict(summary.statistics.channel_message_counts)
    return reader


def linear(
    f: IO[bytes], scan: Scan, topics: set[str] | None, p: Path | None = None
) -> Iterator[tuple[Schema | None, Channel, Message]]:
    """Yield messages record by record; stops quietly at the first damage (noted in scan).

    A chunk that fails its CRC check is raised as an InputError naming ``p``
    (or skipped and noted with ``scan.salvage``); the data-section CRC is
    computed on the way and checked at the DataEnd record (the result is in
    ``scan.data_crc`` / raised / noted by :func:`_judge_data_crc`).
    """
    scan.linear = True
    f.seek(0, io.SEEK_END)
    size = f.tell()
    f.seek(len(MAGIC))
    pos = len(MAGIC)
    crc = zlib.crc32(MAGIC)
    seen: dict[str, int] = {}
    path = p if p is not None else Path(getattr(f, "name", "?"))
    while True:
        head = f.read(RECORD_PREFIX.size)
        if len(head) < RECORD_PREFIX.size:
            scan.damage = scan.damage or "file is truncated (no footer)"
            if head:
                scan.damage = f"{scan.damage}; it ends inside a record at byte {pos}"
            return
        opcode, length = RECORD_PREFIX.unpack(head)
        if opcode == 0:  # reserved: zero bytes (a recording that stopped), not a record
            zeros = f"zero bytes from byte {pos} on, where a record should start: read up to there"
            scan.damage = f"{scan.damage}; {zeros}" if scan.damage else zeros
            return
        if pos + RECORD_PREFIX.size + length > size:
            scan.damage = scan.damage or "file is truncated (no footer)"
            scan.damage = f"{scan.damage}; the record at byte {pos} is incomplete"
            return
        body = f.read(length)
        if opcode == Opcode.DATA_END:
            stored = (
                DataEnd.read(ReadDataStream(io.BytesIO(body))).data_section_crc
                if len(body) >= 4
                else 0
            )
            if CHECK_CRCS and stored:
                found: list[str] = []
                _judge_data_crc(stored, crc, scan, path, found)
                scan.notes.extend(found)
        elif CHECK_CRCS:
            crc = zlib.crc32(body, zlib.crc32(head, crc))
        try:
            records = _parse_record(opcode, body)
        except CRCValidationError as exc:
            scan.drop(_linear_bad_chunk(pos, body, exc, scan, topics, seen), path)
            pos += RECORD_PREFIX.size + length
            continue
        except MemoryError:
            raise
        except Exception as exc:
            scan.damage = f"damaged record at byte {pos} ({short(exc)})"
            return
        for record in records:
            if isinstance(record, Schema):
                scan.schemas[record.id] = record
            elif isinstance(record, Channel):
                scan.channels[record.id] = record
            elif isinstance(record, Metadata):
                scan.metadata.setdefault(record.name, {}).update(record.metadata)
            elif isinstance(record, Footer):
                return
            elif isinstance(record, Message):
                channel = scan.channels.get(record.channel_id)
                if channel is None:
                    scan.damage = f"message at byte {pos} refers to an unknown channel"
                    return
                if topics is not None and channel.topic not in topics:
                    continue
                seen[channel.topic] = seen.get(channel.topic, 0) + 1
                yield scan.schemas.get(channel.schema_id), channel, record
        pos += RECORD_PREFIX.size + length


def _linear_bad_chunk(
    pos: int,
    body: bytes,
    exc: CRCValidationError,
    scan: Scan,
    topics: set[str] | None,
    seen: dict[str, int],
) -> BadChunk:
    """The record of a chunk that failed its CRC check during a linear scan; its messages
    per topic are counted from the (damaged) records where they still parse, and the
    schemas and channels it defines are kept (later chunks' messages need them)."""
    chunk = cast(Chunk, exc.record)  # get_chunk_data_stream raises it for chunks only
    counts: dict[str, int] = {}
    try:
        for record in chunk_records(chunk, validate_crc=False):
            if isinstance(record, Schema):
                scan.schemas.setdefault(record.id, record)
            elif isinstance(record, Channel):
                scan.channels.setdefault(record.id, record)
            channel = scan.channels.get(getattr(record, "channel_id", -1))
            wanted = channel is not None and (topics is None or channel.topic in topics)
            if isinstance(record, Message) and channel is not None and wanted:
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
    except MemoryError:
        raise
    except Exception:  # the records of a damaged chunk end where they stop parsing
        pass
    return BadChunk(
        pos,
        int(chunk.message_start_time),
        int(chunk.message_end_time),
        int(exc.expected),
        int(exc.actual),
        {t: (seen.get(t, 0), n) for t, n in counts.items()},
    )


def chunk_records(chunk: Chunk, validate_crc: bool) -> list[Any]:
    """The Schema, Channel and Message records of a chunk (``mcap``'s ``breakup_chunk``,
    whose loop this is), refusing a zero opcode: it is reserved, and a chunk whose
    records give way to zero bytes would be walked 9 bytes at a time.

    Raises:
        CRCValidationError: the records do not match the chunk's CRC (``validate_crc``).
        McapError: a zero opcode where a record should start.
    """
    stream, stream_length = get_chunk_data_stream(chunk, validate_crc=validate_crc)
    records: list[Any] = []
    while stream.count < stream_length:
        at = stream.count
        opcode = stream.read1()
        length = stream.read8()
        if opcode == Opcode.CHANNEL:
            records.append(Channel.read(stream))
        elif opcode == Opcode.MESSAGE:
            records.append(Message.read(stream, length))
        elif opcode == Opcode.SCHEMA:
            records.append(Schema.read(stream))
        elif opcode == 0:
            raise McapError(f"zero bytes from byte {at} of the chunk's records on")
        else:  # another record kind: skipped, as the spec says
            stream.read(length)
    return records


def _parse_record(opcode: int, body: bytes) -> list[Any]:
    stream = ReadDataStream(io.BytesIO(body))
    if opcode == Opcode.CHUNK:
        return chunk_records(Chunk.read(stream), validate_crc=CHECK_CRCS)
    if opcode == Opcode.MESSAGE:
        return [Message.read(stream, len(body))]
    if opcode == Opcode.SCHEMA:
        return [Schema.read(stream)]
    if opcode == Opcode.CHANNEL:
        return [Channel.read(stream)]
    if opcode == Opcode.METADATA:
        return [Metadata.read(stream)]
    if opcode == Opcode.FOOTER:
        return [Footer.read(stream)]
    return []
