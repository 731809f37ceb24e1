"""The annotated MCAP (``--format-out mcap``), read back with the ``mcap`` library:
message counts, stamps on the log's own clock, values equal to the analysis, the
schemas (CDR verdict messages read by an independent reader of their ros2msg
definition and by ``mcap_ros2``; the JSON summary against its jsonschema, in the
form Foxglove's parser takes), chunk and message indexes, ``--mcap-copy-input``,
and the output contract (atomic, one-line errors, not read back from a folder)."""

from __future__ import annotations

import hashlib
import io
import json
import math
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message, MessageIndex

from yawq import __version__
from yawq.app.inputs import expand_inputs
from yawq.io.readers import read_log
from yawq.outputs import mcap_out
from yawq.outputs.logs import write_log
from yawq.pipeline import analyse
from yawq.samples import MESSAGE_MAP, message_topics
from yawq.samples.msgwrite import write_message_log
from yawq.vehicle import load_vehicle

from .conftest import ROOT, SAMPLES, invoke, sim, vehicle_toml
from .message_topics import copy_messages

CODES = {"under": -1, "neutral": 0, "over": 1, "undefined": 2}


def read_back(p: Path) -> dict[str, Any]:
    """Everything the mcap library reads from ``p`` (CRCs checked)."""
    with p.open("rb") as f:
        r = make_reader(f, validate_crcs=True)
        summary = r.get_summary()
        assert summary is not None
        msgs: dict[str, list[Message]] = {}
        for _, ch, m in r.iter_messages(log_time_order=False):
            msgs.setdefault(ch.topic, []).append(m)
        meta = {m.name: m.metadata for m in r.iter_metadata()}
    return {"summary": summary, "messages": msgs, "metadata": meta}


#: struct format and size of each fixed-size ros2msg type
CDR_TYPES = {
    "bool": "?", "int8": "b", "uint8": "B", "int16": "h", "uint16": "H", "int32": "i",
    "uint32": "I", "int64": "q", "uint64": "Q", "float32": "f", "float64": "d",
}  # fmt: skip


def definition_fields(text: str) -> list[tuple[str, str]]:
    """The (type, name) of each field of a ros2msg definition (comments and constants
    left out)."""
    fields = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line and "=" not in line:
            typ, name = line.split()
            fields.append((typ, name))
    return fields


def cdr_decode(fields: list[tuple[str, str]], data: bytes) -> dict[str, Any]:
    """A message of these fields read as ROS 2 writes it (XCDR1, little-endian: the
    header 00 01 00 00, then each field aligned to its size from the header's end; a
    string as its uint32 byte count with the NUL, the bytes, the NUL), checking that
    every byte is used."""
    assert data[:4] == b"\x00\x01\x00\x00", data[:4]
    at, out = 4, {}
    for typ, name in fields:
        size = 4 if typ == "string" else struct.calcsize(CDR_TYPES[typ])
        at += -(at - 4) % size
        if typ == "string":
            (n,) = struct.unpack_from("<I", data, at)
            raw = data[at + 4 : at + 4 + n]
            assert len(raw) == n and raw[-1:] == b"\0", name
            out[name], at = raw[:-1].decode(), at + 4 + n
        else:
            (out[name],) = struct.unpack_from("<" + CDR_TYPES[typ], data, at)
            at += size
    assert at == len(data), f"{len(data) - at} bytes after the last field"
    return out


def verdict_definition(back: dict[str, Any]) -> list[tuple[str, str]]:
    """The fields of the ``/yawq/verdict`` messages, from their channel's schema."""
    summary = back["summary"]
    (ch,) = [c for c in summary.channels.values() if c.topic == mcap_out.VERDICT_TOPIC]
    schema = summary.schemas[ch.schema_id]
    assert (ch.message_encoding, schema.encoding) == ("cdr", "ros2msg")
    assert schema.name == mcap_out.VERDICT_SCHEMA_NAME == "yawq/msg/Verdict"
    return definition_fields(schema.data.decode())


def verdicts(back: dict[str, Any]) -> list[dict[str, Any]]:
    fields = verdict_definition(back)
    return [cdr_decode(fields, m.data) for m in back["messages"][mcap_out.VERDICT_TOPIC]]


def column(rows: list[dict[str, Any]], key: str) -> np.ndarray:
    """The values of ``key`` in every message (as float64)."""
    return np.array([r[key] for r in rows], dtype=np.float64)


def single(x: Any) -> np.ndarray:
    """``x`` as the messages write the measured quantities: the nearest float32 (IEEE
    rounding, numpy's conversion), as float64."""
    with np.errstate(over="ignore"):
        return np.asarray(x, dtype=np.float64).astype(np.float32).astype(np.float64)


def ros2_decoded(p: Path) -> list[dict[str, Any]]:
    """The ``/yawq/verdict`` messages of ``p`` as ``mcap_ros2``'s decoder reads them."""
    from mcap_ros2.decoder import DecoderFactory

    with p.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        got = reader.iter_decoded_messages(topics=[mcap_out.VERDICT_TOPIC])
        return [{k: getattr(m, k) for k in m.__slots__} for _, _, _, m in got]


def same_rows(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> bool:
    """Equal rows, NaN equal to NaN."""

    def eq(x: Any, y: Any) -> bool:
        return x == y or (isinstance(x, float) and isinstance(y, float) and x != x and y != y)

    return len(a) == len(b) and all(
        ra.keys() == rb.keys() and all(eq(ra[k], rb[k]) for k in ra)
        for ra, rb in zip(a, b, strict=True)
    )


def foxglove_accepts(schema: dict[str, Any], path: str = "") -> None:
    """The rules of Foxglove's JSON-schema parser (mcap-support parseJsonSchema):
    an object with properties; each property one type of boolean, string, number,
    integer, object (recursively) or array with typed items; no "null", no type lists."""
    assert schema.get("type") == "object", path
    assert isinstance(schema.get("properties"), dict), path
    for name, prop in schema["properties"].items():
        where = f"{path}.{name}"
        typ = prop.get("type")
        assert isinstance(typ, str), where
        assert typ in ("boolean", "string", "number", "integer", "object", "array"), where
        if typ == "object":
            foxglove_accepts(prop, where)
        if typ == "array":
            item = prop["items"].get("type")
            assert item in ("boolean", "string", "number", "integer", "object"), where
            if item == "object":
                foxglove_accepts(prop["items"], where + "[]")


def without_nulls(value: Any) -> Any:
    """The summary JSON as the ``/yawq/summary`` message carries it: null members (and
    arrays holding a null) left out."""
    if isinstance(value, dict):
        return {k: without_nulls(v) for k, v in value.items() if v is not None
                and not (isinstance(v, list) and None in v)}  # fmt: skip
    if isinstance(value, list):
        return [without_nulls(v) for v in value]
    return value


@pytest.fixture
def csv_run(tmp_path: Path) -> tuple[Path, Path]:
    v, s = sim("under", steer="sine", rate=200.0, duration=4.0)
    log = tmp_path / "run.csv"
    write_log(s, log)
    car = tmp_path / "car.toml"
    car.write_text(vehicle_toml(v))
    return log, car


# ------------------------------------------------------------------ a table log


def test_csv_log_verdict_topic_equals_the_analysis(csv_run, tmp_path: Path) -> None:
    log, car = csv_run
    out = tmp_path / "out"
    res = invoke("analyse", log, "--vehicle", car, "--out", out, "--format-out", "mcap")
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == [
        "run.summary.json", "run.summary.md", "run.yawq.mcap"
    ]  # fmt: skip
    back = read_back(out / "run.yawq.mcap")
    lib = analyse(read_log(str(log)).signals, load_vehicle(car))
    rows = verdicts(back)
    n = len(lib.signals)
    assert len(rows) == n
    # stamps: the CSV's own clock (time starts at 0 s), log_time = publish_time, in order
    msgs = back["messages"][mcap_out.VERDICT_TOPIC]
    stamps = np.array([m.log_time for m in msgs], dtype=np.int64)
    np.testing.assert_array_equal(stamps, np.rint(lib.signals.time * 1e9).astype(np.int64))
    assert all(m.publish_time == m.log_time for m in msgs)
    assert [m.sequence for m in msgs] == list(range(n))
    # no time field: the log time is the sample's instant, to the ns
    assert not any("time" in r for r in rows)
    # values: the analysis's (the measured ones as the very float32 nearest it; Q_s
    # exactly), NaN where undefined
    for key in ("eps_d", "eps_n", "q", "confidence"):
        np.testing.assert_array_equal(column(rows, key), single(getattr(lib, key)))
        np.testing.assert_allclose(column(rows, key), getattr(lib, key), rtol=2.0**-24)
    np.testing.assert_array_equal(column(rows, "q_s"), lib.q_s)
    assert [r["segment"] for r in rows] == lib.segment.tolist()
    assert [r["q_reliable"] for r in rows] == lib.q_reliable.tolist()
    assert [r["bridged"] for r in rows] == lib.bridged.tolist()
    assert [CODES[r["state"]] for r in rows] == lib.state.tolist()
    assert [r["state_code"] for r in rows] == lib.state.tolist()
    undefined = [r for r in rows if r["state"] == "undefined"]
    assert undefined and all(math.isnan(r["q_s"]) and math.isnan(r["q"]) for r in undefined)
    assert all(v is not None for r in rows for v in r.values())
    states = {r["state"] for r in rows}
    assert {"under", "over"} <= states
    # the summary: once, at the first sample, the summary JSON file without its nulls
    (summ,) = back["messages"][mcap_out.SUMMARY_TOPIC]
    assert summ.log_time == summ.publish_time == int(stamps[0])
    file_json = (out / "run.summary.json").read_bytes()
    assert json.loads(summ.data) == without_nulls(json.loads(file_json))
    meta = back["metadata"][mcap_out.METADATA_NAME]
    assert meta["summary_sha256"] == hashlib.sha256(file_json).hexdigest()
    assert meta["clock"] == "log" and meta["time_origin_ns"] == "0"
    stats = back["summary"].statistics
    assert stats.message_count == n + 1
    assert stats.message_start_time == 0
    assert stats.message_end_time == int(stamps[-1])


def test_the_verdict_is_ros2_cdr_and_the_summary_json(csv_run, tmp_path) -> None:
    """The verdict: CDR messages of a ros2msg definition (fields by size, the label
    last; the state codes as constants), which ``mcap_ros2`` decodes to the values the
    independent reader reads; the summary: JSON with a jsonschema Foxglove accepts."""
    log, car = csv_run
    out = tmp_path / "out"
    assert invoke("analyse", log, "-V", car, "-o", out, "--format-out", "mcap").exit_code == 0
    p = out / "run.yawq.mcap"
    back = read_back(p)
    summary = back["summary"]
    by_topic = {c.topic: c for c in summary.channels.values()}
    assert set(by_topic) == {mcap_out.VERDICT_TOPIC, mcap_out.SUMMARY_TOPIC}
    assert verdict_definition(back) == [
        ("float32", "q_s"), ("float32", "q"), ("float32", "eps_d"), ("float32", "eps_n"),
        ("float32", "confidence"), ("int32", "segment"), ("int32", "event"),
        ("int8", "state_code"), ("bool", "q_reliable"), ("bool", "bridged"),
        ("string", "state"),
    ]  # fmt: skip
    text = summary.schemas[by_topic[mcap_out.VERDICT_TOPIC].schema_id].data.decode()
    for line in ("int8 UNDER=-1", "int8 NEUTRAL=0", "int8 OVER=1", "int8 UNDEFINED=2"):
        assert line in text.splitlines()
    assert "log_time" in text and "float32" in text  # where the time is; the precision
    rows = verdicts(back)
    assert same_rows(ros2_decoded(p), rows)
    ch = by_topic[mcap_out.SUMMARY_TOPIC]
    schema = summary.schemas[ch.schema_id]
    assert ch.message_encoding == "json"
    assert (schema.name, schema.encoding) == ("yawq.Summary", "jsonschema")
    foxglove_accepts(json.loads(schema.data))


def test_parquet_and_mcap_together_agree(csv_run, tmp_path: Path) -> None:
    log, car = csv_run
    out = tmp_path / "out"
    args = ("analyse", log, "-V", car, "-o", out, "--format-out", "parquet", "--format-out", "mcap")
    res = invoke(*args)
    assert res.exit_code == 0, res.output
    assert "yawq: wrote" in res.stderr and "run.yawq.mcap" in res.stderr
    table = pq.read_table(out / "run.yawq.parquet")
    rows = verdicts(read_back(out / "run.yawq.mcap"))
    assert [r["state"] for r in rows] == table.column("yawq_state").to_pylist()
    np.testing.assert_array_equal(
        column(rows, "eps_d"), single(table.column("yawq_eps_d").to_numpy(zero_copy_only=False))
    )
    np.testing.assert_array_equal(
        column(rows, "q_s"), table.column("yawq_q_s").to_numpy(zero_copy_only=False)
    )
    events = table.column("yawq_event")  # null outside events; -1 in the messages
    assert [r["event"] for r in rows] == events.fill_null(-1).to_pylist()


@pytest.mark.parametrize("sample", ["table1_under_sine.csv", "table1_over.mcap"])
def test_the_log_time_carries_the_time_the_messages_leave_out(tmp_path: Path, sample: str) -> None:
    """The verdict messages have no time field: (log_time - time_origin_ns) / 1e9, the
    origin from the yawq.output metadata, is the annotated Parquet's yawq_time to the
    nanosecond, on a table's clock and a message log's (its input copied beside it)."""
    out = tmp_path / "out"
    args = [
        "analyse",
        SAMPLES / sample,
        "-o",
        out,
        "--format-out",
        "parquet",
        "--format-out",
        "mcap",
    ]
    if sample.endswith(".mcap"):
        args.append("--mcap-copy-input")
    else:
        args += ["-V", SAMPLES / sample.replace(".csv", ".toml")]
    assert invoke(*args).exit_code == 0
    (p,) = out.glob("*.yawq.mcap")
    back = read_back(p)
    msgs = back["messages"][mcap_out.VERDICT_TOPIC]
    assert not any("time" in name for _, name in verdict_definition(back))
    origin = int(back["metadata"][mcap_out.METADATA_NAME]["time_origin_ns"])
    stamps = np.array([m.log_time for m in msgs], dtype=np.int64)
    want = pq.read_table(next(out.glob("*.yawq.parquet"))).column("yawq_time").to_numpy()
    assert stamps[0] == origin and want[0] == 0.0
    np.testing.assert_allclose((stamps - origin) / 1e9, want, rtol=0, atol=0.5e-9 + 1e-15)


def test_chunks_and_message_indexes_point_at_their_messages(
    csv_run, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(mcap_out.writer, "MESSAGES_PER_CHUNK", 97)
    log, car = csv_run
    out = tmp_path / "out"
    assert invoke("analyse", log, "-V", car, "-o", out, "--format-out", "mcap").exit_code == 0
    p = out / "run.yawq.mcap"
    data = p.read_bytes()
    back = read_back(p)
    summary = back["summary"]
    n_verdicts = len(back["messages"][mcap_out.VERDICT_TOPIC])
    assert len(summary.chunk_indexes) == 1 + math.ceil(n_verdicts / 97)  # + the summary's
    assert summary.statistics.chunk_count == len(summary.chunk_indexes)
    fields = verdict_definition(back)
    seen = 0
    for ci in summary.chunk_indexes:
        assert data[ci.chunk_start_offset] == 0x06  # a Chunk record
        body = data[ci.chunk_start_offset + 9 : ci.chunk_start_offset + ci.chunk_length]
        chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
        assert chunk.compression == ci.compression == "zstd"
        records = zstandard.decompress(chunk.data, max_output_size=chunk.uncompressed_size)
        assert len(records) == chunk.uncompressed_size == ci.uncompressed_size
        ((cid, at),) = ci.message_index_offsets.items()
        assert data[at] == 0x07  # a MessageIndex record
        (length,) = struct.unpack_from("<Q", data, at + 1)
        index = MessageIndex.read(ReadDataStream(io.BytesIO(data[at + 9 : at + 9 + length])))
        assert index.channel_id == cid
        for t, off in index.records:
            assert records[off] == 0x05  # a Message record
            (mlen,) = struct.unpack_from("<Q", records, off + 1)
            msg = Message.read(ReadDataStream(io.BytesIO(records[off + 9 : off + 9 + mlen])), mlen)
            assert (msg.channel_id, msg.log_time) == (cid, t)
            if summary.channels[cid].topic == mcap_out.VERDICT_TOPIC:
                cdr_decode(fields, msg.data)
            else:
                json.loads(msg.data)
            seen += 1
        assert ci.message_start_time == index.records[0][0]
        assert ci.message_end_time == index.records[-1][0]
    assert seen == n_verdicts + 1


# ------------------------------------------------------------------ message logs


def test_mcap_input_is_stamped_on_the_clock_its_messages_had(tmp_path: Path) -> None:
    """Header stamps (the map's default clock) 5 s behind the log times: the verdict
    is stamped on the header clock, the aligned grid's own instants (the steer topic,
    std_msgs/Float64, has no header: its log time is on the header clock here)."""
    v, s = sim("over", rate=1000.0, duration=1.0)
    topics = message_topics(s)
    for td in topics:
        if td.msgtype != "std_msgs/msg/Float64":
            td.log_offset_ns = np.full(len(td.t_ns), 5 * 10**9, dtype=np.int64)
    meta = {"yawq": {"vehicle": json.dumps(v.to_dict()), "channels": json.dumps(MESSAGE_MAP)}}
    log = write_message_log(tmp_path / "run.mcap", "mcap-ros2", topics, meta)
    out = tmp_path / "out"
    res = invoke("analyse", log, "-o", out, "--format-out", "mcap")
    assert res.exit_code == 0, res.output
    sig = read_log(str(log)).signals
    start, _ = sig.provenance["align"]["span_ns"]
    assert start == max(int(td.t_ns[0]) for td in topics)  # header stamps, not log times
    msgs = read_back(out / "run.yawq.mcap")["messages"][mcap_out.VERDICT_TOPIC]
    stamps = np.array([m.log_time for m in msgs], dtype=np.int64)
    assert stamps[0] == start and len(stamps) == len(sig)
    np.testing.assert_array_equal(stamps, start + np.rint(sig.time * 1e9).astype(np.int64))
    # the map's [align] rate_hz = 100 grid, to the nanosecond
    assert sig.provenance["align"]["base"] == "uniform 100 Hz"
    np.testing.assert_array_equal(stamps, start + np.arange(len(sig)) * 10_000_000)


def test_copy_input_holds_the_raw_signals_and_the_verdict(tmp_path: Path) -> None:
    src = SAMPLES / "table1_over.mcap"
    out = tmp_path / "out"
    res = invoke("analyse", src, "-o", out, "--format-out", "mcap", "--mcap-copy-input")
    assert res.exit_code == 0, res.output
    p = out / "table1_over.yawq.mcap"
    back = read_back(p)
    orig = read_back(src)
    for topic, msgs in orig["messages"].items():
        got = back["messages"][topic]
        assert [(m.log_time, m.publish_time, m.sequence, m.data) for m in got] == [
            (m.log_time, m.publish_time, m.sequence, m.data) for m in msgs
        ]
    s_in, s_out = orig["summary"], back["summary"]
    for cid, ch in s_in.channels.items():
        assert s_out.channels[cid] == ch
        assert s_out.schemas[ch.schema_id] == s_in.schemas[ch.schema_id]
        assert (
            s_out.statistics.channel_message_counts[cid]
            == s_in.statistics.channel_message_counts[cid]
        )
    assert back["metadata"]["yawq"] == orig["metadata"]["yawq"]  # vehicle and map
    n = len(back["messages"][mcap_out.VERDICT_TOPIC])
    assert s_out.statistics.message_count == s_in.statistics.message_count + n + 1
    assert back["metadata"][mcap_out.METADATA_NAME]["copied_input"] == str(src)
    # one file: yawq reads it back as a log (its own CRC checks pass) to the same verdict
    again = invoke("analyse", p, "--json", "--no-write")
    first = invoke("analyse", src, "--json", "--no-write")
    assert again.exit_code == first.exit_code == 0, again.output
    assert json.loads(again.stdout)["totals_s"] == json.loads(first.stdout)["totals_s"]


def test_copy_input_of_a_table_log_is_a_warning(csv_run, tmp_path: Path) -> None:
    log, car = csv_run
    out = tmp_path / "out"
    res = invoke("analyse", log, "-V", car, "-o", out, "--format-out", "mcap", "--mcap-copy-input")
    assert res.exit_code == 0, res.output
    warnings = json.loads((out / "run.summary.json").read_text())["warnings"]
    assert any("--mcap-copy-input: the log is not an MCAP file (csv)" in w for w in warnings)
    topics = {c.topic for c in read_back(out / "run.yawq.mcap")["summary"].channels.values()}
    assert topics == {mcap_out.VERDICT_TOPIC, mcap_out.SUMMARY_TOPIC}


def test_an_output_warning_is_judged_by_strict(csv_run, tmp_path: Path) -> None:
    """The outputs' own warning is part of the summary the criteria judge: --strict
    fails on it, and the summary JSON records the failed check."""
    log, car = csv_run
    out = tmp_path / "out"
    args = ("-o", out, "--format-out", "mcap", "--mcap-copy-input", "--strict")
    res = invoke("analyse", log, "-V", car, *args)
    assert res.exit_code == 1, res.output
    assert "FAIL" in res.stderr and "--mcap-copy-input" in res.stderr
    (check,) = json.loads((out / "run.summary.json").read_text())["checks"]
    assert check["name"] == "max_warnings" and not check["passed"]


def test_copy_input_of_an_annotated_mcap_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "out"
    args = ("-o", out, "--format-out", "mcap", "--mcap-copy-input")
    assert invoke("analyse", SAMPLES / "table1_over.mcap", *args).exit_code == 0
    again = tmp_path / "again"
    res = invoke("analyse", out / "table1_over.yawq.mcap", "-o", again, *args[2:])
    assert res.exit_code == 2
    line = res.stderr.strip()
    assert "\n" not in line and "already has yawq topics (/yawq/summary, /yawq/verdict)" in line
    assert not again.exists()


def test_copy_input_of_a_truncated_mcap_is_an_error_and_writes_nothing(tmp_path: Path) -> None:
    full = SAMPLES / "table1_over.mcap"
    data = full.read_bytes()
    (summary_start,) = struct.unpack("<Q", data[-28:-20])
    log = tmp_path / "cut.mcap"
    log.write_bytes(data[:summary_start])  # readable (a warning), but no index to copy
    out = tmp_path / "out"
    assert invoke("analyse", log, "-o", out, "--no-write", "-q").exit_code == 0
    res = invoke("analyse", log, "-o", out, "--format-out", "mcap", "--mcap-copy-input")
    assert res.exit_code == 2
    assert res.stderr.count("\n") == 1 and "Traceback" not in res.output
    assert "cut.mcap: --mcap-copy-input: cannot read the file's index" in res.stderr
    assert not out.exists() or not list(out.iterdir())


# ------------------------------------------------------------------ contract


def test_copy_input_needs_mcap_output(csv_run, tmp_path: Path) -> None:
    log, car = csv_run
    res = invoke("analyse", log, "-V", car, "-o", tmp_path / "o", "--mcap-copy-input")
    assert res.exit_code == 2
    assert res.stderr == "yawq: error: --mcap-copy-input needs --format-out mcap\n"
    res = invoke("analyse", log, "-V", car, "--format-out", "mdf")
    assert res.exit_code == 2 and res.stderr.startswith("yawq: error: command line:")


def test_a_failed_mcap_write_leaves_nothing(
    csv_run, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def full(self: Any, extra_counts: dict[int, int]) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(mcap_out.assembler._Assembler, "finish", full)
    log, car = csv_run
    out = tmp_path / "out"
    args = ("-V", car, "-o", out, "--format-out", "parquet", "--format-out", "mcap")
    res = invoke("analyse", log, *args)
    assert res.exit_code == 2
    assert res.stderr.strip().endswith(
        "run.yawq.mcap: cannot write output (No space left on device)"
    )
    assert list(out.iterdir()) == []  # no target, no temporary file


def test_a_folder_analysis_does_not_read_the_mcap_output_back(csv_run, tmp_path: Path) -> None:
    log, car = csv_run
    assert invoke("analyse", log, "-V", car, "-o", tmp_path, "--format-out", "mcap").exit_code == 0
    assert (tmp_path / "run.yawq.mcap").exists()
    assert expand_inputs([str(tmp_path)]) == [str(log)]


def test_negative_clock_is_stamped_from_the_first_sample(csv_run, tmp_path: Path) -> None:
    log, car = csv_run
    text = log.read_text().splitlines()
    head, rows = text[0], text[1:]
    shifted = [",".join([repr(float(r.split(",")[0]) - 10.0), *r.split(",")[1:]]) for r in rows]
    neg = tmp_path / "neg.csv"
    neg.write_text("\n".join([head, *shifted]) + "\n")
    out = tmp_path / "out"
    assert invoke("analyse", neg, "-V", car, "-o", out, "--format-out", "mcap").exit_code == 0
    back = read_back(out / "neg.yawq.mcap")
    assert back["metadata"][mcap_out.METADATA_NAME]["clock"] == "relative"
    assert back["messages"][mcap_out.VERDICT_TOPIC][0].log_time == 0


# ------------------------------------------------------------------ CDR messages


def messages_of(table: pa.Table) -> list[dict[str, Any]]:
    """The verdict messages of ``table``'s rows, read by the independent reader."""
    layout = mcap_out.verdict_layout(table, mcap_out.verdict_fields(table))
    fields = definition_fields(mcap_out.message_definition(layout))
    bodies = mcap_out.verdict_bodies(table, layout)
    tails = bodies.tail.to_pylist() if bodies.tail is not None else [b""] * table.num_rows
    return [cdr_decode(fields, f.tobytes() + t) for f, t in zip(bodies.fixed, tails, strict=True)]


def test_measured_values_are_the_nearest_float32() -> None:
    """Floats become the float32 nearest them (numpy's IEEE conversion is the oracle):
    ±0.0 kept, NaN and nulls NaN, beyond float32's range ±inf, below it 0 or subnormal."""
    rng = np.random.default_rng(7)
    x = np.concatenate(
        [rng.standard_normal(500) * 10.0 ** rng.integers(-50, 50, 500),
         [0.0, -0.0, 5e-324, 1e-40, 1.7976931348623157e308, -1e39, np.nan, np.inf, -np.inf,
          1 / 3]]
    )  # fmt: skip
    n = len(x)
    table = pa.table(
        {
            "state": pa.DictionaryArray.from_arrays(
                pa.array(np.zeros(n, np.int8)), pa.array(["under"])
            ),
            "eps_d": pa.array(x, mask=np.arange(n) == 3),
        }
    )
    got = column(messages_of(table), "eps_d")
    want = single(np.where(np.arange(n) == 3, np.nan, x))
    np.testing.assert_array_equal(got, want)
    assert np.signbit(got[501]) and not np.signbit(got[500])
    tiny = float(single(1e-40))
    assert list(got[502:506]) == [0.0, tiny, np.inf, -np.inf]
    assert 0.0 < tiny < float(np.finfo(np.float32).tiny)  # a subnormal float32


def test_an_event_column_is_carried_by_its_type() -> None:
    """A column of the annotated table named in VERDICT_FIELDS (``event``) joins the
    messages with its own type (int32); columns not named there do not. A null event
    (outside events) is -1 in the messages, as their definition says; a null float NaN."""
    table = pa.table(
        {
            "time": [0.0, 0.01, 0.02],
            "state": pa.DictionaryArray.from_arrays(
                pa.array([0, 3, 2], pa.int8()), pa.array(["under", "neutral", "over", "undefined"])
            ),
            "q_s": pa.array([-1.0, None, 1.0]),
            "event": pa.array([0, None, 1], pa.int32()),
            "steer": [0.1, 0.2, 0.3],
        }
    )
    fields = mcap_out.verdict_fields(table)
    assert [f.key for f in fields] == ["state", "state_code", "q_s", "event"]
    layout = mcap_out.verdict_layout(table, fields)
    assert definition_fields(mcap_out.message_definition(layout)) == [
        ("float32", "q_s"), ("int32", "event"), ("int8", "state_code"), ("string", "state")
    ]  # fmt: skip
    assert same_rows(
        messages_of(table),
        [
            {"q_s": -1.0, "event": 0, "state_code": -1, "state": "under"},
            {"q_s": math.nan, "event": -1, "state_code": 2, "state": "undefined"},
            {"q_s": 1.0, "event": 1, "state_code": 1, "state": "over"},
        ],
    )


def test_an_integer_with_nulls_and_no_stated_fill_is_refused() -> None:
    table = pa.table(
        {
            "state": pa.DictionaryArray.from_arrays(
                pa.array([0, 0], pa.int8()), pa.array(["over"])
            ),
            "segment": pa.array([0, None], pa.int32()),
        }
    )
    with pytest.raises(ValueError, match="'segment' has nulls"):
        messages_of(table)


def test_summary_schema_describes_the_summary() -> None:
    import jsonschema

    value = {
        "a": 1, "b": 0.5, "c": None, "d": "x", "e": True, "f": [],
        "g": [{"k": 1}, {"k": 2.5, "m": "y", "n": None}], "h": {"i": {"j": [1.0, 2]}},
        "nulls": [1.0, None], "nested": [[1]], "mixed": [1, "a"], "nan": math.nan,
        "deep": [{"s": [0.1, 0.2], "o": {"p": None, "q": 1}}, {"s": [], "o": {"q": 2}}],
    }  # fmt: skip
    form, schema = mcap_out.foxglove_form(value)
    assert schema == mcap_out.schema_of(value)
    foxglove_accepts(schema)
    jsonschema.Draft202012Validator(schema).validate(form)
    props = schema["properties"]
    # what one Foxglove type cannot hold is left out: nulls, arrays of arrays, of mixed types
    assert list(form) == list(props) == ["a", "b", "d", "e", "f", "g", "h", "deep"]
    assert [props[k]["type"] for k in "abdefgh"] == [
        "integer", "number", "string", "boolean", "array", "array", "object"
    ]  # fmt: skip
    assert props["g"]["items"]["properties"] == {"k": {"type": "number"}, "m": {"type": "string"}}
    assert form["g"] == [{"k": 1}, {"k": 2.5, "m": "y"}]
    assert props["h"]["properties"]["i"]["properties"]["j"]["items"] == {"type": "number"}
    assert form["deep"][0]["o"] == {"q": 1}


def test_format_out_choices_are_the_library_choices() -> None:
    from yawq import cli_args
    from yawq.app.settings import FORMATS_OUT

    assert tuple(e.value for e in cli_args.FormatOut) == FORMATS_OUT


def test_benchmark_smoke(tmp_path: Path) -> None:
    """benchmarks/annotated_mcap.py runs (tiny size; correctness only, no timing asserts)."""
    import importlib.util

    path = ROOT / "benchmarks" / "annotated_mcap.py"
    spec = importlib.util.spec_from_file_location("annotated_mcap", path)
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    out = tmp_path / "r.json"
    assert bench.main(["--rows", "2000", "--repeat", "1", "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    assert r["rows"] == 2000 and r["mcap_s"] > 0 and r["parquet_s"] > 0


def test_readme_section_shows_real_output(tmp_path: Path) -> None:
    import shutil

    from .readme_run import matches, shown
    from .readme_run import run as shell

    shutil.copytree(SAMPLES, tmp_path / "sample_logs")
    for command in (
        "yawq analyse sample_logs/table1_over.mcap --format-out parquet --format-out mcap "
        "--mcap-copy-input --out results/ > /dev/null",
        "yawq inspect results/table1_over.yawq.mcap",
    ):
        got, code = shell(command, tmp_path)
        want, _ = shown(command)
        assert code == 0 and matches(got.splitlines(), want), got
    p = tmp_path / "results" / "table1_over.yawq.mcap"
    with p.open("rb") as f:
        msgs = [m for _, _, m in make_reader(f).iter_messages(topics=[mcap_out.VERDICT_TOPIC])]
    from .readme_run import DOCS

    # the 151st message as the docs show it: mcap_ros2's decoding, floats as float32 text
    decoded = ros2_decoded(p)[150]
    shown_row = ", ".join(
        f"{k}={np.float32(v)!s}" if isinstance(v, float) else f"{k}={v!r}"
        for k, v in decoded.items()
    )
    assert f"`{shown_row}`" in DOCS and f"(above: {msgs[150].log_time})" in DOCS


def test_copy_input_without_statistics_counts_from_message_indexes(tmp_path: Path) -> None:
    """An input written without a statistics record, with an attachment (a video, say):
    the counts come from its message indexes, the attachment is copied."""
    from mcap.writer import Writer

    src = tmp_path / "nostats.mcap"
    orig = read_back(SAMPLES / "table1_over.mcap")
    with (SAMPLES / "table1_over.mcap").open("rb") as f, src.open("wb") as out:
        r = make_reader(f)
        w = Writer(out, use_statistics=False, chunk_size=4096)
        w.start()
        copy_messages(r, w)
        w.add_attachment(1, 2, "front.mp4", "video/mp4", b"\x00\x01video" * 1000)
        for meta in r.iter_metadata():
            w.add_metadata(meta.name, meta.metadata)
        w.finish()
    out = tmp_path / "out"
    res = invoke("analyse", src, "-o", out, "--format-out", "mcap", "--mcap-copy-input")
    assert res.exit_code == 0, res.output
    p = out / "nostats.yawq.mcap"
    back = read_back(p)
    counts = back["summary"].statistics.channel_message_counts
    by_topic = {c.topic: c.id for c in back["summary"].channels.values()}
    for topic, msgs in orig["messages"].items():
        assert counts[by_topic[topic]] == len(msgs) == len(back["messages"][topic])
    with p.open("rb") as f:
        (att,) = list(make_reader(f).iter_attachments())
    assert (att.name, att.media_type, att.data) == (
        "front.mp4",
        "video/mp4",
        b"\x00\x01video" * 1000,
    )
    assert (att.log_time, att.create_time) == (2, 1)


# ------------------------------------------------------------------ every reader


def summary_groups(data: bytes) -> dict[int, list[int]]:
    """The summary section's records by opcode (their offsets), after checking what
    ``pymcap-cli doctor`` checks of its summary offsets: each points at a group that
    is there (non-empty, in the summary section, all of its records of its opcode),
    and each group of the summary has one."""
    footer = len(data) - 8 - 29  # the Footer record (9 + 20 bytes) before the magic
    assert data[footer] == 0x02 and data[-8:] == mcap_out.MAGIC
    summary_start, offsets_start = struct.unpack_from("<QQ", data, footer + 9)
    assert 0 < summary_start <= offsets_start <= footer
    groups: dict[int, list[int]] = {}
    at = summary_start
    while at < offsets_start:
        op, length = struct.unpack_from("<BQ", data, at)
        groups.setdefault(op, []).append(at)
        at += 9 + length
    assert at == offsets_start
    pointed: set[int] = set()
    while at < footer:
        op, length = struct.unpack_from("<BQ", data, at)
        assert op == 0x0E  # SummaryOffset
        group_op, start, group_length = struct.unpack_from("<BQQ", data, at + 9)
        assert group_length > 0, f"summary offset of an empty group (opcode {group_op:#x})"
        assert summary_start <= start and start + group_length <= offsets_start
        assert [r for r in groups[group_op] if start <= r < start + group_length] == groups[
            group_op
        ]  # the whole group, and nothing else
        pointed.add(group_op)
        at += 9 + length
    assert pointed == set(groups)
    return groups


def validate_messages(p: Path) -> int:
    """Every message of ``p`` against its channel's schema: a JSON one against its JSON
    schema (and each schema against the metaschema, and against Foxglove's parser's
    rules), a CDR one read by the independent reader of its ros2msg definition, every
    byte used; the count."""
    jsonschema = pytest.importorskip(
        "jsonschema", reason="jsonschema (in the test extra) validates the messages"
    )
    n = 0
    with p.open("rb") as f:
        validators: dict[int, Any] = {}
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            if channel.message_encoding == "cdr" and channel.topic.startswith("/yawq/"):
                assert schema is not None and schema.encoding == "ros2msg"
                cdr_decode(definition_fields(schema.data.decode()), message.data)
                n += 1
                continue
            if channel.message_encoding != "json":
                continue
            if channel.id not in validators:
                assert schema is not None and schema.encoding == "jsonschema"
                doc = json.loads(schema.data)
                jsonschema.Draft202012Validator.check_schema(doc)
                foxglove_accepts(doc)
                validators[channel.id] = jsonschema.Draft202012Validator(doc)
            errors = list(validators[channel.id].iter_errors(json.loads(message.data)))
            assert not errors, f"{channel.topic} at {message.log_time}: {errors[0].message}"
            n += 1
    return n


@pytest.mark.parametrize(
    "sample", ["table1_over_sine.parquet", "table1_under_sine.csv", "table1_over.mcap"]
)
def test_every_message_of_an_annotated_sample_validates_against_its_schema(
    tmp_path: Path, sample: str
) -> None:
    """The sine runs have undefined samples (Q, Q_s, confidence NaN) and summaries with
    nulls (options left to the default, no step, left out of the summary message):
    every message validates, and the file's summary offsets point only at groups it
    has."""
    out = tmp_path / "out"
    args = ["analyse", SAMPLES / sample, "-o", out, "--format-out", "mcap"]
    if sample.endswith(".mcap"):
        args.append("--mcap-copy-input")
    else:
        args += [
            "--vehicle",
            SAMPLES / sample.replace(".parquet", ".toml").replace(".csv", ".toml"),
        ]
    res = invoke(*args)
    assert res.exit_code == 0, res.output
    (p,) = out.glob("*.yawq.mcap")
    summary = json.loads(next(out.glob("*.summary.json")).read_text())
    rows = verdicts(read_back(p))
    assert validate_messages(p) == len(rows) + 1 == summary["samples"] + 1
    if "sine" in sample:
        assert any(math.isnan(r["q_s"]) for r in rows) and summary["options"]["min_slip"] is None
    groups = summary_groups(p.read_bytes())
    assert 0x0A not in groups  # no attachments, no AttachmentIndex group or offset to one


def test_copy_keeps_the_input_profile_and_its_groups(tmp_path: Path) -> None:
    out = tmp_path / "out"
    src = SAMPLES / "table1_over.mcap"
    res = invoke("analyse", src, "-o", out, "--format-out", "mcap", "--mcap-copy-input")
    assert res.exit_code == 0, res.output
    p = out / "table1_over.yawq.mcap"
    with src.open("rb") as f, p.open("rb") as g:
        assert make_reader(f).get_header().profile == "ros2"
        header = make_reader(g).get_header()
    assert (header.profile, header.library) == ("ros2", f"yawq {__version__}")
    summary_groups(p.read_bytes())
    csv = invoke("analyse", SAMPLES / "table1_over.csv", "-o", out, "--format-out", "mcap",
                 "-V", SAMPLES / "table1_over.toml")  # fmt: skip
    assert csv.exit_code == 0
    with (out / "table1_over.yawq.mcap").open("rb") as f:
        # a CDR verdict beside a JSON summary: no one profile (ros2's channels are CDR)
        assert make_reader(f).get_header().profile == ""


@pytest.mark.parametrize("name", ["table1_under.mcap", "table1_neutral.mcap", "table1_over.mcap"])
def test_bundled_sample_mcaps_have_summary_offsets_only_for_their_groups(name: str) -> None:
    groups = summary_groups((SAMPLES / name).read_bytes())
    assert {0x03, 0x04, 0x0B, 0x08, 0x0D} <= set(groups)  # schemas ... metadata indexes
    assert 0x0A not in groups  # the samples have no attachments


def test_inspect_of_an_annotated_mcap_maps_no_channel_to_yawq_topics(tmp_path: Path) -> None:
    out = tmp_path / "out"
    src = SAMPLES / "table1_over.mcap"
    assert (
        invoke("analyse", src, "-o", out, "--format-out", "mcap", "--mcap-copy-input").exit_code
        == 0
    )
    res = invoke("inspect", out / "table1_over.yawq.mcap", "--json")
    assert res.exit_code == 0, res.output
    info = json.loads(res.stdout)
    specs = info["suggested_map"]["channels"].values()
    assert specs and not any(s["topic"].startswith("/yawq/") for s in specs)
    plain = json.loads(invoke("inspect", src, "--json").stdout)
    assert info["suggested_map"] == plain["suggested_map"]
    yawq = [t for t in info["topics"] if t["topic"].startswith("/yawq/")]
    assert len(yawq) == 2 and all(t["yawq_output"] and not t["suggested"] for t in yawq)


def chunk_messages(chunks: list[mcap_out.BuiltChunk]) -> list[bytes]:
    """The data of every message of ``chunks``, read by the mcap library's record
    parser (so each record header's length is its record's)."""
    got = []
    for c in chunks:
        raw = zstandard.decompress(c.chunk.data, max_output_size=c.chunk.uncompressed_size)
        at = 0
        while at < len(raw):
            (length,) = struct.unpack_from("<Q", raw, at + 1)
            msg = Message.read(ReadDataStream(io.BytesIO(raw[at + 9 : at + 9 + length])), length)
            got.append(msg.data)
            at += 9 + length
    return got


@pytest.mark.parametrize("start", [0, 3, 70])
def test_undefined_values_are_nan_in_every_chunk_shape(start: int) -> None:
    """NaN and ±inf in a float column (whole chunks, sliced ones, a column without any)
    are written as they are; the record headers' lengths are the records'."""
    rng = np.random.default_rng(start)
    n = 400
    x = rng.standard_normal(n)
    x[::7], x[5], x[11] = np.nan, np.inf, -np.inf
    table = pa.table(
        {
            "time": np.arange(n) / 100.0,
            "state": pa.DictionaryArray.from_arrays(
                pa.array(rng.integers(0, 4, n).astype(np.int8)),
                pa.array(["under", "neutral", "over", "undefined"]),
            ),
            "eps_d": x,
            "eps_n": rng.standard_normal(n),
            "segment": pa.array(np.arange(n) // 10, pa.int32()),
        }
    ).slice(start, 300)
    rows = messages_of(table)
    np.testing.assert_array_equal(column(rows, "eps_d"), single(x[start : start + 300]))
    assert [r["segment"] for r in rows] == list(np.arange(start, start + 300) // 10)
    layout = mcap_out.verdict_layout(table, mcap_out.verdict_fields(table))
    stamps = np.arange(300, dtype=np.uint64) * 10
    built = mcap_out.build_chunk(1, stamps, mcap_out.verdict_bodies(table, layout), 0)
    fields = definition_fields(mcap_out.message_definition(layout))
    assert same_rows([cdr_decode(fields, d) for d in chunk_messages([built])], rows)


def reference_message(table: pa.Table, fields: list[mcap_out.VerdictField], i: int) -> bytes:
    """Row ``i`` packed the straightforward way, field by field with ``struct`` in the
    order of the message definition, each aligned to its size: floats as float32 (null:
    NaN), a null event −1 (the messages' "outside every event"), ``state_code`` from the
    state label (null: undefined), the label as a CDR string."""
    by_key = {f.key: f for f in fields}
    layout = mcap_out.verdict_layout(table, fields)
    out = bytearray(b"\x00\x01\x00\x00")
    for typ, key in definition_fields(mcap_out.message_definition(layout)):
        v = table.column(by_key[key].column)[i].as_py()
        if key == "state":
            v = v if v is not None else "undefined"
        elif key == "state_code":
            v = CODES.get(v, 2) if v is not None else 2
        elif key == "event" and v is None:
            v = -1
        elif typ == "float32" and v is None:
            v = math.nan
        size = 4 if typ == "string" else struct.calcsize(CDR_TYPES[typ])
        out += b"\0" * (-(len(out) - 4) % size)
        if typ == "string":
            out += struct.pack("<I", len(v.encode()) + 1) + v.encode() + b"\0"
        elif typ == "float32":
            with np.errstate(over="ignore"):
                out += np.float32(v).tobytes()  # the nearest float32; beyond: ±inf
        else:
            out += struct.pack("<" + CDR_TYPES[typ], v)
    return bytes(out)


@pytest.mark.parametrize(("n", "step"), [(5, 2), (600, 1), (3000, 8)])
def test_messages_equal_a_struct_pack_of_each_row(n: int, step: int) -> None:
    """The vectorised encoder (one structured array per block, the labels joined by
    Arrow) gives, row by row, the very bytes a field-by-field ``struct.pack`` gives:
    every field, NaN, ±inf, nulls, ±0.0, huge and tiny floats, non-ASCII labels; the
    same messages again from the records of several chunks, each checked by zstd."""
    rng = np.random.default_rng(n)
    special = [0.0, -0.0, 5e-324, -2.2250738585072014e-308, 1.7976931348623157e308,
               -1e300, 1e-7, 123456789012345678.0, 1 / 3, np.nan, np.inf, -np.inf]  # fmt: skip
    x = rng.standard_normal(n) * 10.0 ** rng.integers(-50, 50, n)
    x[: min(n, len(special))] = special[:n]
    labels = ["under", "neutral", "over", "undefined", "über ✓"]
    state = pa.DictionaryArray.from_arrays(
        pa.array(rng.integers(0, len(labels), n).astype(np.int8), mask=rng.random(n) < 0.1),
        pa.array(labels),
    )
    q_s = rng.choice([-1.0, 0.0, 1.0, np.nan], n)
    table = pa.table(
        {
            "time": np.arange(n) * 0.001,
            "state": state,
            "q_s": pa.array(q_s, mask=np.isnan(q_s)),
            "q": rng.permutation(x),
            "eps_d": x,
            "eps_n": -x[::-1],
            "q_reliable": rng.random(n) < 0.5,
            "confidence": rng.choice([1.0, 0.75, np.nan], n),
            "bridged": rng.random(n) < 0.3,
            "segment": pa.array(np.arange(n, dtype=np.int32) // step),
            "event": pa.array(rng.integers(-1, 3, n).astype(np.int32), mask=rng.random(n) < 0.1),
        }
    )
    fields = mcap_out.verdict_fields(table)
    assert fields == list(mcap_out.VERDICT_FIELDS)  # every field
    layout = mcap_out.verdict_layout(table, fields)
    bodies = mcap_out.verdict_bodies(table, layout)
    assert bodies.tail is not None
    got = [f.tobytes() + t for f, t in zip(bodies.fixed, bodies.tail.to_pylist(), strict=True)]
    assert got == [reference_message(table, fields, i) for i in range(n)]
    # the same messages from the chunk records, split over several chunks
    stamps = np.arange(n, dtype=np.uint64)
    chunks = mcap_out.build_chunks(1, stamps, bodies, 0, 256)
    assert [c.messages for c in chunks] == [min(256, n - lo) for lo in range(0, n, 256)]
    for c in chunks:
        # integrity: zstd's content checksum of the records, not the Chunk's CRC-32
        assert c.chunk.uncompressed_crc == 0
        assert zstandard.get_frame_parameters(c.chunk.data).has_checksum
        spoilt = bytearray(c.chunk.data)
        spoilt[-1] ^= 0xFF
        with pytest.raises(zstandard.ZstdError):
            zstandard.decompress(bytes(spoilt), max_output_size=c.chunk.uncompressed_size)
    assert chunk_messages(chunks) == got


def test_the_file_is_the_same_byte_for_byte(
    csv_run, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Equal input, equal file: built by several threads (chunks of several blocks) or
    by one."""
    log, car = csv_run
    monkeypatch.setattr(mcap_out.writer, "MESSAGES_PER_CHUNK", 97)
    files = []
    for threads in (3, 1):
        monkeypatch.setattr(mcap_out.writer, "THREADS", threads)
        out = tmp_path / f"out{threads}"
        assert invoke("analyse", log, "-V", car, "-o", out, "--format-out", "mcap").exit_code == 0
        files.append((out / "run.yawq.mcap").read_bytes())
    assert files[0] == files[1]
    assert len(read_back(tmp_path / "out1" / "run.yawq.mcap")["summary"].chunk_indexes) > 3
