"""ROS 2 sqlite3 bags read without rosbags' reader: the connections and types from the
``topics`` and ``message_definitions`` tables (as ``Sqlite3Reader``/``AnyReader`` build
them) and the messages of the requested topics in one query
(:func:`yawq.io.bulk.ros2_db3.db3_batch`), bulk-decoded."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any
from urllib.parse import quote

from yawq.errors import short
from yawq.io.bulk.cdr_layout import Plan, decode
from yawq.io.bulk.core import BulkUnavailableError, Decoded, log
from yawq.io.bulk.ros2_db3 import db3_batch
from yawq.io.formats.rosbag.bag_types import fill_types, plan_topic, ros2_typestore
from yawq.io.messages import selects
from yawq.io.raw import FieldRequest


def db3_direct(p: Path, by_topic: dict[str, list[FieldRequest]]) -> dict[str, Decoded] | None:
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
    except MemoryError:
        raise
    except Exception as exc:  # anything at all: the AnyReader path judges it
        log.debug("%s: direct sqlite3 read not possible (%s)", p, short(exc))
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
    topics = metadata["topics_with_message_count"]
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
        for idx, x in enumerate(topics)
    ]
    if any(x["topic_metadata"]["serialization_format"] != "cdr" for x in topics):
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


def sqlite_uri(db3: Path) -> str:
    """The read-only SQLite URI of ``db3``: the file system's bytes of its name
    percent-encoded, so that a byte that is not UTF-8, ``?``, ``#`` or ``%`` in it
    names the file instead of failing or ending the path."""
    return f"file:{quote(os.fsencode(db3))}?immutable=1"


def _db3_direct_read(
    db3: Path, meta_conns: list[Any] | None, by_topic: dict[str, list[FieldRequest]]
) -> dict[str, Decoded] | None:
    import apsw

    if _db3_truncated(db3):
        return None
    dbconn = apsw.Connection(
        sqlite_uri(db3), flags=apsw.SQLITE_OPEN_READONLY | apsw.SQLITE_OPEN_URI
    )
    try:
        storage = _storage_connections(dbconn.cursor())
        if storage is None:
            return None
        conns = storage if meta_conns is None else _with_definitions(meta_conns, storage)
        got = _plans(conns, by_topic, counted=meta_conns is not None)
        if got is None:
            return None
        plans, wanted = got
        if meta_conns is None:
            owner = {c.id: c.topic for c in wanted}
        else:
            owner = storage_owner(storage, wanted, False)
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


def _storage_connections(cur: Any) -> list[Any] | None:
    """The connections of the storage file, as rosbags' Sqlite3Reader reads them (its
    schema detection and queries, minus the message counts), or None if unusual."""
    from rosbags.interfaces import (
        Connection,
        ConnectionExtRosbag2,
        MessageDefinition,
        MessageDefinitionFormat,
    )
    from rosbags.rosbag2.metadata import parse_qos

    (tables,) = cur.execute(
        "SELECT count(*) FROM sqlite_master WHERE type='table' AND name IN ('messages', 'topics')"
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
    return storage


def _with_definitions(meta_conns: list[Any], storage: list[Any]) -> list[Any]:
    """The metadata.yaml connections with the definitions the storage file holds."""
    from rosbags.interfaces import MessageDefinitionFormat

    conns = []
    for c in meta_conns:
        msgdef = next(
            (
                y.msgdef
                for y in storage
                if y.msgtype == c.msgtype and y.msgdef.format != MessageDefinitionFormat.NONE
            ),
            None,
        )
        conns.append(c._replace(msgdef=msgdef) if msgdef else c)
    return conns


def _plans(
    conns: list[Any], by_topic: dict[str, list[FieldRequest]], *, counted: bool
) -> tuple[dict[str, Plan], list[Any]] | None:
    """The bulk plan of each requested topic and the connections read, or None where
    the AnyReader path must judge (``counted``: the connections carry message counts)."""
    store = ros2_typestore(conns)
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
        if counted and not sum(c.msgcount for c in tconns):
            return None
        if any(c.ext.serialization_format != "cdr" for c in tconns):
            return None
        try:
            plans[topic] = plan_topic(store, types.pop(), reqs, False)
        except BulkUnavailableError:
            return None
        wanted.extend(tconns)
    if not plans:
        return None
    return plans, wanted


def storage_owner(storage: list[Any], wanted: list[Any], direct: bool) -> dict[int, str]:
    """Storage connection id -> topic for the wanted connections (as rosbags matches them)."""
    if direct:
        return {c.id: c.topic for c in wanted}
    out: dict[int, str] = {}
    for x in storage:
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
