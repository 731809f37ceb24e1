"""Hostile inputs to the log readers and to ``--mcap-copy-input``, through the real CLI.

* ``--mcap-copy-input`` on legal MCAP files whose summary does not repeat the
  Channel or Schema records, or whose ids reach the top of the 16-bit range: the
  output, read back, holds every input topic with its message count and schema,
  and the verdict channel holds exactly the verdicts.
* MDF4: a master channel that jumps back, a channel unit that overrides its
  conversion's unit, a cycle count larger than the records stored.
* MCAP read under a memory limit (a child process with ``RLIMIT_AS``): out of
  memory is an error of its own, never "damaged", never a partial analysis.
* A truncated MCAP followed by zero bytes (a reserved opcode): read to the
  truncation point, quickly.
* A large file of zero bytes named ``.csv`` (sparse, under a memory limit):
  refused as binary data from its first bytes.

The contract for input that cannot be used is the one of ``tests/test_bad_inputs.py``:
exactly one line ``yawq: error: <file>: <problem>``, exit code 2, no traceback,
no output, the input unchanged.
"""

from __future__ import annotations

import hashlib
import json
import struct
import time
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import Writer

from yawq.channels import DEG
from yawq.errors import InputError
from yawq.io.mapping import parse_channel_map
from yawq.io.readers import read_log
from yawq.outputs import mcap_out
from yawq.samples.mdfwrite import MDF_MAP, MdfGroup, map_toml, mdf_groups, write_mdf

from .conftest import SAMPLES, invoke, sim, vehicle_toml
from .message_topics import copy_messages

MCAP_SAMPLE = SAMPLES / "table1_over.mcap"  # carries its vehicle and map as metadata
V, S1K = sim("under", rate=1000.0, duration=3.0)  # the MDF sample logger's groups from it


def sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def one_error(res: Any, path: Path, problem: str) -> None:
    """The contract for unusable input: one ``yawq: error: <file>: ...`` line, exit 2."""
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and "internal error" not in res.stderr, res.stderr
    lines = res.stderr.splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith(f"yawq: error: {path}: "), res.stderr
    assert problem in lines[0], res.stderr
    assert res.stdout == ""


# ------------------------------------------------------- --mcap-copy-input and ids


class _Ids(OrderedDict[int, Any]):
    """The id table of mcap's ``Writer`` (which takes ``len(table) + 1`` as the next
    id), shifted so that the ids handed out start at ``first``."""

    def __init__(self, first: int) -> None:
        super().__init__()
        self.shift = first - 1

    def __len__(self) -> int:
        return super().__len__() + self.shift


def rewrite_mcap(
    src: Path, dst: Path, *, first_channel: int = 1, first_schema: int = 1, **opts: bool
) -> Path:
    """``src`` rewritten by mcap's own Writer with its options ``opts`` (e.g.
    ``repeat_channels=False``), small chunks, channel and schema ids from the given
    first ones on."""
    with src.open("rb") as f, dst.open("wb") as out:
        r = make_reader(f)
        w = Writer(out, chunk_size=4096, **opts)
        w._Writer__channels = _Ids(first_channel)  # type: ignore[attr-defined]
        w._Writer__schemas = _Ids(first_schema)  # type: ignore[attr-defined]
        w.start()
        copy_messages(r, w)
        for meta in r.iter_metadata():
            w.add_metadata(meta.name, meta.metadata)
        w.finish()
    return dst


def topics_linearly(p: Path) -> dict[str, tuple[int, tuple[str, str, bytes] | None]]:
    """Messages per topic and the schema (name, encoding, data) of each, read record by
    record (as a streaming reader does: ids resolved by the definitions met so far).
    Every channel and schema id must be defined once, or the same each time."""
    channels: dict[int, Any] = {}
    schemas: dict[int, Any] = {}
    out: dict[str, tuple[int, tuple[str, str, bytes] | None]] = {}
    with p.open("rb") as f:
        reader = NonSeekingReader(f, validate_crcs=True)
        for schema, channel, _m in reader.iter_messages():
            assert channels.setdefault(channel.id, channel) == channel, "channel id reused"
            if schema is not None:
                assert schemas.setdefault(schema.id, schema) == schema, "schema id reused"
            n, _ = out.get(channel.topic, (0, None))
            kind = None if schema is None else (schema.name, schema.encoding, schema.data)
            out[channel.topic] = (n + 1, kind)
    return out


def topics_indexed(p: Path) -> dict[str, tuple[int, tuple[str, str, bytes] | None]]:
    """The same through the summary (a seeking reader: its channels and schemas)."""
    out: dict[str, tuple[int, tuple[str, str, bytes] | None]] = {}
    with p.open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None
        for schema, channel, _m in reader.iter_messages(log_time_order=False):
            n, _ = out.get(channel.topic, (0, None))
            kind = None if schema is None else (schema.name, schema.encoding, schema.data)
            out[channel.topic] = (n + 1, kind)
        counts = summary.statistics.channel_message_counts
        for c in summary.channels.values():
            assert counts.get(c.id, 0) == out.get(c.topic, (0, None))[0], c.topic
    return out


def check_copy(src: Path, tmp_path: Path) -> None:
    """``--mcap-copy-input`` of ``src``: exit 0, the input unchanged, and the output
    holds every input topic (count and schema), the verdicts and the summary only."""
    before = sha(src)
    out = tmp_path / "out"
    res = invoke("analyse", src, "-o", out, "--format-out", "mcap", "--mcap-copy-input", "-q")
    assert res.exit_code == 0, res.output
    assert sha(src) == before
    samples = json.loads((out / f"{src.stem}.summary.json").read_text())["samples"]
    p = out / f"{src.stem}.yawq.mcap"
    want = topics_linearly(src)
    for got in (topics_linearly(p), topics_indexed(p)):
        assert {t: got[t] for t in want} == want
        assert set(got) == set(want) | {mcap_out.VERDICT_TOPIC, mcap_out.SUMMARY_TOPIC}
        n, schema = got[mcap_out.VERDICT_TOPIC]
        assert n == samples and schema is not None and schema[0] == mcap_out.VERDICT_SCHEMA_NAME
        n, schema = got[mcap_out.SUMMARY_TOPIC]
        assert n == 1 and schema is not None and schema[0] == mcap_out.SUMMARY_SCHEMA_NAME


@pytest.mark.parametrize(
    "opts",
    [
        pytest.param({"repeat_channels": False}, id="no-channels-in-summary"),
        pytest.param({"repeat_channels": False, "repeat_schemas": False}, id="neither"),
        pytest.param({"repeat_schemas": False}, id="no-schemas-in-summary"),
    ],
)
def test_copy_input_takes_ids_from_the_chunks_too(opts: dict[str, bool], tmp_path: Path) -> None:
    """Channel and schema records only in the chunks (legal): the verdict channel and
    schema must not take an id the copied input uses."""
    src = rewrite_mcap(MCAP_SAMPLE, tmp_path / "run.mcap", **opts)
    check_copy(src, tmp_path)


@pytest.mark.parametrize("repeat", [True, False], ids=["summary", "chunks-only"])
def test_copy_input_whose_ids_reach_65535_gets_free_ids(repeat: bool, tmp_path: Path) -> None:
    """The input's channel ids end at 65535 and its schema ids too: the yawq channels
    and schemas take free ids below (no ``ushort format requires`` error)."""
    src = rewrite_mcap(
        MCAP_SAMPLE,
        tmp_path / "run.mcap",
        first_channel=65531,
        first_schema=65531,
        repeat_channels=repeat,
        repeat_schemas=repeat,
    )
    with src.open("rb") as f:
        ids = sorted(c.id for _s, c, _m in NonSeekingReader(f).iter_messages())
    assert ids[-1] == 65535
    check_copy(src, tmp_path)


def test_copy_input_ids_with_none_free_is_one_error_line() -> None:
    """Every id taken: a clear message (the picker; a file with 65,536 channels is
    not built here)."""
    with pytest.raises(InputError, match="no channel id is free"):
        mcap_out.free_ids(set(range(65536)), 2, 0, "channel")
    assert mcap_out.free_ids({1, 2, 65535}, 2, 1, "schema") == [3, 4]
    assert mcap_out.free_ids({1, 65534, 65535}, 2, 1, "schema") == [2, 3]
    assert mcap_out.free_ids(set(), 2, 0, "channel") == [1, 2]


# ------------------------------------------------------------------------- MDF4


def mdf_log(d: Path, groups: list[MdfGroup] | None = None, name: str = "run.mf4") -> Path:
    """The sample logger's two groups (0 Chassis 50 Hz, 1 INS 200 Hz), its vehicle and
    map in the sidecar ``<stem>.toml``."""
    (d / name).with_suffix(".toml").write_text(vehicle_toml(V) + "\n" + map_toml(MDF_MAP))
    return write_mdf(d / name, mdf_groups(S1K) if groups is None else groups)


def shifted(group: MdfGroup, at_s: float, by_s: float) -> MdfGroup:
    """``group`` with its master moved by ``by_s`` from ``at_s`` on."""
    t = np.array(group.time_s, dtype=np.float64)
    t[np.searchsorted(t, at_s) :] += by_s
    return MdfGroup(group.name, group.comment, t, group.channels)


def set_cycles(p: Path, group: int, cycles: Callable[[int], int]) -> int:
    """Patch the cycle count of channel group ``group`` (the ``group``-th CGBLOCK) in
    place; returns the count it had."""
    data = bytearray(p.read_bytes())
    at = -1
    for _ in range(group + 1):
        at = data.index(b"##CG", at + 1)
    (links,) = struct.unpack_from("<Q", data, at + 16)  # block id, reserved, length, links
    where = at + 24 + 8 * links + 8  # after the links: record id (u64), cycle count (u64)
    (n,) = struct.unpack_from("<Q", data, where)
    struct.pack_into("<Q", data, where, cycles(n))
    p.write_bytes(bytes(data))
    return int(n)


def test_mdf_master_that_jumps_back_is_one_error_line(tmp_path: Path) -> None:
    """The INS group's clock jumps back 1 s at 2 s: refused like backward stamps in a
    table (not sorted with a third of the group dropped as repeats)."""
    groups = mdf_groups(S1K)
    groups[1] = shifted(groups[1], 2.0, -1.0)
    log = mdf_log(tmp_path, groups)
    before = sha(log)
    out = tmp_path / "out"
    res = invoke("analyse", log, "-o", out)
    one_error(res, log, "channel group 1 (INS): time stamps go backward: 1 backward step(s), ")
    assert "first at record 401 (t = 1 s, after 1.995 s); rejected (use --sort-time" in res.stderr
    assert sha(log) == before and not out.exists()


def test_mdf_master_one_record_back_and_sort_time(tmp_path: Path) -> None:
    """The Chassis group steps back one period at 1 s: the same error; with
    ``--sort-time`` the log is read, sorted, and the summary says so."""
    groups = mdf_groups(S1K)
    groups[0] = shifted(groups[0], 1.0, -0.03)
    log = mdf_log(tmp_path, groups)
    res = invoke("analyse", log, "--no-write")
    one_error(res, log, "channel group 0 (Chassis): time stamps go backward: 1 backward step(s)")
    res = invoke("analyse", log, "--no-write", "--sort-time", "--json")
    assert res.exit_code == 0, res.output
    warnings = json.loads(res.stdout)["warnings"]
    assert any("'steer': messages out of time order were sorted" in w for w in warnings)


def _unit_log(d: Path, unit: str, conversion: dict[str, Any], raw: np.ndarray) -> Path:
    """One group, canonical channel names in SI; ``steer`` stored as ``raw`` with the
    channel unit ``unit`` and the conversion ``conversion`` (its own ``unit``)."""
    from asammdf import MDF, Signal

    t = S1K.time[::5]
    mdf = MDF(version="4.10")
    sigs = [
        Signal(S1K.get(c)[::5], t, name=c, unit=u)
        for c, u in (("u", "m/s"), ("v", "m/s"), ("yaw_rate", "rad/s"), ("fy_front", "N"),
                     ("fy_rear", "N"))
    ]  # fmt: skip
    sigs.append(Signal(raw, t, name="steer", unit=unit, conversion=conversion))
    mdf.append(sigs)
    mdf.save(d / "units.mf4", overwrite=True)
    mdf.close()
    return d / "units.mf4"


STEER_MAP = parse_channel_map({"steer": "steer"}, None, "test map")


@pytest.mark.parametrize(
    ("unit", "conversion", "scale", "expect"),
    [
        pytest.param("deg", {"a": 1.0, "b": 0.0, "unit": "rad"}, 1.0, "deg", id="deg-over-rad"),
        pytest.param("deg", {"a": 0.01, "b": 0.0, "unit": "rad"}, 0.01, "deg", id="counts"),
        pytest.param("", {"a": 1.0, "b": 0.0, "unit": "deg"}, 1.0, "deg", id="only-conversion"),
    ],
)
def test_mdf_channel_unit_overrides_the_conversion_unit(
    unit: str, conversion: dict[str, Any], scale: float, expect: str, tmp_path: Path
) -> None:
    """ASAM MDF4: the channel's own unit (cn_md_unit) overrides its conversion's
    (cc_md_unit), which applies only when the channel has none."""
    steer_deg = S1K.get("steer")[::5] / DEG
    log = _unit_log(tmp_path, unit, conversion, steer_deg / scale)
    sig = read_log(str(log), channel_map=STEER_MAP).signals
    assert sig.provenance["channels"]["steer"]["unit"] == expect
    assert np.allclose(sig.get("steer"), steer_deg * DEG, rtol=1e-12, atol=0)
    res = invoke("inspect", log, "--json")
    assert res.exit_code == 0, res.output
    (group,) = json.loads(res.stdout)["groups"]
    assert {c["name"]: c["unit"] for c in group["channels"]}["steer"] == expect


@pytest.mark.parametrize(
    ("group", "cycles", "declared", "stored"),
    [
        pytest.param(1, lambda n: 2 * n, 1202, 601, id="twice"),
        pytest.param(0, lambda n: n + 1, 152, 151, id="one-more"),
    ],
)
def test_mdf_cycle_count_beyond_the_records_stored_is_one_error_line(
    group: int, cycles: Callable[[int], int], declared: int, stored: int, tmp_path: Path
) -> None:
    """A group declares more records than its data blocks hold: an error (not zeros
    padded and dropped as repeats with "out of time order" warnings)."""
    log = mdf_log(tmp_path)
    assert set_cycles(log, group, cycles) == stored
    before = sha(log)
    label = ["0 (Chassis)", "1 (INS)"][group]
    problem = (
        f"not a readable MDF file: channel group {label} declares {declared} records but "
        f"its data blocks hold {stored}; damaged or truncated?"
    )
    one_error(invoke("analyse", log, "-o", tmp_path / "out"), log, problem)
    one_error(invoke("inspect", log), log, problem)
    assert sha(log) == before and not (tmp_path / "out").exists()


# -------------------------------------------------------------- out of memory

#: a child process: one warm-up analysis (imports, allocator arenas), then the address
#: space is limited to what it uses plus a margin, and the log is analysed or inspected
LIMITED = """
import json, os, resource, sys
from typer.testing import CliRunner
from yawq.cli import app
warm, margin, args = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
runner = CliRunner()
assert runner.invoke(app, ["analyse", warm, "--no-write", "-q"]).exit_code == 0
with open("/proc/self/status") as f:
    vm = next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmSize:"))
resource.setrlimit(resource.RLIMIT_AS, (vm + (margin << 20), vm + (margin << 20)))
res = runner.invoke(app, args)
print(json.dumps({"code": res.exit_code, "stderr": res.stderr, "stdout": res.stdout}))
"""


def limited(warm: Path, margin_mb: int, *args: str | Path, **env: str) -> dict[str, Any]:
    """``yawq *args`` in a child process whose address space is limited (see LIMITED)."""
    import os
    import subprocess
    import sys

    cmd = [sys.executable, "-c", LIMITED, str(warm), str(margin_mb), *map(str, args)]
    environ = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", **env}
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=environ)
    assert done.returncode == 0, done.stderr
    out: dict[str, Any] = json.loads(done.stdout.splitlines()[-1])
    return out


def mcap_with_blob(src: Path, dst: Path, blob_mb: int) -> Path:
    """``src`` in small chunks with one message of ``blob_mb`` MB (spaces: a few KB
    compressed) half-way, on a topic of its own: a valid log whose reading needs that
    much memory at once, for the chunk holding it and the mapped messages beside it."""
    with src.open("rb") as f, dst.open("wb") as out:
        r = make_reader(f)
        summary = r.get_summary()
        assert summary is not None
        w = Writer(out, chunk_size=4096)
        w.start()
        sids = {
            s.id: w.register_schema(s.name, s.encoding, s.data) for s in summary.schemas.values()
        }
        cids = {
            c.id: w.register_channel(c.topic, c.message_encoding, sids[c.schema_id])
            for c in summary.channels.values()
        }
        blob = w.register_channel(
            "/camera/raw", "json", w.register_schema("test/Blob", "jsonschema", b"{}")
        )
        msgs = list(r.iter_messages(log_time_order=True))
        half = msgs[len(msgs) // 2][2].log_time
        for _, ch, m in msgs:
            if half is not None and m.log_time >= half:
                w.add_message(blob, half, b" " * (blob_mb << 20), half, 0)
                half = None
            w.add_message(cids[ch.id], m.log_time, m.data, m.publish_time, m.sequence)
        for meta in r.iter_metadata():
            w.add_metadata(meta.name, meta.metadata)
        w.finish()
    return dst


@pytest.fixture(scope="module")
def blob_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return mcap_with_blob(MCAP_SAMPLE, tmp_path_factory.mktemp("blob") / "run.mcap", 64)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("command", "decoder"),
    [
        pytest.param("analyse", "auto", id="analyse"),
        pytest.param("analyse", "library", id="analyse-library-decoder"),
        pytest.param("inspect", "auto", id="inspect"),
    ],
)
def test_mcap_out_of_memory_is_not_damage(
    command: str, decoder: str, blob_log: Path, tmp_path: Path
) -> None:
    """A valid MCAP read with 24 MB to spare, one chunk of it needing 64 MB: exit 2, one
    line "out of memory" naming the file; not "damaged record at byte ..." and half of
    the log analysed (which a gate then passes)."""
    before = sha(blob_log)
    out = tmp_path / "out"
    extra = ["-o", str(out)] if command == "analyse" else []
    res = limited(MCAP_SAMPLE, 24, command, blob_log, *extra, YAWQ_DECODER=decoder)
    assert res["code"] == 2, res
    lines = res["stderr"].splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"yawq: error: {blob_log}: out of memory"), res
    assert "damaged" not in res["stderr"] and "internal error" not in res["stderr"]
    assert res["stdout"] == "" and not out.exists()
    assert sha(blob_log) == before


def _raise_memory(*args: Any, **kw: Any) -> Any:
    raise MemoryError


def _raise_arrow_memory(*args: Any, **kw: Any) -> Any:
    import pyarrow as pa

    raise pa.ArrowMemoryError("malloc of size 1073741824 failed")


#: (sample log, what runs out of memory, decoder): every reader's paths that take
#: failures for damage or fall back to another path
OOM_CASES = [
    ("table1_over.mcap", "yawq.io.bulk.mcap_index.decompress_records", _raise_memory, "auto"),
    ("table1_over.mcap", "yawq.io.formats.mcap.log.chunk_records", _raise_memory, "library"),
    (
        "table1_over.mcap",
        "yawq.io.formats.mcap.scan.SeekingReader.get_summary",
        _raise_memory,
        "auto",
    ),
    ("table1_over.csv", "pyarrow.csv.read_csv", _raise_memory, "auto"),
    ("table1_over.parquet", "pyarrow.parquet.ParquetFile.read", _raise_arrow_memory, "auto"),
    ("table1_under_mdf.mf4", "asammdf.MDF.select", _raise_memory, "auto"),
    ("table1_under_mdf.mf4", "asammdf.MDF.__init__", _raise_memory, "auto"),
    ("table1_under_ros1.bag", "rosbags.highlevel.AnyReader.open", _raise_memory, "auto"),
    ("table1_under_ros1.bag", "yawq.io.formats.rosbag.bag.decode", _raise_memory, "auto"),
    ("table1_under_ros2", "rosbags.highlevel.AnyReader.open", _raise_memory, "auto"),
    ("table1_under_ros2", "yawq.io.formats.rosbag.ros2_direct.decode", _raise_memory, "auto"),
]


@pytest.mark.parametrize(
    ("name", "target", "fail", "decoder"),
    [pytest.param(*c, id=f"{c[0]}:{'.'.join(c[1].split('.')[-2:])}:{c[3]}") for c in OOM_CASES],
)
def test_out_of_memory_in_any_reader_is_one_error_line(
    name: str,
    target: str,
    fail: Any,
    decoder: str,
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
) -> None:
    """MemoryError where a reader reads: "out of memory", never "damaged", never read
    by another path, never an internal error."""
    log = SAMPLES / name
    monkeypatch.setenv("YAWQ_DECODER", decoder)
    monkeypatch.setattr(target, fail)
    out = tmp_path / "out"
    res = invoke("analyse", log, "-o", out)
    one_error(res, log, "out of memory")
    assert "damaged" not in res.stderr and not out.exists()


def cut_mcap(src: Path, dst: Path, extra: bytes = b"") -> Path:
    """``src`` cut where its summary starts (a recording that stopped), then ``extra``."""
    data = src.read_bytes()
    (summary_start,) = struct.unpack("<Q", data[-28:-20])  # the footer's first field
    dst.write_bytes(data[:summary_start] + extra)
    return dst


def test_out_of_memory_in_the_linear_scan_is_one_error_line(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """A truncated MCAP is scanned record by record: out of memory there is not "damaged
    record at byte ..., read N samples from the complete part"."""
    log = cut_mcap(MCAP_SAMPLE, tmp_path / "cut.mcap")
    assert invoke("analyse", log, "--no-write", "-q").exit_code == 0  # a recovered truncation
    monkeypatch.setattr("yawq.io.formats.mcap.scan.get_chunk_data_stream", _raise_memory)
    res = invoke("analyse", log, "-o", tmp_path / "out")
    one_error(res, log, "out of memory")
    assert "damaged" not in res.stderr and not (tmp_path / "out").exists()


# ---------------------------------------------------- zero bytes after a truncation

ZEROS_MB = 50


def analysed(log: Path, *args: str) -> tuple[Any, float]:
    t0 = time.perf_counter()
    res = invoke("analyse", log, "--no-write", "--json", *args)
    return res, time.perf_counter() - t0


@pytest.mark.parametrize("decoder", ["auto", "library"])
def test_truncated_mcap_followed_by_zeros_reads_to_the_truncation(
    decoder: str, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """A recording cut before its summary, then 50 MB of zero bytes (a preallocated
    file): opcode 0 is reserved, so the scan stops there; the result is the cut file's,
    with a warning saying where the zeros start, in well under the 24 s it took."""
    monkeypatch.setenv("YAWQ_DECODER", decoder)
    cut = cut_mcap(MCAP_SAMPLE, tmp_path / "cut.mcap")
    zeros = cut_mcap(MCAP_SAMPLE, tmp_path / "zeros.mcap", bytes(ZEROS_MB << 20))
    plain, _ = analysed(cut)
    res, took = analysed(zeros)
    assert plain.exit_code == res.exit_code == 0, res.output
    a, b = json.loads(plain.stdout), json.loads(res.stdout)
    assert (a["samples"], a["totals_s"]) == (b["samples"], b["totals_s"])
    size = cut.stat().st_size
    assert b["warnings"][0].startswith(
        f"file is truncated (no footer); zero bytes from byte {size} on, where a record "
        "should start: read up to there; read "
    ), b["warnings"]
    assert took < 10, took  # a hang guard: 0.5 s per MB before
    t0 = time.perf_counter()
    inv = invoke("inspect", zeros, "--json")
    assert inv.exit_code == 0 and time.perf_counter() - t0 < 10
    assert f"zero bytes from byte {size} on" in json.loads(inv.stdout)["warnings"][0]


def test_a_chunk_of_zero_bytes_after_a_truncation_is_damage_not_a_slow_walk(
    tmp_path: Path,
) -> None:
    """The recording stopped after writing a chunk's header: its 20 MB of records are
    zero bytes (stored uncompressed, no CRC). The chunk is damaged where its records give
    way to zeros; what precedes it is read, quickly."""
    from mcap.data_stream import RecordBuilder
    from mcap.records import Chunk

    b = RecordBuilder()
    Chunk(
        compression="",
        data=bytes(20 << 20),
        message_start_time=0,
        message_end_time=0,
        uncompressed_crc=0,
        uncompressed_size=20 << 20,
    ).write(b)
    cut = cut_mcap(MCAP_SAMPLE, tmp_path / "cut.mcap")
    log = cut_mcap(MCAP_SAMPLE, tmp_path / "run.mcap", b.end())
    plain, _ = analysed(cut)
    res, took = analysed(log)
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["samples"] == json.loads(plain.stdout)["samples"]
    (warning,) = json.loads(res.stdout)["warnings"]
    assert warning.startswith(
        f"damaged record at byte {cut.stat().st_size} (zero bytes from byte 0 of the "
        "chunk's records on); read "
    ), warning
    assert took < 10, took


# ------------------------------------------------------- a large file of zero bytes

GIB = 1 << 30
#: the address-space limit of the child: a third of the zero file's size over what the
#: program needs (about 330 MB with numpy and pyarrow loaded)
LIMIT = 600 << 20


def _limit_memory() -> None:
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (LIMIT, LIMIT))


def yawq_limited(args: list[str], stdin: Path | None = None) -> Any:
    """``python -m yawq *args`` under :data:`LIMIT` (stdin from a file, if given)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    with (stdin or Path(os.devnull)).open("rb") as fin:
        return subprocess.run(
            [sys.executable, "-m", "yawq", *args],
            stdin=fin,
            capture_output=True,
            text=True,
            timeout=120,
            env=env,
            preexec_fn=_limit_memory,
        )


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "problem"),
    [
        pytest.param("zeros.csv", "not a CSV file (binary data)", id="csv"),
        pytest.param("-", "not a CSV file (binary data)", id="csv-stdin"),
        pytest.param("zeros.parquet", "not a readable Parquet file", id="parquet"),
        pytest.param("zeros.mcap", "not an MCAP file", id="mcap"),
        pytest.param("zeros.mf4", "not an MDF file", id="mdf"),
        pytest.param("zeros.bag", "not a ROS 1 bag", id="bag"),
    ],
)
def test_a_1_gb_file_of_zeros_is_refused_from_its_first_bytes(
    name: str, problem: str, tmp_path: Path
) -> None:
    """1 GB of zero bytes (a sparse file: no disk used) under a 600 MB address-space
    limit: one error line, exit 2, from the first bytes (1.1 GB RSS and 4 s before for a
    CSV, which was read whole first)."""
    zeros = tmp_path / ("zeros.csv" if name == "-" else name)
    with zeros.open("wb") as f:
        f.truncate(GIB)
    (tmp_path / "car.toml").write_text(vehicle_toml(V))
    args = ["analyse", name if name == "-" else str(zeros), "-V", str(tmp_path / "car.toml")]
    args += ["--format", "csv"] if name == "-" else []
    t0 = time.perf_counter()
    done = yawq_limited([*args, "-o", str(tmp_path / "out")], zeros if name == "-" else None)
    assert time.perf_counter() - t0 < 30
    assert done.returncode == 2, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        f"yawq: error: {name if name == '-' else zeros}: "
    )
    assert problem in lines[0] and "memory" not in lines[0], done.stderr
    assert done.stdout == "" and not (tmp_path / "out").exists()
    assert zeros.stat().st_size == GIB
