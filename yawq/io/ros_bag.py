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
import warnings as _warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from yawq.errors import InputError
from yawq.io.messages import (
    SeriesCollector,
    check_clock,
    make_typestore,
    numeric_fields,
)
from yawq.io.raw import FieldRequest, LogInventory, RawSeries, TopicInfo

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
        store = self.reader.typestore
        missing = {c.msgtype for c in self.reader.connections} - set(store.fielddefs)
        if not missing:
            return
        fallback = make_typestore(1 if self.ros1 else 2)
        add: dict[str, Any] = {}
        for typ in sorted(missing):
            if typ not in fallback.fielddefs:
                self.unknown[typ] = f"type {typ} is not defined in the bag and is not a known type"
                continue
            add.update(
                {
                    k: v
                    for k, v in _closure(fallback.fielddefs, typ).items()
                    if k not in store.fielddefs
                }
            )
        if add:
            try:
                store.register(add)
            except Exception as exc:  # conflicting definitions etc.
                for typ in missing:
                    self.unknown.setdefault(typ, f"cannot register type {typ}: {_short(exc)}")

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


def _emit(found: list[str], warnings: list[str] | None) -> None:
    if warnings is not None:
        warnings.extend(found)
    else:
        for text in found:
            _warnings.warn(text, stacklevel=3)


def read_bag(
    path: str | Path,
    requests: list[FieldRequest],
    warnings: list[str] | None = None,
) -> dict[FieldRequest, RawSeries]:
    """Read the requested fields of a ROS 1 or ROS 2 bag.

    Args:
        path: ``.bag`` file, ROS 2 bag folder, or bare ``.db3`` file.
        requests: Fields wanted; only their topics are read.
        warnings: Receives notes that did not stop reading (see
            :func:`yawq.io.mcap_log.read_mcap`); None sends them to warnings.warn.

    Raises:
        InputError: unusable bag, missing/empty topic, missing field, unknown
            type, or the ``publish`` clock (bags have none).
    """
    for req in requests:
        check_clock(req, path)
    found: list[str] = []
    with _open(path) as bag:
        found.extend(bag.notes)
        topics = bag.topics
        by_topic: dict[str, list[FieldRequest]] = {}
        for req in dict.fromkeys(requests):
            by_topic.setdefault(req.topic, []).append(req)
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
            typ = info.msgtype or ""
            if typ in bag.unknown:
                raise InputError(f"topic {topic}: {bag.unknown[typ]}", bag.path)
        conns = [c for t in by_topic for c in topics[t].connections]
        collectors: dict[FieldRequest, SeriesCollector] = {}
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
        result = {req: collectors[req].result(found) for req in dict.fromkeys(requests)}
    _emit(found, warnings)
    return result


def inventory_bag(path: str | Path) -> LogInventory:
    """Topics, types, counts, record-time ranges and numeric fields of a bag."""
    found: list[str] = []
    with _open(path) as bag:
        found.extend(bag.notes)
        topics = bag.topics
        conns = [c for info in topics.values() for c in info.connections]
        stats: dict[str, list[Any]] = {}
        firsts: dict[str, tuple[Any, bytes]] = {}
        for conn, timestamp, raw in bag.messages(conns):
            entry = stats.get(conn.topic)
            if entry is None:
                stats[conn.topic] = [1, timestamp, timestamp]
                firsts[conn.topic] = (conn, raw)
            else:
                entry[0] += 1
                entry[1] = min(entry[1], timestamp)
                entry[2] = max(entry[2], timestamp)
        out: list[TopicInfo] = []
        for topic in sorted(topics):
            info = topics[topic]
            count, start, end = stats.get(topic, [0, None, None])
            fields: list[str] = []
            if topic in firsts:
                conn, raw = firsts[topic]
                try:
                    fields = numeric_fields(bag.decode(raw, conn, 0))
                except InputError as exc:
                    found.append(exc.problem)
            encoding = "ros1msg" if bag.ros1 else "cdr"
            out.append(TopicInfo(topic, info.msgtype or "", encoding, count, start, end, fields))
        metadata = _custom_metadata(bag)
        fmt = "ros1bag" if bag.ros1 else "ros2bag"
    return LogInventory(str(path), fmt, out, metadata, found)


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

    Values that are JSON objects of strings (as :mod:`yawq.io.msgwrite` writes
    them) become records under their key; other entries are gathered under
    ``custom_data``.
    """
    with _open(path) as bag:
        return _custom_metadata(bag)


__all__ = ["bag_metadata", "inventory_bag", "read_bag"]
