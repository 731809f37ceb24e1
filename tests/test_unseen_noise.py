"""Noise the automatic estimate (yawq.noise) did not see, each of which moved the
verdict on a simulated under-steering car without a word: the case as found plus one
variant, each against the noise-free truth (``yawq.testing``).

"wrong" is the share of the samples both call under or over that the log calls the
opposite way (about 2 % with test-car noise, 0 on a clean log). Each case must either
bring it back near that figure or make the samples uncertain with a warning — never
leave them silently confident.

- noise that starts partway: the whole-log σ missed it (no filter, confidence 1,
  20 % wrong, 41 % in the noisy half); σ is checked per block and the worst used;
- a yaw rate forward-filled (sample-and-hold) from 20 Hz in a 200 Hz table: its
  staircase differentiated (17 % wrong); the runs of repeats are found and the
  channel interpolated between its own samples, with a warning;
- a yaw rate quantised to 0.1 °/s on an otherwise clean log: no noise seen
  (confidence 1, 9 % wrong, 6x the segments); the grid step is found and its σ
  (step/√12) added to the channel's noise;
- a steady circle with noise: the steer "bandwidth" was the noise's (49 Hz, cut-off
  25 Hz, 18 % wrong); the bandwidth counts only what stands clear of the noise.
"""

from __future__ import annotations

import numpy as np
import pytest

from yawq import noise
from yawq.measures import OVER, UNDEFINED, UNDER
from yawq.pipeline import Options, analyse
from yawq.samples import table1_vehicle
from yawq.signals import Signals
from yawq.sim import Manoeuvre, simulate
from yawq.testing import LOGGED, SensorNoise, random_drive, score_results

CAR = table1_vehicle("under")
FAST = Options(classic=False, plausibility=False)


def _test_car_log(truth: Signals, seed: int) -> Signals:
    """``truth`` logged as the test car of ``yawq.testing.random_drive`` logs it: white
    noise of :class:`~yawq.testing.SensorNoise` on steer, u, v, yaw rate and a_y, no forces."""
    rng = np.random.default_rng(seed)
    sn = SensorNoise()
    sigma = {"steer": sn.steer, "u": sn.u, "v": sn.v, "yaw_rate": sn.yaw_rate, "ay": sn.ay}
    n = len(truth)
    ch = {k: truth.get(k) + rng.normal(0.0, s, n) for k, s in sigma.items()}
    return Signals(time=truth.time, channels=ch, source="<test-car log>")


def _wrong(truth: np.ndarray, logged: np.ndarray, where: np.ndarray) -> float:
    """The share of ``where``'s samples both call under or over that disagree."""
    both = where & np.isin(truth, (UNDER, OVER)) & np.isin(logged, (UNDER, OVER))
    return float(np.mean(truth[both] != logged[both]))


@pytest.mark.parametrize(
    ("start", "quiet"), [(0.5, 0.0), (2 / 3, 0.2)], ids=["as-found-half", "fifth-then-full"]
)
def test_noise_that_starts_partway_is_seen(start: float, quiet: float) -> None:
    """Test-car noise from ``start`` of the log on (before it ``quiet`` times that
    noise): every channel is filtered with its worst block's σ and says so; the state
    is wrong on ≤ 3 % of the decisive samples overall and ≤ 4 % of the noisy part
    (was 20 % and 41 % for the half; the clean-log figure with test-car noise is 2 %)."""
    noisy = random_drive(CAR, seed=11)
    clean = random_drive(CAR, seed=11, noise=SensorNoise.none())
    n = len(noisy.logged)
    late = np.arange(n) >= round(start * n)
    ch = {}
    for k in LOGGED:
        x, x0 = noisy.logged.get(k), clean.logged.get(k)
        ch[k] = np.where(late, x, x0 + quiet * (x - x0))
    logged = Signals(time=noisy.logged.time, channels=ch, source="<noise partway>")
    res = analyse(logged, CAR, FAST)
    prov = res.signals.provenance
    assert set(prov["noise"]["noisy"]) == set(LOGGED) - {"u"}
    assert prov["noise"]["sigma"]["yaw_rate"] == pytest.approx(0.006, rel=0.2)
    assert prov["derive"]["lowpass"]["cutoff_hz"] < 2.0
    assert any("noise on yaw_rate varies along the log" in w for w in res.warnings)
    truth = analyse(noisy.truth, CAR, FAST)
    everywhere = np.ones(n, dtype=bool)
    assert _wrong(truth.state, res.state, everywhere) <= 0.03
    assert _wrong(truth.state, res.state, late) <= 0.04
    assert res.undefined_counts["uncertain"] > 0


def test_one_noise_throughout_is_not_varying() -> None:
    """Stationary test-car noise: no channel is said to vary (its blocks scatter by a
    few per cent, far below the 3x that is a change of noise)."""
    est = noise.estimate(random_drive(CAR, seed=12).logged)
    assert all(c.overall is None for c in est.channels.values())
    assert est.warnings == []


@pytest.mark.parametrize(
    ("slow", "noise_on_r"), [(20.0, False), (30.0, True)], ids=["as-found", "30Hz-noisy-r"]
)
def test_sample_and_held_yaw_rate_is_interpolated(slow: float, noise_on_r: bool) -> None:
    """A 200 Hz log whose yaw rate is forward-filled from ``slow`` Hz (30 Hz: runs of 6
    and 7), on a clean drive or with the yaw-rate sensor's noise: found, interpolated,
    warned about with its rate; wrong ≤ 2 % (was 17 % clean, 31 % noisy; 0 on the
    clean log)."""
    kept = SensorNoise(ay=0.0, u=0.0, v=0.0, steer=0.0, steer_quantum=0.0, ay_bias=0.0)
    d = random_drive(CAR, seed=11, rate=200.0, noise=kept if noise_on_r else SensorNoise.none())
    n = len(d.logged)
    knots = np.unique(np.ceil(np.arange(0.0, n, 200.0 / slow)).astype(int))
    last = np.searchsorted(knots, np.arange(n), side="right") - 1
    ch = {**d.logged.channels, "yaw_rate": d.logged.get("yaw_rate")[knots[last]]}
    logged = Signals(time=d.logged.time, channels=ch, source="<held r>")
    res = analyse(logged, CAR, FAST)
    assert res.signals.provenance["noise"]["held_hz"]["yaw_rate"] == pytest.approx(slow, rel=0.02)
    (w,) = [w for w in res.warnings if "sample-and-held" in w]
    assert w.startswith(f"yaw_rate is sample-and-held at about {slow:.3g} Hz in a 200 Hz log")
    if noise_on_r:  # σ at 30 Hz, stated as 200 Hz white noise of the same low-frequency power
        sigma = res.signals.provenance["noise"]["sigma"]["yaw_rate"]
        assert sigma == pytest.approx(0.006 * np.sqrt(200.0 / slow), rel=0.15)
    score = score_results(analyse(d.truth, CAR, FAST), res)
    assert score.wrong_share <= 0.02, score.wrong_share


def test_holds_that_are_no_sample_and_hold_are_left_alone() -> None:
    """A constant steer, a quantised slow signal (holds of every length) and a clean
    drive have no sample-and-hold."""
    t = np.arange(20_000) / 200.0
    assert noise.hold_knots(np.full(t.size, 0.02)) is None
    q = np.deg2rad(0.1)
    assert noise.hold_knots(np.round(0.3 * np.sin(2 * np.pi * 0.2 * t) / q) * q) is None
    assert noise.estimate(random_drive(CAR, seed=15).logged).held_hz == {}


@pytest.mark.parametrize(
    ("rate", "step_deg", "sigma"),
    [(100.0, 0.1, 0.0), (200.0, 0.2, 2e-4)],
    ids=["as-found", "coarser-200Hz-a-little-noise"],
)
def test_quantised_yaw_rate_is_noise(rate: float, step_deg: float, sigma: float) -> None:
    """A yaw rate on a grid of ``step_deg`` °/s (plus white noise of ``sigma`` rad/s,
    below step/√12): the step is found, its σ used, the log filtered and warned about;
    wrong ≤ 2 % (was 9 %; 0 on the clean log) and at most 1.5x the truth's segments
    (was 6x)."""
    clean = random_drive(CAR, seed=11, rate=rate, noise=SensorNoise.none())
    q = np.deg2rad(step_deg)
    rng = np.random.default_rng(13)
    r = clean.logged.get("yaw_rate") + rng.normal(0.0, sigma, len(clean.logged))
    ch = {**clean.logged.channels, "yaw_rate": np.round(r / q) * q}
    logged = Signals(time=clean.logged.time, channels=ch, source="<quantised r>")
    res = analyse(logged, CAR, FAST)
    c = noise.estimate(logged).channels["yaw_rate"]
    assert c.quantum == pytest.approx(q, rel=1e-9) and c.noisy
    assert c.sigma == pytest.approx(np.hypot(sigma, q / np.sqrt(12.0)), rel=0.2)
    assert res.signals.provenance["derive"]["lowpass"]["cutoff_hz"] < 2.0
    assert any(w.startswith("yaw_rate is quantised in steps of") for w in res.warnings)
    score = score_results(analyse(clean.truth, CAR, FAST), res)
    assert score.wrong_share <= 0.02, score.wrong_share
    assert score.segment_ratio <= 1.5, score.segment_ratio


def test_fine_grids_and_noisy_encoders_are_left_alone() -> None:
    """float32 storage (a grid far finer than 16 bit), the test car's steer encoder
    (0.5 mrad steps well within its 1 mrad noise) and a ramp add nothing and warn of
    nothing."""
    d = random_drive(CAR, seed=14)
    est = noise.estimate(d.logged)
    assert est.channels["steer"].quantum == 0.0 and est.warnings == []
    f32 = {k: x.astype(np.float32).astype(np.float64) for k, x in d.truth.channels.items()}
    clean32 = Signals(time=d.truth.time, channels=f32, source="<float32>")
    assert all(c.quantum == 0.0 for c in noise.estimate(clean32).channels.values())
    # a linear ramp's values are an arithmetic grid too, but it neither holds nor steps back
    t = np.arange(2000) / 200.0
    assert noise.channel_noise(0.05 * np.clip(t / 6.0, 0.0, 1.0)).quantum == 0.0


@pytest.mark.parametrize(
    ("speed", "steer", "rate"),
    [(15.0, 0.02, 100.0), (10.0, -0.03, 200.0)],
    ids=["as-found", "left-200Hz"],
)
def test_steady_circle_noise_is_no_bandwidth(speed: float, steer: float, rate: float) -> None:
    """Constant steer plus white noise has no bandwidth above the noise: the cut-off is
    the 1 Hz minimum (was 25 Hz, 18 % wrong), and the verdict is the truth's (wrong
    ≤ 1 %, against 0 % with ``--lowpass-hz 1``)."""
    man = Manoeuvre(speed=speed, steer="step", amplitude=steer, duration=60.0, rate=rate)
    truth = simulate(CAR, man)
    logged = _test_car_log(truth, seed=31)
    res = analyse(logged, CAR, FAST)
    prov = res.signals.provenance
    assert prov["noise"]["bandwidth_hz"] is None
    assert prov["derive"]["lowpass"]["cutoff_hz"] == noise.MIN_CUTOFF_HZ
    assert "no steer bandwidth" in prov["derive"]["lowpass"]["chosen"]
    score = score_results(analyse(truth, CAR, FAST), res)
    assert score.wrong_share <= 0.01, score.wrong_share
    assert np.mean(res.state == UNDEFINED) < 0.05


def test_a_slow_steer_still_has_its_bandwidth() -> None:
    """The same circle with a 0.2 Hz steer wobble of 5 mrad (5 σ of the noise): its
    bandwidth is the wobble's, not None and not the noise's."""
    man = Manoeuvre(speed=15.0, steer="step", amplitude=0.02, duration=60.0, rate=100.0)
    truth = simulate(CAR, man)
    t = truth.time
    logged = _test_car_log(truth, seed=32)
    wobble = logged.get("steer") + 0.005 * np.sin(2 * np.pi * 0.2 * t)
    bw = noise.bandwidth(t, wobble)
    assert bw is not None and abs(bw - 0.2) <= 2.0 / noise.SEGMENT_S
