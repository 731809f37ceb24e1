"""The faster events (issue 15) give the numbers the code before them gave, bit
for bit (``tests/speed_reference.py`` is that code), on random logs with noise,
NaN and inf, jittered time stamps and short logs."""

from __future__ import annotations

import numpy as np
import pytest

from tests import speed_reference as ref
from yawq import events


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
def test_moving_average_and_events_equal_the_former_code(seed: int) -> None:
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
