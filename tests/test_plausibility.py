"""Whole-log plausibility (``yawq.plausibility``): each single mapping mistake gives one
warning naming the channel and the fix; a correct map stays quiet, clean or noisy, fast
or slow; the checks never change the data and survive any input.

The logs are simulated here: 60 s random drives (``yawq.testing.random_drive``) with the
test car's sensor noise (``SensorNoise``), plus a yaw acceleration, axle forces and a
longitudinal acceleration made from the drive's truth."""

from __future__ import annotations

import importlib.util
import math
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from yawq import plausibility
from yawq.arrays import F64
from yawq.outputs.logs import write_log
from yawq.pipeline import Options, analyse
from yawq.samples import table1_vehicle
from yawq.signals import Signals
from yawq.testing import SensorNoise, random_drive
from yawq.vehicle import Vehicle

from .conftest import ROOT, invoke, vehicle_toml

UNDER = table1_vehicle("under")
SMALL = Vehicle(mass=1000.0, yaw_inertia=1300.0, a=1.0, b=1.5, cf=50000.0, cr=55000.0)
DEG = math.pi / 180.0
G = 9.80665


def drive(
    vehicle: Vehicle = UNDER,
    *,
    noise: SensorNoise | None = None,
    seed: int = 3,
    extra: bool = True,
    duration: float = 45.0,
    **kw: object,
) -> Signals:
    """A logged random drive; ``extra``: also yaw_acc, fy_front, fy_rear and ax."""
    d = random_drive(vehicle, duration=duration, noise=noise, seed=seed, **kw)  # type: ignore[arg-type]
    ch = dict(d.logged.channels)
    if extra:
        rng = np.random.default_rng(seed + 99)
        t, tr = d.truth.time, d.truth.channels
        k = 0.0 if noise == SensorNoise.none() else 1.0
        ch["yaw_acc"] = tr["yaw_acc"] + k * 0.05 * rng.standard_normal(t.size)
        for f in ("fy_front", "fy_rear"):
            ch[f] = tr[f] + k * 0.02 * np.max(np.abs(tr[f])) * rng.standard_normal(t.size)
        ch["ax"] = np.gradient(tr["u"], t) - tr["v"] * tr["yaw_rate"]
        ch["ax"] += k * (0.3 * rng.standard_normal(t.size) + 0.05)
    return replace(d.logged, channels=ch)


def edited(sig: Signals, **fns: Callable[[dict[str, F64]], F64]) -> Signals:
    """A copy with channels replaced (``None``-free) and the helper channel ax dropped."""
    ch = dict(sig.channels)
    for name, fn in fns.items():
        ch[name] = fn(sig.channels)
    ch.pop("ax", None)
    return replace(sig, channels=ch)


def check(sig: Signals, vehicle: Vehicle | None = UNDER) -> list[str]:
    before = {k: x.copy() for k, x in sig.channels.items()}
    out = plausibility.check(sig, vehicle)
    for k, x in sig.channels.items():  # the checks never change the data
        np.testing.assert_array_equal(x, before[k])
    return out


@pytest.fixture(scope="module")
def noisy() -> Signals:
    return drive(noise=SensorNoise())


@pytest.fixture(scope="module")
def imu_only() -> Signals:
    return drive(SMALL, noise=SensorNoise(), seed=5, extra=False, steer="corners")


@pytest.fixture(scope="module")
def clean() -> Signals:
    return drive(noise=SensorNoise.none())


def flip(name: str) -> Callable[[dict[str, F64]], F64]:
    return lambda ch: -ch[name]


def times(name: str, k: float) -> Callable[[dict[str, F64]], F64]:
    return lambda ch: k * ch[name]


#: mistake → (channel edits, how the warning must begin, a fix it must give)
MISTAKES: dict[str, tuple[dict[str, Callable[[dict[str, F64]], F64]], str, str]] = {
    "steer flipped": ({"steer": flip("steer")}, "steer flipped",
                      "set sign = -1 in [channels.steer]"),
    "v flipped": ({"v": flip("v")}, "v flipped", "set sign = -1 in [channels.v]"),
    "yaw_rate flipped": ({"yaw_rate": flip("yaw_rate")}, "yaw_rate flipped",
                         "set sign = -1 in [channels.yaw_rate]"),
    "ay flipped": ({"ay": flip("ay")}, "ay flipped", "set sign = -1 in [channels.ay]"),
    "yaw_acc flipped": ({"yaw_acc": flip("yaw_acc")}, "yaw_acc flipped",
                        "set sign = -1 in [channels.yaw_acc]"),
    "fy_front flipped": ({"fy_front": flip("fy_front")}, "fy_front flipped",
                         "set sign = -1 in [channels.fy_front]"),
    "fy_rear flipped": ({"fy_rear": flip("fy_rear")}, "fy_rear flipped",
                        "set sign = -1 in [channels.fy_rear]"),
    "yaw rate in deg/s read as rad/s": ({"yaw_rate": times("yaw_rate", 1 / DEG)},
                                        "yaw_rate logged in deg/s but read as rad/s",
                                        'set unit = "deg/s" in [channels.yaw_rate]'),
    "yaw acceleration in deg/s² read as rad/s²": (
        {"yaw_acc": times("yaw_acc", 1 / DEG)}, "yaw_acc logged in deg/s² but read as rad/s²",
        'set unit = "deg/s^2" in [channels.yaw_acc]'),
    "a_y in g read as m/s²": ({"ay": times("ay", 1 / G)}, "ay logged in g but read as m/s²",
                              'set unit = "g" in [channels.ay]'),
    "steer in degrees read as radians": ({"steer": times("steer", 1 / DEG)}, "steer is ",
                                         'degrees read as radians? (set unit = "deg" in '
                                         "[channels.steer])"),
    "steering-wheel angle, ratio 15": ({"steer": times("steer", 15.0)}, "steer is 15×",
                                       "a steering-wheel angle, not the road-wheel angle? "
                                       "(steering ratio ≈ 15: map it as steering_wheel with "
                                       "steering_ratio = 15 in [vehicle]"),
    "a_x taken as a_y": ({"ay": lambda ch: ch["ax"]}, "ay is the longitudinal acceleration",
                         "map the accelerometer's lateral (y) axis as ay in [channels.ay]"),
    "speed in km/h read as m/s": ({"u": times("u", 3.6)}, "u logged in km/h but read as m/s",
                                  'set unit = "km/h" in [channels.u]'),
    "front force in kN read as N": ({"fy_front": times("fy_front", 1e-3)},
                                    "fy_front logged in kN but read as N",
                                    'set unit = "kN" in [channels.fy_front]'),
    "IMU upside down": ({"ay": flip("ay"), "yaw_rate": flip("yaw_rate"),
                         "yaw_acc": flip("yaw_acc")},
                        "ay and yaw_rate and yaw_acc flipped together",
                        "set sign = -1 in [channels.ay] and [channels.yaw_rate] and "
                        "[channels.yaw_acc]"),
}  # fmt: skip


@pytest.mark.parametrize("mistake", list(MISTAKES))
def test_each_mistake_gives_one_warning_naming_channel_and_fix(
    mistake: str, noisy: Signals
) -> None:
    edits, begins, fix = MISTAKES[mistake]
    (w,) = check(edited(noisy, **edits))
    assert w.startswith(f"plausibility: {begins}"), w
    assert fix in w, w


@pytest.mark.parametrize("mistake", ["steer flipped", "v flipped", "yaw_rate flipped",
                                     "ay flipped", "yaw rate in deg/s read as rad/s",
                                     "a_y in g read as m/s²", "steer in degrees read as radians",
                                     "steering-wheel angle, ratio 15", "IMU upside down"])  # fmt: skip
def test_mistakes_on_a_log_with_only_imu_ins_and_steer(mistake: str, imu_only: Signals) -> None:
    """What random_drive logs (steer, u, v, yaw_rate, ay): no forces, no yaw_acc."""
    edits, begins, fix = MISTAKES[mistake]
    sig = imu_only
    edits = {k: f for k, f in edits.items() if k in sig.channels}
    (w,) = check(edited(sig, **edits), SMALL)
    assert w.startswith(f"plausibility: {begins.replace(' and yaw_acc', '')}"), w
    assert fix.replace(" and [channels.yaw_acc]", "") in w, w


@pytest.mark.parametrize(
    ("car", "steer", "seed"),
    [(UNDER, "bandlimited", 0), (UNDER, "corners", 1), (SMALL, "bandlimited", 2),
     (SMALL, "corners", 0), (table1_vehicle("over"), "bandlimited", 1)],
    ids=["under", "under-corners", "small", "small-corners", "over"],
)  # fmt: skip
def test_correct_noisy_maps_are_quiet(car: Vehicle, steer: str, seed: int) -> None:
    assert check(drive(car, noise=SensorNoise(), seed=seed, steer=steer), car) == []


def test_correct_clean_map_is_quiet_and_fits_the_kinematic_identities(clean: Signals) -> None:
    """On the exact model: a_y = U·r + V̇, yaw_acc = ṙ, δ = l·r/U + K·a_y in the steady
    state, m·a_y = F_yf + F_yr: every slope is 1 (to the filters' rounding)."""
    assert check(clean) == []
    fits, _ = plausibility.fits(edited(clean), UNDER)
    got = {f.key: f.value for f in fits if f.state == "value"}
    assert set(got) == {"ay_ur", "ay_vdot", "steer_r", "yaw_acc_rdot", "fy_front_ay",
                        "fy_rear_ay"}  # fmt: skip
    assert got["ay_ur"] == pytest.approx(1.0, abs=0.01)
    assert got["ay_vdot"] == pytest.approx(1.0, abs=0.02)
    assert got["yaw_acc_rdot"] == pytest.approx(1.0, abs=0.01)
    assert got["steer_r"] == pytest.approx(1.0, abs=0.05)  # transients: not quite steady
    assert got["fy_front_ay"] == pytest.approx(1.0, abs=0.05)


def test_without_a_vehicle_the_checks_still_work(noisy: Signals) -> None:
    """``yawq inspect`` has no vehicle: a 2.7 m wheelbase, and only the forces' signs."""
    assert check(noisy, None) == []
    (w,) = check(edited(noisy, fy_rear=flip("fy_rear")), None)
    assert w.startswith("plausibility: fy_rear flipped")
    assert check(edited(noisy, fy_rear=times("fy_rear", 1e-3)), None) == []  # scale unknown
    (w,) = check(edited(noisy, steer=times("steer", 1 / DEG)), None)
    assert 'set unit = "deg" in [channels.steer]' in w


def test_low_speed_log_is_quiet_and_still_catches_a_flip() -> None:
    slow = drive(SMALL, noise=SensorNoise(), speed_range=(2.0, 5.0), ay_max=1.5, seed=4)
    assert check(slow, SMALL) == []
    (w,) = check(edited(slow, steer=flip("steer")), SMALL)
    assert w.startswith("plausibility: steer flipped")


def test_creeping_and_straight_logs_say_nothing() -> None:
    """Below walking pace nothing is judged, and a note says so; on a straight with
    |a_y| ≤ 0.1 m/s² the correct map is quiet, and the low-excitation fit still tells a
    flipped steer (from an IMU upside down, which v or ṙ would tell apart with more
    cornering)."""
    creep = drive(SMALL, noise=SensorNoise(), speed_range=(0.5, 1.5), ay_max=0.3, seed=1)
    assert check(creep, SMALL) == []
    (note,) = plausibility.review(creep, SMALL).notes
    assert note.startswith("plausibility: not checked: above 2 m/s for 0.0 s of 45.0 s")
    straight = drive(UNDER, noise=SensorNoise(), speed_range=(25.0, 30.0), ay_max=0.1, seed=2)
    assert check(straight) == []
    (w,) = check(edited(straight, steer=flip("steer")))
    assert w.startswith("plausibility: steer flipped (opposite sign to the yaw rate) or ay and "
                        "yaw_rate and yaw_acc flipped together"), w  # fmt: skip
    assert "set sign = -1 in [channels.steer]; or set sign = -1 in [channels.ay]" in w


def test_an_sae_log_is_consistent(noisy: Signals) -> None:
    """Every lateral channel flipped together is a convention, not a mistake."""
    lateral = ("steer", "v", "yaw_rate", "ay", "yaw_acc", "fy_front", "fy_rear")
    assert check(edited(noisy, **{c: flip(c) for c in lateral})) == []


def test_yaw_rate_or_ay_when_nothing_tells_which(noisy: Signals) -> None:
    """Only u, r and a_y logged: a flip of either explains a_y = −U·r."""
    sig = replace(noisy, channels={c: noisy.channels[c] for c in ("u", "yaw_rate", "ay")})
    (w,) = check(edited(sig, ay=flip("ay")))
    assert w.startswith("plausibility: yaw_rate flipped or ay flipped (opposite sign to u·r)? "
                        "(a_y ≈ −0.9"), w  # fmt: skip
    assert "nothing else logged tells which (a steer or a lateral velocity would)" in w
    assert w.endswith("set sign = -1 in [channels.yaw_rate]; or set sign = -1 in [channels.ay]")


def test_two_mistakes_are_reported_relation_by_relation(noisy: Signals) -> None:
    w = check(edited(noisy, steer=flip("steer"), yaw_acc=times("yaw_acc", 1 / DEG)))
    assert len(w) == 2, w
    assert any("steer ≈ −" in x for x in w) and any("yaw_acc ≈ 57" in x for x in w)


def test_magnitude_alone_when_the_car_does_not_move() -> None:
    """A steering-wheel angle logged while parking: no Ackermann fit, the size tells."""
    n = 2000
    t = np.arange(n) / 100.0
    ch = {"steer": 3.0 * np.sin(t), "u": np.full(n, 0.5), "yaw_rate": 0.05 * np.sin(t)}
    (w,) = check(Signals(time=t, channels=ch, source="parking"))
    assert w.startswith("plausibility: steer reaches 3.00 rad (99th percentile)")
    ch["steer"] = 0.5 * np.sin(t)  # a road-wheel angle at full lock: fine
    assert check(Signals(time=t, channels=ch, source="parking")) == []


def test_derived_channels_name_what_the_map_maps(noisy: Signals) -> None:
    """A steer made from a steering-wheel angle: the fix is on the steering wheel."""
    car = replace(UNDER, steering_ratio=15.0)
    ch = dict(edited(noisy).channels)
    ch["steering_wheel"] = -15.0 * ch.pop("steer")
    res = analyse(replace(noisy, channels=ch), car, Options(classic=False))
    (w,) = [x for x in res.warnings if x.startswith("plausibility:")]
    assert w.startswith("plausibility: steer (steering-wheel angle / ratio 15) flipped")
    assert "set sign = -1 in [channels.steering_wheel]" in w


def test_a_road_wheel_angle_mapped_as_steering_wheel_is_named(noisy: Signals) -> None:
    """A road-wheel angle (an Ackermann command's steering_angle) mapped as the
    steering wheel: the steer the checks see is 1/ratio of the Ackermann angle, and the
    fix is to map it as steer, not a ratio of ≈ 1."""
    car = replace(UNDER, steering_ratio=15.0)
    ch = dict(edited(noisy).channels)
    ch["steering_wheel"] = ch.pop("steer")
    res = analyse(replace(noisy, channels=ch), car, Options(classic=False))
    (w,) = [x for x in res.warnings if x.startswith("plausibility:")]
    assert w.startswith(
        "plausibility: steer (steering-wheel angle / ratio 15) is 1/15 of the Ackermann angle"
    ), w
    assert w.endswith(
        "a road-wheel angle mapped as steering_wheel? (without the ratio 15 it is ≈ 1× the "
        "Ackermann angle: map it as steer in [channels], not steering_wheel)"
    ), w


def test_hostile_inputs_do_not_break_the_checks(noisy: Signals) -> None:
    t = noisy.time
    holes = edited(noisy, yaw_rate=lambda ch: np.where((t > 20) & (t < 25), np.nan, ch["yaw_rate"]))
    assert check(holes) == []
    irregular = replace(edited(noisy), time=t + 0.003 * np.sin(t * 7.0))
    assert check(irregular) == []
    gap = np.ones(t.size, dtype=bool)
    gap[2000:2600] = False  # a 6 s logger pause
    assert check(edited(noisy).take(np.flatnonzero(gap))) == []
    for n in (0, 1, 2, 7, 30):
        short = edited(noisy).take(np.arange(n))
        assert check(short) == []
    const = Signals(time=t[:201], channels={c: np.full(201, x) for c, x in
                    {"steer": 0.02, "u": 10.0, "v": 0.0, "yaw_rate": 0.15, "ay": 1.5}.items()},
                    source="c")  # fmt: skip
    assert check(const) == []
    bad = edited(
        noisy, ay=lambda ch: np.full(t.size, np.inf), steer=lambda ch: ch["steer"] * np.nan
    )
    assert isinstance(check(bad), list)
    assert check(replace(noisy, channels={"steer": noisy.channels["steer"]})) == []


def test_analyse_runs_the_checks_and_no_plausibility_turns_them_off(
    noisy: Signals, tmp_path: Path
) -> None:
    log = tmp_path / "run.parquet"
    write_log(edited(noisy, v=flip("v")), log)
    car = tmp_path / "car.toml"
    car.write_text(vehicle_toml(UNDER))
    base = ["analyse", str(log), "--vehicle", str(car), "--json", "--no-write", "--no-classic"]
    res = invoke(*base)
    assert res.exit_code == 0, res.output
    assert "plausibility: v flipped" in res.stdout and "set sign = -1 in [channels.v]" in res.stdout
    res = invoke(*base, "--no-plausibility")
    assert res.exit_code == 0 and "plausibility:" not in res.stdout


def test_the_corpus_script_runs(capsys: pytest.CaptureFixture[str]) -> None:
    path = ROOT / "benchmarks" / "plausibility_corpus.py"
    spec = importlib.util.spec_from_file_location("plausibility_corpus", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    assert mod.main(["--duration", "40", "--kinds", "T1 under, noisy"]) == 0
    out = capsys.readouterr().out
    assert "| correct map" in out and "0 cell(s) not ok" in out


def test_an_estimated_lateral_velocity_is_not_checked(noisy: Signals) -> None:
    """V from yawq.lateral is made from a_y, U and r: a fit against them proves nothing
    (with a_y flipped, a_y = U·r + V̇ would hold for the V made from it)."""
    sig = replace(edited(noisy, ay=flip("ay")), provenance={"v_source": "estimated"})
    fits, _ = plausibility.fits(sig, UNDER)
    assert "ay_vdot" not in {f.key for f in fits}
    (w,) = check(sig)
    assert w.startswith("plausibility: ay flipped")
