"""Noise estimated from the log (yawq.noise) and the default low-pass it chooses.

Oracles: for white Gaussian noise of σ the estimate is σ (within sampling
error); a signal smooth at the sampling rate is not noisy; a sine's
bandwidth is its frequency; a clean simulated log is analysed untouched, so
the physics oracles keep holding with default options.
"""

from __future__ import annotations

import numpy as np
import pytest

from yawq import noise
from yawq.pipeline import Options, analyse
from yawq.signals import Signals

from .conftest import KINDS, sim

RATE = 100.0
T = np.arange(12_000) / RATE  # 120 s


@pytest.mark.parametrize("sigma", [0.006, 0.5, 20.0])
def test_white_noise_sigma_is_recovered(sigma: float) -> None:
    rng = np.random.default_rng(3)
    smooth = 4.0 * np.sin(2 * np.pi * 0.3 * T) * sigma  # a manoeuvre-like signal
    est = noise.channel_noise(smooth + rng.normal(0.0, sigma, T.size))
    assert est.noisy
    assert est.sigma == pytest.approx(sigma, rel=0.05)
    assert 1.5 < est.ratio < 2.0  # √3 for white noise


@pytest.mark.parametrize("freq", [0.2, 1.0, 3.0])
def test_smooth_signals_are_not_noisy(freq: float) -> None:
    assert not noise.channel_noise(np.sin(2 * np.pi * freq * T)).noisy


def test_quantised_noisy_steer_is_noisy_with_its_sigma() -> None:
    """σ(δ) = 1 mrad plus 0.5 mrad quantisation: the estimate is near the total,
    √(σ² + q²/12) (the MAD of differences that take few discrete values is
    biased low by ~10 %)."""
    rng = np.random.default_rng(4)
    d = 0.02 * np.sin(2 * np.pi * 0.25 * T) + rng.normal(0.0, 1e-3, T.size)
    q = 5e-4
    est = noise.channel_noise(np.round(d / q) * q)
    assert est.noisy
    assert est.sigma == pytest.approx(np.sqrt(1e-6 + q**2 / 12), rel=0.15)


@pytest.mark.parametrize("freq", [0.25, 0.5, 1.0])
def test_bandwidth_of_a_noisy_sine_is_its_frequency(freq: float) -> None:
    rng = np.random.default_rng(5)
    x = 0.02 * np.sin(2 * np.pi * freq * T) + rng.normal(0.0, 1e-3, T.size)
    bw = noise.bandwidth(T, x)
    assert bw is not None and abs(bw - freq) <= 2.0 / noise.SEGMENT_S  # within 2 bins


@pytest.mark.parametrize("kind", KINDS)
def test_clean_simulations_are_analysed_untouched(kind: str) -> None:
    v, s = sim(kind, "sine", frequency=0.5, duration=4.0, rate=500.0)
    auto = analyse(s, v)
    off = analyse(s, v, Options(lowpass_hz=0.0))
    assert auto.signals.provenance["noise"]["cutoff_hz"] is None
    assert "lowpass" not in auto.signals.provenance["derive"]
    np.testing.assert_array_equal(auto.state, off.state)
    np.testing.assert_array_equal(auto.eps_d, off.eps_d)


def test_a_noisy_log_is_filtered_at_three_times_the_steer_bandwidth() -> None:
    v, s = sim("under", "sine", frequency=0.5, duration=40.0, rate=RATE)
    rng = np.random.default_rng(6)
    ch = dict(s.channels)
    for name, sd in (("steer", 1e-3), ("v", 0.02), ("yaw_rate", 0.006)):
        ch[name] = ch[name] + rng.normal(0.0, sd, len(s))
    noisy = Signals(time=s.time, channels=ch, source="noisy")
    res = analyse(noisy, v)
    prov = res.signals.provenance
    assert set(prov["noise"]["noisy"]) >= {"v", "yaw_rate"}
    bw = prov["noise"]["bandwidth_hz"]
    assert bw == pytest.approx(0.5, abs=2.0 / noise.SEGMENT_S)
    assert prov["derive"]["lowpass"]["cutoff_hz"] == pytest.approx(max(3 * bw, 1.0))
    assert prov["noise"]["sigma"]["yaw_rate"] == pytest.approx(0.006, rel=0.1)
    raw = analyse(noisy, v, Options(lowpass_hz=0.0))
    assert len(res.segments) < len(raw.segments) / 3  # the default no longer chatters
