"""Racelogic VBOX ``.vbo`` files (yawq.io.formats.vbo): the sample gives the verdict of
the canonical CSV of the same drive; units, the UTC clock and its midnight, and the
metadata come out as the layout documents them; damaged files are one-line errors.

The fixture ``tests/vbo_layout/`` is written from the documented layout (the public
VBO files found carry Racelogic's copyright and no licence): see its README."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from yawq.io.formats.vbo import read_vbo_table
from yawq.io.logger_csv import column_unit, logger_metadata
from yawq.io.readers import detect_format, read_log
from yawq.samples import table1_vehicle
from yawq.samples.vbowrite import vbo_text
from yawq.sim import Manoeuvre, simulate

from .conftest import SAMPLES, invoke, one_error_line
from .fuzz.harness import mutate, oracle, random_ops

SAMPLE = SAMPLES / "table1_under.vbo"
FIXTURE = Path(__file__).resolve().parent / "vbo_layout" / "vbox3i_cut.vbo"


def test_the_sample_gives_the_verdict_of_the_canonical_csv() -> None:
    """The file's resolution (0.001 km/h, 1e-6 deg ...) and 100 Hz instead of 200 Hz move
    the state totals by less than 1 % of the duration."""
    got = json.loads(invoke("analyse", SAMPLE, "--no-write", "--json").stdout)
    ref = json.loads(invoke("analyse", SAMPLES / "table1_under.csv", "--no-write", "--json").stdout)
    for state, t in ref["totals_s"].items():
        assert got["totals_s"][state] == pytest.approx(t, abs=0.01 * ref["duration_s"]), state
    assert got["warnings"] == []
    assert got["provenance"]["logger"]["File created on"] == "22/10/2025 @ 11:35:31"


def test_the_bundled_sample_is_what_yawq_samples_writes() -> None:
    man = Manoeuvre(speed=10.0, steer="step", amplitude=0.02, duration=3.0, rate=1000.0)
    text = vbo_text(simulate(table1_vehicle("under"), man))
    assert text == vbo_text(simulate(table1_vehicle("under"), man))  # deterministic
    bundled = SAMPLE.read_bytes().decode("ascii").replace("\r\n", "\n")
    head, rows = bundled.split("[data]\n")
    assert text.split("[data]\n")[0] == head
    want = np.loadtxt(rows.splitlines())
    got = np.loadtxt(text.split("[data]\n")[1].splitlines())
    np.testing.assert_allclose(got, want, rtol=0, atol=2e-3)  # the last printed digit


def test_units_clock_and_metadata_of_the_sample() -> None:
    table = read_vbo_table(str(SAMPLE))
    units = {c: column_unit(table, c) for c in table.column_names}
    assert units == {
        "sats": None, "time": "s", "lat": "arcmin (north +)", "long": "arcmin (west +)",
        "velocity": "km/h", "heading": "deg", "height": "m", "vert-vel": "km/h",
        "steer": "deg", "v": "m/s", "yaw_rate": "deg/s", "ay": "g", "fy_front": "N",
        "fy_rear": "N",
    }  # fmt: skip
    t = table.column("time").to_numpy()
    assert t[0] == pytest.approx(10 * 3600 + 35 * 60 + 31.6, abs=1e-6)
    np.testing.assert_allclose(np.diff(t), 0.01, atol=1e-6)
    meta = logger_metadata(table)
    assert meta is not None and meta["Comments"][0] == "(c) yawq sample, written by yawq samples"


def test_detected_from_its_first_line_without_the_suffix(tmp_path: Path) -> None:
    plain = tmp_path / "drive"
    plain.write_bytes(SAMPLE.read_bytes())
    assert detect_format(str(plain)) == "vbo" == detect_format(str(SAMPLE))
    headerless = tmp_path / "export"
    headerless.write_bytes(SAMPLE.read_bytes().split(b"\r\n", 2)[2])  # starts at [header]
    assert detect_format(str(headerless)) == "vbo"


def vbo(tmp_path: Path, *, units: list[str] | None, header: list[str], rows: list[str],
        columns: str = "sats time velocity steer yaw_rate") -> Path:  # fmt: skip
    text = "File created on 01/01/2026 @ 00:59:59\r\n\r\n[header]\r\n" + "\r\n".join(header)
    if units is not None:
        text += "\r\n\r\n[channel units]\r\n" + "\r\n".join(units)
    text += f"\r\n\r\n[column names]\r\n{columns}\r\n\r\n[data]\r\n" + "\r\n".join(rows) + "\r\n"
    p = tmp_path / "run.vbo"
    p.write_text(text, "cp1252")
    return p


HEADER = ["satellites", "time", "velocity kmh", "steering angle", "yaw rate"]
ROWS = [f"008 2359{59 + k * 0.25:05.2f} +036.000 +001.0000 -05.000" for k in range(4)] + [
    f"008 0000{k * 0.25:05.2f} +036.000 +001.0000 -05.000" for k in range(1, 5)
]  # 23:59:59.00 ... 23:59:59.75, then 00:00:00.25 ... 00:00:01.00


def test_a_drive_past_midnight_continues_and_units_align_to_the_last_columns(
    tmp_path: Path,
) -> None:
    p = vbo(tmp_path, units=["deg", "deg/s"], header=HEADER, rows=ROWS)
    table = read_vbo_table(str(p))
    t = table.column("time").to_numpy()
    np.testing.assert_allclose(t - t[0], np.arange(8) * 0.25 + (np.arange(8) >= 4) * 0.25,
                               atol=1e-6)  # fmt: skip
    assert [column_unit(table, c) for c in ("velocity", "steer", "yaw_rate")] == [
        "km/h",
        "deg",
        "deg/s",
    ]
    full = vbo(tmp_path, units=["(null)", "s", "mph", "rad", "rad/s"], header=HEADER, rows=ROWS)
    table = read_vbo_table(str(full))
    assert [column_unit(table, c) for c in ("sats", "velocity", "steer", "yaw_rate")] == [
        None, "mph", "rad", "rad/s"
    ]  # fmt: skip
    bare = vbo(tmp_path, units=None, header=HEADER, rows=ROWS)
    table = read_vbo_table(str(bare))
    assert column_unit(table, "velocity") == "km/h" and column_unit(table, "steer") is None


def test_a_map_names_the_module_channels(tmp_path: Path) -> None:
    from yawq.io.mapping import parse_channel_map

    p = vbo(tmp_path, units=["deg", "deg/s"], header=HEADER, rows=ROWS,
            columns="sats time velocity Steer_Angle YawRate_CAN")  # fmt: skip
    cmap = parse_channel_map({"steer": "Steer_Angle", "yaw_rate": {"field": "YawRate_CAN",
                              "sign": -1.0}}, None, "m")  # fmt: skip
    sig = read_log(str(p), channel_map=cmap).signals
    np.testing.assert_allclose(sig.get("u"), 10.0, rtol=1e-12)  # velocity, km/h
    np.testing.assert_allclose(sig.get("steer"), np.radians(1.0), rtol=1e-12)
    np.testing.assert_allclose(sig.get("yaw_rate"), np.radians(5.0), rtol=1e-12)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace("+001.0000 -05.000\r\n008 2359", "+001.0000 -05.000 7\r\n008 2359", 1),
         "damaged VBO data row at line 18: 6 values for 5 columns"),
        (lambda t: t.replace("-05.000\r\n008 235959.75", "-05.000 7\r\n008 235959.75", 1),
         "damaged VBO data row at line 20 (Error tokenizing data. C error: Expected 5 fields in "
         "line 3, saw 6)"),
        (lambda t: t.replace("+036.000", "+03x.000", 1),
         "VBO column 'velocity' holds '+03x.000' at line 18, not a number"),
        (lambda t: t.replace("+001.0000 -05.000\r\n008 2359", "\r\n008 2359", 1),
         "damaged VBO data row at line 18: 3 values for 5 columns"),
        (lambda t: t.split("[data]")[0], "not a readable VBO file: no [data] section; truncated?"),
        (lambda t: t.replace("[column names]", "[columns]"),
         "not a readable VBO file: no [column names] section"),
        (lambda t: t.split("[data]")[0] + "[data]\r\n",
         "not a readable VBO file: no data rows after [data]"),
        (lambda t: t.replace("sats time", "sats sats"),
         "not a readable VBO file: column 'sats' is named twice"),
        (lambda t: t.replace("File", "\x00ile"), "not a VBO file (binary data)"),
    ],
    ids=["long-first-row", "long-row", "not-a-number", "short-row", "no-data", "no-columns", "no-rows", "twice",
         "binary"],
)  # fmt: skip
def test_damaged_files_are_one_line_errors(tmp_path: Path, edit: object, message: str) -> None:
    p = vbo(tmp_path, units=["deg", "deg/s"], header=HEADER, rows=ROWS)
    text = edit(p.read_bytes().decode("cp1252"))  # type: ignore[operator]
    p.write_bytes(text.encode("cp1252"))
    (tmp_path / "run.toml").write_text((SAMPLES / "table1_under.toml").read_text())
    out = tmp_path / "out"
    assert one_error_line(invoke("analyse", p, "--out", out)) == f"yawq: error: {p}: {message}"
    assert not out.exists() and p.read_bytes() == text.encode("cp1252")


def test_a_last_row_cut_short_is_dropped_with_a_warning(tmp_path: Path) -> None:
    (tmp_path / "run.toml").write_text((SAMPLES / "table1_under.toml").read_text())
    data = SAMPLE.read_bytes()
    p = tmp_path / "run.vbo"
    p.write_bytes(data[: len(data) - 40])
    res = invoke("analyse", p, "--no-write", "--json")
    assert res.exit_code == 0, res.output
    summ = json.loads(res.stdout)
    assert summ["samples"] == 300
    assert "truncated: the last data row was cut short and is dropped" in summ["warnings"]


def test_the_fixture_from_the_documented_layout(tmp_path: Path) -> None:
    """A VBOX 3i layout with the standard IMU channels, a unit for each module channel at
    the end, and a [laptiming] and [AVI] section to skip; inspect proposes a map."""
    table = read_vbo_table(str(FIXTURE))
    assert table.num_rows == 12
    assert column_unit(table, "YawRate") == "deg/s" and column_unit(table, "LatAcc") == "g"
    assert column_unit(table, "Steering_Angle") == "deg"
    res = invoke("inspect", FIXTURE, "--json")
    assert res.exit_code == 0, res.output
    chans = json.loads(res.stdout)["suggested_map"]["channels"]
    assert chans["u"] == {"field": "velocity"} and chans["yaw_rate"] == {"field": "YawRate"}
    assert chans["steer"] == {"field": "Steering_Angle"}


def test_mutated_files_give_a_result_or_a_one_line_error(tmp_path: Path) -> None:
    """The fuzz harness's mutations on the sample: every one analyses or is a yawq error
    (the oracle raises on anything else)."""
    import random

    rng = random.Random(31)
    data = SAMPLE.read_bytes()
    car = tmp_path / "car.toml"
    car.write_text((SAMPLES / "table1_under.toml").read_text())
    seen = set()
    for k in range(60):
        p = tmp_path / f"m{k}.vbo"
        p.write_bytes(mutate(data, random_ops(rng)))
        seen.add(oracle(p, car, None))
    assert seen <= {"result", "error"} and seen == {"result", "error"}
