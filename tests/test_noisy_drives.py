"""Random test-car drives (``yawq.testing.random_drive``) and the verdict score
(``yawq.testing``): the measuring groundwork for verdicts on noisy logs.

The targets of noisy verdicts with default options are asserted on drives of
our own seeds (not the report script's), cars and steer inputs; the report
script ``benchmarks/noisy_verdicts.py`` prints the figures.
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from yawq.measures import NEUTRAL, OVER, UNDEFINED, UNDER
from yawq.pipeline import Options, analyse
from yawq.samples import table1_vehicle
from yawq.sim import Manoeuvre, simulate, simulate_varying_speed
from yawq.testing import (
    LOGGED,
    Drive,
    SensorNoise,
    count_segments,
    random_drive,
    score_results,
    score_states,
)
from yawq.vehicle import Vehicle

from .conftest import ROOT, SAMPLES

UNDER_CAR = table1_vehicle("under")
FAST = Options(classic=False, plausibility=False)


@pytest.fixture(scope="module")
def drive() -> Drive:
    return random_drive(UNDER_CAR, seed=7)


@pytest.mark.parametrize("steer", ["bandlimited", "corners"])
def test_deterministic_per_seed(steer: str) -> None:
    one = random_drive(UNDER_CAR, duration=30.0, steer=steer, seed=3)
    two = random_drive(UNDER_CAR, duration=30.0, steer=steer, seed=3)
    other = random_drive(UNDER_CAR, duration=30.0, steer=steer, seed=4)
    for a, b in ((one.truth, two.truth), (one.logged, two.logged)):
        assert a.channels.keys() == b.channels.keys()
        np.testing.assert_array_equal(a.time, b.time)
        for k in a.channels:
            np.testing.assert_array_equal(a.get(k), b.get(k))
    assert not np.array_equal(one.truth.get("steer"), other.truth.get("steer"))
    gen = random_drive(UNDER_CAR, duration=30.0, steer=steer, seed=np.random.default_rng(3))
    np.testing.assert_array_equal(gen.logged.get("ay"), one.logged.get("ay"))


def test_same_truth_whatever_the_noise(drive: Drive) -> None:
    clean = random_drive(UNDER_CAR, seed=7, noise=SensorNoise.none())
    for k in drive.truth.channels:
        np.testing.assert_array_equal(clean.truth.get(k), drive.truth.get(k))


def test_drive_shape_and_channels(drive: Drive) -> None:
    truth, logged = drive
    assert len(truth) == len(logged) == 12001
    np.testing.assert_allclose(np.diff(truth.time), 0.01, rtol=1e-9)
    assert set(logged.channels) == set(LOGGED) == {"steer", "u", "v", "yaw_rate", "ay"}
    assert {"fy_front", "fy_rear", "ay", "yaw_acc", "u", "v", "yaw_rate", "steer"} <= set(
        truth.channels
    )
    u = truth.get("u")
    assert u.min() >= 10.0 and u.max() <= 18.0 and np.ptp(u) > 2.0  # the speed varies
    assert np.max(np.abs(np.diff(u))) * 100.0 < 2.0  # slowly: |U̇| < 2 m/s²
    assert np.max(np.abs(truth.get("ay"))) == pytest.approx(4.0, rel=1e-12)
    # the truth is the bicycle model: a_y = (F_yf + F_yr)/m, I_zz·ṙ = a·F_yf − b·F_yr
    fyf, fyr = truth.get("fy_front"), truth.get("fy_rear")
    np.testing.assert_allclose(truth.get("ay"), (fyf + fyr) / UNDER_CAR.mass)
    r_dot = np.gradient(truth.get("yaw_rate"), truth.time)
    yaw_acc = truth.get("yaw_acc")
    assert np.max(np.abs(r_dot - yaw_acc)[1:-1]) < 1e-3 * np.max(np.abs(yaw_acc))


def test_varying_speed_model_at_constant_speed_is_simulate() -> None:
    man = Manoeuvre(speed=13.0, steer="sine", amplitude=0.02, duration=4.0, rate=200.0)
    ref = simulate(UNDER_CAR, man)
    got = simulate_varying_speed(UNDER_CAR, ref.time, np.full(len(ref), 13.0), ref.get("steer"))
    for k in ("v", "yaw_rate", "fy_front", "fy_rear", "ay", "yaw_acc"):
        x = ref.get(k)
        assert np.max(np.abs(got.get(k) - x)) <= 1e-12 * np.max(np.abs(x)), k


@pytest.mark.parametrize(("kind", "seed"), [("under", 1), ("over", 2), ("neutral", 3)])
@pytest.mark.parametrize("steer", ["bandlimited", "corners"])
def test_zero_noise_log_agrees_with_the_truth(kind: str, seed: int, steer: str) -> None:
    """Forces derived from a_y and a differentiated r give the truth's verdict."""
    car = table1_vehicle(kind)
    d = random_drive(car, seed=seed, steer=steer, noise=SensorNoise.none())
    truth, logged = analyse(d.truth, car, FAST), analyse(d.logged, car, FAST)
    assert truth.forces.method == "logged" and logged.forces.method == "accel"
    peak = np.max(np.abs(truth.forces.front))
    assert np.max(np.abs(logged.forces.front - truth.forces.front)) < 1e-3 * peak
    s = score_results(truth, logged)
    if kind == "neutral":  # Q_s ≡ 0: nothing decisive, and the log says so too
        assert s.over_share_truth == 0.0 and s.over_share_analysed < 0.01
        return
    decisive = np.isin(truth.state, (UNDER, OVER))
    assert decisive.mean() > 0.5
    assert np.mean(logged.state[decisive] == truth.state[decisive]) >= 0.99
    assert s.decisive_recall >= 0.99 and s.wrong_share <= 0.01


def test_logged_noise_levels_match_the_request(drive: Drive) -> None:
    noise = SensorNoise()
    err = {c: drive.logged.get(c) - drive.truth.get(c) for c in LOGGED}
    sigma = {"ay": noise.ay, "yaw_rate": noise.yaw_rate, "u": noise.u, "v": noise.v,
             "steer": math.hypot(noise.steer, noise.steer_quantum / math.sqrt(12.0))}  # fmt: skip
    bias = {"ay": noise.ay_bias, "yaw_rate": noise.yaw_rate_bias}
    for c in LOGGED:
        assert np.std(err[c]) == pytest.approx(sigma[c], rel=0.10), c
        # the bias within 4 standard errors of the mean (12001 samples)
        assert abs(np.mean(err[c]) - bias.get(c, 0.0)) < 4 * sigma[c] / math.sqrt(err[c].size), c
    q = noise.steer_quantum
    steer = drive.logged.get("steer")
    np.testing.assert_allclose(steer / q, np.round(steer / q), atol=1e-9)


def test_noise_levels_scale(drive: Drive) -> None:
    noise = SensorNoise(ay=0.1, yaw_rate=0.0, u=0.0, v=0.05, steer=0.0, steer_quantum=0.0,
                        ay_bias=0.0, yaw_rate_bias=0.01)  # fmt: skip
    d = random_drive(UNDER_CAR, seed=7, noise=noise)
    err = {c: d.logged.get(c) - d.truth.get(c) for c in LOGGED}
    assert np.std(err["ay"]) == pytest.approx(0.1, rel=0.1)
    assert np.std(err["v"]) == pytest.approx(0.05, rel=0.1)
    np.testing.assert_array_equal(err["u"], 0.0)
    np.testing.assert_array_equal(err["steer"], 0.0)
    np.testing.assert_allclose(err["yaw_rate"], 0.01, atol=1e-15)


UN, NE, OV, UD = UNDER, NEUTRAL, OVER, UNDEFINED


def test_score_on_hand_made_states() -> None:
    """An irregular time base; every figure worked out by hand below."""
    t = np.array([0.0, 1.0, 2.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0, 11.0])
    # durations to the next stamp:  1  1  2  1  1  1  1  2  1  0  (sum 11)
    truth = np.array([UN, UN, UN, OV, OV, NE, UD, UN, UN, UN])
    anal_ = np.array([UN, OV, UN, OV, UN, NE, UN, UD, UN, OV])
    s = score_states(t, truth, anal_)
    assert s.n_samples == 10 and s.duration_s == 11.0
    # both decisive: samples 0 1 2 3 4 8 9 (7); wrong: 1 (U/O), 4 (O/U), 9 (U/O) → 3/7
    assert s.n_both_decisive == 7
    assert s.wrong_share == pytest.approx(3 / 7)
    # truth decisive time: samples 0 1 2 3 4 7 8 9 → 1+1+2+1+1+2+1+0 = 9 s;
    # called the same: 0 (1 s), 2 (2 s), 3 (1 s), 8 (1 s) → 5 s
    assert s.decisive_recall == pytest.approx(5 / 9)
    # truth: over at 3, 4 → 2 s of defined 11 − 1 = 10 s;
    # analysed: over at 1, 3, 9 → 1 + 1 + 0 = 2 s of defined 11 − 2 = 9 s
    assert s.over_share_truth == pytest.approx(2 / 10)
    assert s.over_share_analysed == pytest.approx(2 / 9)
    assert s.undefined_share_truth == pytest.approx(1 / 11)  # sample 6
    assert s.undefined_share_analysed == pytest.approx(2 / 11)  # sample 7 (2 s)
    # runs: truth UUU OO N X UUU → 5; analysed U O U O U N U X U O → 10
    assert (s.segments_truth, s.segments_analysed, s.segment_ratio) == (5, 10, 2.0)


def test_score_edge_cases() -> None:
    t = np.arange(4.0)
    same = np.array([UD, NE, NE, UD])
    s = score_states(t, same, same)
    assert math.isnan(s.wrong_share) and math.isnan(s.decisive_recall)
    assert s.over_share_truth == 0.0 and s.undefined_share_truth == pytest.approx(1 / 3)
    assert s.segments_truth == 3 and s.segment_ratio == 1.0
    allx = np.full(4, UD)
    assert math.isnan(score_states(t, allx, allx).over_share_truth)
    assert count_segments(np.zeros(0, dtype=np.int8)) == 0
    with pytest.raises(Exception, match="one length"):
        score_states(t, same, same[:3])


def test_score_results_matches_the_analysis_segments(drive: Drive) -> None:
    truth, logged = analyse(drive.truth, UNDER_CAR, FAST), analyse(drive.logged, UNDER_CAR, FAST)
    s = score_results(truth, logged)
    assert s.segments_truth == len(truth.segments)
    assert s.segments_analysed == len(logged.segments)
    tot = truth.totals_s
    assert s.over_share_truth == pytest.approx(tot["over"] / (truth.duration_s - tot["undefined"]))
    assert s.undefined_share_analysed == pytest.approx(
        logged.totals_s["undefined"] / logged.duration_s
    )


def test_report_script_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``benchmarks/noisy_verdicts.py`` on short drives and a bundled sample as the real log."""
    path = ROOT / "benchmarks" / "noisy_verdicts.py"
    spec = importlib.util.spec_from_file_location("noisy_verdicts", path)
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    out = tmp_path / "figures.json"
    argv = ["--seeds", "1", "--duration", "10", "--json", str(out),
            "--real", str(SAMPLES / "table1_under_sine.parquet"),
            "--vehicle", str(SAMPLES / "table1_under_sine.toml")]  # fmt: skip
    assert script.main(argv) == 0
    figures = json.loads(out.read_text("utf-8"))
    assert set(figures["simulated"]) == set(script.CARS)
    for per_opt in figures["simulated"].values():
        assert set(per_opt) == {"default", "previous", "tuned"}
        assert per_opt["default"]["segments_truth"] >= 1
    assert figures["real"]["default"]["segments"] >= figures["real"]["tuned"]["segments"] >= 1
    text = capsys.readouterr().out
    assert "wrong" in text and "segs/s" in text


OTHER_GEOMETRY = Vehicle(
    mass=1600.0, yaw_inertia=2600.0, a=1.45, b=1.25, cf=55000.0, cr=95000.0,
    name="front-heavy saloon, a = 1.45 m, b = 1.25 m, under-steer",
)  # fmt: skip


@pytest.mark.parametrize(
    ("car", "steer", "seeds"),
    [
        (table1_vehicle("under"), "bandlimited", (21, 22)),
        (table1_vehicle("over"), "bandlimited", (23, 24)),
        (OTHER_GEOMETRY, "bandlimited", (25, 26)),
        (table1_vehicle("under"), "corners", (27, 28)),
    ],
    ids=["under", "over", "other-geometry", "corners"],
)
def test_noisy_drives_meet_the_verdict_targets_with_default_options(
    car: Vehicle, steer: str, seeds: tuple[int, ...]
) -> None:
    """Realistic test-car noise (IMU a_y and r, INS u and v, steer encoder, biases),
    default options, against the noise-free truth: the state is wrong on <= 3 % of
    the samples both call under or over, >= 85 % of the truth's decisive time is
    called correctly, and there are at most twice as many segments as in the truth
    (mean over two 120 s drives)."""
    scores = []
    for seed in seeds:
        d = random_drive(car, steer=steer, seed=seed)
        truth = analyse(d.truth, car, FAST)
        logged = analyse(d.logged, car, FAST)
        scores.append(score_results(truth, logged))
    wrong = float(np.mean([s.wrong_share for s in scores]))
    recall = float(np.mean([s.decisive_recall for s in scores]))
    ratio = float(np.mean([s.segment_ratio for s in scores]))
    assert wrong <= 0.03, wrong
    assert recall >= 0.85, recall
    assert ratio <= 2.0, ratio


@pytest.mark.slow
def test_with_the_stated_tolerances_cornering_keeps_its_calls() -> None:
    """The test car's team states its sensors' calibration (SensorNoise.tolerances):
    straight running becomes uncertain, but where the truth's |a_y| >= 0.5 m/s², over
    the four cars and steers of the test above (two 120 s drives each, the truth
    exact), at least 95 % of the truth's under/over time is still called the same, no
    case below 94 % (the nearly neutral Table 1 under-steerer: 94.6 % on these seeds,
    its margin is smallest), and <= 3 % of the samples both call are opposite."""
    from dataclasses import replace

    from yawq.testing import SensorNoise

    cases = [(table1_vehicle("under"), "bandlimited", (21, 22)),
             (table1_vehicle("over"), "bandlimited", (23, 24)),
             (OTHER_GEOMETRY, "bandlimited", (25, 26)),
             (table1_vehicle("under"), "corners", (27, 28))]  # fmt: skip
    corners, wrongs = [], []
    for car, steer, seeds in cases:
        stated = replace(car, tolerances=SensorNoise().tolerances())
        scores = []
        for seed in seeds:
            d = random_drive(car, steer=steer, seed=seed)
            truth = analyse(d.truth, car.exact(), FAST)
            scores.append(score_results(truth, analyse(d.logged, stated, FAST)))
        wrongs.append(float(np.mean([s.wrong_share for s in scores])))
        corners.append(float(np.mean([s.cornering_recall for s in scores])))
    assert max(wrongs) <= 0.03, wrongs
    assert float(np.mean(corners)) >= 0.95 and min(corners) >= 0.94, corners
