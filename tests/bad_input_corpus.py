"""The bad-input corpus's building blocks: small generated logs of every format (a 2 s
simulated under-steer step at 100 Hz for tables, a 1 s one at 1 kHz split into topics
for message logs), ways to damage them, the :class:`Case` record, and the checks that a
case ends as the contract says (``check_case`` for ``yawq analyse``, ``check_inspect``
for ``yawq inspect``). The cases themselves are in ``test_bad_inputs.py`` and its
neighbours."""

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

from yawq.outputs.logs import write_log
from yawq.samples import MESSAGE_MAP, map_toml, message_topics, write_message_sample
from yawq.samples.msgwrite import TopicData, write_message_log

from .conftest import invoke, sim, vehicle_toml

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


def args_for(log: Path, *extra: str | Path, vehicle: str | None = "car") -> list[str]:
    out = [str(log)]
    if vehicle:
        out += ["--vehicle", str(log.parent / f"{vehicle}.toml")]
    return out + [str(x) for x in extra]


def csv_case(d: Path, **edits: Callable[[list[str]], None]) -> list[str]:
    car(d)
    return args_for(write_csv(d, **edits))


def msg_case(d: Path, p: Path, map_text: str = CAR_MAP) -> list[str]:
    car(d, map_text)
    return args_for(p)


def fill_the_disk(mp: pytest.MonkeyPatch) -> None:
    """The disk fills up while the summary JSON is written: part of it is on disk."""
    import yawq.outputs.files as writers

    def full(data: bytes, path: Path) -> None:
        path.write_text('{"schema": 1, "fi')
        raise OSError(errno.ENOSPC, "No space left on device")

    mp.setattr(writers, "write_json", full)


def named(rel: str) -> Callable[[Path], str]:
    return lambda d: str(d / rel)


MIN_DEF = ("--min-defined-fraction", "0.5")

# fmt: off


def with_car(d: Path, log: Path) -> list[str]:
    car(d)
    return args_for(log)


def a_file(p: Path) -> Path:
    p.write_text("not a folder\n")
    return p


def ros2_bag(d: Path) -> Path:
    return message_log(d, "ros2bag-sqlite3", "run_ros2")


def ros2_db3_edit(d: Path, edit: Callable[[Path], object]) -> Path:
    folder = ros2_bag(d)
    edit(next(folder.glob("*.db3")))
    return folder


def ros2_meta(d: Path, text: str) -> Path:
    folder = ros2_bag(d)
    (folder / "metadata.yaml").write_text(text)
    return folder


# --------------------------------------------------------------------- checks


def snapshot(d: Path, skip: Path) -> dict[str, str]:
    return {
        str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(d.rglob("*"))
        if p.is_file() and skip not in p.parents
    }


def stray_temp_files(d: Path) -> list[str]:
    return [str(p) for p in d.rglob("*") if p.name.endswith(".tmp") or ".tmp" in p.name]


def check_complete_outputs(out: Path, stem: str) -> dict:
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(stem + e for e in OUTPUTS), names  # nothing else, nothing hidden
    table = pq.read_table(out / f"{stem}.yawq.parquet")
    assert {"yawq_eps_d", "yawq_eps_n", "yawq_q_s", "yawq_state"} <= set(table.column_names)
    summ = json.loads((out / f"{stem}.summary.json").read_text())
    assert (out / f"{stem}.summary.md").read_text().startswith("# yawq summary")
    assert table.num_rows == summ["samples"]
    return summ


def check_case(case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``yawq analyse`` on the case: its error line, warning or FAIL, inputs untouched,
    no stray temporary file, complete outputs or none."""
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
        before = snapshot(d, out if out is not None else tmp_path / "none")
        res = invoke("analyse", *args, input=b"" if args[0] == "-" else None)
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    err = res.stderr
    assert "Traceback" not in res.output and "internal error" not in err, err
    lines = err.splitlines()
    assert all(line.startswith("yawq: ") for line in lines), err  # no stray Python warnings
    assert res.exit_code == case.code, err
    assert snapshot(d, out if out is not None else tmp_path / "none") == before  # untouched
    assert stray_temp_files(tmp_path) == []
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
    summ = check_complete_outputs(out, Path(args[0].rstrip("/")).stem)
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


def check_inspect(case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``yawq inspect`` on the same log: a report (exit 0) or one error line (exit 2)."""
    d = tmp_path / "in"
    d.mkdir()
    with monkeypatch.context() as mp:
        log = case.build(d, mp)[0]
        before = snapshot(d, tmp_path / "none")
        res = invoke("inspect", log, "--json")
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    assert "Traceback" not in res.output and "internal error" not in res.stderr, res.stderr
    assert res.exit_code in (0, 2), res.output
    if res.exit_code == 2:
        assert res.stderr.startswith(f"yawq: error: {log}: ") and res.stderr.count("\n") == 1
    else:
        assert json.loads(res.stdout)["file"] == log
    assert snapshot(d, tmp_path / "none") == before
    assert stray_temp_files(tmp_path) == []
