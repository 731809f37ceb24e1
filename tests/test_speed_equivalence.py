"""The faster events and classic metrics (issue 15) give the numbers the code
before them gave, bit for bit (``tests/speed_reference.py`` is that code), on
random logs with noise, NaN and inf, jittered time stamps, short logs and
every branch of the step detection and the quasi-steady selection."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests import speed_reference as ref
from yawq import events
from yawq.metrics import step, understeer
from yawq.metrics.step import StepOptions
from yawq.metrics.understeer import GradientOptions
from yawq.samples import table1_vehicle
from yawq.sim import Manoeuvre, simulate


def _time(rng: np.random.Generator, n: int, dt: float, jitter: bool) -> np.ndarray:
    if jitter:
        return np.cumsum(rng.uniform(0.5, 1.5, n) * dt)
    return np.arange(n) * dt


def _lateral(rng: np.random.Generator, t: np.ndarray, trial: int) -> np.ndarray:
    n = t.size
    ay = 3 * rng.uniform(0, 2) * np.sin(2 * np.pi * rng.uniform(0.05, 2) * t)
    ay = ay + rng.normal(0, rng.uniform(0, 1), n)
    if trial % 5 == 0:
        ay[rng.integers(0, n, rng.integers(1, 50))] = np.nan
    if trial % 17 == 0:
        ay[:] = np.nan
    if trial % 19 == 0:
        ay[rng.integers(0, n, 3)] = np.inf
    return ay


@pytest.mark.parametrize("seed", range(4))
def test_moving_average_and_events_equal_the_former_code(
    seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(events, "_BLOCK", [1 << 16, 1, 7, 256][seed])  # blocks of every size
    rng = np.random.default_rng(seed)
    found = 0
    for trial in range(60):
        n = int(rng.integers(2, 4000))
        t = _time(rng, n, [0.001, 0.01, 0.05, 0.3][trial % 4], trial % 3 == 0)
        ay = _lateral(rng, t, trial)
        for window in (events.SMOOTH_S, 0.0, 1.0, 1e4):
            fast, slow = events.moving_average(t, ay, window), ref.moving_average(t, ay, window)
            assert np.array_equal(fast, slow, equal_nan=True)
        state = np.repeat(rng.integers(0, 4, n // 7 + 1).astype(np.int8), 7)[:n]
        q = rng.normal(1, 1, n)
        q[rng.random(n) < 0.1] = np.nan
        reliable = rng.random(n) < 0.8
        threshold = [1.0, 0.5, 2.0, 0.0][trial % 4]
        step_time = None if trial % 2 else float(t[rng.integers(0, n)])
        a = events.find_events(t, ay, state, q, reliable, threshold, step_time)
        b = ref.find_events(t, ay, state, q, reliable, threshold, step_time)
        assert np.array_equal(a.sample_event, b.sample_event)
        assert repr(a.events) == repr(b.events)  # repr: every float to the last bit
        found += len(a.events)
        corners = zip(
            events.find_corners(t, ay, threshold), ref.find_corners(t, ay, threshold), strict=True
        )
        for x, y in corners:
            assert np.array_equal(x, y)
    assert found > 100  # the logs have events to compare


def _steer_logs(rng: np.random.Generator):
    """(time, steer) of steps, ramps, sines and holds, clean and noisy."""
    v = table1_vehicle("under")
    for trial in range(120):
        kind = ["step", "ramp", "sine"][trial % 3]
        rate = [1000.0, 100.0, 50.0][trial % 3]
        man = Manoeuvre(
            speed=10.0, steer=kind, amplitude=float(rng.uniform(0.001, 0.08)),
            duration=float(rng.uniform(0.5, 20.0)), rate=rate,
            frequency=float(rng.uniform(0.05, 1)), ramp_time=float(rng.uniform(0.05, 3)),
        )  # fmt: skip
        s = simulate(v, man)
        d = s.get("steer").copy()
        if trial % 4 == 1:  # straight running before the step
            k = int(rng.integers(1, max(2, d.size // 2)))
            d = np.concatenate((np.zeros(k), d[:-k]))
        if trial % 2:
            d = d + rng.normal(0, 1e-3 * rng.uniform(0, 3), d.size)
        yield _time(rng, d.size, 1.0 / rate, trial % 7 == 3), d


@pytest.mark.parametrize("seed", range(3))
def test_step_detection_equals_the_former_code(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(step, "_SCAN", [1 << 16, 1, 61][seed])  # scans in blocks of every size
    rng = np.random.default_rng(seed)
    detected = 0
    for t, d in _steer_logs(rng):
        for opts in (StepOptions(), StepOptions(hold_tol=0.2, min_hold_s=0.01, max_rise_s=5.0)):
            n_end = max(3, math.ceil(opts.steady_fraction * t.size))
            fast = step._detected_step(t, d, opts, n_end)
            assert repr(fast) == repr(ref.detected_step(t, d, opts, n_end))
            detected += not isinstance(fast, str)
    assert detected > 10


@pytest.mark.parametrize("seed", range(2))
def test_quasi_steady_selection_equals_the_former_code(seed: int) -> None:
    rng = np.random.default_rng(seed)
    v = table1_vehicle("under")
    selected = 0
    for trial in range(40):
        kind = ["ramp", "step", "sine"][trial % 3]
        rate = [200.0, 100.0, 1000.0][trial % 3]
        man = Manoeuvre(
            speed=float(rng.uniform(3, 30)), steer=kind, amplitude=float(rng.uniform(0.005, 0.06)),
            duration=float(rng.uniform(2.0, 30.0)), rate=rate,
            frequency=float(rng.uniform(0.05, 1)), ramp_time=float(rng.uniform(0.5, 20)),
        )  # fmt: skip
        s = simulate(v, man)
        t = _time(rng, s.time.size, 1.0 / rate, trial % 5 == 4)
        d, r, u, a = (s.get(c).copy() for c in ("steer", "yaw_rate", "u", "ay"))
        if trial % 2:
            d += rng.normal(0, 2e-4, d.size)
            a += rng.normal(0, 0.05, d.size)
        if trial % 6 == 3:
            r[rng.integers(0, r.size, 4)] = np.nan
        for opts in (
            GradientOptions(),
            GradientOptions(min_steady_s=0.0),
            GradientOptions(max_yaw_acc=1.0, max_steer_rate=1.0, max_ay_rate=5.0),
            GradientOptions(min_steady_s=0.1, min_ay=0.05),
        ):
            dt = understeer.uniform_step(t, understeer.STEP_RTOL)
            rdot = understeer._rate(t, r, opts.deriv_window_s, dt)
            slow = ref.quasi_steady(t, dt, d, r, u, a, rdot, opts)
            fast, fast_rdot = understeer._quasi_steady(t, dt, d, r, u, a, None, opts)
            assert np.array_equal(fast, slow)
            if fast.any():
                assert fast_rdot is not None and np.array_equal(fast_rdot, rdot, equal_nan=True)
            given, _ = understeer._quasi_steady(t, dt, d, r, u, a, rdot, opts)
            assert np.array_equal(given, slow)
            no_time, _ = understeer._quasi_steady(None, None, d, r, u, a, rdot, opts)
            assert np.array_equal(no_time, ref.quasi_steady(None, None, d, r, u, a, rdot, opts))
            selected += int(slow.sum())
    assert selected > 1000


def test_slip_floor_speed_equals_the_former_code() -> None:
    """The median moving speed behind the noisy slip floor, with and without samples
    that are stopped, NaN or inf (the fast path takes the whole copy of |u|)."""
    from yawq import thresholds
    from yawq.noise import ChannelNoise, NoiseEstimate
    from yawq.signals import Signals

    rng = np.random.default_rng(5)
    sigma = {"steer": 1e-3, "v": 0.02, "yaw_rate": 0.006}
    noise = NoiseEstimate(
        {k: ChannelNoise(x, 2.0, True) for k, x in sigma.items()}, None, 1.0, 100.0
    )
    v = table1_vehicle("under")
    gain = thresholds.noise_gain(100.0, 1.0, 0.05).value
    for trial in range(40):
        n = int(rng.integers(1, 3000))
        u = rng.normal(10, 5, n) * (1 if trial % 2 else -1)
        if trial % 3 == 1:
            u[rng.integers(0, n, 5)] = [np.nan, np.inf, -np.inf, 0.5, 1.0]
        if trial % 7 == 6:
            u[:] = 0.3
        sig = Signals(np.arange(n) * 0.01, {"u": u.copy()}, "x")
        got = thresholds._sigma_slip(sig, v, noise, 1.0, 0.05)
        speed = ref.moving_speed(u)
        if speed is None:
            assert got == 0.0
        else:
            s_d, s_v, s_r = (sigma[k] * gain for k in ("steer", "v", "yaw_rate"))
            assert got == math.hypot(s_d, 2.0 * s_v / speed, abs(v.a - v.b) * s_r / speed)
        assert np.array_equal(sig.get("u"), u, equal_nan=True)  # the input is left alone


def test_segment_ids_and_debounce_equal_the_former_code() -> None:
    from yawq import segments

    rng = np.random.default_rng(9)
    for trial in range(60):
        n = int(rng.integers(0, 5000))
        run = int(rng.integers(1, 40))
        codes = np.repeat(rng.integers(0, 4, n // run + 1), run)[:n].astype(np.int8)
        flips = rng.random(n) < 0.05
        codes[flips] = rng.integers(0, 4, int(flips.sum()))
        assert np.array_equal(segments.segment_ids(codes), ref.segment_ids(codes))
        assert segments.segment_ids(codes).dtype == np.int64
        t = _time(rng, n, 0.01, trial % 2 == 0)
        bridge = rng.random(n) < 0.5 if trial % 3 else None
        firm = rng.random(n) < 0.02 if trial % 4 else None
        for min_s in (0.0, 0.05, 0.3):
            got = segments.debounce(t, codes, min_s, bridge, firm)
            assert got.dtype == np.int8
            assert np.array_equal(got, ref.debounce(t, codes, min_s, bridge, firm))
