"""Realistic faults that used to change the verdict without a word: map and sensor
calibration faults on a consistent map (a wrong steering ratio, a steer offset, a
yaw-rate bias, one sensor file of a run folder stamped late).

Each fault is rebuilt on a simulated under-steering car with the test car's sensor
noise (``yawq.testing.random_drive``), as reported, plus one variant; "wrong" is the share
of the samples both call under or over that the log calls opposite to the noise-free
truth (``yawq.testing``). Each fault must now give one summary warning naming
the channel and the fix, and the fix, followed, must bring the verdict back; the
correct map must stay quiet.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from yawq.io.mapping import load_channel_map
from yawq.io.readers import read_log
from yawq.measures import UNDEFINED
from yawq.pipeline import Options, Result, analyse
from yawq.samples import table1_vehicle
from yawq.signals import Signals
from yawq.testing import Drive, random_drive, score_results
from yawq.vehicle import Vehicle

UNDER = table1_vehicle("under")
OVER = table1_vehicle("over")
OPT = Options(classic=False)
DEG = math.pi / 180.0


def with_channels(sig: Signals, drop: tuple[str, ...] = (), **channels: np.ndarray) -> Signals:
    """A copy of ``sig`` with ``channels`` replaced or added and ``drop`` removed."""
    ch = {k: v for k, v in sig.channels.items() if k not in drop}
    ch.update(channels)
    return replace(sig, channels=ch)


def plausibility(res: Result) -> list[str]:
    return [w for w in res.warnings if w.startswith("plausibility:")]


def wrong(truth: Signals, res: Result, car: Vehicle = UNDER) -> float:
    t = analyse(truth, car, replace(OPT, plausibility=False))
    return score_results(t, res).wrong_share


@pytest.fixture(scope="module")
def drive() -> Drive:
    return random_drive(UNDER, seed=21)


def test_the_correct_map_is_quiet(drive: Drive) -> None:
    res = analyse(drive.logged, UNDER, OPT)
    assert plausibility(res) == []
    assert wrong(drive.truth, res) <= 0.035


@pytest.mark.parametrize(("true_ratio", "file_ratio"), [(16.0, 20.0), (16.0, 13.0)])
def test_a_wrong_steering_ratio_is_warned_with_the_ratio_to_set(
    drive: Drive, true_ratio: float, file_ratio: float
) -> None:
    """The log holds the steering-wheel angle; the vehicle file's ratio is wrong."""
    sw = drive.logged.get("steer") * true_ratio
    log = with_channels(drive.logged, drop=("steer",), steering_wheel=sw)
    res = analyse(log, replace(UNDER, steering_ratio=file_ratio), OPT)
    if file_ratio == 20.0:
        assert wrong(drive.truth, res) > 0.4  # the reported 50 %: silent before
    (w,) = plausibility(res)
    assert w.startswith(f"plausibility: steer (steering-wheel angle / ratio {file_ratio:g}) reads")
    fix = float(w.split("set steering_ratio = ")[1].split(" ")[0])
    assert fix == pytest.approx(true_ratio, rel=0.03)
    fixed = analyse(log, replace(UNDER, steering_ratio=fix), OPT)
    assert plausibility(fixed) == []
    assert wrong(drive.truth, fixed) <= 0.04


@pytest.mark.parametrize("offset_deg", [0.3, -0.5])
def test_a_steer_offset_is_warned_with_the_offset_to_set(drive: Drive, offset_deg: float) -> None:
    log = with_channels(drive.logged, steer=drive.logged.get("steer") + offset_deg * DEG)
    res = analyse(log, UNDER, OPT)
    if offset_deg == 0.3:
        assert wrong(drive.truth, res) > 0.2  # the reported 34 %
    (w,) = plausibility(res)
    assert w.startswith(f"plausibility: steer: offset ≈ {offset_deg:+.1f}"[:-1]), w
    fix = float(w.split("set offset = ")[1].split(" ")[0])
    assert fix == pytest.approx(-offset_deg * DEG, abs=0.1 * DEG)
    assert "in [channels.steer]" in w


@pytest.mark.parametrize("bias", [0.01, -0.015])
def test_a_yaw_rate_bias_is_warned_with_the_offset_to_set(drive: Drive, bias: float) -> None:
    log = with_channels(drive.logged, yaw_rate=drive.logged.get("yaw_rate") + bias)
    res = analyse(log, UNDER, OPT)
    if bias == 0.01:
        assert wrong(drive.truth, res) > 0.1  # the reported 13 %
    (w,) = plausibility(res)
    assert w.startswith("plausibility: yaw_rate: bias ≈ "), w
    fix = float(w.split("set offset = ")[1].split(" ")[0])
    assert fix == pytest.approx(-bias, abs=0.004)  # the test car's own a_y offset: 0.05 m/s²
    assert "in [channels.yaw_rate]" in w


@pytest.mark.parametrize("car", [UNDER, OVER], ids=["under", "over"])
def test_correct_maps_of_other_drives_are_quiet(car: Vehicle) -> None:
    for seed in (22, 23):
        d = random_drive(car, seed=seed, duration=60.0, steer="corners")
        assert plausibility(analyse(d.logged, car, OPT)) == []


# ---------------------------------------------------------------------------
# one sensor file of a run folder stamped late

MAP = """
[channels.time]
field = "stamp"
unit = "ns"
[channels.steer]
file = "steering.csv"
field = "angle"{steer_extra}
[channels.u]
file = "ins.csv"
field = "vx"
[channels.v]
file = "ins.csv"
field = "vy"
[channels.yaw_rate]
file = "imu.csv"
field = "gz"{imu_extra}
[channels.ay]
file = "imu.csv"
field = "ay"{imu_extra}
[align]
rate_hz = 100.0
"""


def write_run(folder: Path, d: Drive, late_s: dict[str, float]) -> None:
    """The drive as one CSV per sensor, each file's stamps moved by ``late_s``."""
    folder.mkdir()
    t0 = 1_765_530_000_000_000_000
    files = {"steering.csv": {"angle": "steer"}, "ins.csv": {"vx": "u", "vy": "v"},
             "imu.csv": {"gz": "yaw_rate", "ay": "ay"}}  # fmt: skip
    for name, cols in files.items():
        stamps = t0 + np.round((d.logged.time + late_s.get(name, 0.0)) * 1e9).astype(np.int64)
        table = {"stamp": stamps} | {col: d.logged.get(c) for col, c in cols.items()}
        pd.DataFrame(table).to_csv(folder / name, index=False, float_format="%.9g")


def analyse_run(folder: Path, map_text: str) -> Result:
    (folder.parent / "map.toml").write_text(map_text, "utf-8")
    cmap = load_channel_map(folder.parent / "map.toml")
    log = read_log(str(folder), channel_map=cmap)
    return analyse(log.signals, UNDER, OPT)


@pytest.mark.parametrize(("late_file", "channel"), [("steering.csv", "steer"),
                                                     ("imu.csv", "yaw_rate")])  # fmt: skip
def test_a_sensor_file_stamped_late_is_warned_and_time_offset_fixes_it(
    tmp_path: Path, drive: Drive, late_file: str, channel: str
) -> None:
    write_run(tmp_path / "run", drive, {late_file: 0.3})
    res = analyse_run(tmp_path / "run", MAP.format(steer_extra="", imu_extra=""))
    (w,) = [x for x in plausibility(res) if "stamps are" in x]
    assert f"the {channel} stamps are ≈ 0.3" in w, w
    assert f"set time_offset = -0.30 in [channels.{channel}]" in w, w
    extra = "\ntime_offset = -0.3"
    fixed = analyse_run(
        tmp_path / "run",
        MAP.format(steer_extra=extra if channel == "steer" else "",
                   imu_extra=extra if channel == "yaw_rate" else ""),
    )  # fmt: skip
    assert [x for x in plausibility(fixed) if "stamps are" in x] == []


def test_the_stated_tolerances_keep_a_yaw_rate_bias_from_flipping_most_calls(
    drive: Drive,
) -> None:
    """A gyro zero 0.01 rad/s off, beyond the 0.004 its team states: the warning names
    it, and σ_D with the tolerances leaves the calls it could flip uncertain, so
    far fewer are wrong than without them (measured 6 % against 13 %)."""
    from yawq.testing import SensorNoise

    log = with_channels(drive.logged, yaw_rate=drive.logged.get("yaw_rate") + 0.01)
    bare = wrong(drive.truth, analyse(log, UNDER, OPT))
    stated = replace(UNDER, tolerances=SensorNoise().tolerances())
    res = analyse(log, stated, OPT)
    assert bare > 0.1
    assert wrong(drive.truth, res) < 0.6 * bare
    assert [w for w in plausibility(res) if "yaw_rate: bias" in w]


@pytest.mark.parametrize(
    ("channel", "fault", "tolerance"),
    [("yaw_rate", 0.01, "yaw_rate_bias"), ("steer", 0.5 * DEG, "steer_offset")],
)
def test_an_offset_the_log_shows_widens_its_tolerance(
    drive: Drive, channel: str, fault: float, tolerance: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An offset beyond the stated tolerance, measured and warned about, is what σ_D
    counts for that input: a note says so, and fewer calls are wrong than with the
    stated tolerance alone; a tolerance stated as 0 (an exact input) stays 0."""
    from yawq import plausibility as plaus
    from yawq.testing import SensorNoise

    log = with_channels(drive.logged, **{channel: drive.logged.get(channel) + fault})
    stated = replace(UNDER, tolerances=SensorNoise().tolerances())
    assert getattr(stated.tolerances, tolerance) < abs(fault)
    res = analyse(log, stated, OPT)
    (note,) = [n for n in res.notes if n.startswith("uncertainty:")]
    assert f"the log's own {channel} offset" in note and f"tolerance {tolerance} = " in note
    counted = float(note.split("counts ")[1].split(" ")[0])
    assert counted == pytest.approx(abs(fault), rel=0.3)
    with monkeypatch.context() as m:
        m.setattr(plaus, "widened", lambda vehicle, offsets: (vehicle, []))
        unwidened = analyse(log, stated, OPT)
    assert wrong(drive.truth, res) < wrong(drive.truth, unwidened)
    assert (res.state == UNDEFINED).sum() > (unwidened.state == UNDEFINED).sum()
    exact = analyse(log, UNDER, OPT)  # the simulation's own vehicle: tolerances 0
    assert [n for n in exact.notes if n.startswith("uncertainty:")] == []
