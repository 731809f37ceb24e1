"""Writing message logs (MCAP and ROS bags) for sample data and test fixtures.

:func:`write_message_log` writes one file (or bag folder) from
:class:`TopicData` columns. Messages are built with a rosbags typestore (ROS 2
Humble or ROS 1 Noetic, plus the non-standard vehicle types of
:data:`yawq.io.messages.EXTRA_DEFINITIONS` and any ``extra_definitions``), so
every type those stores know can be written; the yawq sample set uses
geometry_msgs TwistStamped, Twist, WrenchStamped, Vector3Stamped, nav_msgs
Odometry, sensor_msgs Imu, std_msgs Float64/Float32, ackermann_msgs
AckermannDriveStamped and autoware_auto_vehicle_msgs SteeringReport /
VelocityReport.

Formats (``fmt``):

* ``mcap-ros2``: CDR with ``ros2msg`` schemas (full concatenated definition);
* ``mcap-ros2idl``: CDR with ``ros2idl`` schemas (generated IDL, with
  ``#include`` lines as ROS 2 writes them);
* ``mcap-ros1``: ROS 1 serialization with ``ros1msg`` schemas;
* ``mcap-json``: JSON messages shaped like the ROS 2 message
  (``header.stamp.sec/nanosec``) with ``jsonschema`` schemas;
* ``mcap-protobuf``: protobuf messages whose descriptors are generated from the
  ROS definition (package ``pkg.msg``, same field names), so the same dotted
  paths work;
* ``ros1bag``: a ROS 1 ``.bag`` with message definitions in the connections;
* ``ros2bag-sqlite3`` / ``ros2bag-mcap``: a ROS 2 bag folder (metadata.yaml),
  definitions stored in the storage file.

Compression (``zstd`` | ``lz4`` | ``none``) applies to MCAP chunks; ROS 1
bags use lz4 for ``zstd`` or ``lz4`` (ROS 1 has no zstd); ROS 2 mcap storage
supports only zstd (``lz4`` is an error); ROS 2 sqlite3 bags are always
uncompressed. ``metadata`` becomes MCAP metadata records; in ROS 2 bags each
record is stored as a JSON object in metadata.yaml ``custom_data`` under its
name; ROS 1 bags cannot carry it (ValueError).

Writes are atomic: everything is written under a temporary name in the target
folder and renamed into place, replacing an existing file or bag.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from yawq.io.messages import make_typestore, normalize_msgtype, ros1_msgtype

FORMATS = (
    "mcap-ros2",
    "mcap-ros2idl",
    "mcap-json",
    "mcap-ros1",
    "mcap-protobuf",
    "ros1bag",
    "ros2bag-sqlite3",
    "ros2bag-mcap",
)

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


# ------------------------------------------------------------ message building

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


def _to_plain(obj: Any) -> Any:
    """A rosbags message as JSON-able dicts/lists."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (list, tuple)):
        return [_to_plain(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    fields = getattr(obj, "__dataclass_fields__", None)
    if fields is not None:
        return {k: _to_plain(getattr(obj, k)) for k in fields if not k.startswith("_")}
    return obj


def _jsonschema(store: Any, typ: str) -> dict[str, Any]:
    node_t = _nodes()

    def base(name: str) -> dict[str, Any]:
        if name in _FLOATS:
            return {"type": "number"}
        if name in _INTS:
            return {"type": "integer"}
        if name == "bool":
            return {"type": "boolean"}
        return {"type": "string"}

    props: dict[str, Any] = {}
    for name, (node, arg) in store.fielddefs[typ][1]:
        if node == node_t.BASE:
            props[name] = base(arg[0])
        elif node == node_t.NAME:
            props[name] = _jsonschema(store, arg)
        else:
            (sub_node, sub_arg), _size = arg
            item = base(sub_arg[0]) if sub_node == node_t.BASE else _jsonschema(store, sub_arg)
            props[name] = {"type": "array", "items": item}
    return {"title": typ, "type": "object", "properties": props}


def _closure(store: Any, typ: str) -> list[str]:
    """``typ`` and every type it uses, ``typ`` first, each once."""
    node_t = _nodes()
    out: list[str] = []
    todo = [typ]
    while todo:
        name = todo.pop(0)
        if name in out:
            continue
        out.append(name)
        for _f, (node, arg) in store.fielddefs[name][1]:
            if node in (node_t.ARRAY, node_t.SEQUENCE):
                node, arg = arg[0]
            if node == node_t.NAME:
                todo.append(arg)
    return out


_IDL_BASE = {
    "float64": "double",
    "float32": "float",
    "bool": "boolean",
    "byte": "octet",
    "char": "uint8",
    "string": "string",
}


def ros2idl(store: Any, typ: str) -> str:
    """The concatenated ``ros2idl`` schema text of ``typ`` (rosbag2 style, with includes)."""
    node_t = _nodes()
    sep = "=" * 80 + "\n"
    parts: list[str] = []
    for name in _closure(store, typ):
        pkg, _msg, short = name.split("/")
        includes: list[str] = []
        lines: list[str] = []
        for fname, (node, arg) in store.fielddefs[name][1]:
            if node == node_t.BASE:
                lines.append(f"      {_IDL_BASE.get(arg[0], arg[0])} {fname};")
            elif node == node_t.NAME:
                includes.append(f'#include "{arg}.idl"')
                lines.append(f"      {arg.replace('/', '::')} {fname};")
            else:
                (sub_node, sub_arg), size = arg
                if sub_node == node_t.BASE:
                    elem = _IDL_BASE.get(sub_arg[0], sub_arg[0])
                else:
                    includes.append(f'#include "{sub_arg}.idl"')
                    elem = sub_arg.replace("/", "::")
                if node == node_t.ARRAY:
                    lines.append(f"      {elem} {fname}[{size}];")
                elif size:
                    lines.append(f"      sequence<{elem}, {size}> {fname};")
                else:
                    lines.append(f"      sequence<{elem}> {fname};")
        body = "\n".join(
            [
                *sorted(set(includes)),
                "",
                f"module {pkg} {{",
                "  module msg {",
                f"    struct {short} {{",
                *lines,
                "    };",
                "  };",
                "};",
                "",
            ]
        )
        parts.append(f"{sep}IDL: {name}\n{body}")
    return "".join(parts)


# ---------------------------------------------------------------- protobuf


def _proto_classes(store: Any, types: list[str]) -> dict[str, Any]:
    """Protobuf message classes mirroring the ROS types (package ``pkg.msg``)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    node_t = _nodes()
    fdp = descriptor_pb2.FieldDescriptorProto
    scalar = {
        "float64": fdp.TYPE_DOUBLE,
        "float32": fdp.TYPE_FLOAT,
        "int8": fdp.TYPE_INT32,
        "int16": fdp.TYPE_INT32,
        "int32": fdp.TYPE_INT32,
        "uint8": fdp.TYPE_UINT32,
        "uint16": fdp.TYPE_UINT32,
        "uint32": fdp.TYPE_UINT32,
        "byte": fdp.TYPE_UINT32,
        "char": fdp.TYPE_UINT32,
        "int64": fdp.TYPE_INT64,
        "uint64": fdp.TYPE_UINT64,
        "bool": fdp.TYPE_BOOL,
        "string": fdp.TYPE_STRING,
    }
    needed: list[str] = []
    for typ in types:
        needed.extend(t for t in _closure(store, typ) if t not in needed)
    files: dict[str, Any] = {}
    deps: dict[str, set[str]] = {}
    for name in needed:
        pkg = name.rsplit("/", 1)[0]
        fname = f"{pkg}.proto"
        fd = files.get(fname)
        if fd is None:
            fd = descriptor_pb2.FileDescriptorProto(
                name=fname, package=pkg.replace("/", "."), syntax="proto3"
            )
            files[fname] = fd
            deps[fname] = set()
        msg = fd.message_type.add(name=name.rsplit("/", 1)[1])
        for number, (field_name, (node, arg)) in enumerate(store.fielddefs[name][1], start=1):
            fld = msg.field.add(name=field_name, number=number, label=fdp.LABEL_OPTIONAL)
            if node in (node_t.ARRAY, node_t.SEQUENCE):
                fld.label = fdp.LABEL_REPEATED
                node, arg = arg[0]
            if node == node_t.BASE:
                fld.type = scalar[arg[0]]
            else:
                fld.type = fdp.TYPE_MESSAGE
                fld.type_name = "." + arg.replace("/", ".")
                dep = f"{arg.rsplit('/', 1)[0]}.proto"
                if dep != fname:
                    deps[fname].add(dep)
    pool = descriptor_pool.DescriptorPool()
    added: set[str] = set()

    def add(fname: str) -> None:
        if fname in added:
            return
        added.add(fname)
        for dep in sorted(deps[fname]):
            add(dep)
        files[fname].dependency.extend(sorted(deps[fname]))
        pool.Add(files[fname])

    for fname in files:
        add(fname)
    return {
        name: message_factory.GetMessageClass(pool.FindMessageTypeByName(name.replace("/", ".")))
        for name in types
    }


def _fill_proto(pb: Any, obj: Any, store: Any, typ: str) -> None:
    node_t = _nodes()
    for name, (node, arg) in store.fielddefs[typ][1]:
        value = getattr(obj, name)
        if node == node_t.BASE:
            setattr(pb, name, value.item() if isinstance(value, np.generic) else value)
        elif node == node_t.NAME:
            _fill_proto(getattr(pb, name), value, store, arg)
        else:
            (sub_node, sub_arg), _size = arg
            target = getattr(pb, name)
            if sub_node == node_t.BASE:
                target.extend(np.asarray(value).tolist() if len(value) else [])
            else:
                for item in value:
                    _fill_proto(target.add(), item, store, sub_arg)


# ------------------------------------------------------------ atomic output


@contextlib.contextmanager
def _atomic(path: Path) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; move it into place on success."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmpdir = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    tmp = tmpdir / path.name
    try:
        yield tmp
        if path.is_dir() and not path.is_symlink():
            old = tmpdir / (path.name + ".old")
            path.rename(old)
            tmp.rename(path)
        else:
            os.replace(tmp, path)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


# ------------------------------------------------------------------ writing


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


def write_message_log(
    path: str | Path,
    fmt: str,
    topics: list[TopicData],
    metadata: dict[str, dict[str, str]] | None = None,
    compression: str = "zstd",
    *,
    extra_definitions: dict[str, str] | None = None,
    chunk_size: int = 1024 * 1024,
) -> Path:
    """Write ``topics`` as a message log of format ``fmt`` at ``path`` (atomically).

    Args:
        path: Target file (``.mcap``, ``.bag``) or bag folder (``ros2bag-*``).
        fmt: One of :data:`FORMATS`.
        topics: One :class:`TopicData` per topic.
        metadata: ``{name: {key: value}}`` records (see module docstring).
        compression: ``zstd``, ``lz4`` or ``none`` (see module docstring).
        extra_definitions: More ``pkg/msg/Type`` -> ``.msg`` text definitions,
            for custom types (stored in the file like the built-in extras).
        chunk_size: MCAP chunk size in bytes (small values give many chunks).

    Returns:
        The path written.

    Raises:
        ValueError: unknown format/compression/type/field, or inconsistent columns.
    """
    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; expected one of {', '.join(FORMATS)}")
    if compression not in ("zstd", "lz4", "none"):
        raise ValueError(f"unknown compression {compression!r}; expected zstd, lz4 or none")
    if fmt == "ros1bag" and metadata:
        raise ValueError("ROS 1 bags cannot carry metadata records")
    _check(topics)
    target = Path(path)
    with _atomic(target) as tmp:
        if fmt.startswith("mcap-"):
            _write_mcap(tmp, fmt, topics, metadata, compression, extra_definitions, chunk_size)
        elif fmt == "ros1bag":
            _write_ros1bag(tmp, topics, compression, extra_definitions)
        else:
            _write_ros2bag(tmp, fmt, topics, metadata, compression, extra_definitions)
    return target


def _write_mcap(
    tmp: Path,
    fmt: str,
    topics: list[TopicData],
    metadata: dict[str, dict[str, str]] | None,
    compression: str,
    extra: dict[str, str] | None,
    chunk_size: int,
) -> None:
    from mcap.writer import CompressionType, IndexType, Writer

    ros_version = 1 if fmt == "mcap-ros1" else 2
    store = make_typestore(ros_version, extra)
    kinds = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
    msgtypes = [normalize_msgtype(td.msgtype) for td in topics]
    for mt in msgtypes:
        if mt not in store.fielddefs:
            raise ValueError(f"unknown message type {mt!r}")
    classes = _proto_classes(store, sorted(set(msgtypes))) if fmt == "mcap-protobuf" else {}
    with tmp.open("wb") as out:
        # no index group for what the file has none of: the library writes a summary
        # offset for every group it indexes, and one of length 0 (no attachments) is
        # an offset to a missing group (pymcap-cli doctor: SUMMARY_OFFSET_WITHOUT_GROUP)
        indexes = IndexType.CHUNK | IndexType.MESSAGE
        if metadata:
            indexes |= IndexType.METADATA
        writer = Writer(
            out, chunk_size=chunk_size, compression=kinds[compression], index_types=indexes
        )
        writer.start(
            profile="" if fmt in ("mcap-json", "mcap-protobuf") else fmt[5:9], library="yawq"
        )
        channels: list[int] = []
        for td, mt in zip(topics, msgtypes, strict=True):
            if fmt == "mcap-ros2":
                text = store.generate_msgdef(mt, ros_version=2)[0]
                sid = writer.register_schema(mt, "ros2msg", text.encode())
                enc = "cdr"
            elif fmt == "mcap-ros2idl":
                sid = writer.register_schema(mt, "ros2idl", ros2idl(store, mt).encode())
                enc = "cdr"
            elif fmt == "mcap-ros1":
                text = store.generate_msgdef(mt, ros_version=1)[0]
                sid = writer.register_schema(ros1_msgtype(mt), "ros1msg", text.encode())
                enc = "ros1"
            elif fmt == "mcap-json":
                schema = json.dumps(_jsonschema(store, mt)).encode()
                sid = writer.register_schema(mt, "jsonschema", schema)
                enc = "json"
            else:
                from mcap_protobuf.schema import register_schema

                sid = register_schema(writer, classes[mt])
                enc = "protobuf"
            channels.append(writer.register_channel(td.topic, enc, sid))
        encoded: list[list[bytes]] = []
        for td, mt in zip(topics, msgtypes, strict=True):
            blobs: list[bytes] = []
            for msg in _messages(store, td, ros_version):
                if fmt in ("mcap-ros2", "mcap-ros2idl"):
                    blobs.append(bytes(store.serialize_cdr(msg, mt)))
                elif fmt == "mcap-ros1":
                    blobs.append(bytes(store.serialize_ros1(msg, mt)))
                elif fmt == "mcap-json":
                    blobs.append(json.dumps(_to_plain(msg)).encode())
                else:
                    pb = classes[mt]()
                    _fill_proto(pb, msg, store, mt)
                    blobs.append(pb.SerializeToString())
            encoded.append(blobs)
        logs = [td.log_times() for td in topics]
        pubs = [td.publish_times() for td in topics]
        seq = [0] * len(topics)
        for k, i in _order(topics):
            writer.add_message(
                channel_id=channels[k],
                log_time=int(logs[k][i]),
                data=encoded[k][i],
                publish_time=int(pubs[k][i]),
                sequence=seq[k],
            )
            seq[k] += 1
        for name, data in (metadata or {}).items():
            writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})
        writer.finish()  # type: ignore[no-untyped-call]  # mcap-ros1-support is untyped


def _write_ros1bag(
    tmp: Path, topics: list[TopicData], compression: str, extra: dict[str, str] | None
) -> None:
    from rosbags.rosbag1 import Writer

    store = make_typestore(1, extra)
    writer = Writer(tmp)
    if compression != "none":
        writer.set_compression(Writer.CompressionFormat.LZ4)
    with writer:
        _write_bag_topics(writer, store, topics, 1)


def _write_ros2bag(
    tmp: Path,
    fmt: str,
    topics: list[TopicData],
    metadata: dict[str, dict[str, str]] | None,
    compression: str,
    extra: dict[str, str] | None,
) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

    store = make_typestore(2, extra)
    plugin = StoragePlugin.MCAP if fmt == "ros2bag-mcap" else StoragePlugin.SQLITE3
    writer = Writer(tmp, version=9, storage_plugin=plugin)
    if plugin == StoragePlugin.MCAP and compression == "zstd":
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    elif plugin == StoragePlugin.MCAP and compression == "lz4":
        raise ValueError("ROS 2 mcap storage supports only zstd compression")
    for name, data in (metadata or {}).items():
        writer.set_custom_data(name, json.dumps({str(k): str(v) for k, v in data.items()}))
    with writer:
        _write_bag_topics(writer, store, topics, 2)


def _write_bag_topics(writer: Any, store: Any, topics: list[TopicData], ros_version: int) -> None:
    """Add a connection per topic to an open rosbags writer and write every message."""
    serialize = store.serialize_ros1 if ros_version == 1 else store.serialize_cdr
    conns = []
    encoded: list[list[bytes]] = []
    for td in topics:
        mt = normalize_msgtype(td.msgtype)
        if mt not in store.fielddefs:
            raise ValueError(f"unknown message type {mt!r}")
        conns.append(writer.add_connection(td.topic, mt, typestore=store))
        encoded.append([bytes(serialize(m, mt)) for m in _messages(store, td, ros_version)])
    logs = [td.log_times() for td in topics]
    for k, i in _order(topics):
        writer.write(conns[k], int(logs[k][i]), encoded[k][i])


__all__ = ["FORMATS", "TopicData", "ros2idl", "write_message_log"]
