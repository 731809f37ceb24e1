"""The same run through every format gives the same measures; multi-rate
alignment against analytic signals; units, signs and clocks on message logs;
message-log errors through the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from yawq.io.mapping import parse_channel_map
from yawq.io.readers import read_log
from yawq.outputs.logs import write_log
from yawq.pipeline import analyse
from yawq.samples import EPOCH_NS, MESSAGE_MAP, message_topics, write_message_sample
from yawq.samples.msgwrite import write_message_log
from yawq.signals import Series, align

from .conftest import invoke, nan_equal, sim, vehicle_toml

MESSAGE_FORMATS = ["mcap-ros2", "mcap-json", "mcap-ros1", "mcap-protobuf", "ros1bag",
                   "ros2bag-sqlite3", "ros2bag-mcap"]  # fmt: skip
SUFFIX = {"ros1bag": ".bag", "ros2bag-sqlite3": "_ros2", "ros2bag-mcap": "_ros2mcap"}
CMAP = parse_channel_map(MESSAGE_MAP["channels"], MESSAGE_MAP["align"], "test map")


def _reference(kind: str, steer: str, **kw: float):
    """The 1 kHz simulation and its 100 Hz canonical subsample (what alignment must give)."""
    v, s = sim(kind, steer, **kw)
    return v, s, s.take(np.arange(0, len(s), 10))


@pytest.mark.parametrize("fmt", MESSAGE_FORMATS)
def test_step_is_identical_in_every_format(tmp_path: Path, fmt: str) -> None:
    # Step steer: the steer signal is constant, and every 100 Hz base instant is
    # also a twist and a force sample, so alignment is exact: tolerance 1e-12.
    v, s, ref = _reference("over", "step")
    path = tmp_path / f"run{SUFFIX.get(fmt, '.mcap')}"
    write_message_sample(s, v, path, fmt)
    got = read_log(str(path), channel_map=CMAP).signals
    assert len(got) == len(ref) == 301
    np.testing.assert_allclose(got.time, ref.time, rtol=0, atol=1e-12)
    r_ref, r_got = analyse(ref, v), analyse(got, v)
    for name in ("eps_d", "eps_n", "q"):
        np.testing.assert_allclose(
            getattr(r_got, name), getattr(r_ref, name), rtol=1e-12, atol=1e-12
        )
    assert nan_equal(r_got.q_s, r_ref.q_s)
    assert [(x.state, x.n_samples) for x in r_got.segments] == [
        (x.state, x.n_samples) for x in r_ref.segments
    ]
    for a, b in zip(r_got.segments, r_ref.segments, strict=True):
        assert a.start_s == pytest.approx(b.start_s, abs=1e-12) and a.end_s == pytest.approx(
            b.end_s, abs=1e-12
        )


def test_csv_parquet_and_mcap_agree(tmp_path: Path) -> None:
    v, s, ref = _reference("under", "step")
    results = []
    for name in ("run.csv", "run.parquet"):
        write_log(ref, tmp_path / name, v.to_dict())
        results.append(analyse(read_log(str(tmp_path / name)).signals, v))
    write_message_sample(s, v, tmp_path / "run.mcap", "mcap-ros2")
    results.append(analyse(read_log(str(tmp_path / "run.mcap")).signals, v))  # embedded map
    for r in results[1:]:
        np.testing.assert_allclose(r.eps_n, results[0].eps_n, rtol=1e-12, atol=1e-12)
        assert nan_equal(r.q_s, results[0].q_s)


def test_sine_through_mcap_within_interpolation_bound(tmp_path: Path) -> None:
    # The 50 Hz steer is interpolated to 100 Hz: linear interpolation error is at
    # most h²/8·max|δ''| = 0.02²/8 · 0.02·π² ≈ 9.9e-6 rad (h = 20 ms, ω = π rad/s).
    v, s, ref = _reference("under", "sine", duration=4.0)
    write_message_sample(s, v, tmp_path / "run.mcap", "mcap-ros2")
    got = read_log(str(tmp_path / "run.mcap")).signals
    bound = 0.02**2 / 8 * 0.02 * np.pi**2
    err = np.abs(got.get("steer") - ref.get("steer"))
    assert err.max() <= bound * 1.0001 and err.max() > bound / 10  # the bound is tight, not vacuous
    r_ref, r_got = analyse(ref, v), analyse(got, v)
    ok = r_got.q_reliable & r_ref.q_reliable
    np.testing.assert_allclose(r_got.eps_n[ok], r_ref.eps_n[ok], atol=2e-3)
    agree = (r_got.state == r_ref.state).mean()
    assert agree > 0.98  # states differ only at a few change points
    assert [x.state for x in r_got.segments] == [x.state for x in r_ref.segments]


def test_alignment_against_analytic_signals() -> None:
    rng = np.random.default_rng(3)
    f = 1.3  # Hz
    t_fast = np.arange(0, 5.0, 1 / 200) + 0.0007
    t_slow = np.sort(np.arange(0.01, 5.0, 1 / 37) + rng.uniform(-2e-3, 2e-3, 185))
    series = {
        "a": Series((EPOCH_NS + t_fast * 1e9).astype(np.int64), np.sin(2 * np.pi * f * t_fast)),
        "b": Series((EPOCH_NS + t_slow * 1e9).astype(np.int64), np.cos(2 * np.pi * f * t_slow)),
    }
    sig = align(series, "analytic", rate_hz=100.0)
    t_abs = sig.time + sig.time_origin - EPOCH_NS * 1e-9
    assert t_abs[0] >= max(t_fast[0], t_slow[0]) - 1e-9  # no extrapolation before
    assert t_abs[-1] <= min(t_fast[-1], t_slow[-1]) + 1e-9  # nor after
    h = np.max(np.diff(t_slow))
    bound = h**2 / 8 * (2 * np.pi * f) ** 2
    assert np.max(np.abs(sig.get("b") - np.cos(2 * np.pi * f * t_abs))) <= bound
    assert (
        np.max(np.abs(sig.get("a") - np.sin(2 * np.pi * f * t_abs)))
        <= (1 / 200) ** 2 / 8 * (2 * np.pi * f) ** 2 + 1e-12
    )
    assert sig.provenance["align"]["base"] == "uniform 100 Hz"
    assert np.allclose(np.diff(sig.time), 0.01)


def test_dropout_becomes_undefined_not_interpolated(tmp_path: Path) -> None:
    v, s, ref = _reference("under", "sine", duration=4.0)
    topics = message_topics(s)
    tw = next(t for t in topics if t.topic == "/vehicle/twist")
    keep = ~((tw.t_ns >= EPOCH_NS + 1_500_000_000) & (tw.t_ns < EPOCH_NS + 1_800_000_000))
    tw.t_ns = tw.t_ns[keep]
    tw.fields = {k: x[keep] for k, x in tw.fields.items()}
    path = tmp_path / "drop.mcap"
    write_message_log(path, "mcap-ros2", topics)
    got = read_log(str(path), channel_map=CMAP).signals
    r = analyse(got, v)
    hole = (got.time > 1.49 + 1e-9) & (got.time < 1.80 - 1e-9)
    assert hole.sum() == 30
    assert np.all(r.state[hole] == 2)  # undefined
    assert np.all(np.isnan(got.get("u")[hole]))
    assert any("gaps longer than" in w for w in got.warnings)
    assert np.all(r.state[~hole][:100] == analyse(ref, v).state[~hole][:100])


def test_units_signs_and_clocks_on_message_logs(tmp_path: Path) -> None:
    v, s, ref = _reference("over", "step")
    topics = message_topics(s)
    for t in topics:
        if t.topic == "/vehicle/steering_angle":
            t.fields["data"] = np.degrees(t.fields["data"])  # logged in degrees
        if t.topic == "/vehicle/twist":
            t.fields["twist.linear.x"] = t.fields["twist.linear.x"] * 3.6  # km/h
            t.fields["twist.angular.z"] = -t.fields["twist.angular.z"]  # flipped sensor
            t.log_offset_ns = np.full(t.t_ns.size, 7_000_000)  # logged 7 ms late
        if t.topic.startswith("/axle"):
            t.fields["wrench.force.y"] = t.fields["wrench.force.y"] / 1000.0  # kN
        if t.topic == "/imu":
            t.fields["linear_acceleration.y"] = t.fields["linear_acceleration.y"] / 9.80665
    path = tmp_path / "odd.mcap"
    write_message_log(path, "mcap-ros2", topics)
    ch = json.loads(json.dumps(MESSAGE_MAP["channels"]))
    ch["steer"]["unit"] = "deg"
    ch["u"]["unit"] = "km/h"
    ch["yaw_rate"]["sign"] = -1
    ch["fy_front"]["unit"] = ch["fy_rear"]["unit"] = "kN"
    ch["ay"]["unit"] = "g"
    got = read_log(str(path), channel_map=parse_channel_map(ch, MESSAGE_MAP["align"], "m")).signals
    assert got.provenance["clocks"]["u"] == "header" and got.provenance["clocks"]["steer"] == "log"
    r_ref, r_got = analyse(ref, v), analyse(got, v)
    np.testing.assert_allclose(r_got.eps_n, r_ref.eps_n, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(r_got.eps_d, r_ref.eps_d, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(got.get("ay"), ref.get("ay"), rtol=1e-12)
    assert nan_equal(r_got.q_s, r_ref.q_s)
    # the log clock of the twist is 7 ms late: using it shifts u, v, r by 7 ms
    ch["u"]["time"] = ch["v"]["time"] = ch["yaw_rate"]["time"] = "log"
    late = read_log(str(path), channel_map=parse_channel_map(ch, {"base": "u"}, "m")).signals
    # (stamps stay integer nanoseconds: the shift is exact)
    assert (
        late.provenance["align"]["span_ns"][0] - got.provenance["align"]["span_ns"][0] == 7_000_000
    )


def test_message_log_errors_through_cli(tmp_path: Path) -> None:
    v, s, _ = _reference("under", "step", duration=1.0)
    good = tmp_path / "good.mcap"
    write_message_sample(s, v, good, "mcap-ros2")
    out = tmp_path / "out"

    def err(path: Path | str, *extra: str) -> str:
        res = invoke("analyse", str(path), "--out", str(out), *extra)
        assert res.exit_code == 2, res.output
        assert "Traceback" not in res.output and res.stderr.count("\n") == 1
        assert not out.exists() or not any(out.iterdir())
        return res.stderr

    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"\x89MCAP0\r\n" + bytes(range(200)))
    assert "garbage.mcap" in err(garbage)
    notlog = tmp_path / "notes.bag"
    notlog.write_text("hello")
    assert "notes.bag" in err(notlog)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    assert "empty.mcap" in err(empty)
    m = tmp_path / "map.toml"
    m.write_text('[channels.u]\ntopic = "/nope"\nfield = "x"\n')
    msg = err(good, "--map", str(m))
    assert "/nope" in msg and "/vehicle/twist" in msg  # lists what the log has
    m.write_text('[channels.u]\ntopic = "/vehicle/twist"\nfield = "twist.linear.q"\n')
    msg = err(good, "--map", str(m))
    assert "twist.linear.q" in msg and "twist.linear.x" in msg
    folder = tmp_path / "folder"
    folder.mkdir()
    assert "not a ROS 2 bag" in err(folder)


def test_truncated_mcap_is_analysed_with_a_warning(tmp_path: Path) -> None:
    v, s, _ = _reference("under", "step")
    good = tmp_path / "t.mcap"
    write_message_log(good, "mcap-ros2", message_topics(s), chunk_size=4096,
                      metadata={"yawq": {"vehicle": json.dumps(v.to_dict()), "channels": json.dumps(MESSAGE_MAP)}})  # fmt: skip
    data = good.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    car = tmp_path / "car.toml"
    car.write_text(vehicle_toml(v))
    m = tmp_path / "map.toml"
    from yawq.samples import map_toml

    m.write_text(map_toml(MESSAGE_MAP))  # the embedded map was in the lost summary section
    res = invoke(
        "analyse",
        str(cut),
        "--vehicle",
        str(car),
        "--map",
        str(m),
        "--out",
        str(tmp_path / "o"),
        "--json",
    )
    assert res.exit_code == 0, res.output
    summ = json.loads(res.stdout)
    assert any("truncated" in w for w in summ["warnings"])
    assert 0 < summ["duration_s"] < 3.0


def test_inspect_suggests_a_working_map(tmp_path: Path) -> None:
    v, s, _ = _reference("over", "step")
    path = tmp_path / "run.mcap"
    write_message_log(path, "mcap-ros2", message_topics(s))
    res = invoke("inspect", str(path), "--json")
    assert res.exit_code == 0, res.output
    info = json.loads(res.stdout)
    counts = {t["topic"]: t["count"] for t in info["topics"]}
    assert counts == {"/vehicle/twist": 301, "/vehicle/steering_angle": 151, "/axle/front/wrench": 601,
                      "/axle/rear/wrench": 601, "/imu": 301}  # fmt: skip
    rates = {t["topic"]: round(t["rate_hz"]) for t in info["topics"]}
    assert rates["/vehicle/steering_angle"] == 50 and rates["/axle/front/wrench"] == 200
    sug = info["suggested_map"]["channels"]
    assert sug["fy_front"] == {"topic": "/axle/front/wrench", "field": "wrench.force.y"}
    assert sug["steer"] == {"topic": "/vehicle/steering_angle", "field": "data"}
    assert sug["yaw_rate"] == {
        "topic": "/vehicle/twist",
        "field": "twist.angular.z",
    }  # twist outranks imu
    text = invoke("inspect", str(path)).stdout
    toml = text[text.index("[channels]") :]
    m = tmp_path / "map.toml"
    m.write_text(toml)
    car = tmp_path / "car.toml"
    car.write_text(vehicle_toml(v))
    res = invoke(
        "analyse", str(path), "--vehicle", str(car), "--map", str(m), "--json", "--no-write"
    )
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["totals_s"]["over"] > 2.9


def test_inspect_table_columns(tmp_path: Path) -> None:
    _, s = sim("under", rate=100.0)
    log = tmp_path / "log.csv"
    write_log(s, log)
    info = json.loads(invoke("inspect", str(log), "--json").stdout)
    assert info["rows"] == 301 and info["rate_hz"] == pytest.approx(100.0)
    assert info["suggested_map"]["channels"]["yaw_rate"] == {"field": "yaw_rate"}


def test_unmapped_message_log_is_a_clear_error(tmp_path: Path) -> None:
    _v, s, _ = _reference("under", "step", duration=1.0)
    path = tmp_path / "bare.mcap"
    write_message_log(path, "mcap-ros2", message_topics(s))
    res = invoke("analyse", str(path), "--out", str(tmp_path / "o"))
    assert res.exit_code == 2 and "needs a channel map" in res.stderr
