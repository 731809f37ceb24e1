"""Hostile tables (CSV / Parquet) from a review of the tabular input path.

Each defect has its exact reproduction and a variant, run through the real
CLI with the conventions of ``tests/test_bad_inputs.py`` (one error line
naming the file, exit 2, no outputs, input untouched; or exit 0 with a
summary warning saying what was assumed), plus checks of the values where
"it works" is the promise: the time base, the precision of epoch
nanoseconds, and the columns of the annotated output.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv
import pyarrow.parquet as pq
import pytest

from yawq.io.tabular import free_name
from yawq.io.timebase import unit_from_name

from .bad_input_corpus import (
    S100,
    Case,
    args_for,
    car,
    check_case,
    check_inspect,
    csv_bytes,
    csv_cols,
    named,
    parquet,
    parquet_cols,
    put,
    with_car,
)
from .conftest import invoke, sim

N = len(S100)  # 201 rows at 100 Hz
_, S200 = sim("under", rate=200.0, duration=2.0)  # 401 rows at 200 Hz
EPOCH_NS = 1_700_000_000_123_456_789


def csv_with(d: Path, name: str = "run.csv", **cols: list[str]) -> Path:
    """The 100 Hz step as CSV with some columns replaced or added (text cells)."""
    return put(d / name, csv_bytes({**csv_cols(), **cols}))


def csv_time(d: Path, stamps: np.ndarray, header: str = "time") -> Path:
    cols = csv_cols()
    del cols["time"]
    return put(d / "run.csv", csv_bytes({header: [str(int(x)) for x in stamps], **cols}))


def pq_with(d: Path, **cols: object) -> Path:
    return parquet(d, pa.table({**parquet_cols(), **cols}))


def with_map(d: Path, log: Path, map_text: str) -> list[str]:
    car(d)
    return [*args_for(log), "--map", str(car(d, map_text, "map.toml"))]


def csv200_us(d: Path) -> list[str]:
    cols = {"time": [str(round(x * 1e6)) for x in S200.time]}
    for c in ("steer", "u", "v", "yaw_rate", "fy_front", "fy_rear"):
        cols[c] = [repr(float(x)) for x in S200.get(c)]
    return with_car(d, put(d / "run.csv", csv_bytes(cols)))


MS = np.arange(N, dtype=np.int64) * 10  # 100 Hz in ms
YEAR_9999 = np.datetime64("9999-01-01T00:00:00") + np.arange(N) * np.timedelta64(1, "s")
MAP_COL = pa.array([{"k": i} for i in range(N)], type=pa.map_(pa.string(), pa.int64()))

# fmt: off
CASES = [
    # ---- 1. integer stamps in ms / us / ns read as seconds ------------------
    Case("int-ms-time-no-unit", "csv", lambda d, mp: with_car(d, csv_time(d, MS)),
         0, "time: no unit given; integer stamps with median step 10 read as ms (100 Hz, 2 s"),
    Case("int-us-time-200hz", "csv", lambda d, mp: csv200_us(d),
         0, "integer stamps with median step 5000 read as us (200 Hz, 2 s)"),
    Case("int-epoch-ms-time", "parquet",
         lambda d, mp: with_car(d, pq_with(d, time=1_700_000_000_000 + MS)),
         0, "epoch-like values (1.7e+12) read as ms (100 Hz, 2 s)"),
    Case("time-unit-from-column-name", "csv",
         lambda d, mp: with_map(d, csv_time(d, MS, "Time[ms]"), '[channels.time]\nfield = "Time[ms]"\n'),
         0, "the column name 'Time[ms]' says ms: read as ms (100 Hz, 2 s)"),
    Case("whole-number-float-ms-time", "parquet",
         lambda d, mp: with_car(d, pq_with(d, time=MS.astype(np.float64))),
         0, "whole-number stamps with median step 10 read as ms (100 Hz"),
    Case("int-time-ambiguous-unit", "csv",
         lambda d, mp: with_car(d, csv_time(d, np.arange(N) * 100)),
         2, "column 'time' (time) has integer stamps (median step 100) and no unit: ambiguous, "
            "ms (10 Hz, 20 s) or us (10 kHz, 0.02 s)"),
    Case("int-time-no-plausible-unit", "parquet",
         lambda d, mp: with_car(d, pq_with(d, time=np.arange(N, dtype=np.int64) * 10**12)),
         2, "no unit makes them a plausible vehicle log"),
    # ---- 2. booleans accepted as numbers ------------------------------------
    Case("csv-true-false-speed", "csv",
         lambda d, mp: with_car(d, csv_with(d, u=["true", "false"] * (N // 2) + ["true"])),
         2, "column 'u' (u) holds true/false, not numbers (type bool)"),
    Case("parquet-bool-channel", "parquet",
         lambda d, mp: with_map(d, pq_with(d, flag=np.arange(N) % 2 == 0),
                                '[channels.yaw_rate]\nfield = "flag"\n'),
         2, "column 'flag' (yaw_rate) holds true/false, not numbers (type bool)"),
    # ---- 3. internal errors -------------------------------------------------
    Case("csv-duplicate-after-strip", "csv",
         lambda d, mp: with_car(d, put(d / "run.csv", _dup_csv())),
         2, "duplicate column name 'u' (columns 3 and 8: 'u' and ' u ' once spaces are stripped)"),
    Case("parquet-duplicate-column", "parquet",
         lambda d, mp: with_car(d, parquet(d, pa.table(parquet_cols()).append_column(
             "v", pa.array(np.zeros(N))))),
         2, "duplicate column name 'v' (columns 4 and 8); column names must be unique"),
    Case("parquet-map-column-mapped", "parquet",
         lambda d, mp: with_car(d, pq_with(d, u=MAP_COL)),
         2, "column 'u' (u) is not numeric (type map<string, int64"),
    Case("parquet-timestamp-s-year-9999", "parquet",
         lambda d, mp: with_car(d, pq_with(d, time=pa.array(YEAR_9999, pa.timestamp("s")))),
         2, "column 'time' (time) has a stamp 2.53371e+14 ms (≈ year 9999) beyond the range of "
            "nanosecond time stamps (years 1678–2262)"),  # Parquet keeps timestamp[s] as ms
    Case("csv-iso-time-year-9999", "csv",
         lambda d, mp: with_car(d, csv_with(d, time=[str(x).replace("T", " ") for x in YEAR_9999])),
         2, "column 'time' (time) has a stamp 2.53371e+11 s (≈ year 9999) beyond the range of "
            "nanosecond time stamps"),
    Case("int-seconds-1e12-unit-s", "parquet",
         lambda d, mp: with_map(d, pq_with(d, time=10**12 + np.arange(N, dtype=np.int64)),
                                '[channels.time]\nfield = "time"\nunit = "s"\n'),
         2, "has a stamp 1e+12 s (≈ year 33658) beyond the range of nanosecond time stamps"),
    Case("time-scale-1e-320", "parquet",
         lambda d, mp: with_map(d, pq_with(d), '[channels.time]\nfield = "time"\nscale = 1e-320\n'),
         2, "channels.time.scale 1e-320 is too small", names=named("map.toml")),
    Case("time-scale-underflows-with-ns", "parquet",
         lambda d, mp: with_map(d, pq_with(d, time=MS * 1_000_000),
                                '[channels.time]\nfield = "time"\nunit = "ns"\nscale = 1e-300\n'),
         2, "unit ns and scale 1e-300 give 1e-309 s per count, which is not a normal float64"),
    Case("time-scale-sub-ns-steps", "csv",
         lambda d, mp: with_map(d, csv_with(d), '[channels.time]\nfield = "time"\nscale = 1e-9\n'),
         2, "steps are 1e-11 s on average after unit and scale, below 1 ns"),
    Case("epoch-ns-csv-no-unit", "csv",
         lambda d, mp: with_car(d, csv_time(d, EPOCH_NS + MS * 1_000_000)),
         0, "epoch-like values (1.7e+18) read as ns (100 Hz, 2 s)"),
    # ---- 4. input columns named like output columns -------------------------
    # input columns named like yawq's keep their names: see
    # test_input_columns_named_like_yawq_columns_keep_their_names
]
# fmt: on


def _dup_csv() -> bytes:
    cols = csv_cols()
    names = [*cols, " u "]
    rows = zip(*(cols[c] for c in cols), strict=True)
    return (",".join(names) + "\n" + "".join(",".join(r) + ",1\n" for r in rows)).encode()


@pytest.mark.parametrize("case", [c.param() for c in CASES])
def test_hostile_table(case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    check_case(case, tmp_path, monkeypatch)


@pytest.mark.parametrize("case", [pytest.param(c, id=c.id) for c in CASES])
def test_inspect_hostile_table(case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    check_inspect(case, tmp_path, monkeypatch)


# ------------------------------------------------------------- the values


def analyse(args: list[str], out: Path) -> tuple[dict, pa.Table]:
    res = invoke("analyse", *args, "--out", str(out))
    assert res.exit_code == 0, res.stderr
    stem = Path(args[0]).stem
    summ = json.loads((out / f"{stem}.summary.json").read_text())
    return summ, pq.read_table(out / f"{stem}.yawq.parquet")


def time_warnings(summ: dict) -> list[str]:
    return [w for w in summ["warnings"] if w.startswith("time:")]


def test_int_ms_time_gives_the_real_time_base(tmp_path: Path) -> None:
    summ, table = analyse(with_car(tmp_path, csv_time(tmp_path, MS)), tmp_path / "out")
    assert summ["duration_s"] == pytest.approx(2.0)
    np.testing.assert_allclose(table.column("yawq_time").to_numpy(), S100.time, atol=1e-12)
    assert table.column("time").to_pylist() == MS.tolist()  # the logged clock, as logged
    assert table.schema.field("time").metadata[b"unit"] == b"ms"
    assert summ["provenance"]["time"] == {"field": "time", "unit": "ms", "unit_from": "inferred"}


def test_inspect_reports_the_same_time_base(tmp_path: Path) -> None:
    """``yawq inspect`` reads the time column as the analysis does (2 s, not 2000 s)."""
    res = invoke("inspect", str(csv_time(tmp_path, MS)), "--json")
    assert res.exit_code == 0, res.stderr
    info = json.loads(res.stdout)
    assert info["span_s"] == pytest.approx(2.0) and info["rate_hz"] == pytest.approx(100.0)
    assert info["time_unit"] == "ms"
    assert any(w.startswith("time:") and "read as ms" in w for w in info["warnings"])


def test_float_seconds_and_explicit_units_stay_silent(tmp_path: Path) -> None:
    for name, args in {
        "float_s": with_car(tmp_path, csv_with(tmp_path, "float_s.csv")),
        "int_ms_unit": with_map(tmp_path, csv_time(tmp_path, MS),
                                '[channels.time]\nfield = "time"\nunit = "ms"\n'),
        "ts_us": with_car(tmp_path, pq_with(tmp_path, time=pa.array(
            MS * 1000, pa.int64()).cast(pa.timestamp("us")))),
    }.items():  # fmt: skip
        summ, table = analyse(args, tmp_path / name)
        assert time_warnings(summ) == [], name
        assert summ["duration_s"] == pytest.approx(2.0), name
        np.testing.assert_allclose(table.column("yawq_time").to_numpy(), S100.time, atol=1e-9)


def test_epoch_ns_keeps_nanosecond_precision(tmp_path: Path) -> None:
    # 1.7e18 ns as float64 seconds-since-1970 would round to ~0.2 µs steps
    stamps = EPOCH_NS + MS * 1_000_000 + np.arange(N) % 3  # ns jitter that must survive
    args = with_map(tmp_path, pq_with(tmp_path, time=stamps),
                    '[channels.time]\nfield = "time"\nunit = "ns"\n')  # fmt: skip
    summ, table = analyse(args, tmp_path / "out")
    want = (stamps - stamps[0]).astype(np.float64) * 1e-9
    assert np.array_equal(table.column("yawq_time").to_numpy(), want)
    assert np.array_equal(table.column("time").to_numpy(), stamps)  # epoch ns, as logged
    assert summ["time_origin_s"] == pytest.approx(EPOCH_NS * 1e-9, abs=1e-6)
    assert time_warnings(summ) == []


def test_unmapped_nested_columns_are_carried_through(tmp_path: Path) -> None:
    struct = pa.array([{"a": i, "b": "x"} for i in range(N)])
    lists = pa.array([[i, i + 1] for i in range(N)])
    args = with_car(tmp_path, pq_with(tmp_path, tags=MAP_COL, info=struct, pts=lists))
    _, table = analyse([*args, "--sort-time"], tmp_path / "out")
    assert table.schema.field("tags").type == MAP_COL.type
    assert table.column("tags").to_pylist() == MAP_COL.to_pylist()
    assert table.column("info").to_pylist() == struct.to_pylist()
    assert table.column("pts").to_pylist() == lists.to_pylist()


def test_input_columns_named_like_yawq_columns_keep_their_names(tmp_path: Path) -> None:
    state = np.arange(N)
    speed = S100.get("u") * 3.6
    log = pq_with(tmp_path, state=state, q=np.ones(N), Speed=speed, eps_d=np.full(N, 9.0),
                  yawq_q=np.full(N, 7.0))  # fmt: skip
    args = with_map(tmp_path, log, '[channels.u]\nfield = "Speed"\nunit = "km/h"\n')
    summ, table = analyse(args, tmp_path / "out")
    assert b"yawq.renamed_columns" not in table.schema.metadata
    assert "renamed_columns" not in summ["provenance"]
    assert np.array_equal(table.column("state").to_numpy(), state)
    assert np.array_equal(table.column("u").to_numpy(), S100.get("u"))  # the logged 'u'
    assert np.array_equal(table.column("Speed").to_numpy(), speed)  # km/h, as logged
    assert table.schema.field("Speed").metadata[b"unit"] == b"km/h"
    np.testing.assert_allclose(table.column("yawq_u").to_numpy(), S100.get("u"), rtol=1e-12)
    assert np.all(table.column("eps_d").to_numpy() == 9.0)
    assert np.all(table.column("yawq_q").to_numpy() == 7.0)  # the input's, not yawq's Q
    own = json.loads(table.schema.metadata[b"yawq.columns"])
    assert own["q"] == "yawq_yawq_q" and own["state"] == "yawq_state"
    assert pa.types.is_dictionary(table.schema.field("yawq_state").type)  # yawq's own
    assert not np.all(table.column("yawq_eps_d").to_numpy() == 9.0)
    assert len(set(table.column_names)) == len(table.column_names)


def test_yawq_columns_are_the_prefixed_ones_and_listed(tmp_path: Path) -> None:
    log = csv_with(tmp_path, note=["x"] * N)
    _, table = analyse(with_car(tmp_path, log), tmp_path / "o")
    own = json.loads(table.schema.metadata[b"yawq.columns"])
    inputs = pa.csv.read_csv(log).column_names
    assert table.column_names == inputs + list(own.values())
    assert all(c.startswith("yawq_") for c in own.values())
    assert {"eps_d", "eps_n", "q", "q_s", "state", "event", "time"} <= set(own)
    assert free_name("state", {"yawq_state", "yawq_yawq_state"}) == "yawq_yawq_yawq_state"


@pytest.mark.parametrize(
    ("name", "unit"),
    [("time_ms", "ms"), ("t_us", "us"), ("timestamp_ns", "ns"), ("Time[ms]", "ms"),
     ("Time (s)", "s"), ("time.usec", "us"), ("time µs", "us"), ("time", None),
     ("times", None), ("t_ums", None), ("Time[MS]", "ms")],
)  # fmt: skip
def test_unit_from_column_name(name: str, unit: str | None) -> None:
    assert unit_from_name(name) == unit
