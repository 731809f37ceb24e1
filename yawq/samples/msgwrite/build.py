"""Messages from columns: :class:`TopicData` (one topic's stamps and field values) and
the rosbags message objects built from it (every other field zero or empty), checked
for consistent columns, in log-time order across topics; shared by the MCAP and bag
writers."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from yawq.io.messages import normalize_msgtype

_NS = 1_000_000_000


@dataclass
class TopicData:
    """The messages of one topic, as columns.

    ``t_ns[i]`` is the header stamp of message ``i`` (for types with a
    ``header``, or a top-level ``stamp`` such as autoware SteeringReport) and
    also its log time, unless ``log_offset_ns`` is given: then the log time
    (MCAP log_time, bag record time) is ``t_ns + log_offset_ns``. The MCAP
    publish time is ``t_ns + publish_offset_ns`` (default: the log time).
    ``fields`` maps dotted paths (``twist.linear.x``, ``data``,
    ``orientation_covariance.4``) to one value per message; every other field
    keeps its zero/default value. ``frame_ids`` (optional, one string per
    message) sets ``header.frame_id`` of types with a header (default: empty).
    """

    topic: str
    msgtype: str
    t_ns: np.ndarray
    fields: dict[str, np.ndarray] = field(default_factory=dict)
    log_offset_ns: np.ndarray | None = None
    publish_offset_ns: np.ndarray | None = None
    frame_ids: list[str] | None = None

    def log_times(self) -> np.ndarray:
        """Log time of each message, int64 ns."""
        t = np.asarray(self.t_ns, dtype=np.int64)
        if self.log_offset_ns is None:
            return t
        return t + np.asarray(self.log_offset_ns, dtype=np.int64)

    def publish_times(self) -> np.ndarray:
        """Publish time of each message, int64 ns."""
        if self.publish_offset_ns is None:
            return self.log_times()
        t = np.asarray(self.t_ns, dtype=np.int64)
        return t + np.asarray(self.publish_offset_ns, dtype=np.int64)


_FLOATS = {"float32", "float64"}
_INTS = {"int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "byte", "char"}
_DTYPES = {
    "float32": np.float32,
    "float64": np.float64,
    "int8": np.int8,
    "uint8": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "byte": np.uint8,
    "char": np.uint8,
    "bool": np.bool_,
}


def _nodes() -> Any:
    from rosbags.interfaces import Nodetype

    return Nodetype


def _cast(base: str, value: Any) -> Any:
    if base == "float32":
        return float(np.float32(value))  # what the float32 field will hold
    if base == "float64":
        return float(value)
    if base in _INTS:
        return int(value)
    if base == "bool":
        return bool(value)
    raise ValueError(f"cannot set a {base} field from a number")


class _Builder:
    """Builds rosbags message objects of one type from column values."""

    def __init__(self, store: Any, msgtype: str, paths: list[str], ros_version: int) -> None:
        self.store = store
        self.msgtype = msgtype
        self.ros_version = ros_version
        self.seq_sizes: dict[str, int] = {}
        self.targets: list[tuple[tuple[str | int, ...], str]] = []
        if msgtype not in store.fielddefs:
            raise ValueError(f"unknown message type {msgtype!r}")
        for path in paths:
            self.targets.append((self._resolve(path), path))
        names = {name for name, _ in store.fielddefs[msgtype][1]}
        self.stamp: tuple[str, ...] | None = None
        if "header" in names:
            self.stamp = ("header", "stamp")
        elif dict(store.fielddefs[msgtype][1]).get("stamp") == (
            _nodes().NAME,
            "builtin_interfaces/msg/Time",
        ):
            self.stamp = ("stamp",)
        self.has_seq = "header" in names and ros_version == 1
        self.has_header = "header" in names

    def _resolve(self, path: str) -> tuple[str | int, ...]:
        node_t = _nodes()
        parts: list[str | int] = [int(p) if p.isdigit() else p for p in path.split(".")]
        typ = self.msgtype
        i = 0
        while i < len(parts):
            name = parts[i]
            fields = dict(self.store.fielddefs[typ][1])
            if not isinstance(name, str) or name not in fields:
                raise ValueError(f"{self.msgtype} has no field {path!r}")
            node, arg = fields[name]
            last = i == len(parts) - 1
            if node == node_t.BASE:
                if not last:
                    raise ValueError(f"{self.msgtype} has no field {path!r}")
                self._base(arg[0], path)
                return tuple(parts)
            if node == node_t.NAME:
                if last:
                    raise ValueError(f"{self.msgtype} field {path!r} is not a number")
                typ = arg
                i += 1
                continue
            (sub_node, sub_arg), size = arg
            if last or not isinstance(parts[i + 1], int):
                raise ValueError(f"{self.msgtype} field {path!r} needs an element index")
            index = int(parts[i + 1])
            prefix = ".".join(str(p) for p in parts[: i + 1])
            if node == node_t.ARRAY and index >= size:
                raise ValueError(f"{self.msgtype} field {path!r}: index out of range")
            if node == node_t.SEQUENCE:
                self.seq_sizes[prefix] = max(self.seq_sizes.get(prefix, 0), index + 1)
            if sub_node == node_t.BASE:
                if i + 1 != len(parts) - 1:
                    raise ValueError(f"{self.msgtype} has no field {path!r}")
                self._base(sub_arg[0], path)
                return tuple(parts)
            typ = sub_arg
            i += 2
        raise ValueError(f"{self.msgtype} has no field {path!r}")

    def _base(self, base: str, path: str) -> None:
        if base not in _FLOATS | _INTS | {"bool"}:
            raise ValueError(f"{self.msgtype} field {path!r} is a {base}, not a number")

    def default(self, typ: str, prefix: str = "") -> Any:
        """A message of type ``typ`` with every field zero/empty."""
        node_t = _nodes()
        kwargs: dict[str, Any] = {}
        for name, (node, arg) in self.store.fielddefs[typ][1]:
            where = f"{prefix}{name}"
            if node == node_t.BASE:
                base = arg[0]
                kwargs[name] = "" if base == "string" else _cast(base, 0)
            elif node == node_t.NAME:
                kwargs[name] = self.default(arg, where + ".")
            else:
                (sub_node, sub_arg), size = arg
                n = size if node == node_t.ARRAY else self.seq_sizes.get(where, 0)
                if sub_node == node_t.BASE:
                    if sub_arg[0] == "string":
                        kwargs[name] = [""] * n
                    else:
                        kwargs[name] = np.zeros(n, dtype=_DTYPES[sub_arg[0]])
                else:
                    kwargs[name] = [self.default(sub_arg, f"{where}.{k}.") for k in range(n)]
        return self.store.types[typ](**kwargs)

    def build(self, index: int, t_ns: int, values: list[Any], frame_id: str | None = None) -> Any:
        """Message ``index`` stamped ``t_ns`` with one value per target path."""
        msg = self.default(self.msgtype)
        if frame_id:
            msg.header.frame_id = frame_id
        if self.stamp is not None:
            stamp = msg
            for part in self.stamp:
                stamp = getattr(stamp, part)
            stamp.sec = int(t_ns // _NS)
            stamp.nanosec = int(t_ns % _NS)
        if self.has_seq:
            msg.header.seq = index
        for (parts, _path), value in zip(self.targets, values, strict=True):
            obj: Any = msg
            for step in parts[:-1]:
                obj = obj[step] if isinstance(step, int) else getattr(obj, step)
            last = parts[-1]
            if isinstance(last, int):
                obj[last] = value
            else:
                setattr(obj, last, value)
        return msg


def _order(topics: list[TopicData]) -> list[tuple[int, int]]:
    """(topic index, message index) pairs in log-time order (stable)."""
    keys = [(int(t), k, i) for k, td in enumerate(topics) for i, t in enumerate(td.log_times())]
    keys.sort()
    return [(k, i) for _t, k, i in keys]


def _check(topics: list[TopicData]) -> None:
    names = [td.topic for td in topics]
    if len(set(names)) != len(names):
        raise ValueError("each topic may appear only once")
    for td in topics:
        n = len(td.t_ns)
        for key, arr in td.fields.items():
            if len(arr) != n:
                raise ValueError(f"{td.topic}: field {key!r} has {len(arr)} values, t_ns has {n}")
        for offsets in (td.log_offset_ns, td.publish_offset_ns):
            if offsets is not None and len(offsets) != n:
                raise ValueError(f"{td.topic}: offset array length differs from t_ns")
        if td.frame_ids is not None and len(td.frame_ids) != n:
            raise ValueError(f"{td.topic}: frame_ids has {len(td.frame_ids)} values, t_ns has {n}")


def _messages(store: Any, td: TopicData, ros_version: int) -> Iterator[Any]:
    msgtype = normalize_msgtype(td.msgtype)
    paths = list(td.fields)
    builder = _Builder(store, msgtype, paths, ros_version)
    frames = td.frame_ids
    if frames is not None and any(frames) and not builder.has_header:
        raise ValueError(f"{td.topic}: {msgtype} has no header for frame_ids")
    columns = [np.asarray(td.fields[p]) for p in paths]
    casts = [_leaf_base(store, msgtype, p) for p in paths]
    t_ns = np.asarray(td.t_ns, dtype=np.int64)
    for i in range(len(t_ns)):
        values = [_cast(c, col[i]) for c, col in zip(casts, columns, strict=True)]
        yield builder.build(i, int(t_ns[i]), values, None if frames is None else frames[i])


def _leaf_base(store: Any, msgtype: str, path: str) -> str:
    node_t = _nodes()
    typ = msgtype
    parts = path.split(".")
    i = 0
    while True:
        node, arg = dict(store.fielddefs[typ][1])[parts[i]]
        if node in (node_t.ARRAY, node_t.SEQUENCE):
            node, arg = arg[0]
            i += 1
        if node == node_t.BASE:
            return str(arg[0])
        typ = arg
        i += 1
