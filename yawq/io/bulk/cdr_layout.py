"""CDR (ROS 2) and ROS 1 fixed-layout planning, and the numpy decoding of batches.

:func:`make_plan` flattens a message type (rosbags field definitions) into
primitives, fixed arrays, strings and sequences of primitives and locates the
requested fields and the header stamp in that list; :meth:`Plan.run` walks it
over a batch of messages with per-message offsets (see :mod:`yawq.io.bulk`),
and :func:`decode` runs the plans of several topics over a stream of batches.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from yawq.io.bulk.core import (
    NS,
    Batch,
    BulkUnavailableError,
    ByteViews,
    Decoded,
    cat,
)

#: Flattened items beyond which a message type is treated as not fixed.
MAX_ITEMS = 20_000

#: The CDR encapsulation header of little-endian plain CDR (bytes 00 01) read as ``<u2``.
_CDR_LITTLE_ENDIAN = 0x0100
_TIME_TYPES = ("builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration")
_STAMP_PATHS = (("header", "stamp"), ("stamp",), ("timestamp",))
_STAMP_PAIRS = (("sec", "nanosec"), ("secs", "nsecs"), ("sec", "nsec"), ("seconds", "nanos"))
_PRIMS: dict[str, str] = {
    "bool": "u1",
    "byte": "i1",  # rosbags: byte is int8, char uint8
    "char": "u1",
    "int8": "i1",
    "uint8": "u1",
    "int16": "<i2",
    "uint16": "<u2",
    "int32": "<i4",
    "uint32": "<u4",
    "int64": "<i8",
    "uint64": "<u8",
    "float32": "<f4",
    "float64": "<f8",
}
_SIZES = {name: np.dtype(code).itemsize for name, code in _PRIMS.items()}


@dataclass(frozen=True)
class _Item:
    """One element of a flattened message type, in serialization order."""

    kind: str  # prim | array | string | seq | stop
    base: str = ""
    count: int = 0  # elements of a fixed array
    path: str = ""
    in_time: bool = False  # inside builtin_interfaces Time/Duration
    why: str = ""  # for stop


def _flatten(
    defs: Mapping[str, Any], typ: str, prefix: str, out: list[_Item], in_time: bool, depth: int
) -> bool:
    """Append the items of ``typ``; False after appending a ``stop`` item."""
    from rosbags.interfaces import Nodetype

    if depth > 32 or len(out) > MAX_ITEMS:
        out.append(_Item("stop", why="message type too deep or too large"))
        return False
    if typ not in defs:
        out.append(_Item("stop", why=f"type {typ} is not defined"))
        return False
    fields = defs[typ][1]
    if not fields:
        out.append(_Item("stop", why=f"type {typ} has no fields"))
        return False
    for name, (node, arg) in fields:
        path = f"{prefix}{name}"
        if node == Nodetype.BASE:
            base = arg[0]
            if base == "string":
                out.append(_Item("string", path=path))
            elif base in _PRIMS:
                out.append(_Item("prim", base, 1, path, in_time))
            else:
                out.append(_Item("stop", why=f"field {path} is a {base}"))
                return False
        elif node == Nodetype.NAME:
            if not _flatten(defs, arg, path + ".", out, in_time or arg in _TIME_TYPES, depth + 1):
                return False
        elif node == Nodetype.ARRAY:
            (sub_node, sub_arg), size = arg
            if sub_node == Nodetype.BASE and sub_arg[0] in _PRIMS:
                out.append(_Item("array", sub_arg[0], int(size), path, in_time))
            elif sub_node == Nodetype.BASE and sub_arg[0] == "string":
                out.extend(_Item("string", path=f"{path}.{i}") for i in range(size))
            elif sub_node == Nodetype.NAME:
                for i in range(size):
                    sub_time = in_time or sub_arg in _TIME_TYPES
                    if not _flatten(defs, sub_arg, f"{path}.{i}.", out, sub_time, depth + 1):
                        return False
            else:
                out.append(_Item("stop", why=f"field {path} is an array of {sub_arg[0]}"))
                return False
        elif node == Nodetype.SEQUENCE:
            (sub_node, sub_arg), _bound = arg
            if sub_node == Nodetype.BASE and sub_arg[0] in _PRIMS:
                out.append(_Item("seq", sub_arg[0], 0, path, in_time))
            else:
                what = sub_arg[0] if sub_node == Nodetype.BASE else sub_arg
                out.append(_Item("stop", why=f"variable-length array {path} of {what}"))
                return False
        else:  # pragma: no cover - rosbags has no other node types
            out.append(_Item("stop", why=f"field {path} has an unknown node type"))
            return False
    return True


@dataclass
class Plan:
    """Where the requested numeric fields and the header stamp of one message type lie.

    Build with :func:`make_plan`; :meth:`run` decodes a batch of messages.
    """

    msgtype: str
    cdr: bool
    items: list[_Item]
    targets: dict[str, tuple[int, int]]  # field -> (item index, element index or -1)
    stamp: tuple[tuple[int, str], tuple[int, str]] | None  # (item, dtype) of sec, nanosec
    last: int  # last item to walk
    complete: bool  # the walk reaches the end of the message (total size is checked)

    def run(
        self, buf: Any, starts: np.ndarray, lengths: np.ndarray
    ) -> tuple[dict[str, np.ndarray], np.ndarray | None]:
        """Values (float64) of every target field and header stamps (int64 ns) or None.

        ``buf`` holds the messages; ``starts``/``lengths`` (int64) locate them.

        Raises:
            BulkUnavailableError: a message does not fit the layout (the library
                decoder must judge it).
        """
        try:
            return self._run(ByteViews(buf), starts, lengths)
        except BulkUnavailableError:
            raise
        except (IndexError, ValueError, OverflowError) as exc:
            raise BulkUnavailableError(f"message bytes do not fit {self.msgtype} ({exc})") from None

    def _run(
        self, views: ByteViews, starts: np.ndarray, lengths: np.ndarray
    ) -> tuple[dict[str, np.ndarray], np.ndarray | None]:
        cdr = self.cdr
        origin = 4 if cdr else 0
        if cdr:
            if (lengths < 4).any():
                raise BulkUnavailableError("a message is shorter than its CDR header")
            if (views.get("<u2")[starts] != _CDR_LITTLE_ENDIAN).any():
                raise BulkUnavailableError("not little-endian CDR")
        base = starts + origin
        walk = _Walk()
        where: dict[int, np.ndarray] = {}
        counts: dict[int, np.ndarray] = {}
        needed = {k for k, _ in self.targets.values()}
        if self.stamp is not None:
            needed.update(k for k, _ in self.stamp)
        for k in range(self.last + 1):
            item = self.items[k]
            if item.kind in ("prim", "array"):
                size = _SIZES[item.base]
                walk.align(size if cdr else 1)
                if k in needed:
                    where[k] = walk.at(base)
                walk.c += size * item.count
            elif item.kind == "string":
                walk.align(4 if cdr else 1)
                at = walk.at(base)
                n = views.get("<u4")[at].astype(np.int64)
                if cdr:
                    if (n < 1).any():
                        raise BulkUnavailableError("a CDR string has length 0")
                    if views.get("u1")[at + 3 + n].any():
                        raise BulkUnavailableError("a CDR string lacks its terminator")
                walk.advance(4 + n)
            elif item.kind == "seq":
                walk.align(4 if cdr else 1)
                n = views.get("<u4")[walk.at(base)].astype(np.int64)
                walk.c += 4
                size = _SIZES[item.base]
                if cdr and size > 1:
                    # elements are aligned only when there are any (as rosbags and Fast-CDR do)
                    rel = walk.rel()
                    rel = np.where(n > 0, (rel + size - 1) & -size, rel)
                    walk.set(rel)
                if k in needed:
                    where[k] = walk.at(base)
                    counts[k] = n
                walk.advance(n * size)
            else:  # stop: never walked past (make_plan stops before)
                raise BulkUnavailableError(item.why)
        spare = (lengths - origin) - walk.rel()  # bytes after the last field walked
        if self.complete:
            ok = bool((spare.view(np.uint64) <= 3).all()) if cdr else not spare.any()
        else:
            ok = bool((spare >= 0).all())
        if not ok:
            raise BulkUnavailableError(f"message sizes do not match the {self.msgtype} layout")
        values: dict[str, np.ndarray] = {}
        for name, (k, index) in self.targets.items():
            item = self.items[k]
            off = where[k]
            if index >= 0:
                if item.kind == "seq" and (counts[k] <= index).any():
                    raise BulkUnavailableError(f"some messages have no element {name}")
                off = off + index * _SIZES[item.base]
            raw = views.get(_PRIMS[item.base])[off]
            if item.base == "bool":
                raw = raw != 0
            values[name] = raw.astype(np.float64, copy=False)
        header = None
        if self.stamp is not None:
            (ks, ds), (kn, dn) = self.stamp
            header = views.get(ds)[where[ks]].astype(np.int64)
            header *= NS
            header += views.get(dn)[where[kn]]
        return values, header


class _Walk:
    """The position of the walk relative to the CDR origin: ``dyn + c``.

    ``dyn`` is None while every message is at the same position, else an
    int64 array (one position per message) known to be a multiple of ``known``.
    """

    def __init__(self) -> None:
        self.dyn: np.ndarray | None = None
        self.c = 0
        self.known = 8
        self._based: np.ndarray | None = None  # base + dyn, reset whenever dyn changes

    def rel(self) -> Any:
        return self.c if self.dyn is None else self.dyn + self.c

    def at(self, base: np.ndarray) -> np.ndarray:
        """Absolute offsets of the current position (``base``: each message's origin)."""
        if self.dyn is None:
            fixed: np.ndarray = base + self.c
            return fixed
        if self._based is None:
            self._based = base + self.dyn
        moved: np.ndarray = self._based + self.c
        return moved

    def align(self, a: int) -> None:
        if a == 1:
            return
        if self.dyn is None or self.known >= a:
            self.c = (self.c + a - 1) & -a
        else:
            self.set((self.dyn + self.c + a - 1) & -a)

    def advance(self, amount: np.ndarray) -> None:
        self.set(self.rel() + amount)

    def set(self, rel: Any) -> None:
        self._based = None
        rel = np.asarray(rel, dtype=np.int64)
        if rel.ndim == 0:
            self.dyn, self.c, self.known = None, int(rel), 8
            return
        first = int(rel[0])
        if (rel == first).all():
            self.dyn, self.c, self.known = None, first, 8
            return
        low = int(np.bitwise_or.reduce(rel))
        self.dyn, self.c = rel, 0
        self.known = min(8, low & -low) if low else 8


def make_plan(
    defs: Mapping[str, Any],
    msgtype: str,
    fields: Iterable[str],
    *,
    cdr: bool,
    want_stamp: bool,
    library: str = "rosbags",
) -> Plan:
    """The bulk plan for ``fields`` of ``msgtype``.

    Args:
        defs: rosbags field definitions, ``{type: (constants, fields)}``.
        msgtype: ``pkg/msg/Type``.
        fields: Dotted paths (as in :class:`yawq.io.raw.FieldRequest`).
        cdr: CDR (ROS 2) rather than ROS 1 serialization.
        want_stamp: Locate the header stamp too (some request uses ``header``).
        library: The library decoder the result must equal: ``rosbags``,
            ``mcap_ros2`` or ``genpy`` (``mcap_ros1``). ``byte``/``char`` fields
            are left to the latter two (their signedness differs from
            rosbags'), and so are fields inside ``time``/``duration`` for genpy,
            which names them ``secs``/``nsecs`` and reads ROS 1 time as unsigned.

    Raises:
        BulkUnavailableError: a field is not at a position the bulk decoder can
            compute (or does not exist: the library path reports that).
    """
    items: list[_Item] = []
    complete = _flatten(defs, msgtype, "", items, msgtype in _TIME_TYPES, 0)
    stop = len(items) - (0 if complete else 1)
    index: dict[str, int] = {}
    for k, item in enumerate(items[:stop]):
        if item.kind in ("prim", "array", "seq"):
            index[item.path] = k
    why = "" if complete else items[-1].why

    def locate(name: str) -> tuple[int, int]:
        k = index.get(name)
        if k is not None and items[k].kind == "prim":
            return k, -1
        head, _, tail = name.rpartition(".")
        k = index.get(head)
        if head and tail.isdigit() and k is not None and items[k].kind != "prim":
            i = int(tail)
            if items[k].kind == "array" and i >= items[k].count:
                raise BulkUnavailableError(f"{msgtype} has no field {name!r}")
            return k, i
        extra = f" (it follows a {why})" if why else ""
        raise BulkUnavailableError(f"{msgtype} field {name!r} is not at a fixed position{extra}")

    genpy = library == "genpy"
    targets: dict[str, tuple[int, int]] = {}
    for name in dict.fromkeys(fields):
        k, i = locate(name)
        item = items[k]
        odd = item.base in ("byte", "char") and library != "rosbags"
        if odd or (genpy and item.in_time):
            raise BulkUnavailableError(f"{msgtype} field {name!r} is left to the library decoder")
        targets[name] = (k, i)
    stamp = _find_stamp(defs, msgtype, genpy) if want_stamp else None
    if stamp is not None:
        sec_path, sec_dtype, nsec_path, nsec_dtype = stamp
        ks, ks_i = locate(sec_path)
        kn, kn_i = locate(nsec_path)
        if ks_i >= 0 or kn_i >= 0:  # pragma: no cover - defensive
            raise BulkUnavailableError(f"{msgtype} has no usable header stamp")
        plan_stamp: tuple[tuple[int, str], tuple[int, str]] | None = (
            (ks, sec_dtype),
            (kn, nsec_dtype),
        )
    else:
        plan_stamp = None
    needed = [k for k, _ in targets.values()]
    if plan_stamp is not None:
        needed += [k for k, _ in plan_stamp]
    last = stop - 1 if complete else max(needed, default=-1)
    return Plan(msgtype, cdr, items, targets, plan_stamp, last, complete)


def _find_stamp(
    defs: Mapping[str, Any], msgtype: str, genpy: bool
) -> tuple[str, str, str, str] | None:
    """(sec path, sec dtype, nanosec path, nanosec dtype) as SeriesCollector would find it."""
    from rosbags.interfaces import Nodetype

    for path in _STAMP_PATHS:
        typ: str | None = msgtype
        for part in path:
            fields = dict(defs[typ][1]) if typ is not None and typ in defs else {}
            node = fields.get(part)
            typ = node[1] if node is not None and node[0] == Nodetype.NAME else None
            if typ is None:
                break
        if typ is None or typ not in defs:
            continue
        fields = dict(defs[typ][1])
        for sec, nsec in _STAMP_PAIRS:
            if genpy and typ in _TIME_TYPES:
                sec, nsec = "sec", "nanosec"  # genpy's secs/nsecs are rosbags' sec/nanosec
            a, b = fields.get(sec), fields.get(nsec)
            if a is None or b is None or a[0] != Nodetype.BASE or b[0] != Nodetype.BASE:
                continue
            if a[1][0] not in _PRIMS or b[1][0] not in _PRIMS:
                continue
            kinds = {np.dtype(_PRIMS[a[1][0]]).kind, np.dtype(_PRIMS[b[1][0]]).kind}
            if not kinds <= {"i", "u"} or max(_SIZES[a[1][0]], _SIZES[b[1][0]]) > 4:
                raise BulkUnavailableError(
                    f"{msgtype} stamp {'.'.join(path)} is not 32-bit integers"
                )
            sec_dtype, nsec_dtype = _PRIMS[a[1][0]], _PRIMS[b[1][0]]
            if genpy and typ == "builtin_interfaces/msg/Time":
                sec_dtype = "<u4"  # genpy reads ROS 1 time as two uint32
            elif genpy and typ in _TIME_TYPES:
                raise BulkUnavailableError(f"{msgtype} stamp is a duration")
            prefix = ".".join(path)
            return f"{prefix}.{sec}", sec_dtype, f"{prefix}.{nsec}", nsec_dtype
    return None


# ------------------------------------------------------------ batch decoding


def decode(
    batches: Iterable[Batch],
    plans: Mapping[str, Plan],
    *,
    time_order: bool = False,
) -> tuple[dict[str, Decoded], dict[str, BulkUnavailableError]]:
    """Run the plans over the batches.

    Returns the decoded topics and, separately, the topics whose messages
    did not fit their plan (with the reason); a topic without any message in
    the batches is in neither. ``time_order`` sorts each topic by log time,
    ties broken by ``Rows.keys``.
    """
    parts: dict[str, list[tuple[Any, ...]]] = {t: [] for t in plans}
    failed: dict[str, BulkUnavailableError] = {}
    for buf, rows_by_topic in batches:
        for topic, rows in rows_by_topic.items():
            if topic in failed or rows.starts.size == 0:
                continue
            try:
                values, header = plans[topic].run(buf, rows.starts, rows.lengths)
            except BulkUnavailableError as exc:
                failed[topic] = exc
                parts[topic].clear()
                continue
            parts[topic].append((values, header, rows.log, rows.publish, rows.keys))
    out: dict[str, Decoded] = {}
    for topic, plist in parts.items():
        if topic not in failed and plist:
            out[topic] = _join(plist, time_order)
    return out, failed


def _join(plist: list[tuple[Any, ...]], time_order: bool) -> Decoded:
    names = list(plist[0][0])
    values = {n: cat([p[0][n] for p in plist]) for n in names}
    header = None if plist[0][1] is None else cat([p[1] for p in plist])
    log_ns = cat([p[2] for p in plist])
    publish = None if plist[0][3] is None else cat([p[3] for p in plist])
    if time_order:
        nkeys = len(plist[0][4])
        keys = [cat([p[4][i] for p in plist]) for i in range(nkeys)]
        order = np.lexsort((*keys, log_ns))
        values = {n: v[order] for n, v in values.items()}
        header = None if header is None else header[order]
        log_ns = log_ns[order]
        publish = None if publish is None else publish[order]
    return Decoded(values, header, log_ns, publish)
