"""Segments tile the log: totals add up to the duration, whatever the sampling."""

from __future__ import annotations

import numpy as np
import pytest

from yawq.measures import NEUTRAL, OVER, UNDEFINED, UNDER
from yawq.pipeline import analyse
from yawq.segments import find_segments, longest, segment_ids, totals

from .conftest import sim


def test_segments_by_hand() -> None:
    t = np.array([0.0, 0.1, 0.3, 0.35, 1.0, 1.2])
    codes = np.array([NEUTRAL, NEUTRAL, UNDER, UNDER, UNDEFINED, OVER])
    segs = find_segments(t, codes)
    assert [(s.state, s.start_s, s.end_s, s.n_samples) for s in segs] == [
        ("neutral", 0.0, 0.3, 2),
        ("under", 0.3, 1.0, 2),
        ("undefined", 1.0, 1.2, 1),
        ("over", 1.2, 1.2, 1),
    ]
    assert totals(segs) == pytest.approx(
        {"neutral": 0.3, "under": 0.7, "undefined": 0.2, "over": 0.0}
    )
    assert segment_ids(codes).tolist() == [0, 0, 1, 1, 2, 3]
    assert longest(segs)["under"] == segs[1]


def test_single_sample_and_empty() -> None:
    segs = find_segments(np.array([5.0]), np.array([UNDER]))
    assert len(segs) == 1 and segs[0].duration_s == 0.0
    assert find_segments(np.zeros(0), np.zeros(0, dtype=int)) == []


def test_totals_add_up_on_irregular_sampling() -> None:
    v, s = sim("under", "sine", duration=4.0, rate=1000.0)
    rng = np.random.default_rng(7)
    keep = np.sort(rng.choice(len(s), size=900, replace=False))  # random, irregular stamps
    irregular = s.take(keep)
    assert np.ptp(np.diff(irregular.time)) > 0.005  # really irregular
    r = analyse(irregular, v)
    assert len(r.segments) > 5
    assert sum(r.totals_s.values()) == pytest.approx(r.duration_s, abs=1e-12)
    assert r.duration_s == pytest.approx(irregular.time[-1] - irregular.time[0])
    # contiguous tiling: each segment ends where the next starts
    for a, b in zip(r.segments, r.segments[1:], strict=False):
        assert a.end_s == b.start_s
    assert r.segments[0].start_s == irregular.time[0] and r.segments[-1].end_s == irregular.time[-1]
