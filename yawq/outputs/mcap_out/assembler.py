"""The MCAP file written record by record (:class:`_Assembler`): the magic and
header, schemas, channels, built chunks, chunks and attachments copied byte for byte
from another file, metadata, then DataEnd, the summary section (statistics, indexes,
summary offsets, CRCs) and the footer.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from typing import IO, Any

from mcap.data_stream import RecordBuilder
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (
    AttachmentIndex,
    Channel,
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

from ... import __version__
from ..annotated import meta_text
from .chunks import BuiltChunk

MAGIC = b"\x89MCAP0\r\n"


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
