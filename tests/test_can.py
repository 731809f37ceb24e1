"""Raw CAN logs with a CAN database (yawq.io.formats.can): the vectorised decoder
against cantools' own per-frame decode, the sample's verdict against the same
drive's MCAP, and the errors a user gets.

The oracle for the decoder is cantools (``Message.decode``) on every frame: yawq's
decode must give the same physical values for Intel and Motorola, signed and
unsigned, multiplexed, extended-ID and IEEE-float signals.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

can = pytest.importorskip("can", reason="raw CAN needs the extra yawq[can] (python-can)")
cantools = pytest.importorskip("cantools", reason="raw CAN needs the extra yawq[can] (cantools)")

from yawq.io.formats.can import bit_positions, decode_signal  # noqa: E402
from yawq.samples.canwrite import DBC  # noqa: E402

from .conftest import SAMPLES, child_env, invoke, one_error_line, yawq_command  # noqa: E402

BLF = SAMPLES / "table1_under_can.blf"
ASC = SAMPLES / "table1_under_can.asc"
CANDUMP = SAMPLES / "table1_under_can.log"
MF4 = SAMPLES / "table1_under_can.mf4"
#: signals the sample does not have: IEEE floats, a 64-bit one, Motorola unsigned
EXTRA_DBC = """VERSION ""
BS_:
BU_: X
BO_ 1 FLOATS: 8 X
 SG_ F32 : 0|32@1- (1,0) [0|0] "" X
 SG_ U16M : 39|16@0+ (0.5,-3) [0|0] "" X
BO_ 2 WIDE: 8 X
 SG_ I64 : 0|64@1- (1e-06,0) [0|0] "" X
SIG_VALTYPE_ 1 F32 : 1;
"""


def cantools_values(db, frames, message):
    """Every signal of ``message`` per frame, decoded by cantools (NaN where a
    multiplexed signal is not selected)."""
    msg = db.get_message_by_name(message)
    rows = [msg.decode(bytes(f.data), decode_choices=False, scaling=True) for f in frames]
    return {s.name: np.array([r.get(s.name, np.nan) for r in rows], float) for s in msg.signals}


def test_the_decoder_equals_cantools_on_every_frame_of_the_sample() -> None:
    db = cantools.database.load_string(DBC, strict=False)
    frames = list(can.LogReader(str(BLF)))
    for msg in db.messages:
        mine = [f for f in frames if f.arbitration_id == msg.frame_id]
        assert mine, msg.name
        data = np.array([list(f.data) for f in mine], np.uint8)
        want = cantools_values(db, mine, msg.name)
        for sig in msg.signals:
            got = decode_signal(data, sig)
            sel = ~np.isnan(want[sig.name])
            np.testing.assert_allclose(got[sel], want[sig.name][sel], rtol=1e-12, atol=1e-12)


def test_the_decoder_equals_cantools_on_random_payloads_of_other_layouts() -> None:
    db = cantools.database.load_string(EXTRA_DBC, strict=False)
    rng = np.random.default_rng(7)
    data = rng.integers(0, 256, (500, 8), dtype=np.uint8)
    data[:, 3] &= 0x3F  # finite float32s (no NaN/inf exponents)
    for name in ("FLOATS", "WIDE"):
        msg = db.get_message_by_name(name)
        rows = [msg.decode(bytes(r), decode_choices=False) for r in data]
        for sig in msg.signals:
            want = np.array([r[sig.name] for r in rows], float)
            np.testing.assert_allclose(decode_signal(data, sig), want, rtol=1e-12, atol=0)


def test_motorola_bit_order() -> None:
    """DBC start bit 15 (bit 7 of byte 1) is the MSB; the bits below follow, then bit 7
    of byte 2: a 12-bit signal spans byte 1 and the high nibble of byte 2."""
    assert bit_positions(15, 12, True).tolist() == [15, 14, 13, 12, 11, 10, 9, 8, 23, 22, 21, 20]
    assert bit_positions(4, 4, False).tolist() == [7, 6, 5, 4]


NEEDS_ASAMMDF = pytest.mark.skipif(
    importlib.util.find_spec("asammdf") is None, reason="MDF4 needs the extra yawq[mdf]"
)


@pytest.mark.parametrize(
    "log", [BLF, ASC, CANDUMP, pytest.param(MF4, marks=NEEDS_ASAMMDF)],
    ids=["blf", "asc", "candump", "mf4"],
)  # fmt: skip
def test_the_sample_gives_the_verdict_of_the_same_drive_as_mcap(log: Path) -> None:
    """The database's resolution (0.01 km/h, 0.0001 deg ...) moves the state totals by
    less than 1 % of the duration."""
    res = invoke("analyse", str(log), "--no-write", "--json")
    assert res.exit_code == 0, res.output
    summ = json.loads(res.stdout)
    ref = json.loads(invoke("analyse", str(SAMPLES / "table1_under.mcap"), "--no-write",
                            "--json").stdout)  # fmt: skip
    for state, t in ref["totals_s"].items():
        assert summ["totals_s"][state] == pytest.approx(t, abs=0.01 * ref["duration_s"]), state
    assert summ["warnings"] == [
        "16 of 1219 frame(s), 1 ID(s), are not in the CAN database and were skipped"
    ]
    assert summ["provenance"]["can_database"].endswith("table1_under_can.dbc")


def copy_sample(tmp_path: Path, map_edit: tuple[str, str] | None = None) -> Path:
    for suffix in (".blf", ".dbc", ".toml"):
        shutil.copy(SAMPLES / f"table1_under_can{suffix}", tmp_path / f"run{suffix}")
    if map_edit is not None:
        side = tmp_path / "run.toml"
        side.write_text(side.read_text().replace(*map_edit))
    return tmp_path / "run.blf"


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (('signal = "SteerAngle"', 'signal = "SteerAngel"'),
         "signal 'SteerAngel' is not in message 'STEERING' (signals: Page, SteerAngle, SteerRate)"),
        (('message = "AXLE_FORCES"', 'message = "AXLE_FORCE"'),
         "message 'AXLE_FORCE' is not in the CAN database"),
    ],
)  # fmt: skip
def test_names_the_database_does_not_have(
    tmp_path: Path, edit: tuple[str, str], message: str
) -> None:
    log = copy_sample(tmp_path, edit)
    res = invoke("analyse", str(log), "--no-write")
    assert res.exit_code == 2
    assert message in one_error_line(res)


def test_a_signal_whose_message_never_appears(tmp_path: Path) -> None:
    log = copy_sample(tmp_path)
    (tmp_path / "run.dbc").write_text(
        DBC + '\nBO_ 800 EXTRA: 8 CHASSIS\n SG_ Ghost : 0|8@1+ (1,0) [0|0] "m/s" X\n'
    )
    side = tmp_path / "run.toml"
    side.write_text(side.read_text().replace('message = "VEHICLE_DYN"\nsignal = "LatVel"',
                                             'message = "EXTRA"\nsignal = "Ghost"'))  # fmt: skip
    res = invoke("analyse", str(log), "--no-write")
    assert res.exit_code == 2
    assert (
        "message 'EXTRA' (ID 0x320) of signal 'Ghost' never appears in the log"
        in one_error_line(res)
    )


def test_without_a_database_and_with_a_damaged_log(tmp_path: Path) -> None:
    log = copy_sample(tmp_path)
    (tmp_path / "run.dbc").unlink()
    res = invoke("analyse", str(log), "--no-write")
    assert res.exit_code == 2
    assert "needs its CAN database: pass --dbc car.dbc, set dbc = " in one_error_line(res)
    log = copy_sample(tmp_path)
    (tmp_path / "run.dbc").write_text("this is not a database\n")
    res = invoke("analyse", str(log), "--no-write")
    assert res.exit_code == 2 and "not a readable CAN database" in one_error_line(res)
    log = copy_sample(tmp_path)
    log.write_bytes(log.read_bytes()[:3000])  # python-can reads a cut BLF up to the cut
    res = invoke("analyse", str(log), "--no-write", "--json")
    assert res.exit_code == 0, res.output
    warnings = json.loads(res.stdout)["warnings"]
    assert (
        "truncated: 3000 of the 8434 bytes its header gives; the frames after the cut are lost"
        in warnings
    )
    data = bytearray((SAMPLES / "table1_under_can.blf").read_bytes())
    for i in range(200, 1200, 7):  # a damaged compressed block
        data[i] ^= 0xFF
    log.write_bytes(bytes(data))
    res = invoke("analyse", str(log), "--out", str(tmp_path / "out"))
    assert res.exit_code == 2 and "damaged or truncated CAN log" in one_error_line(res)
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())
    assert log.read_bytes() == bytes(data)


def test_the_dbc_key_of_a_map_file_is_relative_to_it(tmp_path: Path) -> None:
    (tmp_path / "db").mkdir()
    shutil.copy(SAMPLES / "table1_under_can.dbc", tmp_path / "db" / "chassis.dbc")
    shutil.copy(BLF, tmp_path / "drive.blf")
    text = (SAMPLES / "table1_under_can.toml").read_text()
    car, channels = text.split("[channels.", 1)
    (tmp_path / "car.toml").write_text(car)
    (tmp_path / "map.toml").write_text('dbc = "db/chassis.dbc"\n\n[channels.' + channels)
    res = invoke("analyse", str(tmp_path / "drive.blf"), "--vehicle", str(tmp_path / "car.toml"),
                 "--map", str(tmp_path / "map.toml"), "--no-write", "--json")  # fmt: skip
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["provenance"]["can_database"].endswith("chassis.dbc")


def test_the_dbc_option_of_analyse_and_inspect(tmp_path: Path) -> None:
    """--dbc names a database that is not beside the log; other formats ignore it in
    analyse (a folder may mix them) and inspect refuses it."""
    (tmp_path / "db").mkdir()
    shutil.copy(SAMPLES / "table1_under_can.dbc", tmp_path / "db" / "chassis.dbc")
    shutil.copy(BLF, tmp_path / "drive.blf")
    text = (SAMPLES / "table1_under_can.toml").read_text()
    (tmp_path / "drive.toml").write_text(text)  # the sidecar: vehicle and map, no dbc
    dbc = str(tmp_path / "db" / "chassis.dbc")
    res = invoke("analyse", str(tmp_path / "drive.blf"), "--dbc", dbc, "--no-write", "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["provenance"]["can_database"] == dbc
    listing = invoke("inspect", str(tmp_path / "drive.blf"), "--dbc", dbc)
    assert listing.exit_code == 0 and "VEHICLE_DYN" in listing.stdout
    assert "SteerAngle  → steer" in listing.stdout
    other = invoke("analyse", str(SAMPLES / "table1_under.parquet"), "--dbc", dbc, "--no-write")
    assert other.exit_code == 0, other.output
    res = invoke("inspect", str(SAMPLES / "table1_under.parquet"), "--dbc", dbc)
    assert res.exit_code == 2 and "--dbc is for raw CAN logs" in one_error_line(res)


@pytest.mark.parametrize("suffix", [".blf", ".asc"])
def test_mutated_can_logs_give_a_result_or_a_one_line_error(tmp_path: Path, suffix: str) -> None:
    """The fuzz harness's mutations (bit flips, cut and repeated spans, tokens, odd
    integers) on the sample BLF and ASC: every one analyses or is a yawq error (the
    harness's oracle raises on anything else: a crash, a hang, an internal error)."""
    import random

    from .fuzz.harness import mutate, oracle, random_ops

    rng = random.Random(11)  # the harness draws with the standard library's generator
    data = (SAMPLES / f"table1_under_can{suffix}").read_bytes()
    seen = set()
    for k in range(30):
        d = tmp_path / str(k)
        d.mkdir()
        for side in (".dbc", ".toml"):
            shutil.copy(SAMPLES / f"table1_under_can{side}", d / f"run{side}")
        log = d / f"run{suffix}"
        log.write_bytes(mutate(data, random_ops(rng)))
        seen.add(oracle(log, None, None))
    assert seen <= {"result", "error"} and seen


def test_what_python_can_logs_while_reading_is_no_stray_stderr_line(tmp_path: Path) -> None:
    """A BLF mutated so that python-can logs 'Unknown object header version (47862)'
    before it gives up: the only line on stderr is yawq's error (the logged line went
    to stderr as it was, outside the one-line rule)."""
    import random

    from .fuzz.harness import mutate, random_ops

    rng = random.Random(5)
    data = (SAMPLES / "table1_under_can.blf").read_bytes()
    for _ in range(108):  # the 108th mutation of this draw is such a file
        mutated = mutate(data, random_ops(rng))
    log = copy_sample(tmp_path)
    log.write_bytes(mutated)
    # a child process: in this one pytest's log capture would take python-can's record
    proc = subprocess.run(yawq_command("analyse", log, "--no-write"), capture_output=True,
                          text=True, env=child_env(), timeout=120)  # fmt: skip
    assert proc.returncode == 2
    (line,) = proc.stderr.splitlines()
    assert line.startswith(f"yawq: error: {log}: damaged or truncated CAN log"), proc.stderr
