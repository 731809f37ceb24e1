"""Noise the automatic estimate (yawq.noise) did not see, each of which moved the
verdict on a simulated under-steering car without a word: the case as found plus one
variant, each against the noise-free truth (``yawq.verdict_score``).

"wrong" is the share of the samples both call under or over that the log calls the
opposite way (about 2 % with test-car noise, 0 on a clean log). Each case must either
bring it back near that figure or make the samples uncertain with a warning — never
leave them silently confident.

- a steady circle with noise: the steer "bandwidth" was the noise's (49 Hz, cut-off
  25 Hz, 18 % wrong); the bandwidth counts only what stands clear of the noise.
"""

from __future__ import annotations

import numpy as np
import pytest

from yawq import noise
from yawq.measures import UNDEFINED
from yawq.pipeline import Options, analyse
from yawq.samples import table1_vehicle
from yawq.signals import Signals
from yawq.sim import Manoeuvre, SensorNoise, simulate
from yawq.verdict_score import score_results

CAR = table1_vehicle("under")
FAST = Options(classic=False, plausibility=False)


def _test_car_log(truth: Signals, seed: int) -> Signals:
    """``truth`` logged as the test car of ``yawq.sim.random_drive`` logs it: white
    noise of :class:`~yawq.sim.SensorNoise` on steer, u, v, yaw rate and a_y, no forces."""
    rng = np.random.default_rng(seed)
    sn = SensorNoise()
    sigma = {"steer": sn.steer, "u": sn.u, "v": sn.v, "yaw_rate": sn.yaw_rate, "ay": sn.ay}
    n = len(truth)
    ch = {k: truth.get(k) + rng.normal(0.0, s, n) for k, s in sigma.items()}
    return Signals(time=truth.time, channels=ch, source="<test-car log>")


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
