"""The index of a ROS 1 (v2.0) bag, read without rosbags: connections, chunk infos and
the per-connection ``IndexData`` arrays, giving the messages of some connections as
batches of raw bytes; and the typestore rosbags' reader would build for the bag.

Record kinds are named by their ``op`` codes in the bag format
(http://wiki.ros.org/Bags/Format/2.0).
"""

from __future__ import annotations

import struct
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import IO, Any

import numpy as np

from yawq.io.bulk.core import (
    NS,
    Batch,
    BulkUnavailableError,
    ByteViews,
    Rows,
    batch_limit,
    cat,
)

#: ``op`` header values of the ROS 1 bag record kinds.
OP_MESSAGE_DATA = 0x02
OP_BAG_HEADER = 0x03
OP_INDEX_DATA = 0x04
OP_CHUNK = 0x05
OP_CHUNK_INFO = 0x06
OP_CONNECTION = 0x07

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
        fields, dl = _record(f, OP_BAG_HEADER)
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
            head, dl = _record(f, OP_CONNECTION)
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
            head, dl = _record(f, OP_CHUNK_INFO)
            if _u32(head, "ver") != 1:
                raise BulkUnavailableError("unsupported chunk info version")
            if len(head.get("chunk_pos", b"")) != 8:
                raise BulkUnavailableError("damaged chunk info")
            (pos,) = struct.unpack("<Q", head["chunk_pos"])
            count = _u32(head, "count")
            info = f.read(dl)
            if len(info) != dl or dl != 8 * count:
                raise BulkUnavailableError("damaged chunk info")
            pairs = np.frombuffer(info, dtype="<u4").reshape(-1, 2)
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
            head, dl = _record(f, OP_CHUNK)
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
                ihead, idl = _record(f, OP_INDEX_DATA)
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
            if batch.size >= batch_limit(batch_bytes):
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

        out: bytes = lz4.frame.decompress(data)
        return out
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
            t = entries[:, 0].astype(np.int64) * NS + entries[:, 1].astype(np.int64)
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
        views = ByteViews(buf)
        out: dict[str, Rows] = {}
        for topic, lst in self.pending.items():
            o, end, t, counter, rank, cids = (cat([x[i] for x in lst]) for i in range(6))
            if (o + 4 > end).any():
                raise BulkUnavailableError("index data points past its chunk")
            hl = views.get("<u4")[o].astype(np.int64)
            first = int(o[0])
            hl0 = int(hl[0])
            if (hl != hl0).any() or first + 8 + hl0 > len(buf):
                raise BulkUnavailableError("message records differ in layout")
            op_at, conn_at = _ros1_layout(bytes(buf[first + 4 : first + 4 + hl0]))
            if (views.get("u1")[o + 4 + op_at] != OP_MESSAGE_DATA).any():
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
    except MemoryError:
        raise
    except Exception as exc:
        raise BulkUnavailableError(f"cannot build the bag's types ({exc})") from None
    return store
