"""Reading MCAP message logs: fields as :class:`RawSeries`, inventory and metadata.

Supported message encodings (channel message encoding / schema encoding):

* ``cdr`` / ``ros2msg``: decoded with ``mcap_ros2``;
* ``cdr`` / ``ros2idl``: decoded with a rosbags typestore built from the IDL
  (``#include`` lines are stripped first: rosbags 0.11.6-0.11.9 rejects them);
* ``ros1`` / ``ros1msg``: decoded with ``mcap_ros1``;
* ``json`` / ``jsonschema`` (or no schema): ``json.loads``;
* ``protobuf`` / ``protobuf``: decoded with ``mcap_protobuf``.

Chunks may be uncompressed, lz4 or zstd. A complete file is read through its
summary (chunk index), touching only chunks holding the requested topics;
topics whose layout allows it are decoded in bulk by :mod:`.bulk`.

CRCs: every chunk that is decompressed is checked against its
``uncompressed_crc``, the summary against the footer's ``summary_crc`` and,
for a complete file, the data section against the DataEnd
``data_section_crc`` (each only where the writer stored one, i.e. non-zero).
A mismatch is an :class:`InputError` unless ``salvage=True``: then the
damaged chunks are skipped (their messages are dropped and a NaN sample is
put in each series where they were, so the stretch is undefined after
alignment, whatever its length), a damaged summary is ignored (the file is
read record by record) and a warning says what was dropped.
:data:`yawq.io.formats.mcap.scan.CHECK_CRCS` switches the checks off (for benchmarks).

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

from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from mcap.data_stream import ReadDataStream
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import CRCValidationError

from yawq.errors import InputError
from yawq.io.bulk.core import BulkUnavailableError, Decoded, assemble, resolve_decoder
from yawq.io.bulk.mcap_index import BadChunk, index_counts, index_stats
from yawq.io.formats.mcap import scan as mcap_scan
from yawq.io.formats.mcap.bulk import _read_bulk
from yawq.io.formats.mcap.decoders import Decoders, decode_message, short
from yawq.io.formats.mcap.scan import (
    MAGIC,
    Scan,
    check_data_crc,
    chunk_records,
    drop_warning,
    linear,
    mark_holes,
    open_summary,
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


# ------------------------------------------------------------- record access


def _iter_indexed(
    reader: SeekingReader, topics: Iterable[str] | None
) -> Iterator[tuple[Schema | None, Channel, Message]]:
    yield from reader.iter_messages(
        topics=None if topics is None else list(topics), log_time_order=False
    )


def _iter_chunks(
    f: IO[bytes], scan: Scan, channel_ids: dict[str, list[int]], p: Path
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
            records = chunk_records(chunk, validate_crc=mcap_scan.CHECK_CRCS)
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
            scan = Scan(salvage=salvage)
            reader = open_summary(f, scan, p)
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
                    check_data_crc(f, scan, p, found)
                except (InputError, BulkUnavailableError):
                    raise
                except MemoryError:
                    raise
                except Exception as exc:
                    scan = Scan(damage=f"damaged chunk ({short(exc)})", salvage=salvage)
                    found.clear()
            if result is None:
                if mode == "bulk":
                    why = scan.damage or "the file has no chunk index"
                    raise BulkUnavailableError(f"{p}: {why}; only the library decoder reads it")
                messages = linear(f, scan, topics, p)
                result = _collect(messages, scan, requests, p, found, partial=True)
                if scan.damage:
                    found.insert(0, _damage_warning(scan, result))
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror or exc}", p) from None
    mark_holes(result, scan)
    drop = drop_warning(scan)
    found[:0] = scan.notes + ([drop] if drop else [])
    emit_warnings(found, warnings)
    return result


def _channel_ids(scan: Scan, requests: list[FieldRequest], p: Path) -> dict[str, list[int]]:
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


def _damage_warning(scan: Scan, result: dict[FieldRequest, RawSeries]) -> str:
    n = sum(s.values.size for s in result.values())
    return f"{scan.damage}; read {n} samples from the complete part before the damage"


def _check_topics(scan: Scan, topics: set[str], p: Path, *, complete: bool) -> None:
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
    scan: Scan,
    requests: list[FieldRequest],
    p: Path,
    found: list[str],
    *,
    partial: bool = False,
    done: dict[str, Decoded] | None = None,
) -> dict[FieldRequest, RawSeries]:
    """Decode ``messages`` with the library decoders; ``done`` topics are bulk-decoded already."""
    done = done or {}
    decoders = Decoders(p)
    by_topic: dict[str, list[FieldRequest]] = {}
    for req in dict.fromkeys(requests):
        by_topic.setdefault(req.topic, []).append(req)
    collectors: dict[FieldRequest, SeriesCollector] = {}
    counts: dict[str, int] = {t: 0 for t in by_topic if t not in done}
    for schema, channel, message in messages:
        reqs = by_topic.get(channel.topic)
        if not reqs or channel.topic in done or not selects(reqs[0], channel.id, _msgtype(schema)):
            continue
        msg = decode_message(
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
            scan = Scan(salvage=True)  # an inventory reports CRC problems
            reader = open_summary(f, scan, p)
            stats: dict[int, list[Any]] = {}
            firsts: dict[int, Message] = {}
            ok = False
            if reader is not None:
                try:
                    if not _tally_from_index(f, reader, scan, stats, firsts):
                        _tally(_iter_indexed(reader, None), stats, firsts)
                    scan.metadata = _read_metadata_indexed(reader)
                    ok = True
                except MemoryError:
                    raise
                except Exception as exc:
                    scan = Scan(damage=f"damaged chunk ({short(exc)})", salvage=True)
                    stats.clear()
                    firsts.clear()
            if not ok:
                _tally(linear(f, scan, None, p), stats, firsts)
                if scan.damage:
                    if not scan.channels:
                        raise InputError(f"{scan.damage}; no complete record could be read", p)
                    n = sum(s[0] for s in stats.values())
                    found.append(f"{scan.damage}; inventoried {n} messages before the damage")
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror or exc}", p) from None
    drop = drop_warning(scan)
    found[:0] = scan.notes + ([drop.replace("mapped topics", "file")] if drop else [])

    decoders = Decoders(p)
    by_topic: dict[str, TopicInfo] = {}
    for cid, channel in sorted(scan.channels.items()):
        schema = scan.schemas.get(channel.schema_id)
        count, start, end = stats.get(cid, [0, None, None])
        fields: list[str] = []
        if cid in firsts:
            try:
                msg = decode_message(decoders.get(schema, channel), firsts[cid].data, channel, 0, p)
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
    scan: Scan,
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
            scan = Scan(salvage=True)  # read_mcap reports CRC problems
            reader = open_summary(f, scan, p)
            if reader is not None:
                try:
                    return _read_metadata_indexed(reader)
                except MemoryError:
                    raise
                except Exception:
                    pass
            scan = Scan(salvage=True)  # read_mcap reports CRC problems
            for _ in linear(f, scan, set(), p):
                pass
            return scan.metadata
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror or exc}", p) from None


__all__ = ["inventory_mcap", "mcap_metadata", "read_mcap"]
