"""The messages of some topics of a ROS 2 ``.db3`` (SQLite) storage file as one batch of
raw bytes, read with a single aggregate query (rosbags' own query as the fallback)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from yawq.io.bulk.core import Batch, Rows, log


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
    except MemoryError:
        raise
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
