"""Bulk decoding of fixed-layout ROS messages with numpy, straight from the raw bytes.

Decoding a ROS message into a Python object costs 5-20 µs, so the library
decoders (``mcap_ros2``/``mcap_ros1`` for MCAP, rosbags for bags) read
50-180k messages per second. The readers here never build a message object:

1. **Raw bytes, no per-message Python.** The payloads of the requested topics
   are gathered into one buffer plus numpy arrays of start offsets, lengths and
   clocks: for MCAP from the summary's chunk indexes and the per-chunk
   ``MessageIndex`` records (:func:`mcap_batches`); for ROS 1 bags from the
   chunk-info and ``IndexData`` records (:class:`Ros1Bag`); for ROS 2 ``.db3``
   storage from one SQL query whose aggregates concatenate the rows inside
   SQLite (:func:`db3_batch`). Each chunk is decompressed once.
2. **Offsets from the message definition.** :func:`make_plan` flattens the
   message type (rosbags field definitions) into primitives, fixed arrays,
   strings and sequences of primitives, and :meth:`Plan.run` walks that list
   with *per-message* offset arrays: a string (e.g. ``header.frame_id``) or a
   sequence moves the following fields by its own length in each message, CDR
   alignment is applied to the real position, and as long as every message
   has the same string lengths the walk stays scalar. Values are then read
   with one fancy-indexing gather per field from a strided, unaligned view of
   the buffer.

Anything the bulk path cannot do exactly like the library is reported by
raising :class:`BulkUnavailableError`; the readers then use the library path for
that topic (or file), so results and error messages are unchanged. That
covers variable-length arrays of strings or messages, ``wstring``, big-endian
CDR, messages whose size does not match their layout, MCAP files without
index or summary (truncated files), chunk compressions other than
none/lz4/zstd (bz2 for ROS 1), per-message compressed ROS 2 bags, and topics
whose channels mix schemas.

Which path is used: ``read_mcap``/``read_bag`` take ``decoder="auto"`` (bulk
where possible, the default), ``"bulk"`` (raise :class:`BulkUnavailableError`
instead of falling back; for tests and benchmarks) or ``"library"``. When
the argument is None, the environment variable ``YAWQ_DECODER`` and then
:data:`DEFAULT_DECODER` decide. The logger ``yawq.io.bulk`` notes each
fallback at DEBUG level.
"""

from __future__ import annotations

import logging
import os
import struct
import zlib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import IO, Any

import numpy as np

from yawq.io.messages import SeriesCollector, make_series
from yawq.io.raw import FieldRequest, RawSeries

log = logging.getLogger(__name__)

DECODERS = ("auto", "bulk", "library")
#: The decoder used when neither the ``decoder`` argument nor ``YAWQ_DECODER`` says.
DEFAULT_DECODER = "auto"
#: Decompressed bytes gathered before the messages are decoded (bounds memory).
BATCH_BYTES = 64 << 20
#: Flattened items beyond which a message type is treated as not fixed.
MAX_ITEMS = 20_000

_NS = 1_000_000_000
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


class BulkUnavailableError(Exception):
    """The bulk decoder cannot read this topic or file exactly like the library."""


@dataclass
class BadChunk:
    """An MCAP chunk whose decompressed records do not match their stored CRC."""

    offset: int  # of the chunk record in the file
    start_ns: int  # message log-time range the chunk declares
    end_ns: int
    stored: int
    computed: int
    #: topic -> (messages of that topic read before this chunk, messages of it in the chunk)
    messages: dict[str, tuple[int, int]]


class ChunkCrcError(BulkUnavailableError):
    """A chunk fails its CRC check (``mcap_batches`` without a ``damaged`` list)."""

    def __init__(self, bad: BadChunk) -> None:
        super().__init__(f"chunk at byte {bad.offset} fails its CRC check")
        self.bad = bad


def resolve_decoder(decoder: str | None) -> str:
    """The decoder to use: the argument, else ``$YAWQ_DECODER``, else :data:`DEFAULT_DECODER`."""
    value = decoder or os.environ.get("YAWQ_DECODER") or DEFAULT_DECODER
    if value not in DECODERS:
        raise ValueError(f"unknown decoder {value!r}; expected one of {', '.join(DECODERS)}")
    return value


def fall_back(mode: str, what: str, exc: BaseException) -> None:
    """Note that ``what`` goes to the library decoder; in ``bulk`` mode raise instead."""
    reason = str(exc) or type(exc).__name__
    if mode == "bulk":
        raise BulkUnavailableError(f"{what}: {reason}") from None
    log.debug("%s: using the library decoder (%s)", what, reason)


# ------------------------------------------------------------------ layouts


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
            return self._run(_Views(buf), starts, lengths)
        except BulkUnavailableError:
            raise
        except (IndexError, ValueError, OverflowError) as exc:
            raise BulkUnavailableError(f"message bytes do not fit {self.msgtype} ({exc})") from None

    def _run(
        self, views: _Views, starts: np.ndarray, lengths: np.ndarray
    ) -> tuple[dict[str, np.ndarray], np.ndarray | None]:
        cdr = self.cdr
        origin = 4 if cdr else 0
        if cdr:
            if (lengths < 4).any():
                raise BulkUnavailableError("a message is shorter than its CDR header")
            if (views.get("<u2")[starts] != 0x0100).any():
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
            header *= _NS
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
            return base + self.c
        if self._based is None:
            self._based = base + self.dyn
        return self._based + self.c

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


class _Views:
    """Unaligned, overlapping views of a byte buffer: ``views.get(dt)[i]`` reads ``dt`` at byte i."""

    def __init__(self, buf: Any) -> None:
        self.buf = buf
        self.size = len(buf)
        self._cache: dict[str, np.ndarray] = {}

    def get(self, dtype: str) -> np.ndarray:
        view = self._cache.get(dtype)
        if view is None:
            dt = np.dtype(dtype)
            n = max(self.size - dt.itemsize + 1, 0)
            view = np.ndarray(shape=(n,), dtype=dt, buffer=self.buf, offset=0, strides=(1,))
            self._cache[dtype] = view
        return view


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
            fields = dict(defs[typ][1]) if typ in defs else {}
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


@dataclass
class Rows:
    """Where the messages of one topic lie in a batch buffer, with their clocks."""

    starts: np.ndarray  # int64 offsets of the payloads
    lengths: np.ndarray  # int64 payload sizes
    log: np.ndarray  # int64 ns
    publish: np.ndarray | None = None  # int64 ns (MCAP only)
    #: tie-break keys for time ordering, least significant first (np.lexsort order)
    keys: tuple[np.ndarray, ...] = ()


@dataclass
class Decoded:
    """The decoded samples of one topic, in the library decoder's order."""

    values: dict[str, np.ndarray]
    header: np.ndarray | None
    log: np.ndarray
    publish: np.ndarray | None = None


Batch = tuple[Any, dict[str, Rows]]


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


def _cat(arrays: Sequence[np.ndarray]) -> np.ndarray:
    return arrays[0] if len(arrays) == 1 else np.concatenate(arrays)


def _join(plist: list[tuple[Any, ...]], time_order: bool) -> Decoded:
    names = list(plist[0][0])
    values = {n: _cat([p[0][n] for p in plist]) for n in names}
    header = None if plist[0][1] is None else _cat([p[1] for p in plist])
    log_ns = _cat([p[2] for p in plist])
    publish = None if plist[0][3] is None else _cat([p[3] for p in plist])
    if time_order:
        nkeys = len(plist[0][4])
        keys = [_cat([p[4][i] for p in plist]) for i in range(nkeys)]
        order = np.lexsort((*keys, log_ns))
        values = {n: v[order] for n, v in values.items()}
        header = None if header is None else header[order]
        log_ns = log_ns[order]
        publish = None if publish is None else publish[order]
    return Decoded(values, header, log_ns, publish)


def concat(parts: Sequence[Decoded]) -> Decoded:
    """Join the decoded samples of one topic read from several files, in order."""
    if len(parts) == 1:
        return parts[0]
    names = list(parts[0].values)
    return Decoded(
        {n: np.concatenate([p.values[n] for p in parts]) for n in names},
        None if parts[0].header is None else np.concatenate([p.header for p in parts]),  # type: ignore[misc]
        np.concatenate([p.log for p in parts]),
        None if parts[0].publish is None else np.concatenate([p.publish for p in parts]),  # type: ignore[misc]
    )


def assemble(
    requests: Sequence[FieldRequest],
    collectors: Mapping[FieldRequest, SeriesCollector],
    done: Mapping[str, Decoded],
    found: list[str],
) -> dict[FieldRequest, RawSeries]:
    """One RawSeries per request (in request order), from collectors or bulk-decoded topics.

    ``found`` receives the clock notes in request order, as with the library
    path. Arrays shared by several requests of one bulk-decoded topic are
    copied, so that no two series share memory.
    """
    out: dict[FieldRequest, RawSeries] = {}
    given: set[int] = set()
    for req in dict.fromkeys(requests):
        d = done.get(req.topic)
        if d is None:
            out[req] = collectors[req].result(found)
            continue
        series = make_series(req, d.values[req.field], d.log, d.publish, d.header, found)
        for name in ("t_ns", "values"):
            arr = getattr(series, name)
            if id(arr) in given:
                setattr(series, name, arr.copy())
            else:
                given.add(id(arr))
        out[req] = series
    return out


# ------------------------------------------------------------------- MCAP


def _decompress(data: Any, compression: str, size: int, dctx: Any) -> bytes:
    if compression == "":
        raw = bytes(data)
    elif compression == "zstd":
        raw = dctx.decompress(data, max_output_size=size)
    elif compression == "lz4":
        import lz4.frame

        raw = lz4.frame.decompress(bytes(data))
    else:
        raise BulkUnavailableError(f"chunk compression {compression!r} is not supported in bulk")
    if len(raw) != size:
        raise BulkUnavailableError("chunk size does not match its index")
    return raw


def mcap_batches(
    f: IO[bytes],
    chunk_indexes: Sequence[Any],
    channels: Mapping[str, Iterable[int]],
    *,
    check_crc: bool = False,
    unindexed: str = "fail",
    chunk_window: bool = False,
    batch_bytes: int | None = None,
    damaged: list[BadChunk] | None = None,
) -> Iterator[Batch]:
    """The messages of ``channels`` (topic -> channel ids) of an indexed MCAP file, in batches.

    Chunks are read in ``chunk_indexes`` order (``mcap`` ChunkIndex records or
    rosbags ChunkInfo tuples: both have the fields used), messages within a
    chunk in file order; ``Rows.keys`` are (offset in chunk, chunk offset in file).

    Args:
        check_crc: Verify each chunk's CRC (a stored CRC of 0 means none). A
            mismatch raises :class:`ChunkCrcError` (a :class:`BulkUnavailableError`)
            unless ``damaged`` is given: then the chunk is skipped and noted there.
        unindexed: What to do with a chunk without message indexes: ``fail``
            (raise :class:`BulkUnavailableError`; the ``mcap`` reader scans it) or
            ``skip`` (rosbags ignores it).
        chunk_window: Drop messages outside their chunk's time range (as rosbags does).
    """
    import zstandard

    dctx = zstandard.ZstdDecompressor()
    owner: dict[int, str] = {cid: topic for topic, ids in channels.items() for cid in ids}
    seen: dict[str, int] = {}  # messages per topic in the chunks used so far
    batch = _McapBatch()
    for ci in chunk_indexes:
        mio = ci.message_index_offsets
        if not mio:
            if unindexed == "skip":
                continue
            raise BulkUnavailableError("a chunk has no message index")
        present = sorted(cid for cid in mio if cid in owner)
        if not present:
            continue
        raw, entries, crc = _read_chunk(f, ci, present, check_crc, dctx)
        counts: dict[str, int] = {}
        for cid, offs in entries:
            counts[owner[cid]] = counts.get(owner[cid], 0) + offs.size
        if crc is not None:
            bad = BadChunk(
                int(ci.chunk_start_offset),
                int(ci.message_start_time),
                int(ci.message_end_time),
                *crc,
                {t: (seen.get(t, 0), n) for t, n in counts.items()},
            )
            if damaged is None:
                raise ChunkCrcError(bad)
            damaged.append(bad)
            continue
        for t, n in counts.items():
            seen[t] = seen.get(t, 0) + n
        batch.add(raw, ci, entries, owner)
        if batch.size >= (batch_bytes or BATCH_BYTES):
            yield batch.flush(chunk_window)
            batch = _McapBatch()
    if batch.bufs:
        yield batch.flush(chunk_window)


def _read_chunk(
    f: IO[bytes], ci: Any, cids: list[int], check_crc: bool, dctx: Any
) -> tuple[bytes, list[tuple[int, np.ndarray]], tuple[int, int] | None]:
    """The decompressed records of a chunk, the message offsets of ``cids`` in it and,
    when ``check_crc`` and the records do not match the stored CRC, (stored, computed)."""
    start = int(ci.chunk_start_offset)
    total = int(ci.chunk_length) + int(ci.message_index_length)
    f.seek(start)
    blob = f.read(total)
    if len(blob) != total or total < 49:
        raise BulkUnavailableError("file ends inside a chunk")
    if blob[0] != 0x06:
        raise BulkUnavailableError("chunk index does not point at a chunk")
    _t0, _t1, usize, crc, clen = struct.unpack_from("<QQQII", blob, 9)
    compression = blob[41 : 41 + clen].decode()
    (rlen,) = struct.unpack_from("<Q", blob, 41 + clen)
    data_at = 49 + clen
    if data_at + rlen > int(ci.chunk_length):
        raise BulkUnavailableError("chunk record is inconsistent")
    raw = _decompress(memoryview(blob)[data_at : data_at + rlen], compression, usize, dctx)
    bad = None
    if check_crc and crc:
        computed = zlib.crc32(raw)
        if computed != crc:
            bad = (int(crc), int(computed))
    entries: list[tuple[int, np.ndarray]] = []
    for cid in cids:
        rel = int(ci.message_index_offsets[cid]) - start
        if rel < int(ci.chunk_length) or rel + 15 > total:
            raise BulkUnavailableError("message index outside its chunk")
        opcode, _length, channel, alen = struct.unpack_from("<BQHI", blob, rel)
        if opcode != 0x07 or channel != cid or alen % 16 or rel + 15 + alen > total:
            raise BulkUnavailableError("damaged message index")
        pairs = np.frombuffer(blob, dtype="<u8", count=alen // 8, offset=rel + 15)
        entries.append((cid, pairs[1::2].astype(np.int64)))
    return raw, entries, bad


class _McapBatch:
    """Decompressed chunks and, per topic, the message record offsets in them."""

    def __init__(self) -> None:
        self.bufs: list[bytes] = []
        self.size = 0
        self.chunks: list[tuple[int, int, int, int, int]] = []  # base, end, t0, t1, file offset
        self.pending: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}

    def add(
        self, raw: bytes, ci: Any, entries: list[tuple[int, np.ndarray]], owner: dict[int, str]
    ) -> None:
        base = self.size
        self.bufs.append(raw)
        self.size += len(raw)
        k = len(self.chunks)
        self.chunks.append(
            (
                base,
                self.size,
                int(ci.message_start_time),
                int(ci.message_end_time),
                int(ci.chunk_start_offset),
            )
        )
        by_topic: dict[str, list[tuple[np.ndarray, int]]] = {}
        for cid, offs in entries:
            by_topic.setdefault(owner[cid], []).append((offs, cid))
        for topic, lst in by_topic.items():
            offs = _cat([o for o, _ in lst])
            cids = _cat([np.full(o.size, c, np.int64) for o, c in lst])
            order = np.argsort(offs, kind="stable")  # file order (indexes may be time-sorted)
            offs, cids = offs[order], cids[order]
            self.pending.setdefault(topic, []).append((offs, cids, np.full(offs.size, k)))

    def flush(self, chunk_window: bool) -> Batch:
        buf = self.bufs[0] if len(self.bufs) == 1 else b"".join(self.bufs)
        views = _Views(buf)
        table = np.array(self.chunks, dtype=np.int64).reshape(-1, 5)
        out: dict[str, Rows] = {}
        for topic, lst in self.pending.items():
            in_chunk = _cat([x[0] for x in lst])
            cids = _cat([x[1] for x in lst])
            chunk_ix = _cat([x[2] for x in lst])
            o = in_chunk + table[chunk_ix, 0]
            end = table[chunk_ix, 1]
            if (o + 31 > end).any():
                raise BulkUnavailableError("message index points past its chunk")
            if (views.get("u1")[o] != 0x05).any():
                raise BulkUnavailableError("message index does not point at messages")
            reclen = views.get("<u8")[o + 1].astype(np.int64)
            if (reclen < 22).any() or (o + 9 + reclen > end).any():
                raise BulkUnavailableError("damaged message record")
            if (views.get("<u2")[o + 9].astype(np.int64) != cids).any():
                raise BulkUnavailableError("message index channel mismatch")
            log_ns = views.get("<i8")[o + 15]
            publish = views.get("<i8")[o + 23]
            starts = o + 31
            lengths = reclen - 22
            if chunk_window:
                logu = log_ns.view(np.uint64)
                t0 = table[chunk_ix, 2].view(np.uint64)
                t1 = table[chunk_ix, 3].view(np.uint64)
                keep = (logu >= t0) & (logu <= t1)
                if not keep.all():
                    starts, lengths, log_ns, publish = (
                        starts[keep],
                        lengths[keep],
                        log_ns[keep],
                        publish[keep],
                    )
                    in_chunk, chunk_ix = in_chunk[keep], chunk_ix[keep]
            out[topic] = Rows(starts, lengths, log_ns, publish, (in_chunk, table[chunk_ix, 4]))
        return buf, out


# ------------------------------------------------------------- ROS 1 bags

_ROS1_MAGIC = b"#ROSBAG V2.0\n"


def _header_fields(data: bytes) -> dict[str, bytes]:
    """The ``name=value`` fields of a ROS 1 bag record header."""
    out: dict[str, bytes] = {}
    i = 0
    while i < len(data):
        if i + 4 > len(data):
            raise BulkUnavailableError("damaged record header")
        (n,) = struct.unpack_from("<I", data, i)
        item = data[i + 4 : i + 4 + n]
        i += 4 + n
        name, sep, value = item.partition(b"=")
        if not sep or len(item) != n:
            raise BulkUnavailableError("damaged record header")
        out[name.decode("latin-1")] = value
    return out


def _record(f: IO[bytes], op: int) -> tuple[dict[str, bytes], int]:
    """Read a record header at the current position; returns its fields and data length."""
    head = f.read(4)
    if len(head) != 4:
        raise BulkUnavailableError("bag ends inside a record")
    (hl,) = struct.unpack("<I", head)
    raw = f.read(hl + 4)
    if len(raw) != hl + 4:
        raise BulkUnavailableError("bag ends inside a record")
    fields = _header_fields(raw[:hl])
    if fields.get("op") != bytes([op]):
        raise BulkUnavailableError(f"expected a record of type {op}")
    (dl,) = struct.unpack_from("<I", raw, hl)
    return fields, dl


def _u32(fields: dict[str, bytes], name: str) -> int:
    value = fields.get(name, b"")
    if len(value) != 4:
        raise BulkUnavailableError(f"record field {name} missing")
    return int(struct.unpack("<I", value)[0])


@dataclass
class Ros1Connection:
    """A connection record of a ROS 1 bag (names normalized as rosbags does)."""

    id: int
    topic: str
    msgtype: str
    md5sum: str
    msgdef: str


@dataclass
class Ros1Chunk:
    """A chunk-info record: where the chunk is and how many messages of each connection."""

    pos: int
    counts: dict[int, int]


class Ros1Bag:
    """The index of a ROS 1 (v2.0) bag: connections and chunk infos, read without rosbags.

    rosbags' reader builds one Python object per message while opening a bag;
    this reads only the per-chunk records, and :meth:`batches` reads the
    per-connection ``IndexData`` arrays with numpy.

    Raises:
        BulkUnavailableError: anything unusual (the library reader reports it).
    """

    def __init__(self, f: IO[bytes]) -> None:
        from rosbags.typesys.msg import normalize_msgtype

        self.f = f
        f.seek(0)
        if f.readline() != _ROS1_MAGIC:
            raise BulkUnavailableError("not a ROS 1 v2.0 bag")
        fields, dl = _record(f, 0x03)
        if len(fields.get("index_pos", b"")) != 8:
            raise BulkUnavailableError("bag header lacks index_pos")
        (index_pos,) = struct.unpack("<Q", fields["index_pos"])
        if fields.get("encryptor"):
            raise BulkUnavailableError("encrypted bag")
        if index_pos == 0:
            raise BulkUnavailableError("bag is not indexed")
        conn_count = _u32(fields, "conn_count")
        chunk_count = _u32(fields, "chunk_count")
        self.connections: list[Ros1Connection] = []
        self.chunks: list[Ros1Chunk] = []
        if chunk_count == 0:
            return
        f.seek(index_pos)
        for _ in range(conn_count):
            head, dl = _record(f, 0x07)
            data = _header_fields(f.read(dl))
            topic = head.get("topic", b"").decode()
            if not topic or "type" not in data or "md5sum" not in data:
                raise BulkUnavailableError("damaged connection record")
            self.connections.append(
                Ros1Connection(
                    _u32(head, "conn"),
                    _normalize_topic(topic),
                    normalize_msgtype(data["type"].decode()),
                    data["md5sum"].decode(),
                    data.get("message_definition", b"").decode(),
                )
            )
        for _ in range(chunk_count):
            head, dl = _record(f, 0x06)
            if _u32(head, "ver") != 1:
                raise BulkUnavailableError("unsupported chunk info version")
            if len(head.get("chunk_pos", b"")) != 8:
                raise BulkUnavailableError("damaged chunk info")
            (pos,) = struct.unpack("<Q", head["chunk_pos"])
            count = _u32(head, "count")
            data = f.read(dl)
            if len(data) != dl or dl != 8 * count:
                raise BulkUnavailableError("damaged chunk info")
            pairs = np.frombuffer(data, dtype="<u4").reshape(-1, 2)
            self.chunks.append(Ros1Chunk(int(pos), {int(a): int(b) for a, b in pairs.tolist()}))

    def message_counts(self) -> dict[int, int]:
        """Messages per connection id, from the chunk infos."""
        out: dict[int, int] = {}
        for chunk in self.chunks:
            for cid, n in chunk.counts.items():
                out[cid] = out.get(cid, 0) + n
        return out

    def batches(
        self, conns: Mapping[str, Sequence[int]], batch_bytes: int | None = None
    ) -> Iterator[Batch]:
        """The messages of ``conns`` (topic -> connection ids, in library order), in batches.

        ``Rows.keys`` are (index position per connection, connection rank):
        with the log (record) time first they give rosbags' merge order.
        """
        owner = {cid: (topic, rank) for topic, ids in conns.items() for rank, cid in enumerate(ids)}
        seen = dict.fromkeys(owner, 0)
        batch = _Ros1Batch()
        f = self.f
        for chunk in self.chunks:
            if not any(cid in owner for cid in chunk.counts):
                continue
            f.seek(chunk.pos)
            head, dl = _record(f, 0x05)
            compression = head.get("compression", b"").decode()
            size = _u32(head, "size")
            data = f.read(dl)
            if len(data) != dl:
                raise BulkUnavailableError("bag ends inside a chunk")
            raw = _ros1_decompress(data, compression)
            if len(raw) != size:
                raise BulkUnavailableError("chunk size mismatch")
            found: list[tuple[int, np.ndarray]] = []
            for _ in range(len(chunk.counts)):
                ihead, idl = _record(f, 0x04)
                if _u32(ihead, "ver") != 1:
                    raise BulkUnavailableError("unsupported index data version")
                cid = _u32(ihead, "conn")
                count = _u32(ihead, "count")
                payload = f.read(idl)
                if len(payload) != idl or idl != 12 * count:
                    raise BulkUnavailableError("damaged index data")
                if cid in owner:
                    found.append((cid, np.frombuffer(payload, dtype="<u4").reshape(-1, 3)))
            batch.add(raw, found, owner, seen)
            if batch.size >= (batch_bytes or BATCH_BYTES):
                yield batch.flush()
                batch = _Ros1Batch()
        if batch.bufs:
            yield batch.flush()


def _normalize_topic(name: str) -> str:
    return f"{'/' * (name[0] == '/')}{'/'.join(x for x in name.split('/') if x)}"


def _ros1_decompress(data: bytes, compression: str) -> bytes:
    if compression == "none":
        return data
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    if compression == "bz2":
        import bz2

        return bz2.decompress(data)
    raise BulkUnavailableError(f"chunk compression {compression!r} is not supported")


class _Ros1Batch:
    def __init__(self) -> None:
        self.bufs: list[bytes] = []
        self.size = 0
        self.ends: list[int] = []
        self.pending: dict[str, list[tuple[np.ndarray, ...]]] = {}

    def add(
        self,
        raw: bytes,
        found: list[tuple[int, np.ndarray]],
        owner: dict[int, tuple[str, int]],
        seen: dict[int, int],
    ) -> None:
        base = self.size
        self.bufs.append(raw)
        self.size += len(raw)
        self.ends.append(self.size)
        for cid, entries in found:
            topic, rank = owner[cid]
            n = entries.shape[0]
            t = entries[:, 0].astype(np.int64) * _NS + entries[:, 1].astype(np.int64)
            counter = np.arange(seen[cid], seen[cid] + n, dtype=np.int64)
            seen[cid] += n
            self.pending.setdefault(topic, []).append(
                (
                    entries[:, 2].astype(np.int64) + base,
                    np.full(n, self.size, np.int64),
                    t,
                    counter,
                    np.full(n, rank, np.int64),
                    np.full(n, cid, np.int64),
                )
            )

    def flush(self) -> Batch:
        buf = self.bufs[0] if len(self.bufs) == 1 else b"".join(self.bufs)
        views = _Views(buf)
        out: dict[str, Rows] = {}
        for topic, lst in self.pending.items():
            o, end, t, counter, rank, cids = (_cat([x[i] for x in lst]) for i in range(6))
            if (o + 4 > end).any():
                raise BulkUnavailableError("index data points past its chunk")
            hl = views.get("<u4")[o].astype(np.int64)
            first = int(o[0])
            hl0 = int(hl[0])
            if (hl != hl0).any() or first + 8 + hl0 > len(buf):
                raise BulkUnavailableError("message records differ in layout")
            op_at, conn_at = _ros1_layout(bytes(buf[first + 4 : first + 4 + hl0]))
            if (views.get("u1")[o + 4 + op_at] != 0x02).any():
                raise BulkUnavailableError("index data does not point at message records")
            if (views.get("<u4")[o + 4 + conn_at].astype(np.int64) != cids).any():
                raise BulkUnavailableError("index data connection mismatch")
            if (o + 8 + hl0 > end).any():
                raise BulkUnavailableError("damaged message record")
            lengths = views.get("<u4")[o + 4 + hl0].astype(np.int64)
            starts = o + 8 + hl0
            if (starts + lengths > end).any():
                raise BulkUnavailableError("damaged message record")
            out[topic] = Rows(starts, lengths, t, None, (counter, rank))
        return buf, out


def _ros1_layout(header: bytes) -> tuple[int, int]:
    """Offsets of the ``op`` and ``conn`` values inside a message record header."""
    i = 0
    op_at = conn_at = -1
    while i + 4 <= len(header):
        (n,) = struct.unpack_from("<I", header, i)
        item = header[i + 4 : i + 4 + n]
        if item.startswith(b"op=") and n == 4:
            op_at = i + 7
        elif item.startswith(b"conn=") and n == 9:
            conn_at = i + 9
        i += 4 + n
    if op_at < 0 or conn_at < 0:
        raise BulkUnavailableError("message record header lacks op or conn")
    return op_at, conn_at


def ros1_typestore(bag: Ros1Bag, default: Any) -> Any:
    """The typestore rosbags' AnyReader would build for ``bag`` (before yawq's fill-ins).

    Raises:
        BulkUnavailableError: a definition does not parse or its md5 does not match
            (AnyReader reports that as an error).
    """
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    typs: dict[str, Any] = {}
    try:
        for conn in bag.connections:
            typs.update(get_types_from_msg(conn.msgdef, conn.msgtype))
        if not bag.connections:
            typs.update(default.fielddefs)
        store = get_typestore(Stores.EMPTY)
        store.register(typs)
        for conn in bag.connections:
            if conn.md5sum and store.generate_msgdef(conn.msgtype)[1] != conn.md5sum:
                raise BulkUnavailableError(f"type {conn.msgtype} md5 mismatch")
    except BulkUnavailableError:
        raise
    except Exception as exc:
        raise BulkUnavailableError(f"cannot build the bag's types ({exc})") from None
    return store


# ------------------------------------------------------------ ROS 2 .db3


def db3_batch(dbconn: Any, owner: Mapping[int, str]) -> Batch:
    """The messages of the topics ``owner`` (storage topic id -> topic) of one ``.db3`` file.

    The rows are concatenated inside SQLite by aggregates over a plain scan,
    so Python sees one row instead of one per message; each topic is then
    sorted by (timestamp, rowid), the order of rosbags' ``ORDER BY timestamp``
    through the ``timestamp_idx`` index. Without that index, or when the
    aggregates do not add up (they are checked), rosbags' own query is run and
    its rows are fetched one by one.
    """
    ids = tuple(owner)
    marks = ",".join("?" for _ in ids)
    got = _db3_aggregated(dbconn, marks, ids, len(ids) > 1)
    ordered = got is None
    if got is None:
        sub = (
            "SELECT topics.id,messages.timestamp,messages.data "
            "FROM messages JOIN topics ON messages.topic_id=topics.id "
            f"WHERE topics.id IN ({marks}) ORDER BY timestamp"
        )
        got = _db3_rows(dbconn, sub, ids)
    buf, cids, ts, lengths = got
    starts = np.zeros(lengths.size, np.int64)
    if lengths.size:
        np.cumsum(lengths[:-1], out=starts[1:])
    out: dict[str, Rows] = {}
    by_topic: dict[str, list[int]] = {}
    for cid, topic in owner.items():
        by_topic.setdefault(topic, []).append(cid)
    for topic, tids in by_topic.items():
        if len(by_topic) == 1:
            rows = Rows(starts, lengths, ts)
        else:
            mask = np.isin(cids, tids)
            rows = Rows(starts[mask], lengths[mask], ts[mask])
        if not ordered and rows.log.size > 1 and not (np.diff(rows.log) >= 0).all():
            order = np.argsort(rows.log, kind="stable")  # scan order is rowid order
            rows = Rows(rows.starts[order], rows.lengths[order], rows.log[order])
        out[topic] = rows
    return buf, out


def _db3_aggregated(
    dbconn: Any, marks: str, ids: tuple[int, ...], need_ids: bool
) -> tuple[bytes, np.ndarray, np.ndarray, np.ndarray] | None:
    try:
        (encoding,) = next(iter(dbconn.execute("PRAGMA encoding")))
        indexes = list(dbconn.execute("PRAGMA index_list(messages)"))
        by_time = False
        for row in indexes:
            cols = [r[2] for r in dbconn.execute(f"PRAGMA index_info({_quote(row[1])})")]
            by_time = by_time or cols == ["timestamp"]
        if str(encoding).upper() != "UTF-8" or not by_time:
            return None
        query = (
            f"SELECT count(*), {'group_concat(topic_id)' if need_ids else 'min(topic_id)'}, "
            "group_concat(timestamp), group_concat(length(data)), "
            "CAST(group_concat(CAST(data AS TEXT), '') AS BLOB) "
            f"FROM messages WHERE topic_id IN ({marks})"
        )
        ((n, cid_text, ts_text, len_text, blob),) = list(dbconn.execute(query, ids))
    except Exception as exc:
        log.debug("db3 aggregate query failed (%s); fetching rows", exc)
        return None
    if not n:
        empty = np.zeros(0, np.int64)
        return b"", empty, empty, empty
    if need_ids:
        cids = np.fromstring(cid_text, dtype=np.int64, sep=",")
    else:
        cids = np.full(n, int(cid_text), np.int64)
    ts = np.fromstring(ts_text, dtype=np.int64, sep=",")
    lengths = np.fromstring(len_text, dtype=np.int64, sep=",")
    ok = (
        isinstance(blob, bytes)
        and cids.size == ts.size == lengths.size == n
        and int(lengths.sum()) == len(blob)
    )
    return (blob, cids, ts, lengths) if ok else None


def _quote(name: str) -> str:
    return '"' + str(name).replace('"', '""') + '"'


def _db3_rows(
    dbconn: Any, sub: str, ids: tuple[int, ...]
) -> tuple[bytes, np.ndarray, np.ndarray, np.ndarray]:
    from operator import itemgetter

    rows = list(dbconn.execute(sub, ids))
    n = len(rows)
    data = list(map(itemgetter(2), rows))
    cids = np.fromiter(map(itemgetter(0), rows), np.int64, n)
    ts = np.fromiter(map(itemgetter(1), rows), np.int64, n)
    lengths = np.fromiter(map(len, data), np.int64, n)
    return b"".join(data), cids, ts, lengths
