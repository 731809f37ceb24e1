"""Reading MCAP message logs: fields as :class:`RawSeries`, inventory and metadata.

Supported message encodings (channel message encoding / schema encoding):

* ``cdr`` / ``ros2msg``: decoded with ``mcap_ros2``;
* ``cdr`` / ``ros2idl``: decoded with a rosbags typestore built from the IDL
  (``#include`` lines are stripped first: rosbags 0.11.6-0.11.9 rejects them);
* ``ros1`` / ``ros1msg``: decoded with ``mcap_ros1``;
* ``json`` / ``jsonschema`` (or no schema): ``json.loads``;
* ``protobuf`` / ``protobuf``: decoded with ``mcap_protobuf``.

Chunks may be uncompressed, lz4 or zstd. A complete file is read through its
summary (chunk index), touching only chunks holding the requested topics.

CRCs: every chunk that is decompressed is checked against its
``uncompressed_crc``, the summary against the footer's ``summary_crc`` and,
for a complete file, the data section against the DataEnd
``data_section_crc`` (each only where the writer stored one, i.e. non-zero).
A mismatch is an :class:`InputError` unless ``salvage=True``: then the
damaged chunks are skipped (their messages are dropped and a NaN sample is
put in each series where they were, so the stretch is undefined after
alignment, whatever its length), a damaged summary is ignored (the file is
read record by record) and a warning says what was dropped.
:data:`CHECK_CRCS` switches the checks off (for benchmarks).

Truncated or damaged files: when the footer or summary cannot be read, or
reading through the index fails, the file is scanned record by record from the
start and every complete record (chunk, message, channel, ...) before the
damage is used. The readers then succeed with what was recovered and report
the damage as a warning string: :func:`read_mcap` appends it to the
``warnings`` list passed in (if none is passed, it is issued with
:func:`warnings.warn`), :func:`inventory_mcap` puts it in
``LogInventory.warnings``. When nothing usable precedes the damage (e.g. the
file ends inside the header), an :class:`InputError` is raised.
"""

from __future__ import annotations

import contextlib
import io
import json
import struct
import zlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, breakup_chunk

from yawq.errors import InputError
from yawq.io.bulk.cdr_layout import Plan, decode, make_plan
from yawq.io.bulk.core import (
    BulkUnavailableError,
    Decoded,
    assemble,
    fall_back,
    resolve_decoder,
)
from yawq.io.bulk.mcap_index import (
    BadChunk,
    ChunkCrcError,
    index_counts,
    index_stats,
    mcap_batches,
)
from yawq.io.messages import (
    SeriesCollector,
    check_clock,
    emit_warnings,
    normalize_msgtype,
    numeric_fields,
    pick_channels,
    selects,
)
from yawq.io.raw import FieldRequest, LogChannel, LogInventory, RawSeries, TopicInfo

MAGIC = b"\x89MCAP0\r\n"
FOOTER_SIZE = 1 + 8 + 8 + 8 + 4  # opcode, length, summary start, summary offset start, CRC
DATA_END_SIZE = 1 + 8 + 4  # opcode, length, data section CRC
#: Verify the chunk, summary and data-section CRCs the file stores (off: benchmarks only).
CHECK_CRCS = True
#: Bytes read at a time for the data-section CRC.
CRC_BLOCK = 16 << 20

Decoder = Callable[[bytes], Any]


# ---------------------------------------------------------------- file checks


def _check_file(path: str | Path) -> Path:
    p = Path(path)
    if not p.exists():
        raise InputError("no such file", p)
    if p.is_dir():
        raise InputError("is a folder, not an MCAP file", p)
    try:
        size = p.stat().st_size
        with p.open("rb") as f:
            head = f.read(len(MAGIC))
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror or exc}", p) from None
    if size == 0:
        raise InputError("empty file (0 bytes), not an MCAP file", p)
    if head != MAGIC[: len(head)] or not head:
        raise InputError("not an MCAP file (bad magic bytes at start)", p)
    if len(head) < len(MAGIC):
        raise InputError("truncated MCAP file: it ends inside the header", p)
    return p


# ------------------------------------------------------------------ decoders


def _strip_includes(idl: str) -> str:
    return "\n".join(line for line in idl.splitlines() if not line.lstrip().startswith("#include"))


def _idl_types(schema: Schema) -> tuple[dict[str, Any], str]:
    """Field definitions from a ``ros2idl`` schema (plus Humble types it uses) and its type."""
    from rosbags.typesys import Stores, get_types_from_idl, get_typestore

    text = schema.data.decode()
    sep = "=" * 80 + "\n"
    parts = [text]
    if sep in text:
        parts = []
        for chunk in text.split(sep):
            if chunk.startswith("IDL: "):
                chunk = chunk.split("\n", 1)[1] if "\n" in chunk else ""
            if chunk.strip():
                parts.append(chunk)
    types: dict[str, Any] = {}
    for part in parts:
        types.update(get_types_from_idl(_strip_includes(part)))
    base = get_typestore(Stores.ROS2_HUMBLE)
    missing = _missing_refs(types, base.fielddefs)
    name = normalize_msgtype(schema.name)
    return {**{k: base.fielddefs[k] for k in missing}, **types}, name


def _idl_decoder(schema: Schema) -> Decoder:
    from rosbags.typesys import Stores, get_typestore

    defs, name = _idl_types(schema)
    store = get_typestore(Stores.EMPTY)
    store.register(defs)
    if name not in store.fielddefs:
        raise ValueError(f"the IDL defines no type {name!r}")

    def decode(data: bytes) -> Any:
        return store.deserialize_cdr(data, name)

    return decode


def _msg_types(schema: Schema, ros_version: int) -> tuple[dict[str, Any], str]:
    """Field definitions from a ``ros2msg``/``ros1msg`` schema (plus known types it uses)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    name = normalize_msgtype(schema.name)
    types = dict(get_types_from_msg(schema.data.decode(), name))
    base = get_typestore(Stores.ROS1_NOETIC if ros_version == 1 else Stores.ROS2_HUMBLE)
    missing = _missing_refs(types, base.fielddefs)
    return {**{k: base.fielddefs[k] for k in missing}, **types}, name


def _missing_refs(types: dict[str, Any], known: dict[str, Any]) -> set[str]:
    """Names referenced by ``types`` (transitively) that only ``known`` defines."""
    from rosbags.interfaces import Nodetype

    out: set[str] = set()
    todo = list(types.values())
    while todo:
        _, fields = todo.pop()
        for _name, desc in fields:
            node, arg = desc
            if node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                node, arg = arg[0]
            if node == Nodetype.NAME and arg not in types and arg not in out and arg in known:
                out.add(arg)
                todo.append(known[arg])
    return out


def _json_decode(data: bytes) -> Any:
    return json.loads(data)


class _Decoders:
    """Builds and caches one decoder per schema."""

    def __init__(self, path: Path) -> None:
        from mcap_protobuf.decoder import DecoderFactory as ProtobufFactory
        from mcap_ros1.decoder import DecoderFactory as Ros1Factory
        from mcap_ros2.decoder import DecoderFactory as Ros2Factory

        self.path = path
        self._ros2 = Ros2Factory()
        self._ros1 = Ros1Factory()
        self._pb = ProtobufFactory()
        self._cache: dict[tuple[int, str], Decoder] = {}

    def get(self, schema: Schema | None, channel: Channel) -> Decoder:
        key = (0 if schema is None else schema.id, channel.message_encoding)
        dec = self._cache.get(key)
        if dec is None:
            dec = self._make(schema, channel)
            self._cache[key] = dec
        return dec

    def _make(self, schema: Schema | None, channel: Channel) -> Decoder:
        menc = channel.message_encoding
        senc = "" if schema is None else schema.encoding
        what = f"topic {channel.topic}"
        if menc == "json" and senc in ("", "jsonschema"):
            return _json_decode
        if schema is None:
            raise InputError(
                f"{what}: message encoding {menc!r} without a schema is not supported", self.path
            )
        known = {
            ("cdr", "ros2msg"),
            ("cdr", "ros2idl"),
            ("ros1", "ros1msg"),
            ("protobuf", "protobuf"),
        }
        if (menc, senc) not in known:
            raise InputError(
                f"{what}: unsupported message encoding {menc!r} with schema encoding {senc!r} "
                "(supported: ros2msg, ros2idl, ros1msg, json, protobuf)",
                self.path,
            )
        if senc in ("ros2msg", "ros1msg", "ros2idl") and not bytes(schema.data).strip():
            raise InputError(
                f"{what}: message type {schema.name} is not defined (its schema carries no "
                "definition text)",
                self.path,
            )
        try:
            if senc == "ros2idl":
                return _idl_decoder(schema)
            factory = {"ros2msg": self._ros2, "ros1msg": self._ros1, "protobuf": self._pb}[senc]
            # the vendored ROS parsers print parse errors to stderr before raising
            with contextlib.redirect_stderr(io.StringIO()):
                dec = factory.decoder_for(menc, schema)
        except InputError:
            raise
        except Exception as exc:
            raise InputError(
                f"{what}: cannot parse its {senc} schema {schema.name!r}: {_short(exc)}",
                self.path,
            ) from None
        if dec is None:
            raise InputError(f"{what}: no decoder for schema {schema.name!r}", self.path)
        return dec


def _short(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 160 else text[:157] + "..."


def _decode(dec: Decoder, data: bytes, channel: Channel, index: int, path: Path) -> Any:
    try:
        return dec(data)
    except Exception as exc:
        raise InputError(
            f"topic {channel.topic}: cannot decode message {index}: {_short(exc)}", path
        ) from None


# ------------------------------------------------------------- record access


@dataclass
class _Scan:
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
            raise InputError(_crc_problem(bad), p)
        old = self.dropped.get(bad.offset)
        if old is not None:
            bad.messages = {**old.messages, **bad.messages}
        self.dropped[bad.offset] = bad


def _crc_problem(bad: BadChunk) -> str:
    return (
        f"chunk at byte offset {bad.offset} (log time {bad.start_ns}–{bad.end_ns} ns) fails its "
        f"CRC check (stored 0x{bad.stored:08x}, computed 0x{bad.computed:08x}): the file is "
        "damaged; --salvage analyses the rest"
    )


def _check_summary_crc(f: IO[bytes], size: int, scan: _Scan, p: Path) -> bool:
    """False when the footer's summary CRC does not match (salvage: noted; else raised)."""
    f.seek(size - len(MAGIC) - FOOTER_SIZE)
    footer = f.read(FOOTER_SIZE)
    if len(footer) != FOOTER_SIZE or footer[0] != Opcode.FOOTER:
        return True
    start, _offsets, stored = struct.unpack_from("<QQI", footer, 9)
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


def _check_data_crc(f: IO[bytes], scan: _Scan, p: Path, found: list[str]) -> None:
    """Verify the DataEnd ``data_section_crc`` of an indexed file (one pass over the data)."""
    start = scan.summary_start
    if not CHECK_CRCS or start < len(MAGIC) + DATA_END_SIZE:
        return
    f.seek(start - DATA_END_SIZE)
    rec = f.read(DATA_END_SIZE)
    opcode, length, stored = struct.unpack("<BQI", rec) if len(rec) == DATA_END_SIZE else (0, 0, 0)
    if opcode != Opcode.DATA_END or length < 4 or not stored:
        return
    f.seek(0)
    computed = _crc_range(f, start - DATA_END_SIZE)
    _judge_data_crc(stored, computed, scan, p, found)


def _judge_data_crc(stored: int, computed: int, scan: _Scan, p: Path, found: list[str]) -> None:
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


def _drop_warning(scan: _Scan) -> str | None:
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


def _mark_holes(result: dict[FieldRequest, RawSeries], scan: _Scan) -> None:
    """Put a NaN sample where each dropped chunk's messages were, in every affected series,
    so alignment leaves the stretch undefined instead of interpolating across it."""
    at: dict[str, list[int]] = {}
    for bad in scan.dropped.values():
        for topic, (pos, n) in bad.messages.items():
            if n:
                at.setdefault(topic, []).append(pos)
    for req, rs in result.items():
        pos = np.unique(np.asarray(at.get(req.topic, []), dtype=np.int64))
        pos = pos[(pos > 0) & (pos < rs.t_ns.size)]  # at the ends the span just shrinks
        if not pos.size:
            continue
        t = rs.t_ns.astype(np.int64)
        mid = t[pos - 1] + (t[pos] - t[pos - 1]) // 2
        rs.t_ns = np.insert(t, pos, mid)
        rs.values = np.insert(rs.values.astype(np.float64), pos, np.nan)


def _open_summary(f: IO[bytes], scan: _Scan, p: Path) -> SeekingReader | None:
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
    except Exception as exc:
        scan.damage = f"summary section is damaged ({_short(exc)})"
        return None
    if summary is None or not summary.chunk_indexes or not summary.channels:
        return None  # valid file without index: read linearly, no warning
    if CHECK_CRCS and not _check_summary_crc(f, size, scan, p):
        return None
    f.seek(size - len(MAGIC) - FOOTER_SIZE + 9)
    scan.summary_start = struct.unpack("<Q", f.read(8))[0]
    scan.summary = summary
    scan.schemas = dict(summary.schemas)
    scan.channels = dict(summary.channels)
    if summary.statistics is not None:
        scan.counts = dict(summary.statistics.channel_message_counts)
    return reader


def _linear(
    f: IO[bytes], scan: _Scan, topics: set[str] | None, p: Path | None = None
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
        head = f.read(9)
        if len(head) < 9:
            scan.damage = scan.damage or "file is truncated (no footer)"
            if head:
                scan.damage = f"{scan.damage}; it ends inside a record at byte {pos}"
            return
        opcode, length = struct.unpack("<BQ", head)
        if pos + 9 + length > size:
            scan.damage = scan.damage or "file is truncated (no footer)"
            scan.damage = f"{scan.damage}; the record at byte {pos} is incomplete"
            return
        body = f.read(length)
        if opcode == Opcode.DATA_END:
            if CHECK_CRCS and len(body) >= 4 and (stored := struct.unpack_from("<I", body)[0]):
                found: list[str] = []
                _judge_data_crc(stored, crc, scan, path, found)
                scan.notes.extend(found)
        elif CHECK_CRCS:
            crc = zlib.crc32(body, zlib.crc32(head, crc))
        try:
            records = _parse_record(opcode, body)
        except CRCValidationError as exc:
            scan.drop(_linear_bad_chunk(pos, body, exc, scan, topics, seen), path)
            pos += 9 + length
            continue
        except Exception as exc:
            scan.damage = f"damaged record at byte {pos} ({_short(exc)})"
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
        pos += 9 + length


def _linear_bad_chunk(
    pos: int,
    body: bytes,
    exc: CRCValidationError,
    scan: _Scan,
    topics: set[str] | None,
    seen: dict[str, int],
) -> BadChunk:
    """The record of a chunk that failed its CRC check during a linear scan; its messages
    per topic are counted from the (damaged) records where they still parse, and the
    schemas and channels it defines are kept (later chunks' messages need them)."""
    chunk = exc.record
    counts: dict[str, int] = {}
    with contextlib.suppress(Exception):
        for record in breakup_chunk(chunk, validate_crc=False):
            if isinstance(record, Schema):
                scan.schemas.setdefault(record.id, record)
            elif isinstance(record, Channel):
                scan.channels.setdefault(record.id, record)
            channel = scan.channels.get(getattr(record, "channel_id", -1))
            wanted = channel is not None and (topics is None or channel.topic in topics)
            if isinstance(record, Message) and channel is not None and wanted:
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return BadChunk(
        pos,
        int(chunk.message_start_time),
        int(chunk.message_end_time),
        int(exc.expected),
        int(exc.actual),
        {t: (seen.get(t, 0), n) for t, n in counts.items()},
    )


def _parse_record(opcode: int, body: bytes) -> list[Any]:
    stream = ReadDataStream(io.BytesIO(body))
    if opcode == Opcode.CHUNK:
        return list(breakup_chunk(Chunk.read(stream), validate_crc=CHECK_CRCS))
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


def _iter_indexed(
    reader: SeekingReader, topics: Iterable[str] | None
) -> Iterator[tuple[Schema | None, Channel, Message]]:
    yield from reader.iter_messages(
        topics=None if topics is None else list(topics), log_time_order=False
    )


def _iter_chunks(
    f: IO[bytes], scan: _Scan, channel_ids: dict[str, list[int]], p: Path
) -> Iterator[tuple[Schema | None, Channel, Message]]:
    """The messages of ``channel_ids`` (topic -> channel ids) through the chunk index, in
    the order of ``SeekingReader.iter_messages(log_time_order=False)`` (chunk index order,
    file order within a chunk), checking each chunk's CRC with the ``mcap`` library."""
    summary = scan.summary
    owner = {cid: topic for topic, ids in channel_ids.items() for cid in ids}
    seen: dict[str, int] = {}
    for ci in summary.chunk_indexes:
        mio = ci.message_index_offsets
        if mio and not any(cid in owner for cid in mio):
            continue
        f.seek(ci.chunk_start_offset + 1 + 8)
        chunk = Chunk.read(ReadDataStream(f))
        try:
            records = breakup_chunk(chunk, validate_crc=CHECK_CRCS)
        except CRCValidationError as exc:
            counts = index_counts(f, ci, owner)
            bad = BadChunk(
                int(ci.chunk_start_offset),
                int(ci.message_start_time),
                int(ci.message_end_time),
                int(exc.expected),
                int(exc.actual),
                {t: (seen.get(t, 0), n) for t, n in counts.items()},
            )
            scan.drop(bad, p)
            continue
        for record in records:
            if not isinstance(record, Message):
                continue
            channel = summary.channels[record.channel_id]
            topic = owner.get(channel.id)
            if topic is None:
                continue
            seen[topic] = seen.get(topic, 0) + 1
            schema = None if channel.schema_id == 0 else summary.schemas[channel.schema_id]
            yield schema, channel, record


def _topics_line(channels: dict[int, Channel]) -> str:
    names = sorted({c.topic for c in channels.values()})
    return ", ".join(names) if names else "(none)"


def _msgtype(schema: Schema | None) -> str:
    return "" if schema is None else normalize_msgtype(schema.name)


def _encoding(schema: Schema | None, channel: Channel) -> str:
    if channel.message_encoding == "json":
        return "json"
    if schema is None:
        return channel.message_encoding
    return schema.encoding


# -------------------------------------------------------------------- public


def read_mcap(
    path: str | Path,
    requests: list[FieldRequest],
    warnings: list[str] | None = None,
    *,
    decoder: str | None = None,
    salvage: bool = False,
) -> dict[FieldRequest, RawSeries]:
    """Read the requested fields of an MCAP file.

    Args:
        path: The ``.mcap`` file.
        requests: Fields wanted; only their topics are read.
        warnings: Receives one line per problem that did not stop reading (a
            truncated/damaged file read up to the damage, all-zero header
            stamps replaced by log time, chunks skipped by ``salvage``). When
            None, they go to :func:`warnings.warn`.
        decoder: ``auto`` (bulk numpy decoding where the layout allows, else
            the library decoders), ``bulk`` (raise
            :class:`yawq.io.bulk.core.BulkUnavailableError` rather than fall back) or
            ``library``; None: ``$YAWQ_DECODER`` or
            :data:`yawq.io.bulk.core.DEFAULT_DECODER`.
        salvage: Skip chunks that fail their CRC check (their samples become
            undefined) and ignore a summary that fails its CRC, with a warning,
            instead of raising.

    Returns:
        One :class:`RawSeries` per request, in file order.

    Raises:
        InputError: the file is not a usable MCAP file, fails a CRC check
            (without ``salvage``), or a topic/field is missing, empty or cannot
            be decoded.
    """
    mode = resolve_decoder(decoder)
    p = _check_file(path)
    for req in requests:
        check_clock(req, p)
    topics = {r.topic for r in requests}
    found: list[str] = []
    try:
        with p.open("rb") as f:
            scan = _Scan(salvage=salvage)
            reader = _open_summary(f, scan, p)
            result: dict[FieldRequest, RawSeries] | None = None
            if reader is not None:
                _check_topics(scan, topics, p, complete=True)
                try:
                    picked = _channel_ids(scan, requests, p)
                    done = {}
                    if mode != "library":
                        done = _read_bulk(f, scan, picked, requests, p, mode)
                    rest = {t: ids for t, ids in picked.items() if t not in done}
                    messages = _iter_chunks(f, scan, rest, p) if rest else iter(())
                    result = _collect(messages, scan, requests, p, found, done=done)
                    _check_data_crc(f, scan, p, found)
                except (InputError, BulkUnavailableError):
                    raise
                except Exception as exc:
                    scan = _Scan(damage=f"damaged chunk ({_short(exc)})", salvage=salvage)
                    found.clear()
            if result is None:
                if mode == "bulk":
                    why = scan.damage or "the file has no chunk index"
                    raise BulkUnavailableError(f"{p}: {why}; only the library decoder reads it")
                messages = _linear(f, scan, topics, p)
                result = _collect(messages, scan, requests, p, found, partial=True)
                if scan.damage:
                    found.insert(0, _damage_warning(scan, result))
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror or exc}", p) from None
    _mark_holes(result, scan)
    drop = _drop_warning(scan)
    found[:0] = scan.notes + ([drop] if drop else [])
    emit_warnings(found, warnings)
    return result


def _channel_ids(scan: _Scan, requests: list[FieldRequest], p: Path) -> dict[str, list[int]]:
    """The channel read for each requested topic (see :func:`pick_channels`)."""
    by_topic: dict[str, list[FieldRequest]] = {}
    for req in dict.fromkeys(requests):
        by_topic.setdefault(req.topic, []).append(req)
    out: dict[str, list[int]] = {}
    for topic, reqs in by_topic.items():
        channels = [
            LogChannel(
                c.id,
                _msgtype(scan.schemas.get(c.schema_id)),
                _encoding(scan.schemas.get(c.schema_id), c),
                None if scan.counts is None else scan.counts.get(c.id, 0),
            )
            for c in scan.channels.values()
            if c.topic == topic
        ]
        out[topic] = pick_channels(topic, reqs, channels, p)
    return out


def _bulk_plan(
    channels: list[Channel], scan: _Scan, reqs: list[FieldRequest], decoders: _Decoders
) -> Plan:
    """The bulk plan for one topic (its channels must share one schema)."""
    encodings = {c.message_encoding for c in channels}
    schema_ids = {c.schema_id for c in channels}
    if len(encodings) != 1 or len(schema_ids) != 1:
        raise BulkUnavailableError("the topic's channels differ in schema or encoding")
    schema = scan.schemas.get(schema_ids.pop())
    encoding = encodings.pop()
    if schema is None:
        raise BulkUnavailableError(f"message encoding {encoding!r} without a schema")
    kind = (encoding, schema.encoding)
    if kind not in (("cdr", "ros2msg"), ("cdr", "ros2idl"), ("ros1", "ros1msg")):
        raise BulkUnavailableError(f"no bulk decoder for {encoding}/{schema.encoding}")
    for channel in channels:  # the library decoder must accept the schema (same errors)
        decoders.get(schema, channel)
    try:
        if kind == ("cdr", "ros2msg"):
            (defs, name), cdr, library = _msg_types(schema, 2), True, "mcap_ros2"
        elif kind == ("cdr", "ros2idl"):
            (defs, name), cdr, library = _idl_types(schema), True, "rosbags"
        else:
            (defs, name), cdr, library = _msg_types(schema, 1), False, "genpy"
    except Exception as exc:
        raise BulkUnavailableError(
            f"cannot parse the schema for bulk decoding ({_short(exc)})"
        ) from None
    return make_plan(
        defs,
        name,
        [r.field for r in reqs],
        cdr=cdr,
        want_stamp=any(r.clock == "header" for r in reqs),
        library=library,
    )


def _read_bulk(
    f: IO[bytes],
    scan: _Scan,
    picked: dict[str, list[int]],
    requests: list[FieldRequest],
    p: Path,
    mode: str,
) -> dict[str, Decoded]:
    """Bulk-decode every requested topic that allows it (the rest: library decoders)."""
    by_topic: dict[str, list[FieldRequest]] = {}
    for req in dict.fromkeys(requests):
        by_topic.setdefault(req.topic, []).append(req)
    decoders = _Decoders(p)
    plans: dict[str, Plan] = {}
    channel_ids: dict[str, list[int]] = {}
    for topic, reqs in by_topic.items():
        channels = [scan.channels[i] for i in picked[topic]]
        try:
            plans[topic] = _bulk_plan(channels, scan, reqs, decoders)
        except BulkUnavailableError as exc:
            fall_back(mode, f"{p}: topic {topic}", exc)
            continue
        channel_ids[topic] = [c.id for c in channels]
    if not plans:
        return {}
    damaged: list[BadChunk] = []
    try:
        batches = mcap_batches(
            f,
            scan.summary.chunk_indexes,
            channel_ids,
            check_crc=CHECK_CRCS,
            damaged=damaged if scan.salvage else None,
        )
        done, failed = decode(batches, plans)
    except ChunkCrcError as exc:
        raise InputError(_crc_problem(exc.bad), p) from None
    except Exception as exc:  # damaged chunks etc.: the library path judges
        fall_back(
            mode,
            str(p),
            exc if isinstance(exc, BulkUnavailableError) else BulkUnavailableError(_short(exc)),
        )
        return {}
    for topic, exc in failed.items():
        fall_back(mode, f"{p}: topic {topic}", exc)
    for topic in set(plans) - set(done) - set(failed):
        fall_back(mode, f"{p}: topic {topic}", BulkUnavailableError("no messages in the index"))
    for bad in damaged:  # only the topics decoded here: the library path notes its own
        bad.messages = {t: v for t, v in bad.messages.items() if t in done}
        scan.drop(bad, p)
    return done


def _damage_warning(scan: _Scan, result: dict[FieldRequest, RawSeries]) -> str:
    n = sum(s.values.size for s in result.values())
    return f"{scan.damage}; read {n} samples from the complete part before the damage"


def _check_topics(scan: _Scan, topics: set[str], p: Path, *, complete: bool) -> None:
    have = {c.topic for c in scan.channels.values()}
    for topic in sorted(topics):
        if topic not in have:
            where = "" if complete else " (in the readable part of this damaged file)"
            raise InputError(
                f"topic {topic} not found{where}; topics: {_topics_line(scan.channels)}", p
            )
    if scan.counts is not None:
        for topic in sorted(topics):
            ids = [c.id for c in scan.channels.values() if c.topic == topic]
            if sum(scan.counts.get(i, 0) for i in ids) == 0:
                raise InputError(f"topic {topic} has no messages", p)


def _collect(
    messages: Iterator[tuple[Schema | None, Channel, Message]],
    scan: _Scan,
    requests: list[FieldRequest],
    p: Path,
    found: list[str],
    *,
    partial: bool = False,
    done: dict[str, Decoded] | None = None,
) -> dict[FieldRequest, RawSeries]:
    """Decode ``messages`` with the library decoders; ``done`` topics are bulk-decoded already."""
    done = done or {}
    decoders = _Decoders(p)
    by_topic: dict[str, list[FieldRequest]] = {}
    for req in dict.fromkeys(requests):
        by_topic.setdefault(req.topic, []).append(req)
    collectors: dict[FieldRequest, SeriesCollector] = {}
    counts: dict[str, int] = {t: 0 for t in by_topic if t not in done}
    for schema, channel, message in messages:
        reqs = by_topic.get(channel.topic)
        if not reqs or channel.topic in done or not selects(reqs[0], channel.id, _msgtype(schema)):
            continue
        msg = _decode(
            decoders.get(schema, channel), message.data, channel, counts[channel.topic], p
        )
        counts[channel.topic] += 1
        for req in reqs:
            col = collectors.get(req)
            if col is None:
                col = SeriesCollector(req, p, _msgtype(schema), has_publish=True)
                collectors[req] = col
            col.add(msg, message.log_time, message.publish_time)
    if partial:
        if not scan.channels and scan.damage:
            raise InputError(f"{scan.damage}; no complete record could be read", p)
        _check_topics(scan, set(by_topic), p, complete=not scan.damage)
        _channel_ids(scan, requests, p)  # several channels on a topic: an error
    for topic, n in counts.items():
        if n == 0:
            extra = " in the readable part of this damaged file" if scan.damage else ""
            raise InputError(f"topic {topic} has no messages{extra}", p)
    return assemble(requests, collectors, done, found)


def inventory_mcap(path: str | Path) -> LogInventory:
    """Topics, types, message counts, time ranges, numeric fields and metadata of an MCAP file.

    A truncated or damaged file is inventoried up to the damage and the damage
    is reported in ``LogInventory.warnings``; a topic whose messages cannot be
    decoded is listed without numeric fields, with a warning.
    """
    p = _check_file(path)
    found: list[str] = []
    try:
        with p.open("rb") as f:
            scan = _Scan(salvage=True)  # an inventory reports CRC problems
            reader = _open_summary(f, scan, p)
            stats: dict[int, list[Any]] = {}
            firsts: dict[int, Message] = {}
            ok = False
            if reader is not None:
                try:
                    if not _tally_from_index(f, reader, scan, stats, firsts):
                        _tally(_iter_indexed(reader, None), stats, firsts)
                    scan.metadata = _read_metadata_indexed(reader)
                    ok = True
                except Exception as exc:
                    scan = _Scan(damage=f"damaged chunk ({_short(exc)})", salvage=True)
                    stats.clear()
                    firsts.clear()
            if not ok:
                _tally(_linear(f, scan, None, p), stats, firsts)
                if scan.damage:
                    if not scan.channels:
                        raise InputError(f"{scan.damage}; no complete record could be read", p)
                    n = sum(s[0] for s in stats.values())
                    found.append(f"{scan.damage}; inventoried {n} messages before the damage")
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror or exc}", p) from None
    drop = _drop_warning(scan)
    found[:0] = scan.notes + ([drop.replace("mapped topics", "file")] if drop else [])

    decoders = _Decoders(p)
    by_topic: dict[str, TopicInfo] = {}
    for cid, channel in sorted(scan.channels.items()):
        schema = scan.schemas.get(channel.schema_id)
        count, start, end = stats.get(cid, [0, None, None])
        fields: list[str] = []
        if cid in firsts:
            try:
                msg = _decode(decoders.get(schema, channel), firsts[cid].data, channel, 0, p)
                fields = numeric_fields(msg)
            except InputError as exc:
                found.append(exc.problem)
        info = by_topic.get(channel.topic)
        if info is None:
            by_topic[channel.topic] = TopicInfo(
                channel.topic,
                _msgtype(schema),
                _encoding(schema, channel),
                count,
                start,
                end,
                fields,
            )
        else:  # several channels on one topic: merge
            info.count += count
            info.start_ns = _min(info.start_ns, start)
            info.end_ns = _max(info.end_ns, end)
            info.numeric_fields = info.numeric_fields or fields
    topics = [by_topic[k] for k in sorted(by_topic)]
    return LogInventory(str(p), "mcap", topics, scan.metadata, found)


def _min(a: int | None, b: int | None) -> int | None:
    return b if a is None else a if b is None else min(a, b)


def _max(a: int | None, b: int | None) -> int | None:
    return b if a is None else a if b is None else max(a, b)


def _tally(
    messages: Iterator[tuple[Schema | None, Channel, Message]],
    stats: dict[int, list[Any]],
    firsts: dict[int, Message],
) -> None:
    for _schema, channel, message in messages:
        entry = stats.get(channel.id)
        t = message.log_time
        if entry is None:
            stats[channel.id] = [1, t, t]
            firsts[channel.id] = message
        else:
            entry[0] += 1
            if t < entry[1]:
                entry[1] = t
            if t > entry[2]:
                entry[2] = t


def _tally_from_index(
    f: IO[bytes],
    reader: SeekingReader,
    scan: _Scan,
    stats: dict[int, list[Any]],
    firsts: dict[int, Message],
) -> bool:
    """Counts and log-time ranges per channel from the MessageIndex records
    (parsed with numpy, no message decoded), and the first message of each
    channel; False when the index does not allow it (then every message is read)."""
    summary = scan.summary
    if summary is None or not summary.chunk_indexes:
        return False
    if not index_stats(f, summary.chunk_indexes, stats):
        return False
    counts = getattr(summary.statistics, "channel_message_counts", None)
    if counts and any(counts.get(cid, 0) != st[0] for cid, st in stats.items()):
        return False  # the index and the statistics disagree: trust a full read
    for cid, channel in scan.channels.items():
        if cid in stats:
            for _schema, _channel, message in reader.iter_messages(topics=[channel.topic]):
                if _channel.id == cid:
                    firsts[cid] = message
                    break
    return True


def _read_metadata_indexed(reader: SeekingReader) -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {}
    for record in reader.iter_metadata():
        out.setdefault(record.name, {}).update(record.metadata)
    return out


def mcap_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """The metadata records of an MCAP file, ``{name: {key: value}}``.

    Records with the same name are merged (later keys win). A truncated file
    gives the records before the damage.
    """
    p = _check_file(path)
    try:
        with p.open("rb") as f:
            scan = _Scan(salvage=True)  # read_mcap reports CRC problems
            reader = _open_summary(f, scan, p)
            if reader is not None:
                try:
                    return _read_metadata_indexed(reader)
                except Exception:
                    pass
            scan = _Scan(salvage=True)  # read_mcap reports CRC problems
            for _ in _linear(f, scan, set(), p):
                pass
            return scan.metadata
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror or exc}", p) from None


__all__ = ["inventory_mcap", "mcap_metadata", "read_mcap"]
