"""Shared fixtures and helpers: the repository's paths, running the CLI in process, the
paper's vehicles and exactly simulated manoeuvres, and comparisons of floats that another
library computed (to a stated tolerance, never to the last bit)."""

from __future__ import annotations

import os
import sys

# One BLAS thread per test process, as the yawq command sets for itself: with a worker
# per core, OpenBLAS's own threads would oversubscribe the machine (its spinning threads
# made tests here up to 10x slower). numpy reads this when first imported, below.
if "numpy" not in sys.modules:
    for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
        os.environ.setdefault(_name, "1")

import io
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest
from click.testing import Result
from typer.testing import CliRunner

from yawq.outputs.logs import write_log
from yawq.samples import table1_vehicle
from yawq.signals import Signals
from yawq.sim import Manoeuvre, simulate
from yawq.vehicle import Tolerances, Vehicle

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ROOT / "sample_logs"
KINDS = ("under", "neutral", "over")

#: relative tolerance for floats that numpy, scipy, pyarrow or asammdf computed or
#: formatted: releases differ in the last bit or the last printed digit; no analysis
#: can notice a change this small
LIBRARY_RTOL = 1e-12


def invoke(*args: str | Path, input: bytes | str | None = None) -> Result:
    """``yawq ARGS`` run in process: ``.exit_code``, ``.stdout``, ``.stderr``."""
    from yawq.cli import app

    return CliRunner().invoke(app, [str(a) for a in args], input=input)


def invoke_clean(*args: str | Path, input: bytes | str | None = None) -> Result:
    """`invoke`, asserting that yawq did not crash: no exception but its exit, no
    traceback, no ``internal error``."""
    res = invoke(*args, input=input)
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    assert "Traceback" not in res.output and "internal error" not in res.stderr, res.stderr
    return res


def child_env() -> dict[str, str]:
    """The environment for ``python -m yawq`` in a child process: this checkout's yawq,
    no display."""
    return {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}


def yawq_command(*args: str | Path) -> list[str]:
    """``python -m yawq ARGS`` as an argument list for :mod:`subprocess`."""
    return [sys.executable, "-m", "yawq", *map(str, args)]


def one_error_line(res: Result) -> str:
    """The single ``yawq: error: ...`` line of a run that refused its input (exit 2, no
    traceback, nothing on stdout)."""
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and "Exception ignored" not in res.stderr
    assert res.stderr.count("\n") == 1 and res.stdout == "", res.output
    assert res.stderr.startswith("yawq: error: "), res.stderr
    return res.stderr.strip()


def assert_close(got: np.ndarray, want: np.ndarray, rtol: float = LIBRARY_RTOL) -> None:
    """Equal up to ``rtol`` relative to the larger of each value and the array's largest
    magnitude (a value near zero in a channel of order one may differ by 1e-17); NaN
    where ``want`` has NaN."""
    want = np.asarray(want, dtype=float)
    got = np.asarray(got, dtype=float)
    finite = want[np.isfinite(want)]
    scale = float(np.max(np.abs(finite))) if finite.size else 0.0
    np.testing.assert_allclose(got, want, rtol=rtol, atol=rtol * scale, equal_nan=True)


def assert_same_csv(got: bytes, want: bytes, rtol: float = LIBRARY_RTOL) -> None:
    """Two CSV files with the same header, rows and text columns, and numeric columns
    equal to ``rtol`` (the float text of another library's release may end in another
    digit)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    a = pacsv.read_csv(io.BytesIO(got))
    b = pacsv.read_csv(io.BytesIO(want))
    assert a.column_names == b.column_names and a.num_rows == b.num_rows
    for name in b.column_names:
        x, y = a.column(name), b.column(name)
        assert x.type == y.type, name
        if pa.types.is_floating(y.type):
            assert_close(x.to_numpy(), y.to_numpy(), rtol)
        else:
            assert x.equals(y), name


def sim(
    kind: str = "under", steer: str = "step", izz: float = 2000.0, **kw: float
) -> tuple[Vehicle, Signals]:
    """A Table 1 vehicle and its simulated response (1 kHz unless given)."""
    v = table1_vehicle(kind, izz)
    man = Manoeuvre(steer=steer, **{"duration": 3.0, "rate": 1000.0, **kw})
    return v, simulate(v, man)


def vehicle_toml(v: Vehicle) -> str:
    """``[vehicle]`` of ``v`` (its tolerances inline when not the defaults: a simulated
    log is exact)."""
    body = "\n".join(
        f"{k} = {getattr(v, k)!r}" for k in ("mass", "yaw_inertia", "a", "b", "cf", "cr")
    )
    if v.tolerances != Tolerances():
        body += (
            "\ntolerances = { "
            + ", ".join(f"{k} = {x!r}" for k, x in asdict(v.tolerances).items())
            + " }"
        )
    return f"[vehicle]\n{body}\n"


@pytest.fixture
def under_run(tmp_path: Path) -> tuple[Path, Path, Signals]:
    """A CSV log of the under-steer step and its vehicle file."""
    v, s = sim("under", rate=200.0)
    log = tmp_path / "run.csv"
    write_log(s, log)
    car = tmp_path / "car.toml"
    car.write_text(vehicle_toml(v))
    return log, car, s


def nan_equal(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(a, b, equal_nan=True))


def big_sine_log(d: Path, seconds: float) -> tuple[Path, Path]:
    """A long 1 kHz sine-steer log (for kill and signal tests) and its vehicle file."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    n = round(seconds * 1000)
    t = np.arange(n) / 1000.0
    w = 2 * np.pi * 0.5 * t
    table = pa.table({
        "time": t, "steer": 0.02 * np.sin(w), "u": np.full(n, 10.0),
        "v": -0.05 * np.sin(w + 0.3), "yaw_rate": 0.15 * np.sin(w + 0.1),
        "fy_front": 1500 * np.sin(w + 0.05), "fy_rear": 1300 * np.sin(w + 0.2),
    })  # fmt: skip
    log = d / "big.parquet"
    pq.write_table(table, log)
    car = d / "car.toml"
    car.write_text(vehicle_toml(table1_vehicle("under")))
    return log, car


REAL_TRACK = ROOT / "tests" / "real_logs" / "stanford_corners"


@pytest.fixture(scope="module")
def real_report(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Path]:
    """``yawq analyse --report html`` of the real track excerpt with two criteria failing:
    (the page's text, the output folder)."""
    out = tmp_path_factory.mktemp("real")
    res = invoke("analyse", REAL_TRACK / "stanford_corners.parquet", "-V",
                 REAL_TRACK / "vehicle.toml", "--max-over", "0.3", "--max-event-over", "0.3",
                 "--report", "html", "--out", out, "-q")  # fmt: skip
    assert res.exit_code == 1, res.output  # the criteria fail
    return (out / "stanford_corners.report.html").read_text("utf-8"), out
