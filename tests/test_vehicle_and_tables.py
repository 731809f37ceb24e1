"""Vehicle files, channel maps on tables, units and signs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from yawq.errors import InputError
from yawq.io.mapping import load_channel_map
from yawq.io.readers import read_log
from yawq.pipeline import analyse
from yawq.vehicle import G, load_vehicle, load_vehicle_file

from .conftest import nan_equal, sim


def test_vehicle_properties(tmp_path: Path) -> None:
    p = tmp_path / "car.toml"
    p.write_text(
        '[vehicle]\nname = "x"\nmass = 1300\nyaw_inertia = 2000\na = 1.2\nb = 1.4\ncf = 52500\ncr = 60000\n'
    )
    v = load_vehicle(p)
    assert v.wheelbase == pytest.approx(2.6)
    assert v.rho == pytest.approx(1.4 * 60000 / (1.2 * 52500))
    # K_us = m·a·g·(ρ − 1)/(l·C_r), eq. (13)
    assert v.k_us == pytest.approx(1300 * 1.2 * G * (v.rho - 1) / (2.6 * 60000))


@pytest.mark.parametrize(
    ("body", "msg"),
    [
        ("mass = 1300\nyaw_inertia = 2000\na = 1.2\nb = 1.4\ncf = 52500", "both cf and cr"),
        ("mass = 1300\nyaw_inertia = 2000\na = 1.2\nb = 1.4\nwheelbase = 3", "unknown vehicle key"),
        ("mass = true\nyaw_inertia = 2000\na = 1.2\nb = 1.4", "vehicle.mass must be a number"),
        ("mass = nan\nyaw_inertia = 2000\na = 1.2\nb = 1.4", "vehicle.mass must be positive"),
        ("mass = 1300\nyaw_inertia = -5\na = 1.2\nb = 1.4", "vehicle.yaw_inertia must be positive"),
    ],
)
def test_bad_vehicle_values(tmp_path: Path, body: str, msg: str) -> None:
    p = tmp_path / "car.toml"
    p.write_text("[vehicle]\n" + body + "\n")
    with pytest.raises(InputError, match=msg) as exc:
        load_vehicle(p)
    assert str(p) in str(exc.value)


def test_vehicle_file_without_vehicle_table(tmp_path: Path) -> None:
    p = tmp_path / "car.toml"
    p.write_text("[analysis]\nepsilon = 0.1\n")
    with pytest.raises(InputError, match="no \\[vehicle\\] table"):
        load_vehicle_file(p)


def test_map_units_signs_and_padded_headers_match_canonical(tmp_path: Path) -> None:
    v, s = sim("over", "sine", duration=4.0, rate=200.0)
    canon = tmp_path / "canon.parquet"
    pq.write_table(pa.table({"time": s.time, **s.channels}), canon)
    # a "simulator export": padded headers, ms, deg, km/h, kN, steering-wheel ratio, flipped v
    odd = pa.table({
        " Time_ms ": s.time * 1000.0,
        " SWA_deg": np.degrees(s.get("steer")) * 15.0,
        "Speed ": s.get("u") * 3.6,
        "Vy": -s.get("v"),
        "YawRate_dps": np.degrees(s.get("yaw_rate")),
        "FyF_kN": s.get("fy_front") / 1000.0,
        "FyR_kN": s.get("fy_rear") / 1000.0,
    })  # fmt: skip
    csv = tmp_path / "odd.csv"
    from yawq.outputs.logs import write_csv

    write_csv(odd, csv)
    mp = tmp_path / "map.toml"
    mp.write_text(
        '[channels.time]\nfield = "Time_ms"\nunit = "ms"\n'
        '[channels.steer]\nfield = "SWA_deg"\nunit = "deg"\nscale = 0.06666666666666667\n'
        '[channels.u]\nfield = "Speed"\nunit = "km/h"\n'
        '[channels.v]\nfield = "Vy"\nsign = -1\n'
        '[channels.yaw_rate]\nfield = "YawRate_dps"\nunit = "deg/s"\n'
        '[channels.fy_front]\nfield = "FyF_kN"\nunit = "kN"\n'
        '[channels.fy_rear]\nfield = "FyR_kN"\nunit = "kN"\n'
    )
    a = analyse(read_log(str(canon)).signals, v)
    b = analyse(read_log(str(csv), channel_map=load_channel_map(mp)).signals, v)
    np.testing.assert_allclose(b.eps_d, a.eps_d, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b.eps_n, a.eps_n, rtol=1e-9, atol=1e-9)
    assert nan_equal(a.q_s, b.q_s)
    assert [x.state for x in a.segments] == [x.state for x in b.segments]


@pytest.mark.parametrize(
    ("text", "msg"),
    [
        ('[channels.u]\nfield = "Speed"\nunit = "furlong/fortnight"\n', "is not a unit of speed"),
        ('[channels.speed]\nfield = "Speed"\n', "unknown channel 'speed'"),
        ('[channels.u]\nfield = "Speed"\nsign = 2\n', "sign must be 1 or -1"),
        ('[align]\nrate_hz = 100\nbase = "u"\n', "rate_hz or base, not both"),
    ],
)
def test_bad_maps(tmp_path: Path, text: str, msg: str) -> None:
    p = tmp_path / "map.toml"
    p.write_text(text)
    with pytest.raises(InputError, match=msg):
        load_channel_map(p)


def test_map_naming_missing_column_lists_columns(tmp_path: Path) -> None:
    _, s = sim("under", rate=100.0)
    log = tmp_path / "log.parquet"
    pq.write_table(pa.table({"time": s.time, **s.channels}), log)
    mp = tmp_path / "map.toml"
    mp.write_text('[channels.u]\nfield = "Speed"\n')
    with pytest.raises(InputError, match=r"column 'Speed' \(u\) missing \(have: time, steer, u"):
        read_log(str(log), channel_map=load_channel_map(mp))


def test_parquet_timestamp_time_column(tmp_path: Path) -> None:
    v, s = sim("under", rate=100.0)
    t0 = np.datetime64("2026-12-12T10:00:00", "ns")
    stamps = t0 + (s.time * 1e9).round().astype("timedelta64[ns]")
    log = tmp_path / "abs.parquet"
    pq.write_table(pa.table({"time": pa.array(stamps), **s.channels}), log)
    sig = read_log(str(log)).signals
    np.testing.assert_allclose(sig.time, s.time, atol=1e-12)
    assert sig.time_origin == pytest.approx(t0.astype("int64") * 1e-9)
    assert math.isclose(analyse(sig, v).totals_s["under"], analyse(s, v).totals_s["under"])
