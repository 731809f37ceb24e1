"""Reading ROS 1 ``.bag`` files and ROS 2 bags through ``rosbags.highlevel.AnyReader``.

Accepted paths (located and opened by :mod:`.file`):

* a ROS 1 ``.bag`` file;
* a ROS 2 bag folder with ``metadata.yaml`` (sqlite3 or mcap storage), or its
  ``metadata.yaml`` file;
* a bare ROS 2 ``.db3`` (or ``.mcap`` storage) file, without metadata.yaml;
* a folder without metadata.yaml holding exactly one ``.db3`` file (read
  directly, with a warning).

Message types are registered from the definitions the bag carries (ROS 1
connection headers, ROS 2 ``message_definitions`` table or mcap schemas).
Types the bag does not define are taken from rosbags' ROS 1 Noetic / ROS 2
Humble typestores plus :data:`yawq.io.messages.EXTRA_DEFINITIONS`; a type
found nowhere is an :class:`InputError` when its topic is requested (and a
warning in the inventory).

Bags have no publish time: the ``publish`` clock is an InputError. ``log`` is
the bag record timestamp, ``header`` the header stamp (falling back to ``log``
for types without one). Damaged or truncated bags are an InputError (no
partial recovery: re-index the bag with ROS tools).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from yawq.errors import InputError
from yawq.io.bulk.cdr_layout import Plan, decode
from yawq.io.bulk.core import (
    BulkUnavailableError,
    Decoded,
    assemble,
    concat,
    fall_back,
    resolve_decoder,
)
from yawq.io.bulk.mcap_index import mcap_batches
from yawq.io.bulk.ros1_index import Ros1Bag, ros1_typestore
from yawq.io.bulk.ros2_db3 import db3_batch
from yawq.io.formats.rosbag.bag_types import fill_types, plan_topic
from yawq.io.formats.rosbag.file import _Bag, _open, _resolve
from yawq.io.formats.rosbag.ros2_direct import db3_direct, storage_owner
from yawq.io.messages import (
    SeriesCollector,
    check_clock,
    emit_warnings,
    make_typestore,
    numeric_fields,
    pick_channels,
    selects,
)
from yawq.io.raw import FieldRequest, LogChannel, LogInventory, RawSeries, TopicInfo


def read_bag(
    path: str | Path,
    requests: list[FieldRequest],
    warnings: list[str] | None = None,
    *,
    decoder: str | None = None,
) -> dict[FieldRequest, RawSeries]:
    """Read the requested fields of a ROS 1 or ROS 2 bag.

    Args:
        path: ``.bag`` file, ROS 2 bag folder, or bare ``.db3`` file.
        requests: Fields wanted; only their topics are read.
        warnings: Receives notes that did not stop reading (see
            :func:`yawq.io.formats.mcap.log.read_mcap`); None sends them to warnings.warn.
        decoder: ``auto``, ``bulk`` or ``library`` (see
            :func:`yawq.io.formats.mcap.log.read_mcap`).

    Raises:
        InputError: unusable bag, missing/empty topic, missing field, unknown
            type, or the ``publish`` clock (bags have none).
    """
    mode = resolve_decoder(decoder)
    for req in requests:
        check_clock(req, path)
    found: list[str] = []
    by_topic: dict[str, list[FieldRequest]] = {}
    for req in dict.fromkeys(requests):
        by_topic.setdefault(req.topic, []).append(req)
    notes: list[str] = []
    p, ros1 = _resolve(path, notes)
    done: dict[str, Decoded] = {}
    if not ros1 and mode != "library":
        direct = db3_direct(p, by_topic)
        if direct is not None:
            found.extend(notes)
            result = assemble(requests, {}, direct, found)
            emit_warnings(found, warnings)
            return result
    if ros1 and mode != "library":
        done = _ros1_bulk(p, Path(path), by_topic, mode)
    if ros1 and not set(by_topic) - set(done):
        result = assemble(requests, {}, done, found)
        emit_warnings(found, warnings)
        return result
    with _open(path) as bag:
        found.extend(bag.notes)
        _check_requests(bag, by_topic)
        if not ros1 and mode != "library":
            done = _ros2_bulk(bag, by_topic, mode)
        rest = {t: reqs for t, reqs in by_topic.items() if t not in done}
        collectors = _collect_library(bag, rest)
        result = assemble(requests, collectors, done, found)
    emit_warnings(found, warnings)
    return result


def _check_requests(bag: _Bag, by_topic: dict[str, list[FieldRequest]]) -> None:
    topics = bag.topics
    for topic in sorted(by_topic):
        if topic not in topics:
            raise InputError(f"topic {topic} not found; topics: {bag.topic_line()}", bag.path)
        info = topics[topic]
        for req in by_topic[topic]:
            if req.clock == "publish":
                raise InputError(
                    f"{topic}: ROS bags record no publish time; use clock 'header' or 'log'",
                    bag.path,
                )
        if info.msgcount == 0:
            raise InputError(f"topic {topic} has no messages", bag.path)
        conns = _picked(bag, topic, by_topic[topic])
        typ = conns[0].msgtype or ""
        if typ in bag.unknown:
            raise InputError(f"topic {topic}: {bag.unknown[typ]}", bag.path)


def _picked(bag: _Bag, topic: str, reqs: list[FieldRequest]) -> list[Any]:
    """The one connection of ``topic`` the map reads (see :func:`pick_channels`)."""
    conns = bag.topics[topic].connections
    listed = [
        LogChannel(c.id, c.msgtype, _conn_encoding(c), c.msgcount if c.msgcount >= 0 else None)
        for c in conns
    ]
    ids = pick_channels(topic, reqs, listed, bag.path)
    return [c for c in conns if c.id in ids]


def _conn_encoding(conn: Any) -> str:
    ext = conn.ext
    if hasattr(ext, "serialization_format"):
        return str(ext.serialization_format)
    caller = getattr(ext, "callerid", None)
    return f"ros1, callerid {caller}" if caller else "ros1"


def _collect_library(
    bag: _Bag, by_topic: dict[str, list[FieldRequest]]
) -> dict[FieldRequest, SeriesCollector]:
    """Decode the messages of ``by_topic`` one by one with rosbags."""
    collectors: dict[FieldRequest, SeriesCollector] = {}
    if not by_topic:
        return collectors
    conns = [c for t, reqs in by_topic.items() for c in _picked(bag, t, reqs)]
    counts = dict.fromkeys(by_topic, 0)
    for conn, timestamp, raw in bag.messages(conns):
        msg = bag.decode(raw, conn, counts[conn.topic])
        counts[conn.topic] += 1
        for req in by_topic[conn.topic]:
            col = collectors.get(req)
            if col is None:
                col = SeriesCollector(req, bag.path, conn.msgtype, has_publish=False)
                collectors[req] = col
            col.add(msg, timestamp)
    for topic, n in counts.items():
        if n == 0:
            raise InputError(f"topic {topic} has no messages", bag.path)
    return collectors


def _ros1_bulk(
    p: Path, shown: Path, by_topic: dict[str, list[FieldRequest]], mode: str
) -> dict[str, Decoded]:
    """Bulk-decode the topics of a ROS 1 bag that allow it, without rosbags' reader."""
    try:
        with p.open("rb") as f:
            bag = Ros1Bag(f)
            store = ros1_typestore(bag, make_typestore(1))
            unknown = fill_types(store, {c.msgtype for c in bag.connections}, True)
            counts = bag.message_counts()
            plans: dict[str, Plan] = {}
            conns: dict[str, list[int]] = {}
            for topic, reqs in by_topic.items():
                tconns = [
                    c
                    for c in bag.connections
                    if c.topic == topic and selects(reqs[0], c.id, c.msgtype)
                ]
                types = {c.msgtype for c in tconns}
                try:
                    if not tconns or not sum(counts.get(c.id, 0) for c in tconns):
                        raise BulkUnavailableError("topic missing or empty")
                    if len(tconns) != 1 or len({r.channel_id for r in reqs}) != 1:
                        raise BulkUnavailableError("several connections: the library path judges")
                    typ = types.pop() if len(types) == 1 else None
                    if typ in unknown:
                        raise BulkUnavailableError(unknown[typ])
                    plans[topic] = plan_topic(store, typ, reqs, True)
                except BulkUnavailableError as exc:
                    fall_back(mode, f"{shown}: topic {topic}", exc)
                    continue
                conns[topic] = [c.id for c in tconns]
            if not plans:
                return {}
            done, failed = decode(bag.batches(conns), plans, time_order=True)
    except MemoryError:
        raise
    except Exception as exc:
        if isinstance(exc, BulkUnavailableError) and mode == "bulk":
            raise
        fall_back(mode, str(shown), exc)
        return {}
    for topic in plans:
        if topic not in done:
            fall_back(
                mode, f"{shown}: topic {topic}", failed.get(topic, BulkUnavailableError("empty"))
            )
    return done


def _ros2_bulk(bag: _Bag, by_topic: dict[str, list[FieldRequest]], mode: str) -> dict[str, Decoded]:
    """Bulk-decode the topics of an open ROS 2 bag (sqlite3 or mcap storage) that allow it."""
    store = bag.reader.typestore
    topics = bag.topics
    plans: dict[str, Plan] = {}
    for topic, reqs in by_topic.items():
        try:
            if len(topics[topic].connections) != 1:
                raise BulkUnavailableError("several connections on the topic")
            if any(c.ext.serialization_format != "cdr" for c in topics[topic].connections):
                raise BulkUnavailableError("not CDR")
            plans[topic] = plan_topic(store, topics[topic].msgtype, reqs, False)
        except BulkUnavailableError as exc:
            fall_back(mode, f"{bag.path}: topic {topic}", exc)
    if not plans:
        return {}
    parts: dict[str, list[Decoded]] = {t: [] for t in plans}
    try:
        storages, direct = _storages(bag)
        wanted = [c for t in plans for c in topics[t].connections]
        for storage in storages:
            owner = storage_owner(storage.connections, wanted, direct)
            if not owner:
                continue
            sub = {owner[k]: plans[owner[k]] for k in owner}
            done, failed = _decode_storage(storage, owner, sub)
            for topic, why in failed.items():
                fall_back(mode, f"{bag.path}: topic {topic}", why)
                plans.pop(topic, None)
                parts.pop(topic, None)
            for topic, dec in done.items():
                if topic in parts:
                    parts[topic].append(dec)
            wanted = [c for t in plans for c in topics[t].connections]
    except MemoryError:
        raise
    except Exception as exc:
        if isinstance(exc, BulkUnavailableError) and mode == "bulk":
            raise
        fall_back(mode, str(bag.path), exc)
        return {}
    out: dict[str, Decoded] = {}
    for topic, plist in parts.items():
        if plist:
            out[topic] = concat(plist)
        else:
            fall_back(mode, f"{bag.path}: topic {topic}", BulkUnavailableError("no messages found"))
    return out


def _storages(bag: _Bag) -> tuple[list[Any], bool]:
    """The storage files of an open ROS 2 bag, and whether the bag is one bare storage file.

    rosbags has no public API for a storage file's raw rows or chunk index, so this
    and :func:`_decode_storage` are the only places that read its reader's
    internals: ``AnyReader.readers``, ``Reader.storage`` (a rosbags
    ``ReaderProtocol``), a ``DirectoryReader``'s ``storages``,
    ``Sqlite3Reader.dbconn`` and ``McapReader.chunks`` / ``.path``.
    """
    (reader,) = bag.reader.readers
    top = reader.storage
    storages = getattr(top, "storages", None)
    direct = storages is None
    if storages is None:
        storages = [top]
    if reader.compression_mode == "message":
        raise BulkUnavailableError("messages are compressed one by one")
    return list(storages), direct


def _decode_storage(
    storage: Any, owner: dict[int, str], plans: dict[str, Plan]
) -> tuple[dict[str, Decoded], dict[str, BulkUnavailableError]]:
    """Bulk-decode the ``owner`` connections (storage id -> topic) of one storage file."""
    if hasattr(storage, "dbconn"):
        return decode([db3_batch(storage.dbconn, owner)], plans)
    if hasattr(storage, "chunks"):
        if not storage.chunks:
            raise BulkUnavailableError("mcap storage without chunk index")
        ids: dict[str, list[int]] = {}
        for cid, topic in owner.items():
            ids.setdefault(topic, []).append(cid)
        with Path(storage.path).open("rb") as f:
            batches = mcap_batches(
                f, storage.chunks, ids, check_crc=True, unindexed="skip", chunk_window=True
            )
            return decode(batches, plans, time_order=True)
    raise BulkUnavailableError(f"unknown storage {type(storage).__name__}")


def inventory_bag(path: str | Path) -> LogInventory:
    """Topics, types, counts, record-time ranges and numeric fields of a bag.

    The first message of each topic gives its numeric fields; counts and time
    ranges then come from one bulk read of one field per topic (record times),
    so a large bag is not decoded message by message. A topic without a
    numeric field, or an empty one, is counted by walking the messages.
    """
    found: list[str] = []
    with _open(path) as bag:
        found.extend(bag.notes)
        topics = bag.topics
        conns = [c for info in topics.values() for c in info.connections]
        firsts: dict[str, tuple[Any, bytes]] = {}
        for conn, _timestamp, raw in bag.messages(conns):
            firsts.setdefault(conn.topic, (conn, raw))
            if len(firsts) == len(topics):
                break
        fields: dict[str, list[str]] = {}
        for topic, (conn, raw) in firsts.items():
            try:
                fields[topic] = numeric_fields(bag.decode(raw, conn, 0))
            except InputError as exc:
                found.append(exc.problem)
        stats: dict[str, list[Any]] = {}
        if all(fields.get(t) for t in topics):
            stats = _stats_by_bulk(path, fields)
        if not stats:
            stats = _stats_by_walk(bag, conns)
        out: list[TopicInfo] = []
        for topic in sorted(topics):
            count, start, end = stats.get(topic, [0, None, None])
            encoding = "ros1msg" if bag.ros1 else "cdr"
            out.append(
                TopicInfo(
                    topic, topics[topic].msgtype or "", encoding, count, start, end,
                    fields.get(topic, []),
                )
            )  # fmt: skip
        metadata = _custom_metadata(bag)
        fmt = "ros1bag" if bag.ros1 else "ros2bag"
    return LogInventory(str(path), fmt, out, metadata, found)


def _stats_by_bulk(path: str | Path, fields: dict[str, list[str]]) -> dict[str, list[Any]]:
    """[count, first, last] record time per topic from one field's series ({} if unusable)."""
    reqs = [FieldRequest(topic, names[0], "log") for topic, names in fields.items()]
    try:
        got = read_bag(path, reqs, warnings=[])
    except InputError:
        return {}
    out: dict[str, list[Any]] = {}
    for req in reqs:
        t = got[req].t_ns
        out[req.topic] = [int(t.size), int(t.min()), int(t.max())] if t.size else [0, None, None]
    return out


def _stats_by_walk(bag: _Bag, conns: list[Any]) -> dict[str, list[Any]]:
    """[count, first, last] record time per topic by walking every message."""
    stats: dict[str, list[Any]] = {}
    for conn, timestamp, _raw in bag.messages(conns):
        entry = stats.get(conn.topic)
        if entry is None:
            stats[conn.topic] = [1, timestamp, timestamp]
        else:
            entry[0] += 1
            entry[1] = min(entry[1], timestamp)
            entry[2] = max(entry[2], timestamp)
    return stats


def _custom_metadata(bag: _Bag) -> dict[str, dict[str, str]]:
    if bag.ros1:
        return {}
    custom: dict[str, Any] = {}
    for reader in bag.reader.readers:
        storage = getattr(reader, "storage", None)
        meta = getattr(storage, "metadata", None)
        custom.update(getattr(meta, "custom", None) or {})
    out: dict[str, dict[str, str]] = {}
    plain: dict[str, str] = {}
    for key, value in custom.items():
        try:
            parsed = json.loads(value) if isinstance(value, str) else None
        except ValueError:
            parsed = None
        if isinstance(parsed, dict) and all(isinstance(v, str) for v in parsed.values()):
            out[str(key)] = {str(k): v for k, v in parsed.items()}
        else:
            plain[str(key)] = str(value)
    if plain:
        out["custom_data"] = plain
    return out


def bag_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """Metadata of a ROS 2 bag from metadata.yaml ``custom_data`` ({} for ROS 1 bags).

    Values that are JSON objects of strings (as :mod:`yawq.samples.msgwrite` writes
    them) become records under their key; other entries are gathered under
    ``custom_data``.
    """
    with _open(path) as bag:
        return _custom_metadata(bag)


__all__ = ["bag_metadata", "inventory_bag", "read_bag"]
