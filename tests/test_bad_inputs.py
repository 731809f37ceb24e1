"""Hostile input through the real CLI (``yawq analyse``), one case per problem.

Every case ends in one of two ways:

* (a) the log (or vehicle, map, output folder) cannot be used: exactly one
  line ``yawq: error: <file>: <problem>`` on stderr, exit code 2, no
  traceback, no output file and no temporary file left behind;
* (b) the data is usable: exit 0 with complete outputs whose summary
  ``warnings`` name the problem — or exit 1 when too little of the log could
  be assessed to pass ``--min-defined-fraction``, with a FAIL line that says so
  (never a silent ``neutral`` or a pass).

In every case the input files are byte-for-byte unchanged, every stderr line
is a ``yawq:`` line (no Python warnings, no traceback), and ``yawq inspect``
on the same log also ends in a result or a one-line error.

All inputs are generated here, small: a 2 s simulated under-steer step at
100 Hz for tables, a 1 s one at 1 kHz split into topics for message logs.
"""

from __future__ import annotations

import errno
import hashlib
import json
import sqlite3
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from mcap.writer import CompressionType, Writer
from typer.testing import CliRunner

from yawq.cli import app
from yawq.outputs.logs import write_log
from yawq.samples import MESSAGE_MAP, map_toml, message_topics, write_message_sample
from yawq.samples.msgwrite import TopicData, write_message_log

from .conftest import sim, vehicle_toml

runner = CliRunner()

V, S100 = sim("under", rate=100.0, duration=2.0)  # tables: 201 rows
_, S1K = sim("under", rate=1000.0, duration=1.0)  # message logs: topics at 50-200 Hz
COLS = ("time", "steer", "u", "v", "yaw_rate", "fy_front", "fy_rear")
CAR = vehicle_toml(V)
CAR_MAP = CAR + "\n" + map_toml(MESSAGE_MAP)  # vehicle + logger map for message logs
OUTPUTS = (".yawq.parquet", ".summary.json", ".summary.md")
THING_MAP = "".join(
    f'[channels.{c}]\ntopic = "/thing"\nfield = "x"\n\n' for c in COLS[1:]
)  # every channel from one custom topic


# ------------------------------------------------------------------ builders


def csv_cols(n: int | None = None) -> dict[str, list[str]]:
    """The canonical columns of the 100 Hz step as text cells (round-trip floats)."""
    k = len(S100) if n is None else n
    cols = {"time": [repr(float(x)) for x in S100.time[:k]]}
    for c in COLS[1:]:
        cols[c] = [repr(float(x)) for x in S100.get(c)[:k]]
    return cols


def csv_bytes(cols: dict[str, list[str]]) -> bytes:
    names = list(cols)
    rows = zip(*(cols[c] for c in names), strict=True)
    return (",".join(names) + "\n" + "".join(",".join(r) + "\n" for r in rows)).encode()


def write_csv(d: Path, name: str = "run.csv", **edits: Callable[[list[str]], None]) -> Path:
    cols = csv_cols()
    for col, fn in edits.items():
        fn(cols[col])
    p = d / name
    p.write_bytes(csv_bytes(cols))
    return p


def constant_csv(d: Path, name: str, **values: float) -> Path:
    """A 2 s, 100 Hz steady-cornering log with constant channels (overridable)."""
    base = {"steer": 0.02, "u": 10.0, "v": -0.1, "yaw_rate": 0.15, "fy_front": 1500.0,
            "fy_rear": 1300.0, "ay": 1.5, **values}  # fmt: skip
    cols = {"time": [repr(i / 100) for i in range(201)]}
    cols.update({k: [repr(float(v))] * 201 for k, v in base.items()})
    p = d / name
    p.write_bytes(csv_bytes(cols))
    return p


def set_cell(row: int, text: str) -> Callable[[list[str]], None]:
    def fn(cells: list[str]) -> None:
        cells[row] = text

    return fn


def all_cells(text: str) -> Callable[[list[str]], None]:
    def fn(cells: list[str]) -> None:
        cells[:] = [text] * len(cells)

    return fn


def put(p: Path, data: bytes | str) -> Path:
    if isinstance(data, str):
        data = data.encode()
    p.write_bytes(data)
    return p


def car(d: Path, text: str = CAR, name: str = "car.toml") -> Path:
    p = d / name
    p.write_text(text)
    return p


def vehicle_text(**changes: object) -> str:
    """CAR with keys replaced (None: removed); values are TOML source text."""
    lines = []
    for line in CAR.splitlines():
        key = line.split(" = ")[0]
        if key in changes:
            if changes[key] is not None:
                lines.append(f"{key} = {changes[key]}")
        else:
            lines.append(line)
    return "\n".join(lines) + "\n"


def parquet(d: Path, table: pa.Table, name: str = "run.parquet") -> Path:
    p = d / name
    pq.write_table(table, p)
    return p


def parquet_cols() -> dict[str, object]:
    return {"time": S100.time, **{c: S100.get(c) for c in COLS[1:]}}


def good_parquet(d: Path, name: str = "run.parquet") -> Path:
    p = d / name
    write_log(S100, p, V.to_dict())
    return p


def message_log(d: Path, fmt: str, name: str) -> Path:
    """A valid message log (MCAP / bags carry the vehicle and map where they can)."""
    return write_message_sample(S1K, V, d / name, fmt)


def chunked_mcap(d: Path, fmt: str, name: str) -> Path:
    """A message log in many small MCAP chunks (so a cut can land inside one)."""
    meta = {"yawq": {"vehicle": json.dumps(V.to_dict()), "channels": json.dumps(MESSAGE_MAP)}}
    return write_message_log(d / name, fmt, message_topics(S1K), meta, chunk_size=2048)


def raw_mcap(
    d: Path, name: str, encoding: str, schema_encoding: str, schema: bytes, data: bytes,
    schema_name: str = "pkg/msg/Thing",
) -> Path:  # fmt: skip
    """An MCAP with one topic /thing of one schema and a few messages."""
    p = d / name
    with p.open("wb") as f:
        w = Writer(f, compression=CompressionType.NONE)
        w.start()
        sid = w.register_schema(schema_name, schema_encoding, schema)
        cid = w.register_channel("/thing", encoding, sid)
        for i in range(5):
            w.add_message(cid, log_time=i * 10_000_000, data=data, publish_time=i * 10_000_000)
        w.finish()
    return p


def mcap_summary_start(data: bytes) -> int:
    # footer: opcode(1) length(8) summary_start(8) summary_offset_start(8) crc(4), magic(8)
    return int(struct.unpack("<Q", data[-28:-20])[0])


def cut(src: Path, dst: Path, size: int) -> Path:
    dst.write_bytes(src.read_bytes()[:size])
    return dst


PROBE = "yawq_test_msgs/msg/Probe"
PROBE_MSG = "std_msgs/Header header\nfloat64 value\n"


def probe_bag(d: Path) -> Path:
    """A ROS 2 db3 bag of a custom type whose stored definition is then deleted."""
    folder = d / "probe_ros2"
    t = 1_700_000_000_000_000_000 + np.arange(50, dtype=np.int64) * 10_000_000
    td = TopicData("/thing", PROBE, t, {"value": np.linspace(0.0, 1.0, 50)})
    write_message_log(folder, "ros2bag-sqlite3", [td], extra_definitions={PROBE: PROBE_MSG})
    with sqlite3.connect(next(folder.glob("*.db3"))) as con:
        con.execute("DELETE FROM message_definitions WHERE topic_type = ?", (PROBE,))
    con.close()
    return folder


def corrupt(p: Path, start: int, length: int, byte: int = 0xA5) -> Path:
    data = bytearray(p.read_bytes())
    data[start : start + length] = bytes([byte]) * length
    p.write_bytes(bytes(data))
    return p


# --------------------------------------------------------------------- cases


@dataclass
class Case:
    """``build(dir, monkeypatch)`` makes the inputs and returns the CLI arguments after
    ``analyse`` (``--out`` is added unless given). ``code`` 2: ``message`` is in the
    error line, which must name ``names`` (default: the first argument); 0: a summary
    warning contains ``message``; 1: a FAIL line contains ``message``."""

    id: str
    fmt: str
    build: Callable[[Path, pytest.MonkeyPatch], list[str]]
    code: int
    message: str
    names: Callable[[Path], str] | None = None
    warning: str | None = None  # code 1: also a summary warning with this text
    xfail: str | None = None  # a known bug in a file being rewritten (strict xfail)

    def param(self) -> object:
        marks = [pytest.mark.xfail(strict=True, reason=self.xfail)] if self.xfail else []
        return pytest.param(self, id=self.id, marks=marks)


def _args(log: Path, *extra: str | Path, vehicle: str | None = "car") -> list[str]:
    out = [str(log)]
    if vehicle:
        out += ["--vehicle", str(log.parent / f"{vehicle}.toml")]
    return out + [str(x) for x in extra]


def csv_case(d: Path, **edits: Callable[[list[str]], None]) -> list[str]:
    car(d)
    return _args(write_csv(d, **edits))


def msg_case(d: Path, p: Path, map_text: str = CAR_MAP) -> list[str]:
    car(d, map_text)
    return _args(p)


def _enospc(mp: pytest.MonkeyPatch) -> None:
    """The disk fills up while the summary JSON is written: part of it is on disk."""
    import yawq.outputs.files as writers

    def full(data: bytes, path: Path) -> None:
        path.write_text('{"schema": 1, "fi')
        raise OSError(errno.ENOSPC, "No space left on device")

    mp.setattr(writers, "write_json", full)


def _named(rel: str) -> Callable[[Path], str]:
    return lambda d: str(d / rel)


MIN_DEF = ("--min-defined-fraction", "0.5")

# fmt: off
CASES = [
    # ---- paths -------------------------------------------------------------
    Case("missing-path", "path", lambda d, mp: [str(d / "nope.csv"), "--vehicle", str(car(d))],
         2, "file not found"),
    Case("missing-glob", "path", lambda d, mp: [str(d / "nope*.csv"), "--vehicle", str(car(d))],
         2, "file not found"),
    Case("folder-without-logs", "path",
         lambda d, mp: [str((d / "empty").mkdir() or d / "empty"), "--vehicle", str(car(d))],
         2, "is a folder with no logs in it"),
    Case("unknown-binary-format", "path",
         lambda d, mp: [str(put(d / "run.dat", b"\xff\xfe\x00\x01" * 64)), "--vehicle", str(car(d))],
         2, "unknown log format (use --format"),
    # ---- CSV ---------------------------------------------------------------
    Case("csv-zero-bytes", "csv",
         lambda d, mp: _with_car(d, put(d / "run.csv", b"")),
         2, "file is empty"),
    Case("csv-whitespace-only", "csv",
         lambda d, mp: _with_car(d, put(d / "run.csv", b"\n  \n\n")),
         2, "file is empty"),
    Case("csv-binary-garbage", "csv",
         lambda d, mp: _with_car(d, put(d / "run.csv", bytes(range(256)) * 4)),
         2, "not a CSV file (binary data)"),
    Case("csv-header-no-rows", "csv",
         lambda d, mp: _with_car(d, put(d / "run.csv", ",".join(COLS) + "\n")),
         2, "no data rows (columns: time, steer, u, v, yaw_rate, fy_front, fy_rear)"),
    Case("csv-text-in-numeric-column", "csv", lambda d, mp: csv_case(d, u=set_cell(5, "fast")),
         2, "column 'u' (u) is not numeric: 'fast' at row 6 (line 7)"),
    Case("csv-ragged-row", "csv", lambda d, mp: csv_case(d, v=set_cell(7, "0.1,0.2")),
         2, "not a readable CSV file (CSV parse error: Expected 7 columns, got 8"),
    Case("csv-not-utf8", "csv",
         lambda d, mp: _with_car(d, put(d / "run.csv", b"time,st\xe9er\n0,1\n")),
         2, "not a readable CSV file"),
    Case("csv-nan-value", "csv", lambda d, mp: csv_case(d, yaw_rate=set_cell(50, "nan")),
         0, "1 sample(s) with missing or non-finite inputs are undefined"),
    Case("csv-infinite-value", "csv", lambda d, mp: csv_case(d, fy_rear=set_cell(60, "-inf")),
         0, "1 sample(s) with missing or non-finite inputs are undefined"),
    Case("csv-empty-cells", "csv",
         lambda d, mp: csv_case(d, steer=set_cell(10, ""), v=set_cell(11, "")),
         0, "2 sample(s) with missing or non-finite inputs are undefined"),
    Case("csv-nan-time", "csv", lambda d, mp: csv_case(d, time=set_cell(5, "nan")),
         2, "1 time stamp(s) are missing or not finite, first at row 6"),
    Case("csv-duplicate-time", "csv", lambda d, mp: csv_case(d, time=set_cell(5, "0.04")),
         2, "0 backward step(s) and 1 repeated stamp(s), first at row 6 (t = 0.04); rejected"),
    Case("csv-backward-time", "csv", lambda d, mp: csv_case(d, time=set_cell(5, "0.01")),
         2, "1 backward step(s) and 0 repeated stamp(s), first at row 6 (t = 0.01); rejected"),
    Case("csv-backward-time-sorted", "csv",
         lambda d, mp: [*csv_case(d, time=set_cell(5, "0.065")), "--sort-time"],
         0, "time stamps sorted (1 backward step(s) and 0 repeated stamp(s)); 0 repeated"),
    Case("csv-one-sample", "csv",
         lambda d, mp: _with_car(d, put(d / "run.csv", csv_bytes(csv_cols(1)))),
         2, "only 1 sample: a log needs at least 2 samples"),
    Case("csv-zero-speed", "csv",
         lambda d, mp: [*csv_case(d, u=all_cells("0.0")), *MIN_DEF],
         1, "no defined time: the log could not be assessed",
         warning="no sample could be assessed"),
    Case("csv-negative-speed", "csv",
         lambda d, mp: [*csv_case(d, u=all_cells("-10.0")), *MIN_DEF],
         1, "no defined time: the log could not be assessed",
         warning="no sample could be assessed"),
    Case("csv-constant-zero-steer", "csv",
         lambda d, mp: [*_with_car(d, constant_csv(d, "run.csv", steer=0.0, v=0.0, yaw_rate=0.0,
                                                    fy_front=0.0, fy_rear=0.0, ay=0.0)), *MIN_DEF],
         1, "no defined time: the log could not be assessed",
         warning="no sample could be assessed"),
    Case("csv-zero-speed-gated-on-over-steer", "csv",
         lambda d, mp: [*csv_case(d, u=all_cells("0.0")), "--max-over", "1.0"],
         1, "longest over-steer segment could not be assessed: no defined time",
         warning="no sample could be assessed"),
    Case("csv-mostly-undefined", "csv",
         lambda d, mp: [*csv_case(d, u=lambda c: c.__setitem__(slice(0, 150), ["0.5"] * 150)),
                        *MIN_DEF],
         1, "defined time 25.0 % of the duration < minimum 50.0 %"),
    Case("csv-empty-column", "csv",
         lambda d, mp: [*csv_case(d, yaw_rate=all_cells("")), *MIN_DEF],
         1, "no defined time", warning="201 sample(s) with missing or non-finite inputs"),
    Case("csv-steer-degrees-as-radians", "csv",
         lambda d, mp: _with_car(d, constant_csv(d, "run.csv", steer=1.146)),
         0, 'degrees read as radians (set unit = "deg" in [channels.steer])'),
    Case("csv-yaw-rate-deg-per-s-as-rad", "csv",
         lambda d, mp: _with_car(d, constant_csv(d, "run.csv", yaw_rate=0.15 * 57.29577951)),
         0, "plausibility: yaw_rate logged in deg/s but read as rad/s? ("),
    Case("csv-missing-channel", "csv",
         lambda d, mp: _with_car(d, put(d / "run.csv",
             csv_bytes({k: v for k, v in csv_cols().items() if k != "yaw_rate"}))),
         2, "column 'yaw_rate' missing (have: time, steer, u, v, fy_front, fy_rear)"),
    Case("csv-missing-time", "csv",
         lambda d, mp: _with_car(d, put(d / "run.csv",
             csv_bytes({k: v for k, v in csv_cols().items() if k != "time"}))),
         2, "column 'time' (time) missing (have: steer, u, v,"),
    Case("csv-half-force-pair", "csv",
         lambda d, mp: _with_car(d, put(d / "run.csv",
             csv_bytes({k: v for k, v in csv_cols().items() if k != "fy_rear"}))),
         0, "only fy_front is logged (no fy_rear): it is ignored and the axle forces come from 'accel'"),
    Case("csv-map-missing-column", "csv",
         lambda d, mp: [*csv_case(d), "--map",
                        str(car(d, '[channels.u]\nfield = "Speed"\nunit = "km/h"\n', "map.toml"))],
         2, "column 'Speed' (u) missing (have: time, steer, u, v, yaw_rate, fy_front, fy_rear)"),
    Case("csv-map-bad-unit", "csv",
         lambda d, mp: [*csv_case(d), "--map",
                        str(car(d, '[channels.u]\nfield = "u"\nunit = "furlong"\n', "map.toml"))],
         2, "channels.u.unit 'furlong' is not a unit of speed", names=_named("map.toml")),
    Case("csv-map-not-toml", "csv",
         lambda d, mp: [*csv_case(d), "--map", str(car(d, "[channels.u\nfield =", "map.toml"))],
         2, "not valid TOML", names=_named("map.toml")),
    Case("csv-map-missing-file", "csv",
         lambda d, mp: [*csv_case(d), "--map", str(d / "nomap.toml")],
         2, "not found", names=_named("nomap.toml")),
    Case("stdin-empty", "csv", lambda d, mp: ["-", "--format", "csv", "--vehicle", str(car(d))],
         2, "file is empty", names=lambda d: "-"),
    # ---- vehicle file ------------------------------------------------------
    Case("vehicle-missing-value", "vehicle",
         lambda d, mp: [str(write_csv(d)), "--vehicle", str(car(d, vehicle_text(mass=None)))],
         2, "vehicle is missing mass (kg)", names=_named("car.toml")),
    Case("vehicle-negative-value", "vehicle",
         lambda d, mp: [str(write_csv(d)), "--vehicle", str(car(d, vehicle_text(b="-1.4")))],
         2, "vehicle.b must be positive (m), got -1.4", names=_named("car.toml")),
    Case("vehicle-zero-value", "vehicle",
         lambda d, mp: [str(write_csv(d)), "--vehicle", str(car(d, vehicle_text(yaw_inertia="0")))],
         2, "vehicle.yaw_inertia must be positive", names=_named("car.toml")),
    Case("vehicle-non-numeric-value", "vehicle",
         lambda d, mp: [str(write_csv(d)), "--vehicle", str(car(d, vehicle_text(mass='"heavy"')))],
         2, "vehicle.mass must be a number in kg, got 'heavy'", names=_named("car.toml")),
    Case("vehicle-nan-value", "vehicle",
         lambda d, mp: [str(write_csv(d)), "--vehicle", str(car(d, vehicle_text(a="nan")))],
         2, "vehicle.a must be positive (m), got nan", names=_named("car.toml")),
    Case("vehicle-not-toml", "vehicle",
         lambda d, mp: [str(write_csv(d)), "--vehicle", str(car(d, "[vehicle\nmass = "))],
         2, "not valid TOML", names=_named("car.toml")),
    Case("vehicle-file-missing", "vehicle",
         lambda d, mp: [str(write_csv(d)), "--vehicle", str(d / "none.toml")],
         2, "vehicle file not found", names=_named("none.toml")),
    Case("vehicle-none-at-all", "vehicle", lambda d, mp: [str(write_csv(d))],
         2, "no vehicle data: give --vehicle FILE"),
    # ---- Parquet -----------------------------------------------------------
    Case("parquet-zero-bytes", "parquet",
         lambda d, mp: _with_car(d, put(d / "run.parquet", b"")),
         2, "not a readable Parquet file"),
    Case("parquet-binary-garbage", "parquet",
         lambda d, mp: _with_car(d, put(d / "run.parquet", b"PAR1" + bytes(range(256)) * 3)),
         2, "not a readable Parquet file"),
    Case("parquet-truncated", "parquet",
         lambda d, mp: _with_car(d, cut(good_parquet(d, "full.parquet"), d / "run.parquet",
                                        (d / "full.parquet").stat().st_size // 2)),
         2, "not a readable Parquet file"),
    Case("parquet-text-in-numeric-column", "parquet",
         lambda d, mp: _with_car(d, parquet(d, pa.table({**parquet_cols(), "u": pa.array(
             ["10.0"] * 7 + ["fast"] + ["10.0"] * (len(S100) - 8))}))),
         2, "column 'u' (u) is not numeric: 'fast' at row 8"),
    Case("parquet-non-numeric-type", "parquet",
         lambda d, mp: _with_car(d, parquet(d, pa.table({**parquet_cols(), "v": pa.array(
             [[0.0, 1.0]] * len(S100))}))),
         2, "column 'v' (v) is not numeric (type list<"),
    Case("parquet-no-rows", "parquet",
         lambda d, mp: _with_car(d, parquet(d, pa.table(parquet_cols()).slice(0, 0))),
         2, "no data rows (columns: time, steer, u, v, yaw_rate, fy_front, fy_rear)"),
    Case("parquet-nan-and-inf", "parquet",
         lambda d, mp: _with_car(d, parquet(d, pa.table({**parquet_cols(), "steer": np.where(
             np.arange(len(S100)) % 50 == 7, np.nan, S100.get("steer")), "u": np.where(
             np.arange(len(S100)) == 99, np.inf, S100.get("u"))}))),
         0, "5 sample(s) with missing or non-finite inputs are undefined"),
    Case("parquet-repeated-timestamps", "parquet",
         lambda d, mp: _with_car(d, parquet(d, pa.table({**parquet_cols(), "time": pa.array(
             (np.arange(len(S100)) // 2 * 10_000_000).astype("datetime64[ns]"))}))),
         2, "0 backward step(s) and 100 repeated stamp(s), first at row 2"),
    Case("parquet-embedded-vehicle-not-json", "parquet",
         lambda d, mp: [str(parquet(d, pa.table(parquet_cols()).replace_schema_metadata(
             {"yawq.vehicle": "{mass: 1300"})))],
         2, "metadata 'yawq.vehicle' is not valid JSON"),
    Case("parquet-embedded-vehicle-negative-mass", "parquet",
         lambda d, mp: [str(parquet(d, pa.table(parquet_cols()).replace_schema_metadata(
             {"yawq.vehicle": json.dumps({**V.to_dict(), "mass": -1300.0})})))],
         2, "vehicle.mass must be positive (kg), got -1300",
         names=_named("run.parquet (embedded vehicle)")),
    # ---- MCAP --------------------------------------------------------------
    Case("mcap-zero-bytes", "mcap",
         lambda d, mp: msg_case(d, put(d / "run.mcap", b"")),
         2, "empty file"),
    Case("mcap-binary-garbage", "mcap",
         lambda d, mp: msg_case(d, put(d / "run.mcap", bytes(range(256)) * 4)),
         2, "not an MCAP file (bad magic bytes at start)"),
    Case("mcap-truncated-in-magic", "mcap",
         lambda d, mp: msg_case(d, cut(message_log(d, "mcap-ros2", "full.mcap"), d / "run.mcap", 5)),
         2, "truncated MCAP file: it ends inside the header"),
    Case("mcap-truncated-in-header-record", "mcap",
         lambda d, mp: msg_case(d, cut(message_log(d, "mcap-ros2", "full.mcap"), d / "run.mcap", 30)),
         2, "file is truncated (no footer); the record at byte 8 is incomplete; no complete record"),
    Case("mcap-truncated-mid-chunk-early", "mcap",
         lambda d, mp: msg_case(d, cut(message_log(d, "mcap-ros2", "full.mcap"), d / "run.mcap", 2000)),
         2, "no complete record could be read"),
    Case("mcap-truncated-after-magic", "mcap",
         lambda d, mp: msg_case(d, cut(message_log(d, "mcap-ros2", "full.mcap"), d / "run.mcap", 8)),
         2, "truncated"),
    Case("mcap-truncated-mid-chunk", "mcap",
         lambda d, mp: msg_case(d, cut(chunked_mcap(d, "mcap-ros2", "full.mcap"), d / "run.mcap",
                                       (d / "full.mcap").stat().st_size // 2)),
         0, "file is truncated (no footer)"),
    Case("mcap-truncated-before-summary", "mcap",
         lambda d, mp: msg_case(d, cut(message_log(d, "mcap-ros2", "full.mcap"), d / "run.mcap",
                                       mcap_summary_start((d / "full.mcap").read_bytes()))),
         0, "file is truncated (no footer)"),
    Case("mcap-json-truncated-mid-chunk", "mcap",
         lambda d, mp: msg_case(d, cut(chunked_mcap(d, "mcap-json", "full.mcap"), d / "run.mcap",
                                       (d / "full.mcap").stat().st_size * 2 // 3)),
         0, "file is truncated (no footer)"),
    Case("mcap-ros1-truncated-mid-chunk", "mcap",
         lambda d, mp: msg_case(d, cut(chunked_mcap(d, "mcap-ros1", "full.mcap"), d / "run.mcap",
                                       (d / "full.mcap").stat().st_size * 3 // 5)),
         0, "file is truncated (no footer)"),
    Case("mcap-unknown-encoding", "mcap",
         lambda d, mp: msg_case(d, raw_mcap(d, "run.mcap", "cbor", "cddl", b"thing = {}", b"\xa0"),
                                CAR + THING_MAP),
         2, "topic /thing: unsupported message encoding 'cbor' with schema encoding 'cddl'"),
    Case("mcap-broken-schema", "mcap",
         lambda d, mp: msg_case(d, raw_mcap(d, "run.mcap", "cdr", "ros2msg", b"floot64 x\n!!! bad",
                                            b"\x00\x01\x00\x00" + bytes(8)), CAR + THING_MAP),
         2, "topic /thing: cannot"),
    Case("mcap-type-without-definition", "mcap",
         lambda d, mp: msg_case(d, raw_mcap(d, "run.mcap", "cdr", "ros2msg", b"",
                                            b"\x00\x01\x00\x00" + bytes(8)), CAR + THING_MAP),
         2, "pkg/msg/Thing is not defined"),
    Case("mcap-undecodable-message", "mcap",
         lambda d, mp: msg_case(d, raw_mcap(d, "run.mcap", "cdr", "ros2msg", b"float64 x\n",
                                            b"\x00\x01", "std_msgs/msg/Float64"),
                                CAR + THING_MAP),
         2, "topic /thing: cannot decode message 0"),
    Case("mcap-json-not-json", "mcap",
         lambda d, mp: msg_case(d, raw_mcap(d, "run.mcap", "json", "jsonschema",
                                            b'{"type": "object"}', b"{not json"), CAR + THING_MAP),
         2, "topic /thing: cannot decode message 0"),
    Case("mcap-map-missing-topic", "mcap",
         lambda d, mp: msg_case(d, message_log(d, "mcap-ros2", "run.mcap"),
                                CAR_MAP.replace('"/vehicle/twist"', '"/nope"')),
         2, "topic /nope not found; topics: /axle/front/wrench, /axle/rear/wrench, /imu,"),
    Case("mcap-map-missing-field", "mcap",
         lambda d, mp: msg_case(d, message_log(d, "mcap-ros2", "run.mcap"),
                                CAR_MAP.replace('"twist.linear.y"', '"twist.linear.q"')),
         2, "has no field 'twist.linear.q'; numeric fields: "),
    Case("mcap-map-text-field", "mcap",
         lambda d, mp: msg_case(d, message_log(d, "mcap-ros2", "run.mcap"),
                                CAR_MAP.replace('"twist.linear.y"', '"header.frame_id"')),
         2, "field 'header.frame_id' is not numeric"),
    Case("mcap-ros1-no-map", "mcap",
         lambda d, mp: msg_case(d, write_message_log(d / "run.mcap", "mcap-ros1",
                                                     message_topics(S1K)), CAR),
         2, "a message log needs a channel map naming topics and fields"),
    Case("mcap-table-map", "mcap",
         lambda d, mp: msg_case(d, write_message_log(d / "run.mcap", "mcap-ros2",
                                                     message_topics(S1K)),
                                CAR + '[channels.u]\nfield = "u"\n'),
         2, "a message log needs a channel map naming topics and fields"),
    # ---- ROS 1 bag ---------------------------------------------------------
    Case("bag-zero-bytes", "bag",
         lambda d, mp: msg_case(d, put(d / "run.bag", b"")),
         2, "empty file (0 bytes)"),
    Case("bag-binary-garbage", "bag",
         lambda d, mp: msg_case(d, put(d / "run.bag", b"\x00garbage" * 100)),
         2, "not a ROS 1 bag (bad magic, expected '#ROSBAG V2.0')"),
    Case("bag-damaged-index", "bag",
         lambda d, mp: msg_case(d, corrupt(message_log(d, "ros1bag", "run.bag"),
                                           (d / "run.bag").stat().st_size - 200, 200)),
         2, "cannot open ROS 1 bag: damaged or truncated"),
    Case("bag-truncated", "bag",
         lambda d, mp: msg_case(d, cut(message_log(d, "ros1bag", "full.bag"), d / "run.bag",
                                       (d / "full.bag").stat().st_size // 2)),
         2, "cannot open ROS 1 bag: damaged or truncated"),
    Case("bag-no-map", "bag", lambda d, mp: msg_case(d, message_log(d, "ros1bag", "run.bag"), CAR),
         2, "a message log needs a channel map naming topics and fields"),
    Case("bag-map-missing-topic", "bag",
         lambda d, mp: msg_case(d, message_log(d, "ros1bag", "run.bag"),
                                CAR_MAP.replace('"/imu"', '"/gps"')),
         2, "topic /gps not found; topics: "),
    # ---- ROS 2 bag ---------------------------------------------------------
    Case("db3-zero-bytes", "ros2",
         lambda d, mp: msg_case(d, put(d / "run.db3", b"")),
         2, "empty file (0 bytes)"),
    Case("db3-binary-garbage", "ros2",
         lambda d, mp: msg_case(d, put(d / "run.db3", b"not sqlite" * 50)),
         2, "not a ROS 2 .db3 bag (not an SQLite database)"),
    Case("ros2-truncated-db3", "ros2",
         lambda d, mp: msg_case(d, _ros2_db3_edit(d, lambda p: cut(p, p, 6000))),
         2, "cannot open ROS 2 bag: damaged or truncated"),
    Case("ros2-damaged-index-pages", "ros2",
         lambda d, mp: msg_case(d, _ros2_db3_edit(d, lambda p: corrupt(p, 4096, 8192, 0xFF))),
         2, "cannot open ROS 2 bag: damaged or truncated"),
    Case("ros2-broken-metadata", "ros2",
         lambda d, mp: msg_case(d, _ros2_meta(d, "rosbag2_bagfile_information: {version: 9}\n")),
         2, "cannot open ROS 2 bag: damaged or truncated"),
    Case("ros2-metadata-not-yaml", "ros2",
         lambda d, mp: msg_case(d, _ros2_meta(d, "rosbag2_bagfile_information: [\n  {")),
         2, "cannot open ROS 2 bag"),
    Case("ros2-type-without-definition", "ros2",
         lambda d, mp: msg_case(d, probe_bag(d),
                                CAR + THING_MAP.replace('field = "x"', 'field = "value"')),
         2, "yawq_test_msgs/msg/Probe is not defined"),
    Case("ros2-no-map", "ros2",
         lambda d, mp: msg_case(d, write_message_log(d / "run_ros2", "ros2bag-sqlite3",
                                                     message_topics(S1K)), CAR),
         2, "a message log needs a channel map naming topics and fields"),
    # ---- outputs -----------------------------------------------------------
    Case("out-parent-is-a-file", "output",
         lambda d, mp: [*csv_case(d), "--out", str(_file(d / "blocker") / "out")],
         2, "cannot write output folder (Not a directory)", names=_named("blocker/out")),
    Case("out-is-a-file", "output",
         lambda d, mp: [*csv_case(d), "--out", str(_file(d / "blocker"))],
         2, "cannot write output folder (it is a file, not a folder)", names=_named("blocker")),
    Case("out-disk-full", "output", lambda d, mp: _enospc(mp) or csv_case(d),
         2, "cannot write output (No space left on device)", names=_named("out/run.summary.json")),
]
# fmt: on


def _with_car(d: Path, log: Path) -> list[str]:
    car(d)
    return _args(log)


def _file(p: Path) -> Path:
    p.write_text("not a folder\n")
    return p


def _ros2_bag(d: Path) -> Path:
    return message_log(d, "ros2bag-sqlite3", "run_ros2")


def _ros2_db3_edit(d: Path, edit: Callable[[Path], object]) -> Path:
    folder = _ros2_bag(d)
    edit(next(folder.glob("*.db3")))
    return folder


def _ros2_meta(d: Path, text: str) -> Path:
    folder = _ros2_bag(d)
    (folder / "metadata.yaml").write_text(text)
    return folder


# --------------------------------------------------------------------- checks


def _snapshot(d: Path, skip: Path) -> dict[str, str]:
    return {
        str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(d.rglob("*"))
        if p.is_file() and skip not in p.parents
    }


def _stray_temp_files(d: Path) -> list[str]:
    return [str(p) for p in d.rglob("*") if p.name.endswith(".tmp") or ".tmp" in p.name]


def _check_complete_outputs(out: Path, stem: str) -> dict:
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(stem + e for e in OUTPUTS), names  # nothing else, nothing hidden
    table = pq.read_table(out / f"{stem}.yawq.parquet")
    assert {"eps_d", "eps_n", "q_s", "state"} <= set(table.column_names)
    summ = json.loads((out / f"{stem}.summary.json").read_text())
    assert (out / f"{stem}.summary.md").read_text().startswith("# yawq summary")
    assert table.num_rows == summ["samples"]
    return summ


@pytest.mark.parametrize("case", [c.param() for c in CASES])
def test_bad_input(case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    d = tmp_path / "in"
    d.mkdir()
    with monkeypatch.context() as mp:
        args = case.build(d, mp)
        out = tmp_path / "out" if case.fmt != "output" else None
        if out is not None:
            args += ["--out", str(out)]
        elif "--out" not in args:
            out = d / "out"
            args += ["--out", str(out)]
        before = _snapshot(d, out if out is not None else tmp_path / "none")
        res = runner.invoke(app, ["analyse", *args], input=b"" if args[0] == "-" else None)
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    err = res.stderr
    assert "Traceback" not in res.output and "internal error" not in err, err
    lines = err.splitlines()
    assert all(line.startswith("yawq: ") for line in lines), err  # no stray Python warnings
    assert res.exit_code == case.code, err
    assert _snapshot(d, out if out is not None else tmp_path / "none") == before  # untouched
    assert _stray_temp_files(tmp_path) == []
    if case.code == 2:
        named = case.names(d) if case.names else args[0]
        assert len(lines) == 1, err
        prefix = f"yawq: error: {named}: "
        assert lines[0].startswith(prefix), err
        assert case.message in lines[0][len(prefix) :], err  # in the problem, not the path
        assert res.stdout == ""
        if out is not None and out.exists() and out.is_dir():
            assert list(out.iterdir()) == []
        return
    assert out is not None
    summ = _check_complete_outputs(out, Path(args[0].rstrip("/")).stem)
    if case.code == 0:
        assert any(case.message in w for w in summ["warnings"]), summ["warnings"]
        assert all(f"yawq: warning: {args[0]}: {w}" in lines for w in summ["warnings"])
    else:
        assert summ["passed"] is False
        fails = [line for line in lines if line.startswith("yawq: FAIL ")]
        assert len(fails) == 1 and case.message in fails[0], err
        if case.warning:
            assert any(case.warning in w for w in summ["warnings"]), summ["warnings"]
        if "no defined time" in case.message:  # nothing may be reported as assessed
            assert summ["defined_s"] == 0
            assert [summ["totals_s"][k] for k in ("under", "neutral", "over")] == [0, 0, 0]
            assert summ["totals_s"]["undefined"] == pytest.approx(summ["duration_s"])


#: the cases whose first argument is a log ``yawq inspect`` can be pointed at
INSPECTABLE = [c for c in CASES if c.fmt in ("csv", "parquet", "mcap", "bag", "ros2")
               and c.id != "stdin-empty"]  # fmt: skip


@pytest.mark.parametrize("case", [pytest.param(c, id=c.id) for c in INSPECTABLE])
def test_inspect_bad_input(case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``yawq inspect`` on the same log: a report (exit 0) or one error line (exit 2)."""
    d = tmp_path / "in"
    d.mkdir()
    with monkeypatch.context() as mp:
        log = case.build(d, mp)[0]
        before = _snapshot(d, tmp_path / "none")
        res = runner.invoke(app, ["inspect", log, "--json"])
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    assert "Traceback" not in res.output and "internal error" not in res.stderr, res.stderr
    assert res.exit_code in (0, 2), res.output
    if res.exit_code == 2:
        assert res.stderr.startswith(f"yawq: error: {log}: ") and res.stderr.count("\n") == 1
    else:
        assert json.loads(res.stdout)["file"] == log
    assert _snapshot(d, tmp_path / "none") == before
    assert _stray_temp_files(tmp_path) == []


def test_corpus_covers_every_format() -> None:
    counts: dict[str, int] = {}
    for c in CASES:
        counts[c.fmt] = counts.get(c.fmt, 0) + 1
    assert len(CASES) >= 40
    assert set(counts) == {"path", "csv", "vehicle", "parquet", "mcap", "bag", "ros2", "output"}
    assert all(n >= 3 for n in counts.values()), counts


def test_a_bug_on_one_log_is_one_error_line_naming_it_and_the_others_still_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import yawq.batch as batch

    real = batch.analyse

    def flaky(signals, vehicle, options=None):  # type: ignore[no-untyped-def]
        if signals.source.endswith("bad.csv"):
            raise ZeroDivisionError("float division by zero")
        return real(signals, vehicle, options)

    monkeypatch.setattr(batch, "analyse", flaky)
    good, bad = write_csv(tmp_path, "good.csv"), write_csv(tmp_path, "bad.csv")
    out = tmp_path / "out"
    res = runner.invoke(app, ["analyse", str(bad), str(good), "--vehicle", str(car(tmp_path)),
                              "--out", str(out)])  # fmt: skip
    assert res.exit_code == 2
    errors = [line for line in res.stderr.splitlines() if line.startswith("yawq: error: ")]
    assert errors == [
        f"yawq: error: {bad}: internal error (ZeroDivisionError: float division by zero); "
        "please report it, --debug shows the traceback"
    ]
    assert "Traceback" not in res.output
    _check_complete_outputs(out, "good")
