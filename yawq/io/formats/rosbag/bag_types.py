"""The message types of ROS bags: rosbags typestores as ``AnyReader`` builds them, with
yawq's known types filled in, and the bulk plan of one bag topic."""

from __future__ import annotations

from typing import Any

from yawq.errors import short
from yawq.io.bulk.cdr_layout import Plan, make_plan
from yawq.io.bulk.core import BulkUnavailableError, log
from yawq.io.messages import make_typestore
from yawq.io.raw import FieldRequest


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
        except MemoryError:
            raise
        except Exception as exc:  # conflicting definitions etc.
            for typ in missing:
                unknown.setdefault(typ, f"cannot register type {typ}: {short(exc)}")
    return unknown


def plan_topic(store: Any, msgtype: str | None, reqs: list[FieldRequest], ros1: bool) -> Plan:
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


def ros2_typestore(conns: list[Any]) -> Any:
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
    except MemoryError:
        raise
    except Exception as exc:  # parse/registration errors: AnyReader reports them
        log.debug("cannot build the bag's types directly (%s)", short(exc))
        return None
    return store
