"""The Arrow ⇄ NumPy converters of :mod:`yawq.arrowconv` against pyarrow's own
conversions (which import pandas: fine in the test process), and ``yawq analyse``
run in a fresh process, which must never import pandas."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from yawq.arrowconv import (
    as_arrow,
    from_numpy,
    from_strings,
    null,
    null_mask,
    take,
    text,
    to_bool,
    to_f64,
    to_int64,
    to_numpy,
    values,
)

from .conftest import ROOT, sim, vehicle_toml

NUMERIC = ["int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64",
           "float16", "float32", "float64"]  # fmt: skip
#: (offset, length) of the slices: around byte boundaries of the bitmaps, empty, whole
SLICES = [(0, 37), (1, 20), (3, 5), (7, 9), (8, 16), (13, 0), (0, 0), (5, 32)]


def _data(dtype: str, n: int, rng: np.random.Generator) -> np.ndarray:
    if dtype == "bool":
        return rng.random(n) < 0.5
    if dtype.startswith("float"):
        x = rng.normal(size=n).astype(dtype)
        x[::5] = np.nan
        return x
    info = np.iinfo(dtype)
    return rng.integers(info.min, info.max, size=n, dtype=dtype, endpoint=True)


def _pyarrow_arrays(dtype: str, with_nulls: bool) -> list[pa.Array | pa.ChunkedArray]:
    """Arrays made by pyarrow: whole, sliced, chunked (with empty chunks), empty."""
    rng = np.random.default_rng(7)
    x = _data(dtype, 37, rng)
    mask = rng.random(37) < 0.3 if with_nulls else None
    whole = pa.array(x, mask=mask)
    out: list[pa.Array | pa.ChunkedArray] = [whole]
    out += [whole.slice(o, n) for o, n in SLICES]
    out.append(pa.chunked_array([whole.slice(3, 10), whole.slice(0, 0), whole.slice(13, 24)]))
    out.append(pa.chunked_array([whole.slice(9, 11)]))
    out.append(pa.chunked_array([], whole.type))
    return out


@pytest.mark.parametrize("with_nulls", [False, True])
@pytest.mark.parametrize("dtype", NUMERIC)
def test_numeric_to_numpy_as_pyarrow(dtype: str, with_nulls: bool) -> None:
    for arr in _pyarrow_arrays(dtype, with_nulls):
        want = arr.to_numpy(zero_copy_only=False)
        got = to_numpy(arr)
        assert got.dtype == want.dtype and np.array_equal(got, want, equal_nan=True)
        assert got.flags.writeable == want.flags.writeable  # same copy-or-view rule
        assert np.array_equal(null_mask(arr), arr.is_null().to_numpy(zero_copy_only=False))
        valid = ~null_mask(arr)
        assert np.array_equal(values(arr)[valid], want[valid], equal_nan=True)
        # float64 with NaN at nulls, as the readers had it
        f = to_f64(arr)
        assert f.dtype == np.float64
        assert np.array_equal(f, want.astype(np.float64), equal_nan=True)
        if np.dtype(dtype).kind in "iu" and dtype != "uint64":
            ints, nulls = to_int64(arr)
            ref = arr.cast(pa.int64()).fill_null(0).to_numpy(zero_copy_only=False)
            assert ints.dtype == np.int64 and np.array_equal(ints, ref)
            assert np.array_equal(nulls, ~valid)


@pytest.mark.parametrize("with_nulls", [False, True])
def test_bool_to_numpy(with_nulls: bool) -> None:
    for arr in _pyarrow_arrays("bool", with_nulls):
        for fill in (False, True):
            want = arr.fill_null(fill).to_numpy(zero_copy_only=False)
            got = to_bool(arr, null=fill)
            assert got.dtype == np.bool_ and np.array_equal(got, want)
            assert got.flags.writeable  # unpacked: always a new array
        if not with_nulls:
            assert np.array_equal(to_numpy(arr), arr.to_numpy(zero_copy_only=False))
    with pytest.raises(TypeError):
        to_bool(pa.array([1, 2]))


def test_zero_copy_is_read_only() -> None:
    x = np.arange(10.0)
    arr = pa.array(x)
    v = values(pa.chunked_array([arr]))
    assert not v.flags.writeable and np.shares_memory(v, np.frombuffer(arr.buffers()[1]))
    with pytest.raises(ValueError):
        v[0] = 1.0
    # nulls or several chunks: a copy the caller may write
    assert to_f64(pa.array(x, mask=x > 5)).flags.writeable
    assert to_f64(pa.chunked_array([arr, arr])).flags.writeable
    ints, _ = to_int64(pa.array(np.arange(4), mask=np.array([0, 1, 0, 0], bool)))
    ints[0] = 5  # writable


@pytest.mark.parametrize("with_mask", [False, True])
@pytest.mark.parametrize("dtype", [*NUMERIC, "bool"])
def test_from_numpy_as_pa_array(dtype: str, with_mask: bool) -> None:
    rng = np.random.default_rng(3)
    for n in (0, 1, 7, 8, 9, 64, 1001):
        x = _data(dtype, n, rng)
        mask = rng.random(n) < 0.25 if with_mask else None
        got = from_numpy(x, mask=mask)
        want = pa.array(x, mask=mask)
        got.validate(full=True)
        assert got.type == want.type and got.null_count == want.null_count
        assert got.equals(want) or np.array_equal(  # NaN: Arrow's equals says unequal
            to_numpy(got), want.to_numpy(zero_copy_only=False), equal_nan=True
        )
        assert np.array_equal(null_mask(got), np.zeros(n, bool) if mask is None else mask)
        back = values(got)
        keep = slice(None) if mask is None else ~mask
        assert np.array_equal(back[keep], x[keep], equal_nan=True)


def test_from_numpy_strided_typed_and_kept_alive() -> None:
    x = np.arange(20, dtype=np.int64)
    got = from_numpy(x[::3])
    assert got.to_pylist() == list(range(0, 20, 3))
    stamps = from_numpy(np.array([0, 1_000_000], np.int64), type=pa.timestamp("ns"))
    assert stamps.type == pa.timestamp("ns") and stamps.cast(pa.int64()).to_pylist() == [0, 10**6]
    y = np.linspace(0.0, 1.0, 1000)
    arr = from_numpy(y)
    del y  # the Arrow array holds the NumPy buffer
    assert arr[999].as_py() == 1.0
    with pytest.raises(TypeError):
        from_numpy(np.array(["a"]))
    with pytest.raises(TypeError):
        from_numpy(np.zeros(2, np.int32), type=pa.int64())
    with pytest.raises(ValueError):
        from_numpy(np.zeros((2, 2)))
    with pytest.raises(ValueError):
        from_numpy(np.zeros(3), mask=np.zeros(2, bool))


def test_strings_scalars_take_as_arrow() -> None:
    words = ["under", "", None, "é ü 漢", "over"]
    got = from_strings(words)
    got.validate(full=True)
    assert got.equals(pa.array(words, pa.string()))
    assert from_strings([]).equals(pa.array([], pa.string()))
    raw = from_strings([b"\x00\x01", b""])
    assert raw.type == pa.binary() and raw.to_pylist() == [b"\x00\x01", b""]
    assert text("null").equals(pa.scalar("null")) and text(b"").equals(pa.scalar(b""))
    assert not null(pa.float64()).is_valid and null(pa.float64()).type == pa.float64()
    col = pa.chunked_array([pa.array([1.0, None]), pa.array([3.0])])
    assert take(col, np.array([2, 0, 1])).to_pylist() == [3.0, 1.0, None]
    assert np.array_equal(take(np.array([5, 6, 7]), np.array([2, 0])), [7, 5])
    assert take([5, 6, 7], np.array([1])).tolist() == [6]
    assert as_arrow(col) is col
    assert as_arrow(np.arange(3.0)).equals(pa.array(np.arange(3.0)))
    assert as_arrow(np.array(["a", "b"])).equals(pa.array(["a", "b"]))  # via pa.array


def test_null_typed_and_temporal() -> None:
    nulls = pa.nulls(4)
    assert np.isnan(to_f64(nulls)).all() and null_mask(nulls).all()
    ts = pa.array([0, None, 5], pa.timestamp("ms"))
    ints, mask = to_int64(ts)
    assert ints.tolist() == [0, 0, 5] and mask.tolist() == [False, True, False]
    with pytest.raises(TypeError):
        values(pa.array(["a"]))


# -- no pandas on the analyse path ----------------------------------------------------------

#: run the CLI in this process, then say whether pandas was imported
NO_PANDAS = """
import sys
sys.argv = ["yawq", *sys.argv[1:]]
from yawq.cli import app
try:
    app(prog_name="yawq")
except SystemExit as exc:
    code = exc.code
else:
    code = 0
assert code == 0, f"exit {code}"
loaded = sorted(m for m in sys.modules if m == "pandas" or m.startswith("pandas."))
assert not loaded, f"pandas imported: {loaded[:5]}"
print("no pandas")
"""


def _hostile_logs(d: Path) -> tuple[Path, Path, Path]:
    """A Parquet log (several row groups) and a CSV log with nulls, NaN, text, integer
    and boolean columns, two rows swapped (``--sort-time``), and the vehicle file."""
    v, s = sim("under", steer="sine", rate=200.0)
    n = len(s.time)
    rng = np.random.default_rng(5)
    cols: dict[str, pa.Array] = {"time": pa.array(s.time)}
    cols.update({k: pa.array(x) for k, x in s.channels.items()})
    cols["steer"] = pa.array(s.channels["steer"], mask=rng.random(n) < 0.02)
    yaw = s.channels["yaw_rate"].copy()
    yaw[rng.integers(0, n, 5)] = np.nan
    cols["yaw_rate"] = pa.array(yaw)
    cols["note"] = pa.array([None if i % 7 == 0 else f"row {i}" for i in range(n)])
    cols["count"] = pa.array(np.arange(n, dtype=np.int32), mask=rng.random(n) < 0.1)
    cols["flag"] = pa.array(rng.random(n) < 0.5, mask=rng.random(n) < 0.1)
    cols["q"] = pa.array(rng.random(n))  # named like an output column: renamed
    order = np.arange(n)
    order[[50, 51]] = order[[51, 50]]
    table = pa.table(cols).take(pa.array(order))
    parquet = d / "log.parquet"
    pq.write_table(table, parquet, row_group_size=100)
    csv = d / "log.csv"
    import pyarrow.csv as pacsv

    pacsv.write_csv(table.drop_columns(["flag"]), csv)
    car = d / "car.toml"
    car.write_text(vehicle_toml(v))
    return parquet, csv, car


def _run_without_pandas(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}  # this checkout's yawq
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(NO_PANDAS), *args],
        capture_output=True, text=True, cwd=cwd, env=env, timeout=300,
    )  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize(
    "case",
    ["parquet", "csv", "parquet-mcap", "sample-parquet", "sample-csv", "multirate-csv", "sensors"],
)
def test_analyse_never_imports_pandas(tmp_path: Path, case: str) -> None:
    parquet, csv, car = _hostile_logs(tmp_path)
    samples = ROOT / "sample_logs"
    out = ["--out", str(tmp_path / "out"), "-q"]
    args = {
        "parquet": [str(parquet), "-V", str(car), "--sort-time"],
        "csv": [str(csv), "-V", str(car), "--sort-time", "--plot", "--report", "html"],
        "parquet-mcap": [str(parquet), "-V", str(car), "--sort-time",
                         "--format-out", "parquet", "--format-out", "mcap"],
        "sample-parquet": [str(samples / "table1_under.parquet")],
        "sample-csv": [str(samples / "table1_over_sine.csv")],
        "multirate-csv": [str(samples / "table1_under_joined.csv")],
        "sensors": [str(samples / "table1_under_sensors")],
    }[case]  # fmt: skip
    proc = _run_without_pandas(["analyse", *args, *out], tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "no pandas" in proc.stdout
    assert any((tmp_path / "out").glob("*.yawq.parquet"))
