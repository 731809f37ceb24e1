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
