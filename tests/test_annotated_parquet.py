"""The annotated Parquet file is the log as logged plus the verdict: every input column
unchanged under its own name (the clock too), yawq's own columns beside them with nulls
where undefined, and a unit in every field's metadata.

The fixture is the real track log excerpt (tests/real_logs/stanford_corners, clock
from 229.99 s) with one steer sample replaced by a 0.478 rad spike, as the full log
has one: the low-pass takes it out of what yawq used, not out of what was logged."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from yawq.io.mapping import ChannelMap, parse_channel_map
from yawq.io.readers import read_log
from yawq.pipeline import Result, analyse
from yawq.samples import write_message_sample
from yawq.vehicle import load_vehicle, load_vehicle_file

from .conftest import invoke, sim, vehicle_toml

REAL = Path(__file__).parent / "real_logs" / "stanford_corners"
SPIKE_ROW, SPIKE_RAD = 1234, 0.478
#: the units the map and the channel table give the mapped columns of the fixture
MAPPED_UNITS = {"t": "s", "delta": "rad", "vx": "m/s", "vy": "m/s", "yawRate": "rad/s",
                "ayCGFilt": "m/s^2", "yawAngAccFilt": "rad/s^2"}  # fmt: skip
YAWQ_FLOATS = ("time", "steer", "u", "v", "yaw_rate", "ay", "yaw_acc", "fy_front", "fy_rear",
               "eps_d", "eps_n", "q", "q_s", "confidence")  # fmt: skip


@pytest.fixture(scope="module")
def spiked(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """The spiked log, its vehicle file, the annotated table the CLI wrote and the
    library's Result of the same log."""
    d = tmp_path_factory.mktemp("spiked")
    table = pq.read_table(REAL / "stanford_corners.parquet")
    delta = table.column("delta").to_numpy().copy()
    delta[SPIKE_ROW] = SPIKE_RAD
    log = d / "track.parquet"
    pq.write_table(table.set_column(1, "delta", pa.array(delta)), log)
    car = d / "vehicle.toml"
    shutil.copy(REAL / "vehicle.toml", car)
    res = invoke("analyse", str(log), "-V", str(car), "-o", str(d / "out"), "-q")
    assert res.exit_code == 0, res.stderr
    path = d / "out" / "track.yawq.parquet"
    cmap = vehicle_map(car)
    result = analyse(read_log(str(log), channel_map=cmap).signals, load_vehicle(car))
    return {"log": log, "car": car, "path": path, "table": pq.read_table(path), "res": result}


def vehicle_map(car: Path) -> ChannelMap:
    """The map in a vehicle file's [channels], as ``yawq analyse -V`` reads it."""
    vf = load_vehicle_file(car)
    return parse_channel_map(vf.channels, vf.align, vf.path)


def own(table: pa.Table) -> dict[str, str]:
    names: dict[str, str] = json.loads(table.schema.metadata[b"yawq.columns"])
    return names


def test_every_input_column_is_the_file_bit_for_bit_first_and_in_order(spiked) -> None:
    table, logged = spiked["table"], pq.read_table(spiked["log"])
    assert table.column_names[: logged.num_columns] == logged.column_names
    for name in logged.column_names:
        a, b = table.column(name), logged.column(name)
        assert a.type == b.type, name
        assert np.array_equal(a.to_numpy().view(np.uint64), b.to_numpy().view(np.uint64)), name
    assert table.column("delta")[SPIKE_ROW].as_py() == SPIKE_RAD  # the spike as logged
    assert abs(table.column("yawq_steer")[SPIKE_ROW].as_py()) < 0.5 * SPIKE_RAD  # low-passed
    assert (
        pc.max(pc.abs(pc.subtract(table.column("ayCGFilt"), table.column("yawq_ay")))).as_py() > 0
    )


def test_the_logged_clock_is_kept_and_the_relative_time_starts_at_plus_zero(spiked) -> None:
    table, res = spiked["table"], spiked["res"]
    t = table.column("t").to_numpy()
    assert t[0] == pytest.approx(229.99, abs=1e-9)  # the log's own clock, not re-based
    rel = table.column("yawq_time").to_numpy()
    assert rel[0] == 0.0 and not np.signbit(rel[0]) and rel.min() == 0.0
    np.testing.assert_allclose(rel, t - t[0], rtol=0, atol=1e-9)  # s from the first sample
    assert np.array_equal(rel, res.signals.time)  # the time base of the summary's times


def test_yawq_columns_hold_what_the_analysis_used(spiked) -> None:
    table, res = spiked["table"], spiked["res"]
    names = own(table)
    assert isinstance(res, Result)
    for ch, x in res.signals.channels.items():  # conditioned SI, exactly
        assert np.array_equal(table.column(names[ch]).to_numpy(), x, equal_nan=True), ch
    want = {"eps_d": res.eps_d, "eps_n": res.eps_n, "q": res.q, "q_s": res.q_s,
            "confidence": res.confidence, "fy_front": res.forces.front,
            "fy_rear": res.forces.rear}  # fmt: skip
    for what, x in want.items():
        assert np.array_equal(table.column(names[what]).to_numpy(), x, equal_nan=True), what
    assert table.column(names["q_reliable"]).to_pylist() == res.q_reliable.tolist()
    assert table.column(names["segment"]).to_pylist() == res.segment.tolist()
    assert res.events is not None
    ev = res.events.sample_event
    assert table.column(names["event"]).to_pylist() == [None if e < 0 else e for e in ev]
    codes = {"under": -1, "neutral": 0, "over": 1, "undefined": 2}
    got = table.column(names["state"]).to_pylist()
    assert [codes[s] for s in got] == res.state.tolist()
    assert pa.types.is_dictionary(table.schema.field(names["state"]).type)


def test_undefined_is_null_never_nan_in_yawq_columns(spiked) -> None:
    table, res = spiked["table"], spiked["res"]
    names = own(table)
    for what in YAWQ_FLOATS:
        col = table.column(names[what])
        assert pc.sum(pc.is_nan(col)).as_py() in (0, None), what  # nulls are not NaN
    undefined = int(np.isnan(res.q_s).sum())
    assert undefined > 0
    q_s = table.column(names["q_s"])
    assert q_s.null_count == undefined
    state = np.array(table.column(names["state"]).to_pylist())
    assert np.array_equal(np.array(q_s.is_null().to_pylist()), state == "undefined")
    assert table.column(names["eps_d"]).null_count == int((~np.isfinite(res.eps_d)).sum()) > 0
    outside = int((res.events.sample_event < 0).sum()) if res.events is not None else 0
    assert table.column(names["event"]).null_count == outside  # not -1


def test_every_field_has_a_unit_and_yawq_fields_a_description(spiked) -> None:
    table = spiked["table"]
    names = own(table)
    for f in table.schema:
        assert f.metadata is not None and b"unit" in f.metadata, f.name
    unit = {f.name: f.metadata[b"unit"].decode() for f in table.schema}
    assert {k: unit[k] for k in MAPPED_UNITS} == MAPPED_UNITS
    assert unit["yawRateFilt"] == unit["axCGFilt"] == ""  # carried: neither map nor file says
    assert unit[names["steer"]] == "rad" and unit[names["ay"]] == "m/s^2"
    assert unit[names["fy_front"]] == "N" and unit[names["time"]] == "s"
    assert unit[names["q"]] == "-"
    assert table.schema.field("delta").metadata[b"channel"] == b"steer"
    for name in names.values():
        assert table.schema.field(name).metadata[b"description"], name
    assert b"yawq.units" not in table.schema.metadata  # per field now


def test_mapped_units_and_signs_come_back_as_logged(tmp_path: Path) -> None:
    """A log in degrees and km/h with a flipped yaw rate (SAE): the input columns keep
    the degrees, km/h and sign; yawq's are SI and ISO, as the analysis used them."""
    v, s = sim("under", steer="sine", rate=200.0, duration=4.0)
    t0 = 1_700_000_000.25
    cols = {
        "stamp": s.time + t0,
        "steer_deg": np.degrees(s.get("steer")),
        "speed_kmh": s.get("u") * 3.6,
        "vy": s.get("v"),
        "r_sae": -s.get("yaw_rate"),
        "fyf": s.get("fy_front"),
        "fyr": s.get("fy_rear"),
        "lap": np.arange(len(s)) // 100,
    }
    log = tmp_path / "deg.parquet"
    pq.write_table(pa.table(cols), log)
    car = tmp_path / "car.toml"
    car.write_text(
        vehicle_toml(v)
        + '\n[channels]\ntime = "stamp"\nsteer = { field = "steer_deg", unit = "deg" }\n'
        'u = { field = "speed_kmh", unit = "km/h" }\nv = "vy"\n'
        'yaw_rate = { field = "r_sae", sign = -1 }\nfy_front = "fyf"\nfy_rear = "fyr"\n'
    )
    res = invoke("analyse", str(log), "-V", str(car), "-o", str(tmp_path / "o"), "-q")
    assert res.exit_code == 0, res.stderr
    table = pq.read_table(tmp_path / "o" / "deg.yawq.parquet")
    for name, x in cols.items():
        assert np.array_equal(table.column(name).to_numpy(), x), name
    unit = {f.name: f.metadata[b"unit"].decode() for f in table.schema}
    assert unit["steer_deg"] == "deg" and unit["speed_kmh"] == "km/h" and unit["stamp"] == "s"
    assert unit["r_sae"] == "rad/s" and unit["lap"] == ""
    lib = analyse(read_log(str(log), channel_map=vehicle_map(car)).signals, v)
    np.testing.assert_array_equal(table.column("yawq_steer").to_numpy(), lib.signals.get("steer"))
    np.testing.assert_allclose(table.column("yawq_steer").to_numpy(), s.get("steer"), atol=1e-12)
    np.testing.assert_allclose(table.column("yawq_yaw_rate").to_numpy(), s.get("yaw_rate"),
                               atol=1e-12)  # fmt: skip


def test_pandas_reads_it_with_the_nulls(spiked) -> None:
    import pandas as pd

    df = pd.read_parquet(spiked["path"])
    table = spiked["table"]
    assert list(df.columns) == table.column_names
    assert df["delta"].iloc[SPIKE_ROW] == SPIKE_RAD
    assert int(df["yawq_q_s"].isna().sum()) == table.column("yawq_q_s").null_count
    assert str(df["yawq_state"].dtype) == "category"
    arrow = pd.read_parquet(spiked["path"], dtype_backend="pyarrow")
    assert int(arrow["yawq_event"].isna().sum()) == table.column("yawq_event").null_count


def test_duckdb_reads_it_with_the_nulls(spiked) -> None:
    duckdb = pytest.importorskip("duckdb")
    table = spiked["table"]
    row = (
        duckdb.connect()
        .execute(
            f"SELECT count(*) FILTER (WHERE yawq_q_s IS NULL), min(t), min(yawq_time), "
            f"max(delta) FROM '{spiked['path']}'"
        )
        .fetchone()
    )
    assert row is not None
    nulls, t0, rel0, peak = row
    assert nulls == table.column("yawq_q_s").null_count
    assert t0 == pytest.approx(229.99, abs=1e-9) and rel0 == 0.0
    assert peak == SPIKE_RAD


def test_the_annotated_file_analysed_again_gives_the_same_file(spiked, tmp_path: Path) -> None:
    """yawq's own columns are left out when it is read back: the input columns and the
    embedded map and vehicle make the same analysis."""
    res = invoke("analyse", str(spiked["path"]), "-o", str(tmp_path), "-q")
    assert res.exit_code == 0, res.stderr
    again = pq.read_table(tmp_path / "track.yawq.yawq.parquet")
    first = spiked["table"]
    assert again.column_names == first.column_names
    for name in first.column_names:
        assert again.column(name).equals(first.column(name)), name
        assert again.schema.field(name).metadata == first.schema.field(name).metadata, name


def test_a_message_log_has_its_fields_on_the_grid_and_the_stamps(tmp_path: Path) -> None:
    """An MCAP log is resampled: each mapped field is a column named topic.field, on the
    grid in the log's own unit and sign; the stamps of the grid are on the log's clock;
    the file analysed again gives the same verdict."""
    v, s = sim("under", steer="sine", rate=1000.0, duration=3.0)
    mcap = write_message_sample(s, v, tmp_path / "run.mcap", "mcap-ros2")
    res = invoke("analyse", str(mcap), "-o", str(tmp_path / "o"), "-q")
    assert res.exit_code == 0, res.stderr
    table = pq.read_table(tmp_path / "o" / "run.yawq.parquet")
    lib = analyse(read_log(str(mcap)).signals, v)
    loaded = read_log(str(mcap)).signals
    names = own(table)
    assert "clock_ns" in names
    stamps = table.column(names["clock_ns"]).to_numpy()
    span = loaded.provenance["align"]["span_ns"]
    assert stamps[0] >= span[0] and stamps[-1] <= span[1]
    assert np.array_equal(np.diff(stamps), np.full(stamps.size - 1, 10_000_000))  # 100 Hz
    for name, lg in loaded.logged.items():
        assert "." in name and table.schema.field(name).metadata[b"channel"] == lg.channel.encode()
        si = loaded.channels[lg.channel]
        np.testing.assert_allclose(table.column(name).to_numpy() * lg.factor + lg.offset, si,
                                   rtol=1e-12, atol=1e-12)  # fmt: skip
    again = invoke("analyse", str(tmp_path / "o" / "run.yawq.parquet"), "-o",
                   str(tmp_path / "again"), "-q")  # fmt: skip
    assert again.exit_code == 0, again.stderr
    back = pq.read_table(tmp_path / "again" / "run.yawq.yawq.parquet")
    assert back.column(names["state"]).to_pylist() == table.column(names["state"]).to_pylist()
    assert np.array_equal(back.column(names["clock_ns"]).to_numpy(), stamps)
    assert lib.state.size == table.num_rows


def test_the_benchmark_runs(tmp_path: Path) -> None:
    """benchmarks/annotated_parquet.py at a tiny size: both layouts written and measured
    (correctness only, no timing asserted)."""
    import importlib.util

    path = Path(__file__).parent.parent / "benchmarks" / "annotated_parquet.py"
    spec = importlib.util.spec_from_file_location("annotated_parquet", path)
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    r = bench.run(2000, 1, tmp_path)
    assert r["rows"] == 2000 and r["after"]["columns"] == r["before"]["columns"] + 7
    assert r["after"]["peak_mb"] > 0 and r["before"]["mb"] > 0
