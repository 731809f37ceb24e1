"""MCAP CRCs: a chunk, summary or data section that fails its CRC check is an input
error (one line naming the file, exit 2, nothing written); ``--salvage`` skips the
damaged chunks with a warning and leaves their stretch undefined. Both decoder
paths (bulk and library) check, and a file that stores no CRC (0) is still read.
"""

from __future__ import annotations

import hashlib
import json
import struct
import zlib
from pathlib import Path

import lz4.frame
import numpy as np
import pytest
import zstandard
from mcap.reader import make_reader

from yawq.errors import InputError
from yawq.io.formats.mcap.log import read_mcap
from yawq.io.raw import FieldRequest
from yawq.io.readers import read_log
from yawq.samples import MESSAGE_MAP, message_topics
from yawq.samples.msgwrite import write_message_log

from .bad_input_corpus import CAR_MAP, S1K, V
from .conftest import invoke

OUTPUTS = (".yawq.parquet", ".summary.json", ".summary.md")
DECODERS = ("auto", "library")
REQS = [FieldRequest(s["topic"], s["field"], "header") for s in MESSAGE_MAP["channels"].values()]


# ------------------------------------------------------------------ builders


def build(d: Path, compression: str = "none", name: str = "run.mcap") -> Path:
    """The 1 s message-log sample in ~12 small chunks (every topic in each)."""
    meta = {"yawq": {"vehicle": json.dumps(V.to_dict()), "channels": json.dumps(MESSAGE_MAP)}}
    return write_message_log(
        d / name, "mcap-ros2", message_topics(S1K), meta, compression, chunk_size=8192
    )


def chunk_indexes(p: Path) -> list:
    with p.open("rb") as f:
        return list(make_reader(f).get_summary().chunk_indexes)


def _chunk_layout(data: bytes, offset: int) -> tuple[int, int, str, int, int]:
    """(uncompressed size, crc field offset, compression, records offset, records length)."""
    usize, _crc, clen = struct.unpack_from("<QII", data, offset + 25)
    compression = data[offset + 41 : offset + 41 + clen].decode()
    (rlen,) = struct.unpack_from("<Q", data, offset + 41 + clen)
    return usize, offset + 33, compression, offset + 49 + clen, rlen


def _decompress(blob: bytes, compression: str, usize: int) -> bytes:
    if compression == "zstd":
        return zstandard.ZstdDecompressor().decompress(blob, max_output_size=usize)
    if compression == "lz4":
        return lz4.frame.decompress(blob)
    return blob


def _last_message_end(records: bytes) -> int:
    i = end = 0
    while i < len(records):
        op, length = struct.unpack_from("<BQ", records, i)
        i += 9 + length
        end = i if op == 0x05 else end
    return end


def damage_chunk(p: Path, k: int | None = None) -> object:
    """Flip one byte inside chunk ``k`` (default: the middle one) such that the chunk still
    decompresses to records of the right size, only different; returns its ChunkIndex."""
    cis = chunk_indexes(p)
    ci = cis[len(cis) // 2 if k is None else k]
    data = bytearray(p.read_bytes())
    usize, _crc_at, compression, at, rlen = _chunk_layout(bytes(data), ci.chunk_start_offset)
    good = _decompress(bytes(data[at : at + rlen]), compression, usize)
    # uncompressed: the last byte of the last message's data (a float's low byte); otherwise
    # the first byte from the middle on whose flip still decompresses to the same size
    plain = compression == ""
    candidates = [_last_message_end(good) - 1] if plain else range(rlen // 2, rlen)
    for i in candidates:
        data[at + i] ^= 0x01
        try:
            out = _decompress(bytes(data[at : at + rlen]), compression, usize)
        except Exception:
            out = b""
        if len(out) == usize and out != good:
            p.write_bytes(bytes(data))
            return ci
        data[at + i] ^= 0x01
    raise AssertionError("no byte of the chunk flips cleanly")  # pragma: no cover


def zero_chunk_crcs(p: Path) -> None:
    """Store no CRC (0) in any chunk, as writers may."""
    data = bytearray(p.read_bytes())
    for ci in chunk_indexes(p):
        crc_at = _chunk_layout(bytes(data), ci.chunk_start_offset)[1]
        data[crc_at : crc_at + 4] = b"\0\0\0\0"
    p.write_bytes(bytes(data))


def summary_start(data: bytes) -> int:
    return int(struct.unpack("<Q", data[-28:-20])[0])


def add_data_crc(p: Path) -> None:
    """Store the correct data-section CRC in the DataEnd record (the mcap writer stores 0)."""
    data = bytearray(p.read_bytes())
    end = summary_start(bytes(data)) - 13
    assert data[end] == 0x0F
    data[end + 9 : end + 13] = struct.pack("<I", zlib.crc32(bytes(data[:end])))
    p.write_bytes(bytes(data))


def damage_header_library(p: Path) -> None:
    """Change one letter of the Header record's library string (in the data section,
    outside any chunk: only the data-section CRC can tell)."""
    data = bytearray(p.read_bytes())
    assert data[8] == 0x01
    (plen,) = struct.unpack_from("<I", data, 17)
    at = 17 + 4 + plen + 4  # first byte of the library string
    data[at] ^= 0x20
    p.write_bytes(bytes(data))


def damage_statistics(p: Path) -> None:
    """Flip a byte of the summary's Statistics message_count (it still parses)."""
    data = bytearray(p.read_bytes())
    pos = summary_start(bytes(data))
    while data[pos] != 0x0B:
        pos += 9 + struct.unpack_from("<Q", data, pos + 1)[0]
    data[pos + 9] ^= 0x01
    p.write_bytes(bytes(data))


# -------------------------------------------------------------------- checks


def _snapshot(d: Path) -> dict[str, str]:
    return {str(x): hashlib.sha256(x.read_bytes()).hexdigest() for x in sorted(d.rglob("*"))}


def analyse(
    tmp: Path, log: Path, decoder: str, mp: pytest.MonkeyPatch, *extra: str
) -> tuple[int, list[str], Path]:
    mp.setenv("YAWQ_DECODER", decoder)
    car = log.parent / "car.toml"
    car.write_text(CAR_MAP)
    out = tmp / "out"
    before = _snapshot(log.parent)
    res = invoke("analyse", str(log), "--vehicle", str(car), "--out", str(out), *extra)
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    assert "Traceback" not in res.output
    assert _snapshot(log.parent) == before  # input untouched
    lines = res.stderr.splitlines()
    assert all(line.startswith("yawq: ") for line in lines), res.stderr
    return res.exit_code, lines, out


def assert_error(code: int, lines: list[str], out: Path, log: Path, *words: str) -> None:
    assert code == 2, lines
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"yawq: error: {log}: "), lines
    for w in words:
        assert w in lines[0], lines
    assert not out.exists() or list(out.iterdir()) == []


def summary_of(out: Path, log: Path) -> dict:
    names = sorted(x.name for x in out.iterdir())
    assert names == sorted(log.stem + e for e in OUTPUTS), names
    return json.loads((out / f"{log.stem}.summary.json").read_text())


# --------------------------------------------------------------------- tests


@pytest.mark.parametrize("decoder", DECODERS)
@pytest.mark.parametrize("compression", ["none", "zstd", "lz4"])
def test_damaged_chunk_is_an_error(
    compression: str, decoder: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    d = tmp_path / "in"
    d.mkdir()
    log = build(d, compression)
    ci = damage_chunk(log)
    code, lines, out = analyse(tmp_path, log, decoder, monkeypatch)
    assert_error(code, lines, out, log, "CRC", f"byte offset {ci.chunk_start_offset}", "--salvage")


@pytest.mark.parametrize("decoder", DECODERS)
@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_salvage_skips_the_damaged_chunk_with_a_warning(
    compression: str, decoder: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    d = tmp_path / "in"
    d.mkdir()
    log = build(d, compression)
    damage_chunk(log)
    code, lines, out = analyse(tmp_path, log, decoder, monkeypatch, "--salvage")
    assert code in (0, 1), lines
    summ = summary_of(out, log)
    crc = [w for w in summ["warnings"] if "CRC" in w]
    assert len(crc) == 1 and "1 chunk(s)" in crc[0] and "skipped (--salvage)" in crc[0], crc
    assert f"yawq: warning: {log}: {crc[0]}" in lines
    assert summ["totals_s"]["undefined"] > 0


@pytest.mark.parametrize("decoder", ("bulk", "library"))
def test_the_damaged_stretch_is_undefined_and_the_rest_unchanged(
    decoder: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    good = build(tmp_path, "none", "good.mcap")
    bad = build(tmp_path, "none", "bad.mcap")
    ci = damage_chunk(bad)
    monkeypatch.setenv("YAWQ_DECODER", decoder)
    ref = read_log(str(good)).signals
    got = read_log(str(bad), salvage=True).signals
    assert any("CRC" in w and "skipped" in w for w in got.warnings), got.warnings
    assert np.array_equal(got.time, ref.time) and got.time_origin == ref.time_origin
    t_ns = (ref.time_origin + ref.time) * 1e9
    inside = (t_ns > ci.message_start_time + 1e6) & (t_ns < ci.message_end_time - 1e6)
    assert inside.sum() >= 5
    for name, values in got.channels.items():
        assert np.isnan(values[inside]).all(), name  # undefined, not interpolated
        ok = ~np.isnan(values)
        assert ok.sum() > 0.8 * values.size
        assert np.array_equal(values[ok], ref.channels[name][ok]), name


def test_bulk_and_library_salvage_the_same(tmp_path: Path) -> None:
    log = build(tmp_path, "zstd")
    damage_chunk(log)
    bulk_w: list[str] = []
    lib_w: list[str] = []
    bulk = read_mcap(log, REQS, bulk_w, decoder="bulk", salvage=True)
    lib = read_mcap(log, REQS, lib_w, decoder="library", salvage=True)
    assert bulk_w == lib_w and len(bulk_w) == 1
    for r in REQS:
        assert np.array_equal(bulk[r].t_ns, lib[r].t_ns)
        assert np.array_equal(bulk[r].values, lib[r].values, equal_nan=True)
    with pytest.raises(InputError, match="CRC"):
        read_mcap(log, REQS, [], decoder="bulk")


@pytest.mark.parametrize("decoder", DECODERS)
def test_chunks_without_crc_are_read(
    decoder: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    d = tmp_path / "in"
    d.mkdir()
    log = build(d, "zstd")
    zero_chunk_crcs(log)
    damage_chunk(log)  # undetectable without a CRC: read as it is
    code, lines, out = analyse(tmp_path, log, decoder, monkeypatch)
    assert code == 0, lines
    assert not any("CRC" in w for w in summary_of(out, log)["warnings"])


@pytest.mark.parametrize("decoder", DECODERS)
def test_damaged_summary(decoder: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    d = tmp_path / "in"
    d.mkdir()
    log = build(d)
    damage_statistics(log)
    code, lines, out = analyse(tmp_path, log, decoder, monkeypatch)
    assert_error(code, lines, out, log, "summary section", "CRC")
    code, lines, out = analyse(tmp_path, log, decoder, monkeypatch, "--salvage")
    assert code == 0, lines
    warns = summary_of(out, log)["warnings"]
    assert any("summary section" in w and "read linearly" in w for w in warns), warns


@pytest.mark.parametrize("decoder", DECODERS)
def test_data_section_crc(decoder: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    d = tmp_path / "in"
    d.mkdir()
    log = build(d)
    add_data_crc(log)
    code, lines, out = analyse(tmp_path, log, decoder, monkeypatch)
    assert code == 0, lines  # a correct data CRC passes
    for x in out.iterdir():
        x.unlink()
    damage_header_library(log)
    code, lines, out = analyse(tmp_path, log, decoder, monkeypatch)
    assert_error(code, lines, out, log, "data section", "CRC")
    code, lines, out = analyse(tmp_path, log, decoder, monkeypatch, "--salvage")
    assert code == 0, lines
    assert any("data section" in w for w in summary_of(out, log)["warnings"])


def test_data_section_crc_of_a_file_read_linearly(tmp_path: Path) -> None:
    log = build(tmp_path)
    add_data_crc(log)
    damage_header_library(log)
    damage_statistics(log)  # the summary is ignored (salvage): the linear scan checks
    warns: list[str] = []
    read_mcap(log, REQS, warns, salvage=True)
    assert any("summary section" in w for w in warns)
    assert any("data section" in w for w in warns), warns


def test_linear_scan_checks_chunk_crcs(tmp_path: Path) -> None:
    log = build(tmp_path)
    damage_chunk(log)
    damage_statistics(log)
    with pytest.raises(InputError, match="CRC"):
        read_mcap(log, REQS, [], salvage=False)
    warns: list[str] = []
    got = read_mcap(log, REQS, warns, salvage=True)
    assert any("1 chunk(s)" in w for w in warns), warns
    ref = read_mcap(log, REQS, [], decoder="library", salvage=True)  # also linear
    for r in REQS:
        assert np.array_equal(got[r].values, ref[r].values, equal_nan=True)
        assert np.isnan(got[r].values).sum() == 1


def test_inspect_reports_instead_of_failing(tmp_path: Path) -> None:
    log = build(tmp_path)
    damage_chunk(log)
    damage_statistics(log)
    res = invoke("inspect", str(log), "--json")
    assert res.exit_code == 0, res.output
    warns = json.loads(res.stdout)["warnings"]
    assert any("CRC" in w for w in warns), warns
