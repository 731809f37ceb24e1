"""Hostile file names on every log format but CSV (``tests/test_hostile_gates.py``
covers ``caf\\xe9.csv``), and the ``YAWQ_DECODER`` choices that cannot read a log.

Each class has its exact reproduction and a variant:

* a Parquet, MCAP, ROS 1 bag, ROS 2 bag (folder with sqlite3 or mcap storage, bare
  ``.db3``) or MDF4 log whose name holds a byte that is not UTF-8 (Latin-1
  ``caf\\xe9``) gave ``internal error (UnicodeEncodeError)`` or "cannot open ROS 2
  bag": ``yawq analyse`` and ``yawq inspect`` read it, print the name escaped,
  write the outputs under the file system's bytes and keep the real name in the
  JSON (its escape ``\\udce9``); variant: a newline byte too, and for ROS 2 bags
  ``#``, ``?`` and ``%``, which SQLite URIs read as syntax;
* ``--format-out mcap`` of such a log: the ``source`` metadata failed to encode;
  it is written escaped (``caf\\udce9``), as the annotated Parquet's metadata;
  variant: ``copied_input`` with ``--mcap-copy-input``;
* ``YAWQ_DECODER=bulk`` (never fall back to the library decoders; for tests and
  benchmarks) on a truncated MCAP gave an internal error: a one-line error naming
  the file and the default decoder, exit 2; variants: a format bulk cannot decode
  (JSON MCAP) under a non-UTF-8 name, and an unknown ``YAWQ_DECODER``.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
from pathlib import Path
from typing import Any

import pytest

from yawq.outputs.annotated import summary_matches
from yawq.samples import message_topics, write_message_sample
from yawq.samples.msgwrite import write_message_log

from .conftest import SAMPLES, invoke_clean, sim

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX file names")

V_UNDER, S_UNDER = sim("under")  # 1 kHz, as the message samples are cut from

LATIN = b"caf\xe9"
NEWLINE = b"caf\xe9\nrun"


def _ros2_mcap(dst: Path) -> None:
    write_message_sample(S_UNDER, V_UNDER, dst, "ros2bag-mcap")


#: format → (how to make the log at a path, its vehicle/map file, the suffix of its name)
FORMATS: dict[str, tuple[Any, str, str]] = {
    "parquet": (SAMPLES / "table1_under.parquet", "table1_under.toml", ".parquet"),
    "mcap": (SAMPLES / "table1_under.mcap", "table1_under.toml", ".mcap"),
    "ros1bag": (SAMPLES / "table1_under_ros1.bag", "table1_under_ros1.toml", ".bag"),
    "ros2bag-sqlite3": (SAMPLES / "table1_under_ros2", "table1_under_ros1.toml", "_ros2"),
    "ros2bag-mcap": (_ros2_mcap, "table1_under_ros1.toml", "_ros2"),
    "db3": (SAMPLES / "table1_under_ros2" / "table1_under_ros2.db3", "table1_under_ros1.toml",
            ".db3"),
    "mdf4": (SAMPLES / "table1_under_mdf.mf4", "table1_under_mdf.toml", ".mf4"),
}  # fmt: skip


def escaped(name: bytes) -> str:
    """How yawq prints a name: the undecodable byte as ``\\xe9``, a newline as ``\\n``."""
    return name.decode("latin-1").replace("\xe9", "\\xe9").replace("\n", "\\n")


def make_log(d: Path, fmt: str, stem: bytes) -> tuple[Path, Path]:
    """The log of ``fmt`` named ``stem`` + its suffix in ``d`` (skipped where the file
    system refuses such a name), and its vehicle/map file."""
    source, toml, suffix = FORMATS[fmt]
    dst = d / os.fsdecode(stem + suffix.encode())
    try:
        if callable(source):
            source(dst)
        elif source.is_dir():
            shutil.copytree(source, dst)
        else:
            shutil.copy(source, dst)
    except OSError as exc:  # e.g. a file system that takes UTF-8 names only
        pytest.skip(f"the file system refuses the name: {exc}")
    return dst, SAMPLES / toml


def digest(p: Path) -> str:
    """A hash of a file or of a folder's files: the input is left untouched."""
    files = sorted(p.rglob("*")) if p.is_dir() else [p]
    return hashlib.sha256(b"".join(f.read_bytes() for f in files if f.is_file())).hexdigest()


def listed(folder: Path) -> set[bytes]:
    return set(os.listdir(os.fsencode(folder)))


def mcap_metadata(path: Path) -> dict[str, str]:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        records = {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
    return records["yawq.output"]


# ------------------------------------------------------------- reading the logs


@pytest.mark.parametrize("fmt", list(FORMATS))
def test_a_latin_1_byte_in_the_name_of_each_format(tmp_path: Path, fmt: str) -> None:
    """Exact reproduction: b'caf\\xe9.parquet' (and a ROS 2 bag so named) gave an internal
    error (UnicodeEncodeError) or 'cannot open ROS 2 bag'; every format now reads, writes
    its outputs under the name's bytes and reports it escaped, the JSON keeping the name;
    the annotated MCAP's ``source`` is written escaped."""
    log, car = make_log(tmp_path, fmt, LATIN)
    before = digest(log)
    out = tmp_path / "out"
    res = invoke_clean("analyse", log, "-V", car, "-o", out, "--format-out", "parquet",
              "--format-out", "mcap")  # fmt: skip
    assert res.exit_code == 0, res.output
    stem = LATIN + (b"_ros2" if FORMATS[fmt][2] == "_ros2" else b"")
    shown = escaped(stem)
    want = {stem + s for s in (b".summary.json", b".summary.md", b".yawq.parquet", b".yawq.mcap")}
    assert listed(out) == want
    assert f"yawq: wrote {out}/{shown}.summary.json" in res.stderr
    assert f"# yawq summary: {tmp_path}/{escaped(LATIN)}" in res.stdout
    name = os.fsdecode(stem)
    text = (out / f"{name}.summary.json").read_bytes().decode("utf-8")  # valid UTF-8
    assert "caf\\udce9" in text
    assert os.fsencode(json.loads(text)["file"]) == os.fsencode(str(log))
    assert summary_matches(out / f"{name}.yawq.parquet", out / f"{name}.summary.json")
    meta = mcap_metadata(out / f"{name}.yawq.mcap")
    assert meta["source"] == str(log).encode("utf-8", "backslashreplace").decode()
    assert "caf\\udce9" in meta["source"]
    assert digest(log) == before

    res = invoke_clean("inspect", log)
    assert res.exit_code == 0, res.output
    assert res.stdout.startswith(f"{tmp_path}/{escaped(LATIN)}")
    assert "[channels]" in res.stdout
    res = invoke_clean("inspect", log, "--json")
    assert res.exit_code == 0, res.output
    assert os.fsencode(json.loads(res.stdout)["file"]) == os.fsencode(str(log))


@pytest.mark.parametrize("fmt", list(FORMATS))
def test_a_newline_byte_too(tmp_path: Path, fmt: str) -> None:
    """Variant: b'caf\\xe9\\nrun': still one escaped line per message, the JSON lines of
    --json valid UTF-8 and carrying the name."""
    log, car = make_log(tmp_path, fmt, NEWLINE)
    res = invoke_clean("analyse", log, "-V", car, "--json", "--no-write")
    assert res.exit_code == 0, res.output
    lines = res.stdout.splitlines()
    assert len(lines) == 1 and "\\udce9\\n" in lines[0]
    assert os.fsencode(json.loads(lines[0])["file"]) == os.fsencode(str(log))
    res = invoke_clean("inspect", log)
    assert res.exit_code == 0, res.output
    assert res.stdout.splitlines()[0].startswith(f"{tmp_path}/{escaped(NEWLINE)}")


@pytest.mark.parametrize("fmt", ["ros2bag-sqlite3", "db3"])
@pytest.mark.parametrize("stem", [b"run#1", b"run?1", b"run%41", b"caf\xe9#?%41"])
def test_sqlite_uri_syntax_in_a_ros_2_bag_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fmt: str, stem: bytes
) -> None:
    """Variant: '#', '?' and '%' end or escape the path of the SQLite URI that rosbags
    opens a .db3 with ('unable to open database file'); read as any other name, by
    yawq's own fast path and by the library decoder alike."""
    log, car = make_log(tmp_path, fmt, stem)
    for decoder in ("auto", "library"):
        monkeypatch.setenv("YAWQ_DECODER", decoder)
        res = invoke_clean("analyse", log, "-V", car, "--json", "--no-write")
        assert res.exit_code == 0, (decoder, res.output)
        assert os.fsencode(json.loads(res.stdout)["file"]) == os.fsencode(str(log))


@pytest.mark.parametrize("inner", ["part#1.db3", "part?%41.db3"])
def test_sqlite_uri_syntax_in_the_storage_file_of_a_ros_2_bag(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, inner: str
) -> None:
    """The folder's name is plain, its storage file's is not (the exact case: '#';
    variant: '?' and '%'): read like the bag it was renamed from, the input untouched."""
    log, car = make_log(tmp_path, "ros2bag-sqlite3", b"run")
    (log / "table1_under_ros2.db3").rename(log / inner)
    meta = log / "metadata.yaml"
    meta.write_text(meta.read_text().replace("table1_under_ros2.db3", json.dumps(inner)))
    before = digest(log)
    want = invoke_clean("analyse", SAMPLES / "table1_under_ros2", "-V", car, "--json",
                        "--no-write")  # fmt: skip
    for decoder in ("auto", "library"):
        monkeypatch.setenv("YAWQ_DECODER", decoder)
        res = invoke_clean("analyse", log, "-V", car, "--json", "--no-write")
        assert res.exit_code == 0, (decoder, res.output)
        assert json.loads(res.stdout)["totals_s"] == json.loads(want.stdout)["totals_s"]
    assert digest(log) == before


def test_the_ros_2_fast_path_reads_such_names(tmp_path: Path) -> None:
    """yawq's own sqlite3 reader (no rosbags reader) opens them itself, percent-encoded."""
    from yawq.io.formats.rosbag.ros2_direct import db3_direct
    from yawq.io.raw import FieldRequest

    req = FieldRequest("/vehicle/twist", "twist.linear.x")
    for stem in (LATIN, b"run#?%41"):
        log, _ = make_log(tmp_path, "ros2bag-sqlite3", stem)
        got = db3_direct(log, {req.topic: [req]})
        assert got is not None and got[req.topic].log.size > 0


def test_a_damaged_ros_2_bag_of_such_a_name_is_named_as_given(tmp_path: Path) -> None:
    """Variant: the error names the bag as given (escaped), never the link it is read by."""
    log, car = make_log(tmp_path, "ros2bag-sqlite3", LATIN)
    db3 = log / "table1_under_ros2.db3"
    db3.write_bytes(db3.read_bytes()[:5000])
    res = invoke_clean("analyse", log, "-V", car, "--no-write")
    assert res.exit_code == 2
    (line,) = res.stderr.splitlines()
    assert line.startswith(f"yawq: error: {tmp_path}/caf\\xe9_ros2: cannot open ROS 2 bag")
    assert f"{tmp_path}/caf\\xe9_ros2/table1_under_ros2.db3" in line
    assert "yawq-bag-" not in line


def test_plot_reads_an_annotated_file_of_such_a_name(tmp_path: Path) -> None:
    """Variant: ``yawq plot`` of ``caf\\xe9.yawq.parquet`` (it re-reads the metadata)."""
    log, car = make_log(tmp_path, "parquet", LATIN)
    out = tmp_path / "out"
    assert invoke_clean("analyse", log, "-V", car, "-o", out, "-q").exit_code == 0
    png = tmp_path / os.fsdecode(LATIN + b".png")
    res = invoke_clean("plot", out / os.fsdecode(LATIN + b".yawq.parquet"), "-o", png)
    assert res.exit_code == 0, res.output
    assert f"yawq: wrote {tmp_path}/caf\\xe9.png" in res.stderr and png.stat().st_size > 0


def test_copied_input_of_such_a_name_is_escaped(tmp_path: Path) -> None:
    """Variant: --mcap-copy-input records the input in ``copied_input``, escaped too; the
    input's own records are copied as they are."""
    log, car = make_log(tmp_path, "mcap", NEWLINE)
    out = tmp_path / "out"
    res = invoke_clean("analyse", log, "-V", car, "-o", out, "-q", "--format-out", "mcap",
              "--mcap-copy-input")  # fmt: skip
    assert res.exit_code == 0, res.output
    meta = mcap_metadata(out / os.fsdecode(NEWLINE + b".yawq.mcap"))
    assert meta["copied_input"] == meta["source"]
    assert meta["source"].endswith("caf\\udce9\nrun.mcap")


# ------------------------------------------------------------- YAWQ_DECODER


#: the vehicle and map of the message samples (the truncated file has lost its metadata)
CAR = SAMPLES / "table1_under_ros1.toml"


def _truncated_mcap(d: Path, stem: bytes) -> Path:
    """A chunked MCAP of the under-steer step, cut in half (mid-chunk)."""
    full = d / "full.mcap"
    write_message_log(full, "mcap-ros2", message_topics(S_UNDER), chunk_size=4096)
    cut = d / os.fsdecode(stem + b".mcap")
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    return cut


def test_bulk_decoder_on_a_truncated_mcap(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Exact reproduction: YAWQ_DECODER=bulk on a truncated MCAP printed 'internal error
    (BulkUnavailableError: ... only the library decoder reads it)'. bulk promises never
    to fall back (the README: for tests and benchmarks), so it stays a refusal, as a
    one-line input error naming the file and the default decoder; the default decoder
    reads the complete part, with the truncation warning."""
    log = _truncated_mcap(tmp_path, b"cut")
    before = digest(log)
    out = tmp_path / "out"
    monkeypatch.setenv("YAWQ_DECODER", "bulk")
    res = invoke_clean("analyse", log, "-V", CAR, "-o", out)
    assert res.exit_code == 2 and res.stdout == ""
    (line,) = res.stderr.splitlines()
    assert line.startswith(f"yawq: error: {log}: YAWQ_DECODER=bulk cannot read it (")
    assert "truncated" in line and "unset YAWQ_DECODER to use the default decoder" in line
    assert not out.exists() and digest(log) == before
    monkeypatch.delenv("YAWQ_DECODER")
    res = invoke_clean("analyse", log, "-V", CAR, "--json", "--no-write")
    assert res.exit_code == 0, res.output
    assert any("file is truncated" in w for w in json.loads(res.stdout)["warnings"])


def test_bulk_decoder_on_a_json_mcap_of_a_latin_1_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Variant: a format bulk has no decoder for (JSON messages), under b'caf\\xe9': the
    same one line, the name escaped and given once; --json prints the error record."""
    log = tmp_path / os.fsdecode(LATIN + b".mcap")
    write_message_sample(S_UNDER, V_UNDER, log, "mcap-json")
    monkeypatch.setenv("YAWQ_DECODER", "bulk")
    res = invoke_clean("analyse", log, "--json", "--no-write")
    assert res.exit_code == 2
    (line,) = res.stderr.splitlines()
    prefix = f"yawq: error: {tmp_path}/caf\\xe9.mcap: YAWQ_DECODER=bulk cannot read it ("
    assert line.startswith(prefix) and line.count("caf\\xe9") == 1
    assert "no bulk decoder for json" in line
    record = json.loads(res.stdout)
    assert "error" in record and os.fsencode(record["file"]) == os.fsencode(str(log))


def test_an_unknown_decoder_is_a_usage_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Variant: YAWQ_DECODER=fast gave 'internal error (ValueError ...)'."""
    log = _truncated_mcap(tmp_path, b"cut")
    monkeypatch.setenv("YAWQ_DECODER", "fast")
    res = invoke_clean("analyse", log, "-V", CAR, "--no-write")
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [
        f"yawq: error: {log}: YAWQ_DECODER: unknown decoder 'fast'; expected one of auto, "
        "bulk, library"
    ]
