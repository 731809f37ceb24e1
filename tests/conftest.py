"""Shared fixtures: the paper's vehicles and exactly simulated manoeuvres."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from yawq.outputs.logs import write_log
from yawq.samples import table1_vehicle
from yawq.signals import Signals
from yawq.sim import Manoeuvre, simulate
from yawq.vehicle import Vehicle

KINDS = ("under", "neutral", "over")


def sim(
    kind: str = "under", steer: str = "step", izz: float = 2000.0, **kw: float
) -> tuple[Vehicle, Signals]:
    """A Table 1 vehicle and its simulated response (1 kHz unless given)."""
    v = table1_vehicle(kind, izz)
    man = Manoeuvre(steer=steer, **{"duration": 3.0, "rate": 1000.0, **kw})
    return v, simulate(v, man)


def vehicle_toml(v: Vehicle) -> str:
    body = "\n".join(
        f"{k} = {getattr(v, k)!r}" for k in ("mass", "yaw_inertia", "a", "b", "cf", "cr")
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
