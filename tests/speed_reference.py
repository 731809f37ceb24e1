"""The code as it was before issue 15 made it faster, kept as the oracle of
``tests/test_speed_equivalence.py``: the fast versions must give the same
numbers, bit for bit (the summaries are compared byte for byte).

Only what changed is here; the helpers that did not change come from the
package.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from yawq.arrays import F64
from yawq.events import (
    MERGE_GAP_S,
    MIN_CORNER_S,
    OFF_SHARE,
    REVERSAL_GAP_S,
    SMOOTH_S,
    Event,
    Events,
    _direction,
    _longest_over,
    _mark_step,
    _over_runs,
    _runs,
)
from yawq.measures import STATE_NAMES, STATES

# -- yawq.events ---------------------------------------------------------------------------


def moving_average(time: F64, x: F64, window_s: float) -> F64:
    n = x.size
    if n < 3 or window_s <= 0:
        return x.copy()
    dt = float(np.median(np.diff(time)))
    half = round(window_s / dt / 2) if dt > 0 else 0
    if half < 1:
        return x.copy()
    ok = np.isfinite(x)
    cs = np.concatenate(([0.0], np.cumsum(np.where(ok, x, 0.0))))
    cn = np.concatenate(([0], np.cumsum(ok)))
    lo = np.clip(np.arange(n) - half, 0, n)
    hi = np.clip(np.arange(n) + half + 1, 0, n)
    cnt = cn[hi] - cn[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        out: F64 = np.where(cnt > 0, (cs[hi] - cs[lo]) / cnt, np.nan)
    return out


def find_corners(
    time: F64, ay: F64, threshold: float
) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.int8], F64]:
    s = moving_average(time, ay, SMOOTH_S)
    mag = np.where(np.isfinite(s), np.abs(s), 0.0)
    sign = np.sign(np.where(np.isfinite(s), s, 0.0)).astype(np.int8)
    code = np.where(mag >= OFF_SHARE * threshold, sign, 0).astype(np.int8)
    i0, i1, sg = _runs(code)
    if i0.size == 0:
        return i0, i1, sg, np.zeros(0)
    gap = time[i0[1:]] - time[i1[:-1]]
    join = (sg[1:] == sg[:-1]) & (gap < MERGE_GAP_S)
    first = np.flatnonzero(np.concatenate(([True], ~join)))
    last = np.concatenate((first[1:], [i0.size])) - 1
    i0, i1, sg = i0[first], i1[last], sg[first]
    peak = np.maximum.reduceat(mag, i0)
    keep = (peak >= threshold) & (time[i1] - time[i0] >= MIN_CORNER_S)
    return i0[keep], i1[keep], sg[keep], peak[keep]


def find_events(
    time: F64,
    ay: F64,
    state: NDArray[np.int8],
    q: F64,
    q_reliable: NDArray[np.bool_],
    threshold: float,
    step_time: float | None = None,
) -> Events:
    n = time.size
    i0, i1, sg, peak = find_corners(time, ay, threshold)
    gap = time[i0[1:]] - time[i1[:-1]]
    reversal = np.concatenate(([False], (sg[1:] != sg[:-1]) & (gap <= REVERSAL_GAP_S)))[: i0.size]
    spans = [
        (int(a), int(b), "reversal" if rev else "corner", _direction(int(g)), float(p))
        for a, b, g, p, rev in zip(i0, i1, sg, peak, reversal, strict=True)
    ]
    if step_time is not None and n:
        spans = _mark_step(time, moving_average(time, ay, SMOOTH_S), spans, step_time)
    sample_event = np.full(n, -1, dtype=np.int32)
    dur = np.concatenate((np.diff(time), [0.0]))
    cum = {
        name: np.concatenate(([0.0], np.cumsum(np.where(state == code, dur, 0.0))))
        for code, name in STATE_NAMES.items()
    }
    over_first, over_last = _over_runs(state)
    dev = np.where(q_reliable, np.abs(q - 1.0), np.nan)
    events: list[Event] = []
    for idx, (a, b, kind, direction, pk) in enumerate(spans):
        sample_event[a : b + 1] = idx
        totals = {s: float(cum[s][b] - cum[s][a]) for s in STATES}
        window = dev[a : b + 1]
        peak_dev = float(np.nanmax(window)) if np.isfinite(window).any() else None
        ep = _longest_over(time, a, b, over_first, over_last)
        events.append(
            Event(idx, kind, direction, float(time[a]), float(time[b]), pk, totals, ep, peak_dev)
        )
    return Events(events, sample_event)
