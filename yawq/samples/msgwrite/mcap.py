"""MCAP files: the schema of each profile (``ros2msg``, ``ros2idl`` generated with
``#include`` lines, ``ros1msg``, ``jsonschema``, protobuf descriptors generated from the
ROS definition), the messages encoded for it, and the writer (chunks, indexes,
metadata records)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from yawq.io.messages import make_typestore, normalize_msgtype, ros1_msgtype

from .build import _FLOATS, _INTS, TopicData, _messages, _nodes, _order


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


# ------------------------------------------------------------------ writing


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
