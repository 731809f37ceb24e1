"""Reading ROS 1 ``.bag`` files and ROS 2 bags through ``rosbags.highlevel.AnyReader``.

Accepted paths:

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

import contextlib
import json
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from yawq.errors import InputError
from yawq.io.bulk.cdr_layout import Plan, decode, make_plan
from yawq.io.bulk.core import (
    BulkUnavailableError,
    Decoded,
    assemble,
    concat,
    fall_back,
    log,
    resolve_decoder,
)
from yawq.io.bulk.mcap_index import mcap_batches
from yawq.io.bulk.ros1_index import Ros1Bag, ros1_typestore
from yawq.io.bulk.ros2_db3 import db3_batch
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

_ROS1_MAGIC = b"#ROSBAG V2.0\n"
_SQLITE_MAGIC = b"SQLite format 3\x00"
_MCAP_MAGIC = b"\x89MCAP0\r\n"


def _short(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 200 else text[:197] + "..."


def _head(p: Path, n: int) -> bytes:
    try:
        with p.open("rb") as f:
            return f.read(n)
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror or exc}", p) from None


def _resolve(path: str | Path, notes: list[str]) -> tuple[Path, bool]:
    """The path to hand to AnyReader and whether it is ROS 1; checks the basics."""
    p = Path(path)
    if not p.exists():
        raise InputError("no such file or folder", p)
    if p.is_file() and p.name == "metadata.yaml":
        p = p.parent
    if p.is_dir():
        if (p / "metadata.yaml").is_file():
            return p, False
        db3 = sorted(p.glob("*.db3"))
        if len(db3) == 1:
            notes.append(f"{p}: no metadata.yaml; reading {db3[0].name} directly")
            return _resolve(db3[0], notes)
        raise InputError("not a ROS 2 bag folder (no metadata.yaml)", p)
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror or exc}", p) from None
    if size == 0:
        raise InputError("empty file (0 bytes)", p)
    suffix = p.suffix.lower()
    if suffix == ".bag":
        if _head(p, len(_ROS1_MAGIC)) != _ROS1_MAGIC:
            raise InputError("not a ROS 1 bag (bad magic, expected '#ROSBAG V2.0')", p)
        return p, True
    if suffix == ".db3":
        if _head(p, len(_SQLITE_MAGIC)) != _SQLITE_MAGIC:
            raise InputError("not a ROS 2 .db3 bag (not an SQLite database)", p)
        return p, False
    if suffix == ".mcap":
        if _head(p, len(_MCAP_MAGIC)) != _MCAP_MAGIC:
            raise InputError("not an MCAP file (bad magic bytes at start)", p)
        return p, False
    raise InputError(
        "not a recognised bag (expected a .bag file, a .db3 file or a ROS 2 bag folder)", p
    )


def _closure(fielddefs: dict[str, Any], name: str) -> dict[str, Any]:
    from rosbags.interfaces import Nodetype

    out: dict[str, Any] = {}
    todo = [name]
    while todo:
        typ = todo.pop()
        if typ in out or typ not in fielddefs:
            continue
        out[typ] = fielddefs[typ]
        for _f, (node, arg) in fielddefs[typ][1]:
            if node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                node, arg = arg[0]
            if node == Nodetype.NAME:
                todo.append(arg)
    return out


def fill_types(store: Any, msgtypes: set[str], ros1: bool) -> dict[str, str]:
    """Register the types in ``msgtypes`` that ``store`` lacks from yawq's known types.

    Returns ``{msgtype: why}`` for the types that stay undecodable.
    """
    unknown: dict[str, str] = {}
    missing = msgtypes - set(store.fielddefs)
    if not missing:
        return unknown
    fallback = make_typestore(1 if ros1 else 2)
    add: dict[str, Any] = {}
    for typ in sorted(missing):
        if typ not in fallback.fielddefs:
            unknown[typ] = f"type {typ} is not defined in the bag and is not a known type"
            continue
        add.update(
            {k: v for k, v in _closure(fallback.fielddefs, typ).items() if k not in store.fielddefs}
        )
    if add:
        try:
            store.register(add)
        except Exception as exc:  # conflicting definitions etc.
            for typ in missing:
                unknown.setdefault(typ, f"cannot register type {typ}: {_short(exc)}")
    return unknown


class _Bag:
    """An open AnyReader plus what yawq needs around it."""

    def __init__(self, reader: Any, path: Path, ros1: bool, notes: list[str]) -> None:
        self.reader = reader
        self.path = path
        self.ros1 = ros1
        self.notes = notes
        self.unknown: dict[str, str] = {}  # msgtype -> why it cannot be decoded
        self._fill_types()

    def _fill_types(self) -> None:
        self.unknown.update(
            fill_types(
                self.reader.typestore, {c.msgtype for c in self.reader.connections}, self.ros1
            )
        )

    @property
    def topics(self) -> dict[str, Any]:
        return self.reader.topics

    def topic_line(self) -> str:
        names = sorted(self.topics)
        return ", ".join(names) if names else "(none)"

    def messages(self, connections: list[Any]) -> Iterator[tuple[Any, int, bytes]]:
        try:
            yield from self.reader.messages(connections=connections)
        except InputError:
            raise
        except Exception as exc:  # damaged storage of every kind
            raise InputError(
                f"damaged bag: cannot read messages ({_short(exc)})", self.path
            ) from None

    def decode(self, raw: bytes, connection: Any, index: int) -> Any:
        typ = connection.msgtype
        if typ in self.unknown:
            raise InputError(f"topic {connection.topic}: {self.unknown[typ]}", self.path)
        try:
            return self.reader.deserialize(raw, typ)
        except Exception as exc:  # deserializer errors of every kind
            raise InputError(
                f"topic {connection.topic}: cannot decode message {index} as {typ}: {_short(exc)}",
                self.path,
            ) from None


@contextlib.contextmanager
def _open(path: str | Path) -> Iterator[_Bag]:
    from rosbags.highlevel import AnyReader

    notes: list[str] = []
    p, ros1 = _resolve(path, notes)
    shown = Path(path)
    try:
        reader = AnyReader([p], default_typestore=make_typestore(1 if ros1 else 2))
        reader.open()
    except InputError:
        raise
    except Exception as exc:  # rosbags/apsw/yaml errors of every kind
        what = "ROS 1 bag" if ros1 else "ROS 2 bag"
        raise InputError(
            f"cannot open {what}: damaged or truncated ({_short(exc)})", shown
        ) from None
    try:
        yield _Bag(reader, shown, ros1, notes)
    finally:
        with contextlib.suppress(Exception):
            reader.close()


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
            :func:`yawq.io.mcap_log.read_mcap`); None sends them to warnings.warn.
        decoder: ``auto``, ``bulk`` or ``library`` (see
            :func:`yawq.io.mcap_log.read_mcap`).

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
        direct = _db3_direct(p, by_topic)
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


def _plan(store: Any, msgtype: str | None, reqs: list[FieldRequest], ros1: bool) -> Plan:
    if not msgtype:
        raise BulkUnavailableError("the topic's connections differ in type")
    if any(r.clock == "publish" for r in reqs):
        raise BulkUnavailableError("publish clock requested")
    return make_plan(
        store.fielddefs,
        msgtype,
        [r.field for r in reqs],
        cdr=not ros1,
        want_stamp=any(r.clock == "header" for r in reqs),
    )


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
                    plans[topic] = _plan(store, typ, reqs, True)
                except BulkUnavailableError as exc:
                    fall_back(mode, f"{shown}: topic {topic}", exc)
                    continue
                conns[topic] = [c.id for c in tconns]
            if not plans:
                return {}
            done, failed = decode(bag.batches(conns), plans, time_order=True)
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
            plans[topic] = _plan(store, topics[topic].msgtype, reqs, False)
        except BulkUnavailableError as exc:
            fall_back(mode, f"{bag.path}: topic {topic}", exc)
    if not plans:
        return {}
    parts: dict[str, list[Decoded]] = {t: [] for t in plans}
    try:
        (reader,) = bag.reader.readers
        top = reader.storage
        storages = getattr(top, "storages", None)
        direct = storages is None
        if direct:
            storages = [top]
        meta = getattr(top, "metadata", None)
        if getattr(meta, "compression_mode", None) == "message":
            raise BulkUnavailableError("messages are compressed one by one")
        wanted = [c for t in plans for c in topics[t].connections]
        for storage in storages:
            owner = _storage_owner(storage, wanted, direct)
            if not owner:
                continue
            sub = {owner[k]: plans[owner[k]] for k in owner}
            if hasattr(storage, "dbconn"):
                done, failed = decode([db3_batch(storage.dbconn, owner)], sub)
            elif hasattr(storage, "chunks"):
                if not storage.chunks:
                    raise BulkUnavailableError("mcap storage without chunk index")
                ids: dict[str, list[int]] = {}
                for cid, topic in owner.items():
                    ids.setdefault(topic, []).append(cid)
                with Path(storage.path).open("rb") as f:
                    batches = mcap_batches(
                        f, storage.chunks, ids, check_crc=True, unindexed="skip", chunk_window=True
                    )
                    done, failed = decode(batches, sub, time_order=True)
            else:
                raise BulkUnavailableError(f"unknown storage {type(storage).__name__}")
            for topic, exc in failed.items():
                fall_back(mode, f"{bag.path}: topic {topic}", exc)
                plans.pop(topic, None)
                parts.pop(topic, None)
            for topic, dec in done.items():
                if topic in parts:
                    parts[topic].append(dec)
            wanted = [c for t in plans for c in topics[t].connections]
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


def _db3_direct(p: Path, by_topic: dict[str, list[FieldRequest]]) -> dict[str, Decoded] | None:
    """Bulk-decode the topics of a single-file sqlite3 ROS 2 bag without rosbags' reader.

    rosbags' ``Sqlite3Reader`` counts the messages of every topic and the
    time range of the bag (two full scans) while opening it; this reads only
    the ``topics`` and ``message_definitions`` tables and builds the same
    connections and typestore as ``AnyReader``. It returns None (the caller
    then takes the AnyReader path, which gives the same results, errors and
    fallbacks as before) for anything it cannot do exactly like that path: a
    missing/empty topic, an undecodable type, a topic the bulk decoder cannot
    plan, several storage files, compression, an unusual metadata.yaml or
    database, a hash mismatch...
    """
    if any(r.clock == "publish" for reqs in by_topic.values() for r in reqs):
        return None
    try:
        if p.is_dir():
            folder = _db3_folder(p)
            if folder is None:
                return None
            db3, meta_conns = folder
        elif p.suffix.lower() == ".db3":
            db3, meta_conns = p, None
        else:
            return None
        return _db3_direct_read(db3, meta_conns, by_topic)
    except Exception as exc:  # anything at all: the AnyReader path judges it
        log.debug("%s: direct sqlite3 read not possible (%s)", p, _short(exc))
        return None


def _db3_folder(p: Path) -> tuple[Path, list[Any]] | None:
    """The storage file and the connections of a bag folder, as rosbags' DirectoryReader reads them.

    None unless the metadata says: one sqlite3 storage file, no compression, CDR only.
    """
    from pathlib import PurePath

    from rosbags.interfaces import (
        Connection,
        ConnectionExtRosbag2,
        MessageDefinition,
        MessageDefinitionFormat,
    )
    from rosbags.rosbag2.metadata import parse_qos
    from ruamel.yaml import YAML

    dct = YAML(typ="safe").load((p / "metadata.yaml").read_text())
    metadata = dct["rosbag2_bagfile_information"]
    if metadata["version"] > 9:
        return None
    paths = [p / PurePath(x).name for x in metadata["relative_file_paths"]]
    if len(paths) != 1 or not paths[0].is_file():
        return None
    if metadata["storage_identifier"] != "sqlite3":
        return None
    mode = metadata.get("compression_mode", "").lower()
    if mode and mode != "none":
        return None
    none = MessageDefinition(MessageDefinitionFormat.NONE, "")
    conns = [
        Connection(
            idx + 1,
            x["topic_metadata"]["name"],
            x["topic_metadata"]["type"],
            none,
            x["topic_metadata"].get("type_description_hash", ""),
            x["message_count"],
            ConnectionExtRosbag2(
                x["topic_metadata"]["serialization_format"],
                parse_qos(x["topic_metadata"].get("offered_qos_profiles", [])),
            ),
            None,
        )
        for idx, x in enumerate(metadata["topics_with_message_count"])
    ]
    if any(c.ext.serialization_format != "cdr" for c in conns):
        return None
    # keys and values rosbags requires (it fails on them otherwise)
    int(metadata["duration"]["nanoseconds"])
    int(metadata["starting_time"]["nanoseconds_since_epoch"])
    int(metadata["message_count"])
    metadata.get("files", [])[:]
    return paths[0], conns


def _db3_truncated(db3: Path) -> bool:
    """The SQLite header promises more pages than the file holds."""
    with db3.open("rb") as f:
        head = f.read(100)
    if len(head) < 100:
        return True
    page = int.from_bytes(head[16:18], "big")
    page = 65536 if page == 1 else page
    pages = int.from_bytes(head[28:32], "big")
    if head[24:28] != head[92:96] or not pages:
        return False  # header size not valid: SQLite uses the file size
    return page * pages > db3.stat().st_size


def _db3_direct_read(
    db3: Path, meta_conns: list[Any] | None, by_topic: dict[str, list[FieldRequest]]
) -> dict[str, Decoded] | None:
    import apsw
    from rosbags.interfaces import (
        Connection,
        ConnectionExtRosbag2,
        MessageDefinition,
        MessageDefinitionFormat,
    )
    from rosbags.rosbag2.metadata import parse_qos

    if _db3_truncated(db3):
        return None
    dbconn = apsw.Connection(
        f"file:{db3}?immutable=1", flags=apsw.SQLITE_OPEN_READONLY | apsw.SQLITE_OPEN_URI
    )
    try:
        cur = dbconn.cursor()
        # the schema detection and queries of rosbags' Sqlite3Reader, minus the counts
        (tables,) = cur.execute(
            "SELECT count(*) FROM sqlite_master "
            "WHERE type='table' AND name IN ('messages', 'topics')"
        ).fetchone()
        if tables != 2:
            return None
        if cur.execute("PRAGMA table_info(schema)").fetchall():
            (schema,) = cur.execute("SELECT schema_version FROM schema").fetchone() or (-1,)
        elif any(x[1] == "offered_qos_profiles" for x in cur.execute("PRAGMA table_info(topics)")):
            schema = 2
        else:
            schema = 1
        fmtmap = {"ros2msg": MessageDefinitionFormat.MSG, "ros2idl": MessageDefinitionFormat.IDL}
        msgdefs: dict[str, Any] = {}
        if schema >= 4:
            for name, encoding, text in cur.execute(
                "SELECT topic_type, encoding, encoded_message_definition "
                "FROM message_definitions ORDER BY id"
            ):
                if name not in msgdefs:
                    msgdefs[name] = MessageDefinition(fmtmap[encoding], text)
        none = MessageDefinition(MessageDefinitionFormat.NONE, "")
        cols = "id, name, type, serialization_format"
        if schema >= 2:
            cols += ", offered_qos_profiles"
        if schema >= 4:
            cols += ", type_description_hash"
        storage: list[Any] = []
        for row in cur.execute(f"SELECT {cols} FROM topics ORDER BY id"):
            cid, topic, msgtype, fmt = row[:4]
            storage.append(
                Connection(
                    cid,
                    topic,
                    msgtype,
                    msgdefs.get(msgtype, none),
                    row[5] if schema >= 4 else "",
                    -1,  # not counted
                    ConnectionExtRosbag2(fmt, parse_qos(row[4]) if schema >= 2 else []),
                    None,
                )
            )
        if len({c.id for c in storage}) != len(storage):
            return None  # rosbags groups rows by topic id
        if meta_conns is None:
            conns = storage
        else:
            conns = []
            for c in meta_conns:
                msgdef = next(
                    (
                        y.msgdef
                        for y in storage
                        if y.msgtype == c.msgtype
                        and y.msgdef.format != MessageDefinitionFormat.NONE
                    ),
                    None,
                )
                conns.append(c._replace(msgdef=msgdef) if msgdef else c)
        store = _ros2_typestore(conns)
        if store is None:
            return None
        unknown = fill_types(store, {c.msgtype for c in conns}, False)
        plans: dict[str, Plan] = {}
        wanted: list[Any] = []
        for topic, reqs in by_topic.items():
            tconns = [c for c in conns if c.topic == topic]
            types = {c.msgtype for c in tconns}
            if len(tconns) != 1 or types & set(unknown):
                return None  # AnyReader's path reports (or picks) several connections
            if not selects(reqs[0], tconns[0].id, tconns[0].msgtype):
                return None
            if meta_conns is not None and not sum(c.msgcount for c in tconns):
                return None
            if any(c.ext.serialization_format != "cdr" for c in tconns):
                return None
            try:
                plans[topic] = _plan(store, types.pop(), reqs, False)
            except BulkUnavailableError:
                return None
            wanted.extend(tconns)
        if not plans:
            return None
        if meta_conns is None:
            owner = {c.id: c.topic for c in wanted}
        else:
            owner = _storage_owner(SimpleNamespace(connections=storage), wanted, False)
        if set(owner.values()) != set(plans):
            return None
        batch = db3_batch(dbconn, owner)
        if any(topic not in batch[1] or not batch[1][topic].starts.size for topic in plans):
            return None  # an empty topic: the AnyReader path reports it
        done, failed = decode([batch], plans)
        if failed or set(done) != set(plans):
            return None
        return done
    finally:
        dbconn.close()


def _ros2_typestore(conns: list[Any]) -> Any:
    """The typestore AnyReader builds for ROS 2 ``conns`` (before yawq's fill-ins), or None.

    None where AnyReader would fail (a definition that does not parse, a hash mismatch).
    """
    from rosbags.interfaces import MessageDefinitionFormat
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    typs: dict[str, Any] = {}
    digests: dict[str, str] = {}
    try:
        if conns:
            definitions = [c for c in conns if c.msgdef.format != MessageDefinitionFormat.NONE]
            if definitions:
                for c in definitions:
                    if c.msgdef.format == MessageDefinitionFormat.MSG:
                        typs.update(get_types_from_msg(c.msgdef.data, c.msgtype))
                    else:
                        sep = "=" * 80 + "\n"
                        if c.msgdef.data.startswith(f"{sep}IDL: "):
                            for msgdef in c.msgdef.data.split(sep)[1:]:
                                hdr, idl = msgdef.split("\n", 1)
                                if not hdr.startswith("IDL: "):
                                    return None
                                typs.update(get_types_from_idl(idl))
                        else:
                            typs.update(get_types_from_idl(c.msgdef.data))
                    if c.digest:
                        digests[c.msgtype] = c.digest
            else:
                typs.update(make_typestore(2).fielddefs)
        store = get_typestore(Stores.EMPTY)
        store.register(typs)
        for msgtype, digest in digests.items():
            if store.hash_rihs01(msgtype) != digest:
                return None
    except Exception as exc:  # parse/registration errors: AnyReader reports them
        log.debug("cannot build the bag's types directly (%s)", _short(exc))
        return None
    return store


def _storage_owner(storage: Any, wanted: list[Any], direct: bool) -> dict[int, str]:
    """Storage connection id -> topic for the wanted connections (as rosbags matches them)."""
    if direct:
        return {c.id: c.topic for c in wanted}
    out: dict[int, str] = {}
    for x in storage.connections:
        for y in wanted:
            if (
                y.topic == x.topic
                and y.msgtype == x.msgtype
                and y.ext == x.ext
                and (not x.digest or not y.digest or y.digest == x.digest)
            ):
                out[x.id] = y.topic
                break
    return out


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
