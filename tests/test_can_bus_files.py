"""The CAN samples beyond BLF and ASC: an MDF4 bus-logging file (CAN_DataFrame frames,
decoded by yawq's decoder with the database, like a BLF) and a candump -L log. Their
verdicts against the BLF's are in ``test_can.py``; here: they hold the BLF's frames,
the errors a user gets, and damaged files are results or one-line errors."""

from __future__ import annotations

import json
import random
import shutil
from pathlib import Path

import numpy as np
import pytest

can = pytest.importorskip("can", reason="raw CAN needs the extra yawq[can] (python-can)")
pytest.importorskip("cantools", reason="raw CAN needs the extra yawq[can] (cantools)")
pytest.importorskip("asammdf", reason="MDF4 needs the extra yawq[mdf]")

from yawq.io.formats.can import read_frames  # noqa: E402
from yawq.io.formats.mdf_bus import read_bus_frames  # noqa: E402
from yawq.samples import STEP, table1_vehicle  # noqa: E402
from yawq.samples.canwrite import write_can_sample  # noqa: E402
from yawq.samples.mdfwrite import MdfChannel, MdfGroup, write_bus_mdf  # noqa: E402
from yawq.sim import Manoeuvre, simulate  # noqa: E402

from .conftest import SAMPLES, invoke, one_error_line  # noqa: E402
from .fuzz.harness import mutate, oracle, random_ops  # noqa: E402

BLF = SAMPLES / "table1_under_can.blf"
MF4 = SAMPLES / "table1_under_can.mf4"
CANDUMP = SAMPLES / "table1_under_can.log"
IDS = {0x120, 0x200, 0x18FF0010}


def copy_sample(d: Path, suffix: str, dbc: bool = True) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    shutil.copy(SAMPLES / f"table1_under_can{suffix}", d / f"run{suffix}")
    shutil.copy(SAMPLES / "table1_under_can.toml", d / "run.toml")
    if dbc:
        shutil.copy(SAMPLES / "table1_under_can.dbc", d / "run.dbc")
    return d / f"run{suffix}"


@pytest.mark.parametrize("log", [MF4, CANDUMP], ids=["mf4", "candump"])
def test_the_samples_hold_the_blf_frames(log: Path) -> None:
    """Every wanted ID's stamps (to the candump's 1 µs) and payloads equal the BLF's."""
    reader = read_bus_frames if log.suffix == ".mf4" else read_frames
    want = read_frames(str(BLF), IDS, IDS)
    got = reader(str(log), IDS, IDS, None)
    assert (got.total, got.unknown, got.unknown_ids) == (want.total, 16, 1)
    for fid in IDS:
        np.testing.assert_array_equal(got.data[fid], want.data[fid])
        assert np.abs(got.t_ns[fid] - want.t_ns[fid]).max() <= 1000  # ns


def test_the_bundled_samples_are_what_yawq_samples_writes(tmp_path: Path) -> None:
    fast = Manoeuvre(speed=STEP.speed, steer="step", amplitude=STEP.amplitude, duration=3.0,
                     rate=1000.0)  # fmt: skip
    sig = simulate(table1_vehicle("under"), fast)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first = write_can_sample(sig, tmp_path / "a")
    write_can_sample(sig, tmp_path / "b")
    assert sorted(p.suffix for p in first) == [".asc", ".blf", ".dbc", ".log", ".mf4"]
    for p in first:
        again = (tmp_path / "b" / p.name).read_bytes()
        assert p.read_bytes() == again, p.name  # deterministic
        if p.suffix in (".log", ".dbc"):  # text: the same bytes as bundled
            assert p.read_bytes() == (SAMPLES / p.name).read_bytes(), p.name
    new = read_bus_frames(str(tmp_path / "a" / MF4.name), IDS, IDS)
    old = read_bus_frames(str(MF4), IDS, IDS)  # bytes may differ between asammdf releases
    for fid in IDS:
        np.testing.assert_array_equal(new.t_ns[fid], old.t_ns[fid])
        np.testing.assert_array_equal(new.data[fid], old.data[fid])


def test_inspect_lists_the_messages_and_signals_of_a_bus_logging_file(tmp_path: Path) -> None:
    res = invoke("inspect", MF4)
    assert res.exit_code == 0, res.output
    assert "VEHICLE_DYN                      CAN 0x120" in res.stdout
    assert "    SteerAngle  → steer" in res.stdout
    assert 'steer = { topic = "STEERING", field = "SteerAngle" }' in res.stdout
    log = copy_sample(tmp_path / "elsewhere", ".mf4", dbc=False)
    err = one_error_line(invoke("inspect", log))
    assert err == (
        f"yawq: error: {log}: a CAN bus-logging MF4 file (CAN_DataFrame frames) needs its CAN "
        'database: pass --dbc car.dbc, set dbc = "car.dbc" in the channel map, or put run.dbc '
        "beside the log"
    )
    ok = invoke("inspect", log, "--dbc", SAMPLES / "table1_under_can.dbc")
    assert ok.exit_code == 0 and "AXLE_FORCES" in ok.stdout


def test_without_a_database_analyse_says_to_pass_dbc(tmp_path: Path) -> None:
    log = copy_sample(tmp_path, ".mf4", dbc=False)
    out = tmp_path / "out"
    res = invoke("analyse", log, "--out", out)
    assert res.exit_code == 2
    assert "a CAN bus-logging MF4 file (CAN_DataFrame frames) needs its CAN database: pass --dbc" in (
        one_error_line(res)
    )  # fmt: skip
    assert not out.exists()
    res = invoke("analyse", log, "--dbc", SAMPLES / "table1_under_can.dbc", "--no-write", "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["provenance"]["can_database"].endswith("table1_under_can.dbc")


def test_a_file_with_named_channels_and_frames_is_read_as_its_map_says(tmp_path: Path) -> None:
    """The map decides: MDF channel names read the named channels, messages and signals
    the frames; without a database inspect lists the groups and says --dbc lists the rest."""
    frames = list(can.LogReader(str(BLF)))
    t = np.arange(0.0, 3.0, 0.005)
    speed = MdfChannel("VehicleSpeed", np.full(t.size, 36.0), "km/h")
    both = write_bus_mdf(tmp_path / "both.mf4", frames, round(frames[0].timestamp * 1e9),
                         groups=[MdfGroup("Chassis", "", t, [speed])])  # fmt: skip
    info = invoke("inspect", both, "--json")
    assert info.exit_code == 0, info.output
    report = json.loads(info.stdout)
    assert [g["name"] for g in report["groups"]] == ["CAN", "Chassis"]
    assert any("give their database with --dbc car.dbc" in w for w in report["warnings"])
    (tmp_path / "named.toml").write_text('[channels]\nu = "VehicleSpeed"\n')
    from yawq.io.mapping import load_channel_map
    from yawq.io.readers import read_log

    named = read_log(str(both), channel_map=load_channel_map(tmp_path / "named.toml"))
    assert named.format == "mdf" and np.allclose(named.signals.get("u"), 10.0, rtol=1e-12)
    shutil.copy(SAMPLES / "table1_under_can.dbc", tmp_path / "both.dbc")
    text = (SAMPLES / "table1_under_can.toml").read_text()
    (tmp_path / "msg.toml").write_text(text[text.index("[channels.") :])
    framed = read_log(str(both), channel_map=load_channel_map(tmp_path / "msg.toml"))
    assert framed.format == "can" and framed.signals.has("fy_front")


def test_a_bus_logging_file_without_a_map_needs_one(tmp_path: Path) -> None:
    log = copy_sample(tmp_path, ".mf4")
    (tmp_path / "run.toml").write_text((SAMPLES / "table1_under.toml").read_text())  # no map
    err = one_error_line(invoke("analyse", log, "--no-write"))
    assert "a CAN log needs a channel map naming message and signal per channel" in err


def test_a_log_file_that_is_not_candump_is_a_one_line_error(tmp_path: Path) -> None:
    log = tmp_path / "run.log"
    log.write_text("2024-01-01 12:00:00 INFO service started\n")
    shutil.copy(SAMPLES / "table1_under_can.dbc", tmp_path / "run.dbc")
    shutil.copy(SAMPLES / "table1_under_can.toml", tmp_path / "run.toml")
    assert one_error_line(invoke("analyse", log, "--no-write")) == (
        f"yawq: error: {log}: not a candump log (-L format, lines like '(1609459200.000000) "
        "can0 123#DEADBEEF'); its first line is '2024-01-01 12:00:00 INFO service started'"
    )


def test_a_folder_scan_skips_log_files(tmp_path: Path) -> None:
    """A folder's .log files are a program's text logs more often than candump's."""
    copy_sample(tmp_path, ".log")
    (tmp_path / "notes.log").write_text("not a CAN log\n")
    res = invoke("analyse", tmp_path, "--no-write")
    assert res.exit_code == 2 and "no logs" in res.output


@pytest.mark.parametrize("suffix", [".mf4", ".log"])
def test_mutated_files_give_a_result_or_a_one_line_error(tmp_path: Path, suffix: str) -> None:
    """The fuzz harness's mutations on the MF4 and candump samples: every one analyses or
    is a yawq error (the oracle raises on anything else: a crash, a hang, an internal
    error); and the CLI's error is one line, exit 2."""
    rng = random.Random(23)
    data = (SAMPLES / f"table1_under_can{suffix}").read_bytes()
    seen = set()
    for k in range(30):
        log = copy_sample(tmp_path / str(k), suffix)
        log.write_bytes(mutate(data, random_ops(rng)))
        seen.add(oracle(log, None, None))
    assert seen <= {"result", "error"} and "error" in seen
    log = copy_sample(tmp_path / "cut", suffix)
    log.write_bytes(data[: len(data) // 3])
    res = invoke("analyse", log, "--out", tmp_path / "cut" / "out")
    assert res.exit_code in (0, 2), res.output
    if res.exit_code == 2:
        one_error_line(res)
        assert not (tmp_path / "cut" / "out").exists()
