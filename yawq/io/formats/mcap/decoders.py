"""Message decoders of MCAP channels, one per schema: ``mcap_ros2``, ``mcap_ros1``,
``mcap_protobuf``, ``json.loads``, or a rosbags typestore built from a ``ros2idl``
schema; and the field definitions of ROS schemas for the bulk decoders."""

from __future__ import annotations

import contextlib
import io
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mcap.records import Channel, Schema

from yawq import errors
from yawq.errors import InputError
from yawq.io.messages import normalize_msgtype

Decoder = Callable[[bytes], Any]


def _strip_includes(idl: str) -> str:
    return "\n".join(line for line in idl.splitlines() if not line.lstrip().startswith("#include"))


def idl_types(schema: Schema) -> tuple[dict[str, Any], str]:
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

    defs, name = idl_types(schema)
    store = get_typestore(Stores.EMPTY)
    store.register(defs)
    if name not in store.fielddefs:
        raise ValueError(f"the IDL defines no type {name!r}")

    def decode(data: bytes) -> Any:
        return store.deserialize_cdr(data, name)

    return decode


def msg_types(schema: Schema, ros_version: int) -> tuple[dict[str, Any], str]:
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


class Decoders:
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
        except MemoryError:
            raise
        except Exception as exc:
            raise InputError(
                f"{what}: cannot parse its {senc} schema {schema.name!r}: {short(exc)}",
                self.path,
            ) from None
        if dec is None:
            raise InputError(f"{what}: no decoder for schema {schema.name!r}", self.path)
        return dec


def short(exc: BaseException) -> str:
    """:func:`yawq.errors.short` at 160 characters (MCAP errors name record and offset)."""
    return errors.short(exc, 160)


def decode_message(dec: Decoder, data: bytes, channel: Channel, index: int, path: Path) -> Any:
    try:
        return dec(data)
    except MemoryError:
        raise
    except Exception as exc:
        raise InputError(
            f"topic {channel.topic}: cannot decode message {index}: {short(exc)}", path
        ) from None
