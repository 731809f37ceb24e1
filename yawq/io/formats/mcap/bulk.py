"""Bulk (numpy) decoding of MCAP topics for :func:`yawq.io.formats.mcap.log.read_mcap`:
the bulk plan of each requested topic from its schema, and one pass over the chunk
index decoding every topic that allows it (the others fall back to the library
decoders; CRC checks and ``salvage`` as the library path has them)."""

from __future__ import annotations

from pathlib import Path
from typing import IO

from mcap.records import Channel

from yawq.errors import InputError
from yawq.io.bulk.cdr_layout import Plan, decode, make_plan
from yawq.io.bulk.core import BulkUnavailableError, Decoded, fall_back
from yawq.io.bulk.mcap_index import BadChunk, ChunkCrcError, mcap_batches
from yawq.io.formats.mcap import scan as mcap_scan
from yawq.io.formats.mcap.decoders import Decoders, idl_types, msg_types, short
from yawq.io.formats.mcap.scan import Scan, crc_problem
from yawq.io.raw import FieldRequest


def _bulk_plan(
    channels: list[Channel], scan: Scan, reqs: list[FieldRequest], decoders: Decoders
) -> Plan:
    """The bulk plan for one topic (its channels must share one schema)."""
    encodings = {c.message_encoding for c in channels}
    schema_ids = {c.schema_id for c in channels}
    if len(encodings) != 1 or len(schema_ids) != 1:
        raise BulkUnavailableError("the topic's channels differ in schema or encoding")
    schema = scan.schemas.get(schema_ids.pop())
    encoding = encodings.pop()
    if schema is None:
        raise BulkUnavailableError(f"message encoding {encoding!r} without a schema")
    kind = (encoding, schema.encoding)
    if kind not in (("cdr", "ros2msg"), ("cdr", "ros2idl"), ("ros1", "ros1msg")):
        raise BulkUnavailableError(f"no bulk decoder for {encoding}/{schema.encoding}")
    for channel in channels:  # the library decoder must accept the schema (same errors)
        decoders.get(schema, channel)
    try:
        if kind == ("cdr", "ros2msg"):
            (defs, name), cdr, library = msg_types(schema, 2), True, "mcap_ros2"
        elif kind == ("cdr", "ros2idl"):
            (defs, name), cdr, library = idl_types(schema), True, "rosbags"
        else:
            (defs, name), cdr, library = msg_types(schema, 1), False, "genpy"
    except MemoryError:
        raise
    except Exception as exc:
        raise BulkUnavailableError(
            f"cannot parse the schema for bulk decoding ({short(exc)})"
        ) from None
    return make_plan(
        defs,
        name,
        [r.field for r in reqs],
        cdr=cdr,
        want_stamp=any(r.clock == "header" for r in reqs),
        library=library,
    )


def _read_bulk(
    f: IO[bytes],
    scan: Scan,
    picked: dict[str, list[int]],
    requests: list[FieldRequest],
    p: Path,
    mode: str,
) -> dict[str, Decoded]:
    """Bulk-decode every requested topic that allows it (the rest: library decoders)."""
    by_topic: dict[str, list[FieldRequest]] = {}
    for req in dict.fromkeys(requests):
        by_topic.setdefault(req.topic, []).append(req)
    decoders = Decoders(p)
    plans: dict[str, Plan] = {}
    channel_ids: dict[str, list[int]] = {}
    for topic, reqs in by_topic.items():
        channels = [scan.channels[i] for i in picked[topic]]
        try:
            plans[topic] = _bulk_plan(channels, scan, reqs, decoders)
        except BulkUnavailableError as exc:
            fall_back(mode, f"{p}: topic {topic}", exc)
            continue
        channel_ids[topic] = [c.id for c in channels]
    if not plans:
        return {}
    damaged: list[BadChunk] = []
    try:
        batches = mcap_batches(
            f,
            scan.summary.chunk_indexes,
            channel_ids,
            check_crc=mcap_scan.CHECK_CRCS,
            damaged=damaged if scan.salvage else None,
        )
        done, failed = decode(batches, plans)
    except ChunkCrcError as exc:
        raise InputError(crc_problem(exc.bad), p) from None
    except MemoryError:
        raise
    except Exception as exc:  # damaged chunks etc.: the library path judges
        fall_back(
            mode,
            str(p),
            exc if isinstance(exc, BulkUnavailableError) else BulkUnavailableError(short(exc)),
        )
        return {}
    for topic, why in failed.items():
        fall_back(mode, f"{p}: topic {topic}", why)
    for topic in set(plans) - set(done) - set(failed):
        fall_back(mode, f"{p}: topic {topic}", BulkUnavailableError("no messages in the index"))
    for bad in damaged:  # only the topics decoded here: the library path notes its own
        bad.messages = {t: v for t, v in bad.messages.items() if t in done}
        scan.drop(bad, p)
    return done
