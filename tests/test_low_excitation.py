"""Plausibility where the log corners little (a highway, a straight), dead and set-point
channels, and the notes of the checks that cannot run (``yawq.plausibility.review``).

Each check is held to its real-log case (``tests/real_logs/``: the corpus's mistaken map,
through ``yawq analyse`` in process) and to a simulated variant (``yawq.testing.random_drive``
with the test car's sensor noise): the warning names the channel and the fix, and the fix
followed is quiet.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from yawq import plausibility
from yawq.pipeline import Options, analyse
from yawq.samples import table1_vehicle
from yawq.signals import Signals
from yawq.testing import SensorNoise, random_drive

from .real_log_support import harness

UNDER = table1_vehicle("under")
OPT = Options(classic=False)
DEG = math.pi / 180.0


H = harness()
LOGS = {x["name"]: x for x in H.load_manifest()}


def mistake(log: str, mid: str) -> dict[str, Any]:
    return next(m for m in LOGS[log]["mistake"] if m["id"] == mid)


@cache
def corpus(log: str, mid: str | None = None) -> list[str]:
    """The plausibility warnings of a corpus log with its correct map or a mistake."""
    r = H.run(LOGS[log], None if mid is None else mistake(log, mid))
    assert r.exit_code == 0, r.error
    return [w for w in r.warnings if w.startswith("plausibility:")]


def plaus(sig: Signals, car: Any = UNDER) -> list[str]:
    return [w for w in analyse(sig, car, OPT).warnings if w.startswith("plausibility:")]


def with_channels(sig: Signals, drop: tuple[str, ...] = (), **channels: np.ndarray) -> Signals:
    ch = {k: v for k, v in sig.channels.items() if k not in drop}
    ch.update(channels)
    return replace(sig, channels=ch)


@pytest.fixture(scope="module")
def highway() -> Signals:
    """60 s of lane keeping: |a_y| ≤ 0.6 m/s² at 18-30 m/s, v not logged."""
    d = random_drive(UNDER, seed=7, duration=60.0, noise=SensorNoise(), speed_range=(18.0, 30.0),
                     ay_max=0.6)  # fmt: skip
    return with_channels(d.logged, drop=("v",))


def test_the_highway_drive_is_below_the_old_floors_and_quiet(highway: Signals) -> None:
    """The simulated variant corners as little as the RAV4 log: the fits of whole-log
    plausibility skipped it; the low-excitation fits judge it, and the correct map is
    quiet."""
    assert plaus(highway) == []
    fits, _ = plausibility.fits(highway, UNDER)
    steer = next(f for f in fits if f.key == "steer_r")  # weak: the old fit skipped it
    assert steer.state == "value" and steer.weak is not None and steer.weak[0] > 10


# ---------------------------------------------------------------------------
# the steer's sign and scale at little cornering


def test_corpus_highway_steering_wheel_as_steer_names_the_vehicles_ratio() -> None:
    (w,) = corpus("comma2k19_rav4_highway", "steering_wheel_as_steer")
    assert w.startswith("plausibility: steer is 19× the Ackermann angle"), w
    assert w.endswith("map it as steering_wheel in [channels] (the field as it is; "
                      "steering_ratio = 16.88 in [vehicle] then applies))")  # fmt: skip
    assert "set unit" not in w
    # the fix followed (steering_wheel mapped, as the correct map does): no steer warning
    assert not any("steer" in x.split(":")[1] for x in corpus("comma2k19_rav4_highway"))


def test_corpus_highway_steering_wheel_degrees_read_as_radians() -> None:
    (w,) = corpus("comma2k19_rav4_highway", "steering_wheel_deg_as_rad")
    assert w.startswith("plausibility: steer (steering-wheel angle / ratio 16.88) is 65×"), w
    assert w.endswith('set unit = "deg" in [channels.steering_wheel], now "rad")')


def test_corpus_straight_steering_wheel_as_steer() -> None:
    (w,) = corpus("stanford_straight", "steer_is_steering_wheel")
    assert w.startswith("plausibility: steer is 26× the Ackermann angle"), w
    assert "steering_wheel" in w and 'set unit = "deg" in [channels.steer]' in w
    assert corpus("stanford_straight") == []


@pytest.mark.parametrize("ratio", [16.0, 57.3], ids=["steering-wheel", "degrees"])
def test_simulated_highway_steer_scale(highway: Signals, ratio: float) -> None:
    wrong = with_channels(highway, steer=highway.get("steer") * ratio)
    (w,) = plaus(wrong)
    k = float(w.split(" is ")[1].split("×")[0])
    assert k == pytest.approx(ratio, rel=0.25), w
    fix = "map it as steering_wheel" if ratio < 24 else 'set unit = "deg" in [channels.steer]'
    assert fix in w, w
    if ratio < 24:  # the fix followed: a steering-wheel angle through the ratio
        car = replace(UNDER, steering_ratio=ratio)
        sw = with_channels(highway, drop=("steer",), steering_wheel=wrong.get("steer"))
        assert plaus(sw, car) == []


def test_a_unit_already_set_is_not_suggested_again(highway: Signals) -> None:
    """A steer mapped with unit = "deg" that still reads 40× the Ackermann angle is a
    steering-wheel angle, not degrees read as radians."""
    wrong = with_channels(highway, steer=highway.get("steer") * 40.0)
    prov = {"map": {"channels": {"steer": {"field": "SWA", "unit": "deg"}}}}
    (w,) = plaus(replace(wrong, provenance={**wrong.provenance, **prov}))
    assert "set unit" not in w and "a steering-wheel angle, not the road-wheel angle" in w, w


def test_corpus_highway_imu_frame_names_both_causes() -> None:
    """The forward-right-down IMU read as ISO flips a_y and r together: a_y ≈ u·r holds,
    the steer opposes l·r/u. A flipped steer explains it as well (no v is logged), so
    both are named with their fixes, and either gives the same verdict."""
    (w,) = corpus("comma2k19_rav4_highway", "imu_frame_not_flipped")
    assert w.startswith("plausibility: steer (steering-wheel angle / ratio 16.88) flipped "
                        "(opposite sign to the yaw rate) or ay and yaw_rate flipped together"), w  # fmt: skip
    assert w.endswith("set sign = -1 in [channels.steering_wheel]; or set sign = -1 in "
                      "[channels.ay] and [channels.yaw_rate]")  # fmt: skip
    assert "either fix gives the same verdict" in w


@pytest.mark.parametrize(
    ("log", "steer"),
    [("f1tenth_ds1", {"steer": {"file": "commandData.csv", "field": "delta", "sign": -1}}),
     ("aim_sfj_fuji", {"steering_wheel": {"field": "steering", "unit": "deg"}})],
    ids=["1:10 car", "race car"],
)  # fmt: skip
def test_corpus_flipped_steer_with_and_without_a_vehicle(log: str, steer: dict[str, Any]) -> None:
    """A flipped steer on the 1:10 car and the race car, through yawq analyse; and
    without a vehicle file (inspect's 2.7 m wheelbase, 8× the 1:10 car's)."""
    r = H.run(LOGS[log], {"id": "steer_flipped", "channels": steer, "warn_channels": ["steer"]})
    (w,) = [x for x in r.warnings if x.startswith("plausibility:")]
    assert "flipped (opposite sign to the yaw rate)" in w
    assert f"set sign = -1 in [channels.{next(iter(steer))}]" in w
    res = H.run(LOGS[log])  # the fix followed: the correct map
    assert [x for x in res.warnings if x.startswith("plausibility:")] == []


def test_simulated_highway_flipped_steer(highway: Signals) -> None:
    (w,) = plaus(with_channels(highway, steer=-highway.get("steer")))
    assert w.startswith("plausibility: steer flipped (opposite sign to the yaw rate) or ay"), w
    assert "set sign = -1 in [channels.steer]" in w


# ---------------------------------------------------------------------------
# the IMU axes and the speed's unit at little cornering


def test_corpus_highway_and_straight_longitudinal_axis_as_ay() -> None:
    for log in ("comma2k19_rav4_highway", "stanford_straight", "aim_sfj_fuji"):
        (w,) = corpus(log, "ay_is_ax")
        assert w.startswith("plausibility: ay is the longitudinal acceleration, not the "
                            "lateral one (it follows u̇"), (log, w)  # fmt: skip
        assert w.endswith("map the accelerometer's lateral (y) axis as ay in [channels.ay]")


def test_simulated_longitudinal_axis_as_ay_while_braking_into_corners() -> None:
    """Braking into each corner makes a_x and a_y correlate in time (the race car's
    -0.56): the partial slopes against u·r and u̇ still tell the axis."""
    d = random_drive(UNDER, seed=11, duration=60.0, noise=SensorNoise(), speed_range=(10.0, 30.0),
                     steer="corners")  # fmt: skip
    t, tr = d.truth.time, d.truth.channels
    ax = np.gradient(tr["u"], t) - tr["v"] * tr["yaw_rate"]
    ax += 0.3 * np.random.default_rng(3).standard_normal(t.size)
    log = with_channels(d.logged, drop=("v",))
    assert plaus(log) == []
    (w,) = plaus(with_channels(log, ay=ax))
    assert w.startswith("plausibility: ay is the longitudinal acceleration"), w
    assert "map the accelerometer's lateral (y) axis as ay in [channels.ay]" in w


def test_corpus_highway_speed_in_kmh() -> None:
    (w,) = corpus("comma2k19_rav4_highway", "u_kmh_as_ms")
    assert w.startswith("plausibility: u logged in km/h but read as m/s?"), w
    assert w.endswith('set unit = "km/h" in [channels.u]')


def test_simulated_highway_speed_in_kmh(highway: Signals) -> None:
    (w,) = plaus(with_channels(highway, u=highway.get("u") * 3.6))
    assert w.startswith("plausibility: u logged in km/h but read as m/s?"), w


# ---------------------------------------------------------------------------
# dead and set-point channels, a lateral velocity that stays zero


@pytest.mark.parametrize("log", ["f1tenth_ds1", "f1tenth_ds2"])
def test_corpus_all_zero_v(log: str) -> None:
    (w,) = corpus(log, "v_all_zero")
    assert w.startswith("plausibility: v is 0 throughout"), w
    assert "while |a_y| > 2 m/s² for" in w
    assert w.endswith("remove v from [channels] (yawq then estimates it from a_y, u and r), "
                      "or map the measured lateral velocity")  # fmt: skip
    assert corpus(log) == []  # the fix followed: v not mapped, estimated


def test_simulated_zero_and_near_zero_v() -> None:
    d = random_drive(UNDER, seed=5, duration=45.0, noise=SensorNoise(), steer="corners")
    n = len(d.logged)
    (w,) = plaus(with_channels(d.logged, v=np.zeros(n)))
    assert w.startswith("plausibility: v is 0 throughout"), w
    still = 0.002 * np.random.default_rng(1).standard_normal(n)  # noise about zero
    (w,) = plaus(with_channels(d.logged, v=still))
    assert w.startswith("plausibility: v stays within ±"), w
    assert "remove v from [channels]" in w
    assert plaus(with_channels(d.logged, drop=("v",))) == []  # the fix followed
    assert plaus(d.logged) == []


def test_a_steady_turn_and_a_step_steer_hold_their_channels_legitimately() -> None:
    """Constant channels are fine when the car does nothing else: a steady turn (every
    channel constant) and a step steer (the steer constant, the yaw rate one way)."""
    n, t = 3001, np.arange(3001) / 100.0
    steady = {"steer": np.full(n, 0.02), "u": np.full(n, 10.0), "v": np.zeros(n),
              "yaw_rate": np.full(n, 0.15), "ay": np.full(n, 1.5)}  # fmt: skip
    assert plausibility.channel_faults(Signals(time=t, channels=steady, source="s")) == []
    step = dict(steady, yaw_rate=0.15 * (1 - np.exp(-t)), ay=1.5 * (1 - np.exp(-t)))
    assert plausibility.channel_faults(Signals(time=t, channels=step, source="s")) == []


def test_a_dead_steer_while_the_car_turns_both_ways() -> None:
    d = random_drive(UNDER, seed=5, duration=45.0, noise=SensorNoise(), steer="corners")
    (w,) = plaus(with_channels(d.logged, steer=np.zeros(len(d.logged))))
    assert w.startswith("plausibility: steer is 0 throughout"), w
    assert "while" in w and "map the field that holds the measured steer in [channels.steer]" in w


@pytest.mark.parametrize("log", ["f1tenth_ds1", "f1tenth_ds2"])
def test_corpus_commanded_speed(log: str) -> None:
    (w,) = corpus(log, "u_commanded")
    assert w.startswith("plausibility: u holds its value in steps"), w
    assert w.endswith("a commanded or set-point speed, not the measured one? map the measured "
                      "speed (wheel speeds, GNSS, odometry) in [channels.u]")  # fmt: skip
    assert corpus(log) == []  # the fix followed: the particle filter's vx


def test_simulated_commanded_speed_and_a_quantised_sensor() -> None:
    """A commanded speed: the true speed rounded to 0.25 m/s and stepped at random
    instants (a planner's output), with no noise; a measured speed quantised to 0.01 m/s
    holds only where it changes by less than a step a sample, and is not warned."""
    d = random_drive(UNDER, seed=9, duration=45.0, noise=SensorNoise(), speed_range=(8.0, 20.0))
    u = d.truth.get("u")
    rng = np.random.default_rng(4)
    knots = np.flatnonzero(rng.random(u.size) < 0.15)
    idx = np.maximum(np.searchsorted(knots, np.arange(u.size), side="right") - 1, 0)
    command = np.round(u[knots][idx] / 0.25) * 0.25
    (w,) = plaus(with_channels(d.logged, u=command))
    assert w.startswith("plausibility: u holds its value in steps"), w
    assert "map the measured speed" in w and "[channels.u]" in w
    quantised = np.round(d.logged.get("u") / 0.01) * 0.01
    assert plaus(with_channels(d.logged, u=quantised)) == []


# ---------------------------------------------------------------------------
# notes: the checks that could not run


def test_notes_say_which_check_could_not_run_and_why() -> None:
    """A straight at |a_y| ≤ 0.05 m/s²: a_y ≈ u·r cannot be checked (the steer still
    can, its noise being smaller), one line saying so, in the notes and not among the
    warnings."""
    d = random_drive(UNDER, seed=2, duration=40.0, noise=SensorNoise(), speed_range=(25.0, 30.0),
                     ay_max=0.05)  # fmt: skip
    out = plausibility.review(d.logged, UNDER)
    assert out.warnings == []
    (ay,) = [n for n in out.notes if "against a_y ≈ u·r" in n]
    assert ay.startswith("plausibility: could not check the signs and units of ay, yaw_rate "
                         "and u against a_y ≈ u·r: a_y follows u·r too loosely"), ay  # fmt: skip
    assert "needs ±0.30; |a_y| > 1 m/s² for 0.0 s of 40.0 s above 2 m/s)" in ay
    res = analyse(d.logged, UNDER, OPT)
    assert any("against a_y ≈ u·r" in n for n in res.notes)  # (on the low-passed inputs)
    assert not any(n in res.warnings for n in res.notes)


def test_notes_reach_the_summary_json_and_markdown() -> None:
    from yawq.report import markdown, summary

    d = random_drive(UNDER, seed=2, duration=40.0, noise=SensorNoise(), speed_range=(25.0, 30.0),
                     ay_max=0.05)  # fmt: skip
    res = analyse(d.logged, UNDER, OPT)
    js = summary(res)
    assert js["notes"] == res.notes and js["notes"]
    text = markdown(js)
    assert "\nNotes:\n" in text and f"- {res.notes[0]}" in text


def test_the_corpus_correct_maps_give_no_warning_of_a_mistake() -> None:
    """Every corpus log with its correct map: no warning of a mistake (the highway log's
    phone gyro keeps its calibration finding, a zero of -0.42 °/s)."""
    for log in LOGS:
        ws = corpus(log)
        assert all(w.startswith("plausibility: yaw_rate: bias ≈") for w in ws), (log, ws)


def test_messages_are_complete() -> None:
    """No fix is cut off (an empty alternative once left "... in [channels.yaw_rate] or ")."""
    for log, entry in LOGS.items():
        for m in entry["mistake"]:
            for w in corpus(log, m["id"]):
                assert not w.rstrip().endswith((" or", " or:", ":", ";", ",")), w
                assert w.count("(") == w.count(")"), w


def test_inspect_notes_constant_columns_and_does_not_propose_an_all_zero_one(
    tmp_path: Path,
) -> None:
    """An all-zero lateral velocity (a filter state never set) is not proposed as v; a
    constant steer (a step) is proposed, with a note; a constant unmapped column is noted."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    from yawq.inspect import inspect_log, render_text

    d = random_drive(UNDER, seed=5, duration=30.0, noise=SensorNoise(), steer="corners")
    n = len(d.logged)
    cols = {"t": d.logged.time, "vx": d.logged.get("u"), "vy": np.zeros(n),
            "yawRate": d.logged.get("yaw_rate"), "ayCG": d.logged.get("ay"),
            "delta": np.full(n, 0.02), "gear": np.full(n, 3.0)}  # fmt: skip
    path = tmp_path / "run.csv"
    pacsv.write_csv(pa.table(cols), path)
    info = inspect_log(str(path))
    chans = info["suggested_map"]["channels"]
    assert "v" not in chans and chans["steer"] == {"field": "delta"}
    notes = {c["column"]: c.get("note") for c in info["columns"]}
    assert notes["vy"] == "all zero: not proposed" and notes["gear"] == "constant 3"
    assert (
        "v: 'vy' is all zero throughout: not proposed (map a column that varies)" in info["notes"]
    )
    assert any(x.startswith("steer: 'delta' is constant 0.02 throughout (proposed") for x in
               info["notes"])  # fmt: skip
    text = render_text(info)
    assert "note: v: 'vy' is all zero throughout" in text
    assert 'v = { field = "vy" }' not in text


def test_a_message_naming_several_wrong_axes_is_complete() -> None:
    """Only u, r and a_y logged and a_y unrelated to u·r: the gyro's or the
    accelerometer's axis, both fixes written out (one was once left empty)."""
    d = random_drive(UNDER, seed=5, duration=45.0, noise=SensorNoise(), steer="corners")
    rng = np.random.default_rng(2)
    noise = np.convolve(rng.standard_normal(len(d.logged)), np.ones(200) / 20, "same")
    sig = Signals(time=d.logged.time, source="axes", channels={
        "u": d.logged.get("u"), "yaw_rate": d.logged.get("yaw_rate"), "ay": noise})  # fmt: skip
    (w,) = plausibility.check(sig, UNDER)
    assert w.startswith("plausibility: yaw_rate not the yaw axis (another gyro axis?) or ay is "
                        "not the lateral acceleration"), w  # fmt: skip
    assert "map the gyro's z axis in [channels.yaw_rate]; or map the accelerometer's" in w
    assert w.endswith("map the accelerometer's lateral (y) axis as ay in [channels.ay]"), w


def test_simulated_highway_yaw_rate_and_imu_flips(highway: Signals) -> None:
    """The other highway mistakes of the report: a yaw rate flipped alone, and the IMU
    frame left unflipped (a_y and r flipped together)."""
    r, ay = highway.get("yaw_rate"), highway.get("ay")
    (w,) = plaus(with_channels(highway, yaw_rate=-r))
    assert w.startswith("plausibility: yaw_rate flipped?"), w
    assert w.endswith("set sign = -1 in [channels.yaw_rate]")
    (w,) = plaus(with_channels(highway, yaw_rate=-r, ay=-ay))
    assert "ay and yaw_rate flipped together" in w, w
    assert w.endswith("or set sign = -1 in [channels.ay] and [channels.yaw_rate]")


def test_corpus_highway_yaw_rate_flipped() -> None:
    r = H.run(LOGS["comma2k19_rav4_highway"], {"id": "yaw_rate_flipped", "warn_channels": [
        "yaw_rate"], "channels": {"yaw_rate": {"field": "gyro_down"}}})  # fmt: skip
    (w,) = [x for x in r.warnings if x.startswith("plausibility:")]
    assert w.startswith("plausibility: yaw_rate flipped? (a_y ≈ −0.87·u·r; steer ≈ −1.14·l·r/u)")
    assert w.endswith("set sign = -1 in [channels.yaw_rate]")
