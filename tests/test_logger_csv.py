"""Data-logger CSV exports (yawq.io.logger_csv): the AiM / MoTeC layout (metadata
block, names row, units row, blank lines) and a plain names + units CSV.

The AiM case is the corpus's Super FJ excerpt written back with the metadata block
of the export it was cut from (``tests/real_logs/aim_sfj_fuji/SOURCE.md``) and its
units row: with a map that gives no unit it must give the verdict the excerpt
gives with the units typed by hand, which failed before ("Expected 2 columns, got
10"), and with the units row only every column was text.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from .conftest import ROOT, invoke, one_error_line

AIM = ROOT / "tests" / "real_logs" / "aim_sfj_fuji"
#: the metadata block of the AiM export the corpus excerpt was cut from (verbatim)
AIM_HEAD = """\
"Format","AiM CSV File"
"Session","Fuji GP Sh"
"Vehicle","SFJ"
"Racer","CMD"
"Championship","Fuji Practice"
"Comment","new tires!"
"Date","Tuesday, December 16, 2025"
"Time","11:49 AM"
"Sample Rate","20"
"Duration","1135"
"Segment","Session"
"Beacon Markers","145.982","266.988","393.867","514.821","635.866","754.547","872.023","992.456","1135"
"Segment Times","2:25.982","2:01.006","2:06.879","2:00.954","2:01.045","1:58.681","1:57.476","2:00.433","2:22.544"

"""
UNITS = '"s","km/h","deg","g","g","deg/s"'


def excerpt() -> tuple[str, list[str]]:
    lines = (AIM / "aim_sfj_fuji.csv").read_text().splitlines()
    return lines[0], lines[1:]


def map_without_units(tmp_path: Path) -> Path:
    text = (AIM / "vehicle.toml").read_text()
    for unit in ('unit = "deg", ', 'unit = "km/h"', 'unit = "deg/s", ', 'unit = "g", '):
        text = text.replace(unit, "")
    text = text.replace('u = { field = "GPS Speed",  }', 'u = "GPS Speed"')
    assert "unit" not in text.split("[channels]")[1]
    car = tmp_path / "car.toml"
    car.write_text(text)
    return car


def summary(*args: str) -> dict:
    res = invoke("analyse", *args, "--no-write", "--json")
    assert res.exit_code == 0, res.output
    out: dict = json.loads(res.stdout)
    return out


def test_an_aim_export_gives_the_verdict_of_the_units_typed_by_hand(tmp_path: Path) -> None:
    names, rows = excerpt()
    export = tmp_path / "aim.csv"
    export.write_text(AIM_HEAD + names + "\n" + UNITS + "\n\n" + "\n".join(rows) + "\n")
    got = summary(str(export), "--vehicle", str(map_without_units(tmp_path)))
    want = summary(str(AIM / "aim_sfj_fuji.csv"), "--vehicle", str(AIM / "vehicle.toml"))
    assert got["totals_s"] == pytest.approx(want["totals_s"], abs=1e-9)
    logger = got["provenance"]["logger"]
    assert logger["Format"] == "AiM CSV File" and logger["Vehicle"] == "SFJ"
    assert logger["Beacon Markers"][:2] == [145.982, 266.988]  # lap times, as numbers
    assert logger["Segment Times"][0] == "2:25.982"


def test_a_motec_export_and_a_plain_units_row(tmp_path: Path) -> None:
    """MoTeC writes the same layout ("MoTeC CSV File"); other tools a units row only."""
    names, rows = excerpt()
    motec = tmp_path / "motec.csv"
    head = '"Format","MoTeC CSV File","","","Workbook","yawq"\n"Venue","Fuji"\n\n\n'
    motec.write_text(head + names + "\n" + UNITS + "\n\n\n" + "\n".join(rows) + "\n")
    plain = tmp_path / "plain.csv"
    plain.write_text(names + "\n" + UNITS + "\n" + "\n".join(rows) + "\n")
    car = map_without_units(tmp_path)
    want = summary(str(AIM / "aim_sfj_fuji.csv"), "--vehicle", str(AIM / "vehicle.toml"))
    for log in (motec, plain):
        got = summary(str(log), "--vehicle", str(car))
        assert got["totals_s"] == pytest.approx(want["totals_s"], abs=1e-9), log.name
    assert summary(str(motec), "--vehicle", str(car))["provenance"]["logger"]["Venue"] == "Fuji"


def test_a_unit_yawq_does_not_know_is_an_error_naming_column_and_unit(tmp_path: Path) -> None:
    names, rows = excerpt()
    log = tmp_path / "run.csv"
    log.write_text(names + "\n" + UNITS.replace('"km/h"', '"knots"') + "\n" + "\n".join(rows))
    res = invoke("analyse", str(log), "--vehicle", str(map_without_units(tmp_path)), "--no-write")
    assert res.exit_code == 2
    line = one_error_line(res)
    assert "column 'GPS Speed' (u) has unit 'knots' in the file's units row" in line
    assert "[channels.u]" in line


def test_the_maps_unit_overrides_the_files_with_a_note(tmp_path: Path) -> None:
    names, rows = excerpt()
    log = tmp_path / "run.csv"
    log.write_text(names + "\n" + UNITS.replace('"km/h"', '"m/s"') + "\n" + "\n".join(rows))
    got = summary(str(log), "--vehicle", str(AIM / "vehicle.toml"))
    want = summary(str(AIM / "aim_sfj_fuji.csv"), "--vehicle", str(AIM / "vehicle.toml"))
    assert got["totals_s"] == pytest.approx(want["totals_s"], abs=1e-9)
    assert "column 'GPS Speed' (u): the map's unit km/h overrides the file's m/s" in got["warnings"]


def test_a_second_row_of_text_that_is_not_units_is_data(tmp_path: Path) -> None:
    """Only a row of units (no number, one unit yawq knows) is taken for one."""
    log = tmp_path / "run.csv"
    log.write_text("time,u,label\n0.0,10.0,start\n0.1,10.0,go\n")
    from yawq.io.tabular import read_csv_table

    table = read_csv_table(log)
    assert table.num_rows == 2 and table.column("label").to_pylist() == ["start", "go"]


def test_inspect_shows_the_exports_metadata_and_units(tmp_path: Path) -> None:
    names, rows = excerpt()
    export = tmp_path / "aim.csv"
    export.write_text(AIM_HEAD + names + "\n" + UNITS + "\n\n" + "\n".join(rows) + "\n")
    text = invoke("inspect", str(export)).stdout
    assert "  Session: Fuji GP Sh" in text and "  Beacon Markers: 145.982, 266.988" in text
    assert "[km/h]  → u" in text.split("GPS Speed", 1)[1].splitlines()[0]
    info = json.loads(invoke("inspect", str(export), "--json").stdout)
    assert info["logger"]["Vehicle"] == "SFJ"
    assert {c["column"]: c.get("unit") for c in info["columns"]}["YawRate"] == "deg/s"


def test_beacon_markers_give_laps_with_their_time_per_state(tmp_path: Path) -> None:
    """Markers at 160 s and 165 s of the session (the excerpt starts at 156 s): lap 1 is
    the log's first 4 s, lap 2 the next 5 s, what follows the last marker is no lap; each
    lap's seconds per state add up to its duration (20 Hz: every sample 0.05 s)."""
    names, rows = excerpt()
    head = AIM_HEAD.replace(
        '"Beacon Markers","145.982","266.988","393.867","514.821","635.866","754.547","872.023","992.456","1135"',
        '"Beacon Markers","160.000","165.000"',
    )
    export = tmp_path / "aim.csv"
    export.write_text(head + names + "\n" + UNITS + "\n\n" + "\n".join(rows) + "\n")
    summ = summary(str(export), "--vehicle", str(map_without_units(tmp_path)))
    laps = summ["laps"]
    assert [(lap["index"], lap["start_s"], lap["end_s"]) for lap in laps] == [
        (1, 0.0, pytest.approx(4.0)), (2, pytest.approx(4.0), pytest.approx(9.0))]  # fmt: skip
    for lap in laps:
        assert sum(lap["totals_s"].values()) == pytest.approx(lap["duration_s"], abs=1e-9)
    jsonschema = pytest.importorskip("jsonschema", reason="the schema check needs jsonschema")
    from yawq.schemas import schema

    jsonschema.validate(summ, schema("summary"))  # laps and provenance.logger documented
    md = invoke("analyse", str(export), "--vehicle", str(map_without_units(tmp_path)),
                "--no-write").stdout  # fmt: skip
    assert "| lap | start | duration | defined | under | neutral | over |" in md
    assert "| 2 | 4.00 s | 5.00 s |" in md


def test_a_column_named_format_is_not_an_export(tmp_path: Path) -> None:
    """Only "Format","... CSV File" opens a metadata block: a plain table whose first
    column is called Format stays a plain table."""
    from yawq.io.tabular import read_csv_table

    log = tmp_path / "run.csv"
    log.write_text("Format,u,time\n" + "".join(f"1,2,{i / 10}\n" for i in range(300)))
    table = read_csv_table(log)
    assert table.column_names == ["Format", "u", "time"] and table.num_rows == 300


def test_the_bundled_aim_sample_gives_the_canonical_verdict() -> None:
    """sample_logs/table1_under_aim.csv (an AiM export of the under-steer sine: units
    row, AiM's signs, beacon markers) against the canonical CSV of the same drive:
    each state within 1 % of the duration, two laps from the two markers."""
    samples = ROOT / "sample_logs"
    got = summary(str(samples / "table1_under_aim.csv"))
    want = summary(
        str(samples / "table1_under_sine.csv"), "--vehicle", str(samples / "table1_under_sine.toml")
    )
    for state in ("under", "neutral", "over", "undefined"):
        assert got["totals_s"][state] == pytest.approx(
            want["totals_s"][state], abs=0.01 * want["duration_s"]
        )
    assert [lap["duration_s"] for lap in got["laps"]] == pytest.approx([2.0, 2.0])
    assert got["provenance"]["logger"]["Format"] == "AiM CSV File"
    assert got["warnings"] == []


def test_the_bundled_aim_sample_is_what_yawq_samples_writes() -> None:
    """The metadata block and the names and units rows exactly; the numbers to one
    unit of the last of their 9 printed digits (another numpy may round it the other
    way)."""
    import numpy as np

    from yawq.samples import SINE, table1_vehicle
    from yawq.samples.aimwrite import aim_text
    from yawq.sim import simulate

    text = aim_text(simulate(table1_vehicle("under"), SINE))
    bundled = (ROOT / "sample_logs" / "table1_under_aim.csv").read_text("utf-8")
    head, rows = bundled.split("\n\n", 2)[:2], bundled.split("\n\n", 2)[2]
    assert text.split("\n\n", 2)[:2] == head

    def numbers(body: str) -> np.ndarray:
        return np.array([[float(x) for x in ln.strip('"').split('","')] for ln in body.split()])

    want, got = numbers(rows), numbers(text.split("\n\n", 2)[2])
    np.testing.assert_allclose(got, want, rtol=2e-9, atol=1e-300)
