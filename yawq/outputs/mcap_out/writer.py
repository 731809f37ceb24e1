"""What ``yawq analyse`` calls: :func:`result_mcap_writer` (one analysis's
``<stem>.yawq.mcap``), :func:`mcap_writer` and :func:`write_annotated_mcap`, which
builds the verdict chunks in :data:`THREADS` threads, a few blocks ahead, while it
writes the file's start, and assembles the file.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import struct
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import IO, Any, TypeVar

import numpy as np
import pyarrow as pa
from mcap.exceptions import McapError
from mcap.records import Channel, Schema

from ... import __version__
from ...arrowconv import from_strings, to_f64
from ...errors import InputError
from ...pipeline import Result
from ..annotated import META_SUMMARY_SHA256, Clock, annotated_table, log_clock, yawq_columns
from ..files import json_safe, summary_json_text
from .assembler import _Assembler
from .cdr import message_definition, verdict_bodies, verdict_layout
from .chunks import BuiltChunk, build_chunk, build_chunks
from .copy_input import McapInput, _copied_counts, _copy_metadata, open_input
from .schema import (
    SUMMARY_SCHEMA_NAME,
    SUMMARY_TOPIC,
    VERDICT_SCHEMA_NAME,
    VERDICT_TOPIC,
    foxglove_form,
    verdict_fields,
)

#: the MCAP metadata record describing how the file was made
METADATA_NAME = "yawq.output"
#: verdict messages per chunk (about 0.8 MB before compression)
MESSAGES_PER_CHUNK = 16384
#: chunks whose messages are made and joined together (the Python work per call
#: is spread over 64 Ki messages); each is compressed on its own
CHUNKS_PER_BLOCK = 4
#: threads that build chunks (format, join, compress) while the file is written
THREADS = min(4, os.cpu_count() or 1)
_T = TypeVar("_T")
_SHA_KEY = META_SUMMARY_SHA256.encode()


@contextlib.contextmanager
def _ahead(fn: Callable[[int], _T], starts: range) -> Iterator[Iterator[_T]]:
    """``fn`` of each start, in order, computed by :data:`THREADS` threads from the
    start of the ``with`` block, a few ahead of the caller (memory stays bounded: at
    most ``2 * THREADS`` results in flight); on leaving, what has not started is
    cancelled."""
    if THREADS <= 1 or len(starts) <= 1:
        yield map(fn, starts)
        return
    todo = iter(starts)
    pending: deque[Future[_T]] = deque()
    with ThreadPoolExecutor(max_workers=THREADS) as pool:

        def fill() -> None:
            for lo in todo:
                pending.append(pool.submit(fn, lo))
                if len(pending) >= 2 * THREADS:
                    return

        def results() -> Iterator[_T]:
            while pending:
                got = pending.popleft().result()
                fill()
                yield got

        fill()
        try:
            yield results()
        finally:
            for fut in pending:
                fut.cancel()


def write_annotated_mcap(
    path: Path,
    table: pa.Table,
    summary_json: dict[str, Any],
    clock: Clock,
    copy: McapInput | None = None,
    meta: dict[str, str] | None = None,
) -> None:
    """Write ``path``: ``/yawq/verdict`` (one message per row of the annotated
    ``table``), ``/yawq/summary`` (``summary_json`` once, at the first sample's
    stamp), and with ``copy`` the input's records; ``meta`` goes into the
    ``yawq.output`` metadata record."""
    layout = verdict_layout(table, verdict_fields(table))
    time = to_f64(table.column(yawq_columns(table)["time"]))
    block = MESSAGES_PER_CHUNK * CHUNKS_PER_BLOCK
    cid = 1 if copy is None else copy.yawq_channel_ids[0]

    def verdict_chunks(lo: int) -> list[BuiltChunk]:
        part = table.slice(lo, block)
        got = clock.stamps(time[lo : lo + part.num_rows])
        return build_chunks(cid, got, verdict_bodies(part, layout), lo, MESSAGES_PER_CHUNK)

    # the threads make the first blocks while the file's start is written here
    with _ahead(verdict_chunks, range(0, table.num_rows, block)) as blocks, open(path, "wb") as f:
        out = _Assembler(f)
        out.start("" if copy is None else copy.profile)
        extra_counts: dict[int, int] = {}
        src: IO[bytes] | None = None
        try:
            if copy is not None:
                src = open(copy.path, "rb")  # noqa: SIM115 - closed in finally
                for _, s in sorted(copy.schemas.items()):  # every schema before a channel
                    out.add_schema(s)
                for _, c in sorted(copy.channels.items()):
                    out.add_channel(c)
                (sid, sid2), (_, cid2) = copy.yawq_schema_ids, copy.yawq_channel_ids
            else:
                sid, sid2, cid2 = 1, 2, 2
            definition = message_definition(layout).encode()
            out.add_schema(
                Schema(id=sid, name=VERDICT_SCHEMA_NAME, encoding="ros2msg", data=definition)
            )
            summary_value, summary_schema = foxglove_form(summary_json)
            sschema = json.dumps(summary_schema, ensure_ascii=False).encode()
            out.add_schema(
                Schema(id=sid2, name=SUMMARY_SCHEMA_NAME, encoding="jsonschema", data=sschema)
            )
            out.add_channel(
                Channel(
                    id=cid, topic=VERDICT_TOPIC, message_encoding="cdr", metadata={}, schema_id=sid
                )
            )
            out.add_channel(
                Channel(
                    id=cid2,
                    topic=SUMMARY_TOPIC,
                    message_encoding="json",
                    metadata={},
                    schema_id=sid2,
                )
            )
            first = clock.stamps(time[:1]) if len(time) else np.zeros(1, np.uint64)
            text = json_safe(json.dumps(summary_value, ensure_ascii=False, allow_nan=False))
            out.add_chunk(build_chunk(cid2, first, from_strings([text]), 0))
            for built in blocks:
                for one in built:
                    out.add_chunk(one)
            if copy is not None and src is not None:
                for ci in sorted(copy.summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
                    out.copy_chunk(src, ci)
                for ai in copy.summary.attachment_indexes:
                    out.copy_attachment(src, ai)
                _copy_metadata(src, copy.summary, out)
                extra_counts = _copied_counts(copy, out)
            out.add_metadata(
                METADATA_NAME,
                {
                    "yawq_version": __version__,
                    "clock": clock.kind,
                    "time_origin_ns": str(clock.origin_ns),
                    "verdict_fields": json.dumps(layout.keys),
                    "copied_input": "" if copy is None else copy.path,
                    **(meta or {}),
                },
            )
            out.finish(extra_counts)
        except (McapError, struct.error) as exc:
            where = copy.path if copy is not None else path
            raise InputError(f"--mcap-copy-input: cannot copy the input ({exc})", where) from None
        finally:
            if src is not None:
                src.close()


def mcap_writer(
    table: pa.Table,
    summary_json: dict[str, Any],
    clock: Clock,
    copy: McapInput | None = None,
    meta: dict[str, str] | None = None,
) -> Callable[[Path], None]:
    """A writer for :func:`yawq.outputs.atomic.atomic_outputs` (``writer(tmp_path)``)."""

    def write(p: Path) -> None:
        write_annotated_mcap(p, table, summary_json, clock, copy, meta)

    return write


def result_mcap_writer(
    result: Result,
    summary_json: dict[str, Any],
    copy_from: str | None = None,
    table: pa.Table | None = None,
) -> Callable[[Path], None]:
    """The ``<stem>.yawq.mcap`` writer of one analysis: the annotated table's verdict
    columns on the log's clock, the summary, and with ``copy_from`` (an MCAP input)
    its records. The input's index is read now, so that a problem with it is an
    error before anything is written. The ``yawq.output`` metadata records the
    source and the SHA-256 of the summary JSON file written beside it. ``table``: the
    annotated table if the caller has it (made with that SHA-256, which is then taken
    from its metadata rather than the summary text made again), else it is made."""
    recorded = None if table is None else (table.schema.metadata or {}).get(_SHA_KEY)
    if recorded is not None:
        sha = recorded.decode()
    else:
        sha = hashlib.sha256(summary_json_text(summary_json).encode("utf-8")).hexdigest()
    table = annotated_table(result, sha) if table is None else table
    sig = result.signals
    clock = log_clock(sig.time_origin, sig.provenance)
    copy = None if copy_from is None else open_input(copy_from)
    meta = {"source": sig.source, "summary_sha256": sha}
    return mcap_writer(table, summary_json, clock, copy, meta)
