"""ASAM MDF input: MDF4 / MDF3 files written with asammdf from the exactly
simulated Table 1 logs are read back and give the verdict of the same log read from
Parquet — exactly where the rates match, within the interpolation error where the
channel groups run at different rates. Units come from the file; a unit yawq does not
know, a missing channel, an ambiguous name and a damaged file are one-line errors."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from yawq import Options, analyse
from yawq.channels import DEG, G
from yawq.errors import InputError
from yawq.io.file_units import normalized_unit, yawq_unit
from yawq.io.mapping import ChannelMap, parse_channel_map
from yawq.io.readers import detect_format, read_log
from yawq.samples.mdfwrite import MDF_MAP, MdfChannel, MdfGroup, mdf_groups, write_mdf

from .conftest import ROOT, assert_close, invoke, one_error_line, sim

pytest.importorskip("asammdf")

SAMPLE = ROOT / "sample_logs" / "table1_under_mdf.mf4"
V, S = sim("under", rate=1000.0, duration=3.0)
_, SINE = sim("under", steer="sine", rate=1000.0, duration=4.0, frequency=0.5)
CHANNELS = ("steer", "u", "v", "yaw_rate", "fy_front", "fy_rear")
#: canonical channel → (MDF name, unit, factor SI → unit)
LOGGED = {
    "steer": ("RoadWheelAngle", "deg", 1 / DEG),
    "u": ("VehSpd", "km/h", 3.6),
    "v": ("Vy", "m/s", 1.0),
    "yaw_rate": ("YawRate", "deg/s", 1 / DEG),
    "fy_front": ("FyFront", "kN", 1e-3),
    "fy_rear": ("FyRear", "N", 1.0),
}
MAP = parse_channel_map({k: v[0] for k, v in LOGGED.items()}, None, "test map")


def one_group(sig: object, every: int, version: str, path: Path) -> Path:
    """Every channel in one group at 1000/every Hz, in the units of :data:`LOGGED`."""
    t = S.time[::every]
    chans = [MdfChannel(n, S.get(c)[::every] * k, u) for c, (n, u, k) in LOGGED.items()]
    return write_mdf(path, [MdfGroup("All", "every channel", t, chans)], version)


def parquet_of(sig: object, every: int, path: Path, names: tuple[str, ...] = CHANNELS) -> Path:
    pq.write_table(
        pa.table({"time": S.time[::every], **{n: S.get(n)[::every] for n in names}}), path
    )
    return path


def close(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    return bool(np.allclose(a, b, rtol=0, atol=tol, equal_nan=True))


# ------------------------------------------------------------------ round trips


@pytest.mark.parametrize(("version", "suffix"), [("4.10", ".mf4"), ("3.30", ".mdf")])
def test_one_group_at_the_parquet_rate_gives_the_same_verdict(
    tmp_path: Path, version: str, suffix: str
) -> None:
    log = one_group(S, 5, version, tmp_path / f"run{suffix}")
    got = read_log(str(log), channel_map=MAP)
    assert got.format == "mdf" and detect_format(str(log)) == "mdf"
    ref = read_log(str(parquet_of(S, 5, tmp_path / "run.parquet"))).signals
    assert len(got.signals) == len(ref) == 601
    for n in CHANNELS:  # the unit conversion (deg → rad, ...) to rounding
        assert close(got.signals.get(n), ref.get(n), 1e-12 * max(1, np.abs(ref.get(n)).max())), n
    a, b = analyse(got.signals, V, Options()), analyse(ref, V, Options())
    for key in ("eps_d", "eps_n", "q"):
        assert close(getattr(a, key), getattr(b, key), 1e-9), key
    assert np.array_equal(a.q_s, b.q_s, equal_nan=True)
    assert a.totals_s == pytest.approx(b.totals_s, abs=1e-12)
    units = {k: v["unit"] for k, v in got.signals.provenance["channels"].items()}
    assert units == {k: v[1] for k, v in LOGGED.items()}


def test_groups_at_different_rates_are_aligned_within_the_interpolation_error(
    tmp_path: Path,
) -> None:
    """The sample logger (steer and speed at 50 Hz, the INS at 200 Hz) on a sine steer
    against the same drive with every channel at 200 Hz."""
    log = write_mdf(tmp_path / "sine.mf4", mdf_groups(SINE))
    cmap = parse_channel_map(dict(MDF_MAP), None, "m")
    got = read_log(str(log), channel_map=cmap).signals
    assert got.provenance["align"]["base"] == "stamps of 'v'"
    assert len(got) == 801
    names = ("steer", "u", "v", "yaw_rate", "ay")
    pq.write_table(
        pa.table({"time": SINE.time[::5], **{n: SINE.get(n)[::5] for n in names}}),
        tmp_path / "sine.parquet",
    )
    ref = read_log(str(tmp_path / "sine.parquet")).signals
    for n in ("v", "yaw_rate", "ay", "u"):  # 200 Hz group, and a constant speed: exact
        assert close(got.get(n), ref.get(n), 1e-12), n
    d2 = np.abs(np.diff(SINE.get("steer"), 2)).max() / 1e-3**2
    bound = 0.02**2 / 8 * d2  # linear interpolation between 50 Hz samples
    err = np.abs(got.get("steer") - ref.get("steer")).max()
    assert 0 < err <= bound * (1 + 1e-9)
    a, b = analyse(got, V, Options()), analyse(ref, V, Options())
    agree = np.mean((a.q_s == b.q_s) | (np.isnan(a.q_s) & np.isnan(b.q_s)))
    assert agree >= 0.99
    for state in ("under", "over"):
        assert a.totals_s[state] == pytest.approx(b.totals_s[state], abs=0.02)


def test_the_sample_log_through_the_cli_reads_its_sidecar(tmp_path: Path) -> None:
    res = invoke("analyse", str(SAMPLE), "--json", "--no-write")
    assert res.exit_code == 0, res.stderr
    summ = json.loads(res.stdout)
    assert summ["samples"] == 601 and summ["warnings"] == []
    assert summ["totals_s"]["under"] == pytest.approx(2.94, abs=1e-9)
    assert res.stderr == ""


def test_inspect_lists_groups_rates_units_and_comments() -> None:
    res = invoke("inspect", str(SAMPLE), "--json")
    assert res.exit_code == 0, res.stderr
    info = json.loads(res.stdout)
    assert info["format"] == "mdf" and info["version"] == "4.10"
    g0, g1 = info["groups"]
    assert (g0["name"], g0["samples"], g1["name"], g1["samples"]) == ("Chassis", 151, "INS", 601)
    assert g0["rate_hz"] == pytest.approx(50.0) and g1["rate_hz"] == pytest.approx(200.0)
    assert g0["span_s"] == pytest.approx(3.0) and g0["comment"] == "vehicle CAN bus, 50 Hz"
    assert [(c["name"], c["unit"]) for c in g0["channels"]] == [
        ("RoadWheelAngle", "deg"), ("VehicleSpeed", "km/h"),
    ]  # fmt: skip
    assert g1["channels"][1] == {
        "name": "YawRate", "unit": "deg/s", "comment": "yaw rate", "suggested": "yaw_rate",
    }  # fmt: skip
    assert info["suggested_map"]["channels"]["steer"] == {"field": "RoadWheelAngle"}
    text = invoke("inspect", str(SAMPLE)).stdout
    assert "0 Chassis                         151     50.0    3.000  vehicle CAN bus, 50 Hz" in text
    assert "    YawRate                  [deg/s]   → yaw_rate   yaw rate" in text


def test_a_folder_of_logs_includes_mdf_files(tmp_path: Path) -> None:
    from yawq.app.inputs import expand_inputs

    for name in ("a.mf4", "b.MDF", "c.csv"):
        (tmp_path / name).write_bytes(b"")
    found = [Path(p).name for p in expand_inputs([str(tmp_path)])]
    assert found == ["a.mf4", "b.MDF", "c.csv"]


# ------------------------------------------------------------------ units


@pytest.mark.parametrize(
    ("text", "dim", "unit"),
    [
        ("deg", "angle", "deg"), ("°", "angle", "deg"), ("rad", "angle", "rad"),
        ("", "angle", "rad"), ("km/h", "speed", "km/h"), ("KPH", "speed", "km/h"),
        ("m/s", "speed", "m/s"), ("mph", "speed", "mph"), ("deg/s", "rate", "deg/s"),
        ("°/s", "rate", "deg/s"), ("rad/s", "rate", "rad/s"), ("1/s", "rate", "rad/s"),
        ("m/s^2", "accel", "m/s^2"), ("m/s²", "accel", "m/s^2"), ("m/s2", "accel", "m/s^2"),
        ("g", "accel", "g"), ("N", "force", "N"), ("kN", "force", "kN"),
        ("deg/s²", "angacc", "deg/s^2"), (" m / s ", "speed", "m/s"),
    ],
)  # fmt: skip
def test_file_units_map_to_yawq_units(text: str, dim: str, unit: str) -> None:
    assert yawq_unit(text, dim) == unit


def test_a_unit_of_another_dimension_or_unknown_is_none() -> None:
    assert yawq_unit("km/h", "angle") is None
    assert yawq_unit("%", "angle") is None
    assert normalized_unit(" Deg / S² ") == "deg/s^2"


def _write(tmp_path: Path, chans: dict[str, tuple[str, str, float]], **kw: object) -> Path:
    t = S.time[::5]
    group = [MdfChannel(n, S.get(c)[::5] * k, u) for c, (n, u, k) in chans.items()]
    return write_mdf(tmp_path / "run.mf4", [MdfGroup("All", "", t, group)], **kw)  # type: ignore[arg-type]


def test_lateral_acceleration_in_g_from_the_file(tmp_path: Path) -> None:
    log = _write(tmp_path, {**LOGGED, "ay": ("AccY", "g", 1 / G)})
    cmap = parse_channel_map({**{k: v[0] for k, v in LOGGED.items()}, "ay": "AccY"}, None, "m")
    sig = read_log(str(log), channel_map=cmap).signals
    assert close(sig.get("ay"), S.get("ay")[::5], 1e-12)


def test_unknown_unit_is_an_error_naming_channel_and_unit(tmp_path: Path) -> None:
    log = _write(tmp_path, {**LOGGED, "steer": ("RoadWheelAngle", "%", 1.0)})
    with pytest.raises(InputError) as exc:
        read_log(str(log), channel_map=MAP)
    assert exc.value.problem == (
        "channel 'RoadWheelAngle' (steer) has unit '%' in the file, not a unit of angle yawq "
        "knows (rad | deg); give unit (and scale) in [channels.steer]"
    )


def test_the_maps_unit_wins_with_a_warning_and_no_unit_is_si_with_one(tmp_path: Path) -> None:
    log = _write(tmp_path, {**LOGGED, "v": ("Vy", "", 1.0)})
    spec = {k: v[0] for k, v in LOGGED.items()}
    sig = read_log(str(log), channel_map=parse_channel_map(spec, None, "m")).signals
    assert sig.warnings == [
        "channel 'Vy' (v) has no unit in the file: read as m/s "
        '(set unit = "..." in [channels.v] to say so)'
    ]
    timed = parse_channel_map({**spec, "time": "t"}, None, "m")
    assert read_log(str(log), channel_map=timed).signals.warnings[0] == (
        "[channels.time] is not used: MDF time comes from each group's master channel"
    )
    over = {**spec, "steer": {"field": "RoadWheelAngle", "unit": "rad", "scale": DEG}}
    sig = read_log(str(log), channel_map=parse_channel_map(over, None, "m")).signals
    assert close(sig.get("steer"), S.get("steer")[::5], 1e-15)
    assert "channel 'RoadWheelAngle' (steer): the map's unit rad overrides the file's deg" in (
        sig.warnings
    )


# ------------------------------------------------------------------ names and groups


def _two_groups(tmp_path: Path) -> Path:
    t = S.time[::5]
    a = [MdfChannel(n, S.get(c)[::5] * k, u) for c, (n, u, k) in LOGGED.items()]
    b = [MdfChannel("VehSpd", S.get("u")[::10] * 3.6, "km/h"), MdfChannel("Temp", t[::2], "degC")]
    return write_mdf(
        tmp_path / "run.mf4", [MdfGroup("Chassis", "", t, a), MdfGroup("GPS", "", t[::2], b)]
    )


def test_a_name_in_several_groups_must_be_picked(tmp_path: Path) -> None:
    log = _two_groups(tmp_path)
    with pytest.raises(InputError) as exc:
        read_log(str(log), channel_map=MAP)
    assert exc.value.problem == (
        "channel 'VehSpd' (u) is in groups 0 (Chassis) [601 samples], 1 (GPS) [301 samples]; "
        "pick one with group = N in [channels.u]"
    )
    picked = {**{k: v[0] for k, v in LOGGED.items()}, "u": {"field": "VehSpd", "group": 1}}
    sig = read_log(str(log), channel_map=parse_channel_map(picked, None, "m")).signals
    assert sig.provenance["channels"]["u"] == {"name": "VehSpd", "group": 1, "unit": "km/h"}
    assert close(sig.get("u"), S.get("u")[::5], 1e-12)


def test_a_channel_missing_from_its_group_lists_the_group(tmp_path: Path) -> None:
    log = _two_groups(tmp_path)
    wrong = {**{k: v[0] for k, v in LOGGED.items()}, "u": "VehSpd"}
    wrong["steer"] = {"field": "RoadWheelAngle", "group": 1}  # type: ignore[assignment]
    with pytest.raises(InputError) as exc:
        read_log(str(log), channel_map=parse_channel_map(wrong, None, "m"))
    assert exc.value.problem == (
        "channel group 1 (GPS) has no channel 'RoadWheelAngle' (steer); its channels: "
        "VehSpd, Temp; 'RoadWheelAngle' is in group 0 (Chassis)"
    )
    wrong["steer"] = {"field": "RoadWheelAngle", "group": 7}  # type: ignore[assignment]
    with pytest.raises(InputError, match=r"group 7 does not exist \(the file has groups 0–1\)"):
        read_log(str(log), channel_map=parse_channel_map(wrong, None, "m"))


def test_a_missing_channel_lists_what_the_file_has(tmp_path: Path) -> None:
    log = _two_groups(tmp_path)
    cmap = parse_channel_map({**{k: v[0] for k, v in LOGGED.items()}, "u": "Speed"}, None, "m")
    with pytest.raises(InputError) as exc:
        read_log(str(log), channel_map=cmap)
    assert exc.value.problem == (
        "channel 'Speed' (u) not found; channels: group 0 (Chassis): RoadWheelAngle, VehSpd, "
        "Vy, YawRate, FyFront, FyRear; group 1 (GPS): VehSpd, Temp"
    )


def test_without_a_map_canonical_channel_names_are_used(tmp_path: Path) -> None:
    log = _write(tmp_path, {c: (c, "", 1.0) for c in CHANNELS})
    sig = read_log(str(log), channel_map=ChannelMap()).signals
    assert sorted(sig.channels) == sorted(CHANNELS) and len(sig.warnings) == len(CHANNELS)
    bare = write_mdf(
        tmp_path / "bare.mf4",
        [MdfGroup("X", "", S.time[::5], [MdfChannel("Foo", S.time[::5], "")])],
    )
    with pytest.raises(
        InputError, match=r"no channel to read: give a channel map .* group 0 \(X\): Foo$"
    ):
        read_log(str(bare))


def test_invalid_samples_are_nan_and_undefined(tmp_path: Path) -> None:
    from asammdf import MDF, Signal

    t = S.time[::5]
    bits = np.zeros(t.size, dtype=bool)
    bits[100:110] = True
    mdf = MDF(version="4.10")
    sigs = [Signal(S.get(c)[::5] * k, t, name=n, unit=u) for c, (n, u, k) in LOGGED.items()]
    sigs[3] = Signal(
        S.get("yaw_rate")[::5] / DEG, t, name="YawRate", unit="deg/s", invalidation_bits=bits
    )
    mdf.append(sigs)
    mdf.save(tmp_path / "inv.mf4", overwrite=True)
    sig = read_log(str(tmp_path / "inv.mf4"), channel_map=MAP).signals
    r = sig.get("yaw_rate")
    assert np.isnan(r[100:110]).all() and not np.isnan(np.delete(r, np.s_[100:110])).any()


def test_a_text_channel_is_not_numeric(tmp_path: Path) -> None:
    from asammdf import MDF, Signal

    t = S.time[:3]
    mdf = MDF(version="4.10")
    text = np.array([b"ab", b"b", b"c"])
    mdf.append([Signal(text, t, name="RoadWheelAngle", unit="deg", encoding="latin-1")])
    mdf.save(tmp_path / "txt.mf4", overwrite=True)
    cmap = parse_channel_map({"steer": "RoadWheelAngle"}, None, "m")
    with pytest.raises(InputError, match=r"channel 'RoadWheelAngle' \(steer\) in group 0 is not"):
        read_log(str(tmp_path / "txt.mf4"), channel_map=cmap)


def test_message_and_table_keys_are_refused(tmp_path: Path) -> None:
    log = one_group(S, 5, "4.10", tmp_path / "run.mf4")
    for body in ({"topic": "/x", "field": "y"}, {"file": "a.csv", "field": "y"}):
        cmap = parse_channel_map({"steer": body}, None, "m.toml")
        with pytest.raises(InputError, match=r"an MDF file holds channels"):
            read_log(str(log), channel_map=cmap)


# ------------------------------------------------------------------ damaged files


@pytest.mark.parametrize("keep", [0.05, 0.3, 0.6, 0.95, 0.999])
def test_truncated_mdf4_is_one_error_line_naming_the_file(tmp_path: Path, keep: float) -> None:
    data = SAMPLE.read_bytes()
    log = tmp_path / "cut.mf4"
    log.write_bytes(data[: int(len(data) * keep)])
    (tmp_path / "cut.toml").write_text((SAMPLE.with_suffix(".toml")).read_text())
    for cmd in (["analyse", str(log), "--no-write"], ["inspect", str(log)]):
        err = one_error_line(invoke(*cmd))
        assert err.startswith(f"yawq: error: {log}: not a readable MDF file ("), err
        assert err.endswith("damaged or truncated?"), err


def test_not_an_mdf_file_and_empty_file(tmp_path: Path) -> None:
    (tmp_path / "x.mf4").write_bytes(b"PK\x03\x04 not mdf at all")
    assert one_error_line(invoke("inspect", tmp_path / "x.mf4")) == (
        f"yawq: error: {tmp_path / 'x.mf4'}: not an MDF file (it starts with "
        "b'PK\\x03\\x04 not', not 'MDF     ')"
    )
    (tmp_path / "e.mf4").write_bytes(b"")
    assert one_error_line(invoke("inspect", tmp_path / "e.mf4")).endswith("e.mf4: file is empty")


MUTANTS = """
import sys, numpy as np
from pathlib import Path
from yawq.errors import InputError
from yawq.inspect import inspect_log
from yawq.io.mapping import parse_channel_map
from yawq.io.readers import read_log
from yawq.samples.mdfwrite import MDF_MAP
data, out = Path(sys.argv[1]).read_bytes(), Path(sys.argv[2])
cmap = parse_channel_map(dict(MDF_MAP), None, "m")
rng = np.random.default_rng(14)
for k in range(int(sys.argv[3])):
    bad = bytearray(data)
    if k % 2:
        at = int(rng.integers(64, len(bad) - 8))
        bad[at : at + 8] = rng.integers(0, 256, 8).astype(np.uint8).tobytes()
    else:
        for at in rng.integers(64, len(bad), size=1 + k % 6):
            bad[at] ^= int(rng.integers(1, 256))
    p = out / f"m{k}.mf4"
    p.write_bytes(bytes(bad))
    for run in (lambda: read_log(str(p), channel_map=cmap), lambda: inspect_log(str(p))):
        try:
            run()
            print("result", flush=True)
        except InputError as exc:
            assert "\\n" not in str(exc) and str(exc).startswith(str(p)), exc
            print("error", flush=True)
"""


@pytest.mark.slow
def test_mutated_mdf_files_give_a_result_or_a_clean_error(tmp_path: Path) -> None:
    """Bytes changed across the sample (seeded), read and inspected in a child process:
    a crash of asammdf's C code could not hide. Only results and input errors."""
    import subprocess

    n = 80
    proc = subprocess.run(
        [sys.executable, "-c", MUTANTS, str(SAMPLE), str(tmp_path), str(n)],
        capture_output=True, text=True, timeout=600, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stderr == ""  # nothing from asammdf on stderr
    outcomes = proc.stdout.split()
    assert len(outcomes) == 2 * n and set(outcomes) <= {"result", "error"}
    assert outcomes.count("error") > 0


def test_without_asammdf_the_error_says_how_to_install_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "asammdf", None)  # import fails as if not installed
    err = one_error_line(invoke("analyse", SAMPLE, "--no-write"))
    assert err == f"yawq: error: {SAMPLE}: reading .mf4 needs asammdf: pip install 'yawq[mdf]'"


def test_sample_file_is_deterministic_and_current(tmp_path: Path) -> None:
    """The same bytes twice (asammdf would stamp the time of writing), and the bundled
    sample holds what `yawq samples` writes today: the same stamps, and values equal to a
    relative 1e-12 (bytes differ between asammdf versions, which name the writer, and the
    simulation's last bit between numpy and scipy releases)."""
    from yawq.samples import STEP, table1_vehicle
    from yawq.sim import Manoeuvre, simulate

    fast = Manoeuvre(speed=STEP.speed, steer="step", amplitude=STEP.amplitude, duration=3.0,
                     rate=1000.0)  # fmt: skip
    sig = simulate(table1_vehicle("under"), fast)
    a = write_mdf(tmp_path / "a.mf4", mdf_groups(sig)).read_bytes()
    b = write_mdf(tmp_path / "b.mf4", mdf_groups(sig)).read_bytes()
    assert a == b
    cmap = parse_channel_map(dict(MDF_MAP), None, "m")
    new = read_log(str(tmp_path / "a.mf4"), channel_map=cmap).signals
    old = read_log(str(SAMPLE), channel_map=cmap).signals
    assert old.time_origin == new.time_origin and np.array_equal(old.time, new.time)
    for name in MDF_MAP:
        assert_close(new.get(name), old.get(name))
