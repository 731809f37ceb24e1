"""Multi-rate tables: a CSV or Parquet joined from sensors at different
rates, a table whose map has ``[align]``, and a run of several tables (one per sensor,
in one folder) are aligned the way message logs are — each channel interpolated from
its own finite samples, never extrapolated, holes longer than ``max_gap_s`` left NaN
(undefined) — instead of being rejected or left undefined.

The fixtures are the exactly simulated Table 1 under-steer step at 1 kHz, decimated
per sensor as the message-log samples are (steer 50 Hz, twist 100 Hz, axles 200 Hz).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

from yawq import Options, analyse
from yawq.errors import InputError
from yawq.io.mapping import load_channel_map
from yawq.io.multirate import multirate_reason
from yawq.io.readers import read_log
from yawq.samples import MESSAGE_MAP, map_toml, write_message_sample

from .conftest import SAMPLES, assert_same_csv, invoke, sim, vehicle_toml

V, S = sim("under", rate=1000.0, duration=3.0)
T0 = 1_765_530_000_000_000_123  # epoch ns, odd on purpose: exactness is checked
T_NS = T0 + np.round(S.time * 1e9).astype(np.int64)
#: channel → decimation of the 1 kHz simulation (rate = 1000 / n Hz)
EVERY = {"steer": 20, "u": 10, "v": 10, "yaw_rate": 10, "fy_front": 5, "fy_rear": 5}
CHANNELS = tuple(EVERY)


def outer_join(every: dict[str, int] = EVERY) -> dict[str, np.ndarray]:
    """The channels on the union of their stamps (the 200 Hz rows), NaN where a
    channel has no sample: what an outer join of the sensors gives."""
    rows = np.arange(0, len(S), min(every.values()))
    cols = {"time": S.time[rows]}
    for name, n in every.items():
        x = S.get(name)[rows].copy()
        x[rows % n != 0] = np.nan
        cols[name] = x
    return cols


def write_csv(path: Path, cols: dict[str, np.ndarray]) -> Path:
    pacsv.write_csv(pa.table(cols), path)
    return path


def linear_bound(x: np.ndarray, h: float) -> float:
    """The error bound of linear interpolation between samples h apart, h²/8·max|x''|
    (x'' from the 1 kHz truth), plus rounding."""
    d2 = np.diff(x, 2) / 1e-3**2
    return float(h**2 / 8 * np.abs(d2).max()) + 1e-12 * float(np.abs(x).max())


# ------------------------------------------------------------- one outer-joined table


def test_outer_joined_table_is_aligned_on_the_densest_channel(tmp_path: Path) -> None:
    sig = read_log(str(write_csv(tmp_path / "run.csv", outer_join()))).signals
    assert len(sig) == 601 and sig.time[-1] == pytest.approx(3.0, abs=1e-12)
    assert sig.provenance["align"]["base"] == "stamps of 'fy_front'"
    assert sig.warnings[-1] == (
        "multi-rate table (steer, u, v, yaw_rate sampled more sparsely than the rows): each "
        "channel interpolated from its own samples onto the stamps of 'fy_front' (steer 50 Hz; "
        "u, v, yaw_rate 100 Hz; fy_front, fy_rear 200 Hz); set [align] in the map to choose "
        "the time base"
    )
    rows = np.arange(0, len(S), 5)
    for name, n in EVERY.items():
        got, truth = sig.get(name), S.get(name)[rows]
        own = rows % n == 0  # the channel's own samples: exact
        assert np.array_equal(got[own], truth[own]), name
        assert np.abs(got - truth).max() <= linear_bound(S.get(name), n * 1e-3), name
    assert not any(np.isnan(sig.get(n)).any() for n in CHANNELS)


def test_outer_joined_parquet_verdict_matches_the_full_rate_log(tmp_path: Path) -> None:
    """The verdict from the joined sensors equals the one from every channel at 200 Hz
    except within the interpolation error of the slow channels."""
    p = tmp_path / "run.parquet"
    pq.write_table(pa.table(outer_join()), p)
    got = analyse(read_log(str(p)).signals, V, Options())
    rows = np.arange(0, len(S), 5)
    full = {"time": S.time[rows], **{n: S.get(n)[rows] for n in CHANNELS}}
    pq.write_table(pa.table(full), tmp_path / "full.parquet")
    ref = analyse(read_log(str(tmp_path / "full.parquet")).signals, V, Options())
    assert np.array_equal(got.q_s, ref.q_s, equal_nan=True)
    assert got.totals_s == pytest.approx(ref.totals_s, abs=1e-12)  # stamps via integer ns
    assert np.nanmax(np.abs(got.eps_n - ref.eps_n)) < 1e-3
    # where every sensor has a sample (the 50 Hz rows) the measures are exact
    both = rows % 20 == 0
    assert np.allclose(got.eps_d[both], ref.eps_d[both], rtol=0, atol=1e-9, equal_nan=True)
    assert np.allclose(got.eps_n[both], ref.eps_n[both], rtol=0, atol=1e-9, equal_nan=True)


def test_stacked_table_with_repeated_stamps_is_aligned_not_rejected(tmp_path: Path) -> None:
    """One row per sensor sample (two sensors at 100 Hz on the same clock): every stamp
    appears twice, each time holding other channels."""
    rows = np.arange(0, len(S), 10)
    a = {"time": S.time[rows], "steer": S.get("steer")[rows], "u": S.get("u")[rows]}
    b = {"time": S.time[rows], "v": S.get("v")[rows], "yaw_rate": S.get("yaw_rate")[rows]}
    nan = np.full(rows.size, np.nan)
    cols = {
        "time": np.concatenate([a["time"], b["time"]]),
        **{k: np.concatenate([a[k], nan]) for k in ("steer", "u")},
        **{k: np.concatenate([nan, b[k]]) for k in ("v", "yaw_rate")},
    }
    order = np.argsort(cols["time"], kind="stable")
    cols = {k: v[order] for k, v in cols.items()}
    for k in ("fy_front", "fy_rear"):  # the axles logged with the first sensor
        cols[k] = np.where(
            np.isnan(cols["steer"]), np.nan, np.interp(cols["time"], S.time, S.get(k))
        )
    sig = read_log(str(write_csv(tmp_path / "run.csv", cols))).signals
    assert len(sig) == rows.size
    assert "301 repeated stamp(s) holding different channels" in sig.warnings[-1]
    for k in ("steer", "u", "v", "yaw_rate"):
        assert np.array_equal(sig.get(k), S.get(k)[rows]), k


def test_a_dense_table_with_isolated_nan_is_an_ordinary_table() -> None:
    t = S.time[::10]
    dense = {n: S.get(n)[::10].copy() for n in CHANNELS}
    dense["steer"][[7, 50, 200]] = np.nan
    assert multirate_reason(t, dense) is None
    dense["u"][1::2] = np.nan  # u at half the rate
    assert multirate_reason(t, dense) == "u sampled more sparsely than the rows"


def test_hole_longer_than_max_gap_is_undefined_not_interpolated(tmp_path: Path) -> None:
    cols = outer_join()
    hole = (cols["time"] > 1.0) & (cols["time"] < 1.5)  # yaw-rate sensor silent 0.5 s
    cols["yaw_rate"][hole] = np.nan
    sig = read_log(str(write_csv(tmp_path / "run.csv", cols))).signals
    r = sig.get("yaw_rate")
    # samples at 1.00 and 1.50 s: every base instant strictly between them is NaN
    inside = (sig.time > 1.0 + 1e-9) & (sig.time < 1.5 - 1e-9)
    assert np.isnan(r[inside]).all() and inside.sum() == 99
    assert not np.isnan(r[~inside]).any()
    assert "channel 'yaw_rate': 99 sample(s) fall in gaps longer than 0.03 s" in (
        " ".join(sig.warnings)
    )
    res = analyse(sig, V, Options())
    assert res.undefined_counts["missing"] == 99
    assert res.totals_s["undefined"] == pytest.approx(0.495, abs=1e-9)


def test_never_extrapolated_the_span_is_what_every_channel_covers(tmp_path: Path) -> None:
    cols = outer_join()
    late = cols["time"] < 0.5
    cols["steer"][late] = np.nan  # the steer encoder starts 0.5 s late
    sig = read_log(str(write_csv(tmp_path / "run.csv", cols))).signals
    assert sig.time_origin == pytest.approx(0.5, abs=1e-12)
    assert sig.time[-1] == pytest.approx(2.5, abs=1e-12) and len(sig) == 501


def test_align_in_the_map_of_a_dense_table_resamples_it(tmp_path: Path) -> None:
    rows = np.arange(0, len(S), 5)  # 200 Hz, every channel finite
    cols = {
        "t": S.time[rows],
        "extra": np.arange(rows.size),
        **{n: S.get(n)[rows] for n in CHANNELS},
    }
    log = write_csv(tmp_path / "run.csv", cols)
    (tmp_path / "m.toml").write_text('[channels]\ntime = "t"\n\n[align]\nrate_hz = 100\n')
    sig = read_log(str(log), channel_map=load_channel_map(tmp_path / "m.toml")).signals
    assert len(sig) == 301 and sig.provenance["align"]["base"] == "uniform 100 Hz"
    for n in CHANNELS:
        assert np.array_equal(sig.get(n), S.get(n)[::10]), n
    assert sig.passthrough == {}  # not on the rows any more: said so
    assert (
        "left out of the annotated output (the table is resampled at 100 Hz): extra"
        in (sig.warnings[-1])
    )
    (tmp_path / "b.toml").write_text('[channels]\ntime = "t"\n\n[align]\nbase = "u"\n')
    sig = read_log(str(log), channel_map=load_channel_map(tmp_path / "b.toml")).signals
    assert np.array_equal(np.asarray(sig.passthrough["extra"]), np.arange(rows.size))
    assert not any("multi-rate" in w for w in sig.warnings)  # asked for: no warning


def test_unmapped_columns_are_kept_at_the_base_channels_rows(tmp_path: Path) -> None:
    cols = outer_join()
    cols["lap"] = np.arange(cols["time"].size) * 1.0
    sig = read_log(str(write_csv(tmp_path / "run.csv", cols))).signals
    assert np.array_equal(np.asarray(sig.passthrough["lap"]), cols["lap"])


def test_backward_stamps_in_a_multirate_table_are_rejected_unless_sorted(tmp_path: Path) -> None:
    cols = outer_join()
    swap = [10, 11]
    for k in cols:
        cols[k][swap] = cols[k][swap[::-1]]
    log = write_csv(tmp_path / "run.csv", cols)
    with pytest.raises(InputError, match=r"1 backward step\(s\), first at row 12 \(line 13\)"):
        read_log(str(log))
    sig = read_log(str(log), sort_time=True).signals
    assert len(sig) == 601


# ------------------------------------------------------------- a run of several tables

LOGGER_MAP = """[channels]
time = { field = "stamp", unit = "ns" }
steer = { file = "steer.csv", field = "data" }
u = { file = "twist_*.csv", field = "vx" }
v = { file = "twist_*.csv", field = "vy" }
yaw_rate = { file = "twist_*.csv", field = "wz" }
fy_front = { file = "axles.parquet", field = "front" }
fy_rear = { file = "axles.parquet", field = "rear" }

[align]
rate_hz = 100.0
"""


def sensor_files(d: Path, twist: str = "twist_042.csv") -> Path:
    """The message-log sample's sensors, one table each, stamped in epoch ns."""
    d.mkdir(parents=True, exist_ok=True)

    def part(n: int, cols: dict[str, str]) -> pa.Table:
        return pa.table({"stamp": T_NS[::n], **{k: S.get(c)[::n] for k, c in cols.items()}})

    pacsv.write_csv(part(20, {"data": "steer"}), d / "steer.csv")
    pacsv.write_csv(part(10, {"vx": "u", "vy": "v", "wz": "yaw_rate"}), d / twist)
    pq.write_table(part(5, {"front": "fy_front", "rear": "fy_rear"}), d / "axles.parquet")
    (d / "notes.txt").write_text("not a sensor\n")
    return d


def test_run_of_tables_equals_the_same_sensors_as_message_topics(tmp_path: Path) -> None:
    """One table per sensor gives exactly what the MCAP sample (the same sensors as
    topics, the same [align]) gives: the tables are aligned like topics."""
    run = sensor_files(tmp_path / "run042")
    (tmp_path / "logger.toml").write_text(LOGGER_MAP)
    got = read_log(str(run), channel_map=load_channel_map(tmp_path / "logger.toml"))
    assert got.format == "tables"
    mcap = write_message_sample(S, V, tmp_path / "run.mcap", "mcap-ros2")
    ref = read_log(str(mcap)).signals
    assert MESSAGE_MAP["align"] == {"rate_hz": 100.0}
    sig = got.signals
    assert np.array_equal(sig.time, ref.time)
    for n in CHANNELS:
        assert np.array_equal(sig.get(n), ref.get(n)), n
    assert sig.provenance["align"]["span_ns"] == [int(T_NS[0]), int(T_NS[-1])]  # exact ns
    assert sig.time_origin == ref.time_origin
    assert sig.provenance["files"]["u"].endswith("twist_042.csv")
    assert sig.provenance["rates_hz"]["steer"] == pytest.approx(50.0)


def test_runs_of_tables_through_the_cli(tmp_path: Path) -> None:
    """`yawq analyse runs/ --map logger.toml`: each folder holding the map's files is
    one log; a sidecar <run>.toml beside a folder works too."""
    for i in (1, 2):
        sensor_files(tmp_path / "runs" / f"run{i}", twist=f"twist_{i:03d}.csv")
    (tmp_path / "logger.toml").write_text(LOGGER_MAP)
    (tmp_path / "car.toml").write_text(vehicle_toml(V))
    out = tmp_path / "out"
    res = invoke("analyse", str(tmp_path / "runs"), "--map", str(tmp_path / "logger.toml"),
         "--vehicle", str(tmp_path / "car.toml"), "--out", str(out), "--json", "-q")  # fmt: skip
    assert res.exit_code == 0, res.stderr
    lines = [json.loads(x) for x in res.stdout.splitlines()]
    assert [Path(x["file"]).name for x in lines] == ["run1", "run2"]
    assert all(x["samples"] == 301 for x in lines)
    assert sorted(p.name for p in out.iterdir())[:3] == [
        "run1.summary.json", "run1.summary.md", "run1.yawq.parquet",
    ]  # fmt: skip
    side = tmp_path / "runs" / "run1.toml"
    side.write_text(vehicle_toml(V) + "\n" + LOGGER_MAP)
    res = invoke("analyse", str(tmp_path / "runs" / "run1"), "--no-write", "--json")
    assert res.exit_code == 0, res.stderr
    assert json.loads(res.stdout)["totals_s"] == lines[0]["totals_s"]


def _run_error(tmp_path: Path, map_text: str, edit: object = None) -> str:
    run = sensor_files(tmp_path / "run")
    if callable(edit):
        edit(run)
    (tmp_path / "m.toml").write_text(map_text)
    (tmp_path / "car.toml").write_text(vehicle_toml(V))
    res = invoke("analyse", str(run), "--map", str(tmp_path / "m.toml"),
         "--vehicle", str(tmp_path / "car.toml"), "--no-write")  # fmt: skip
    assert res.exit_code == 2, res.output
    assert res.stderr.count("\n") == 1 and "Traceback" not in res.output
    return res.stderr.strip()


def test_run_file_missing_lists_what_the_folder_has(tmp_path: Path) -> None:
    err = _run_error(tmp_path, LOGGER_MAP, lambda d: (d / "steer.csv").unlink())
    assert err == (
        f"yawq: error: {tmp_path / 'run'}: file 'steer.csv' named by the channel map is not "
        "in the folder (have: axles.parquet, notes.txt, twist_042.csv)"
    )


def test_run_file_glob_matching_two_files_is_an_error(tmp_path: Path) -> None:
    def twin(d: Path) -> None:
        (d / "twist_043.csv").write_bytes((d / "twist_042.csv").read_bytes())

    err = _run_error(tmp_path, LOGGER_MAP, twin)
    assert err.endswith(
        "file 'twist_*.csv' named by the channel map matches 2 files "
        "(twist_042.csv, twist_043.csv); name one"
    )


def test_run_column_in_several_tables_must_be_picked(tmp_path: Path) -> None:
    text = LOGGER_MAP.replace('steer = { file = "steer.csv", field = "data" }', "")
    text = text.replace("[channels]\n", '[channels]\nsteer = "stamp"\n')
    err = _run_error(tmp_path, text)
    assert err.endswith(
        "column 'stamp' (steer) is in several tables (twist_042.csv, axles.parquet); "
        'pick one with file = "..." in [channels.steer]'
    )


def test_run_column_missing_names_the_file_and_its_columns(tmp_path: Path) -> None:
    err = _run_error(tmp_path, LOGGER_MAP.replace('field = "wz"', 'field = "gz"'))
    assert err == (
        f"yawq: error: {tmp_path / 'run' / 'twist_042.csv'}: column 'gz' (yaw_rate) missing "
        "(have: stamp, vx, vy, wz)"
    )


def test_run_backward_stamps_name_the_file(tmp_path: Path) -> None:
    def back(d: Path) -> None:
        t = pacsv.read_csv(d / "steer.csv").to_pydict()
        t["stamp"][3], t["stamp"][4] = t["stamp"][4], t["stamp"][3]
        pacsv.write_csv(pa.table(t), d / "steer.csv")

    err = _run_error(tmp_path, LOGGER_MAP, back)
    assert err.startswith(f"yawq: error: {tmp_path / 'run' / 'steer.csv'}: time stamps go backward")


def test_a_map_naming_files_given_one_table_asks_for_the_folder(tmp_path: Path) -> None:
    run = sensor_files(tmp_path / "run")
    (tmp_path / "m.toml").write_text(LOGGER_MAP)
    with pytest.raises(InputError, match=r"give the folder that holds them, not one table"):
        read_log(str(run / "steer.csv"), channel_map=load_channel_map(tmp_path / "m.toml"))


def test_map_file_and_group_keys_are_validated(tmp_path: Path) -> None:
    (tmp_path / "m.toml").write_text('[channels]\nu = { field = "vx", file = "" }\n')
    with pytest.raises(InputError, match=r"channels\.u\.file must be text"):
        load_channel_map(tmp_path / "m.toml")
    (tmp_path / "m.toml").write_text('[channels]\nu = { field = "vx", group = -1 }\n')
    with pytest.raises(InputError, match=r"channels\.u\.group must be a whole number"):
        load_channel_map(tmp_path / "m.toml")


def test_message_map_round_trip_is_unchanged() -> None:
    """The map keys added here do not change what a message map writes."""
    assert "file" not in map_toml(MESSAGE_MAP) and "group" not in map_toml(MESSAGE_MAP)


def test_the_bundled_multirate_samples_are_what_yawq_samples_writes(tmp_path: Path) -> None:
    from yawq.outputs.logs import write_csv
    from yawq.samples import joined_table, table1_vehicle, write_sensor_run
    from yawq.sim import Manoeuvre, simulate

    man = Manoeuvre(speed=10.0, steer="step", amplitude=0.02, duration=3.0, rate=1000.0)
    sig = simulate(table1_vehicle("under"), man)
    write_csv(joined_table(sig), tmp_path / "joined.csv")
    want = (SAMPLES / "table1_under_joined.csv").read_bytes()
    assert_same_csv((tmp_path / "joined.csv").read_bytes(), want)
    written = write_sensor_run(sig, tmp_path / "run")
    assert sorted(p.name for p in written) == sorted(
        p.name for p in (SAMPLES / "table1_under_sensors").iterdir()
    )
    for p in written:
        assert_same_csv(p.read_bytes(), (SAMPLES / "table1_under_sensors" / p.name).read_bytes())
