"""The vectorised reductions the figures draw from: runs of equal value and the state
bands they make (rasterised per pixel column above :data:`MAX_RUNS` runs), min/max
decimation above :data:`MAX_POINTS` samples, the median of each time column, the table
of events and the rows of their numbers."""

from __future__ import annotations

import math

import numpy as np

from .columns import _CODE

#: Above this many samples lines are min/max-decimated for drawing.
MAX_POINTS = 200_000
#: Buckets (≈ pixel columns) used when decimating.
BUCKETS = 2_000
#: Above this many runs, state bands are rasterised per pixel column.
MAX_RUNS = 20_000
#: rows of event numbers over the first panel; a number that would overlap the one
#: before it in every row is left out (the legend says how many are shown)
LABEL_ROWS = 3
#: on a long log ε and Q are drawn as the median of each of this many time columns
COLUMNS = 700


def runs(codes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Maximal runs of equal value: (first index, first index of the next run, value)."""
    n = codes.size
    if n == 0:
        e = np.zeros(0, dtype=np.int64)
        return e, e, codes[:0]
    starts = np.flatnonzero(np.concatenate(([True], codes[1:] != codes[:-1])))
    nxt = np.concatenate((starts[1:], [n - 1]))
    return starts, nxt, codes[starts]


def _spans(
    time: np.ndarray, codes: np.ndarray, ncodes: int
) -> dict[int, list[tuple[float, float]]]:
    """Per code, the (x0, width) of its bands; a band runs from its first sample to the
    first sample of the next run (the last to the last sample), as segments do."""
    n = time.size
    out: dict[int, list[tuple[float, float]]] = {}
    if n == 0:
        return out
    starts, nxt, vals = runs(codes)
    if starts.size > MAX_RUNS and n > 1 and time[-1] > time[0]:
        # rasterise: majority value of each pixel column
        t0, t1 = time[0], time[-1]
        col = np.minimum(((time - t0) / (t1 - t0) * BUCKETS).astype(np.int64), BUCKETS - 1)
        counts = np.bincount(col * ncodes + codes.astype(np.int64), minlength=BUCKETS * ncodes)
        counts = counts.reshape(BUCKETS, ncodes)
        present = counts.sum(axis=1) > 0
        major = counts.argmax(axis=1)
        edges = t0 + (t1 - t0) * np.arange(BUCKETS + 1) / BUCKETS
        # empty columns take the value of the previous non-empty one
        fill = np.maximum.accumulate(np.where(present, np.arange(BUCKETS), 0))
        major = major[fill]
        cs, _, cv = runs(major)
        x0 = edges[cs]
        x1 = np.concatenate((edges[cs[1:]], [edges[-1]]))
        vals = cv
    else:
        x0, x1 = time[starts], time[nxt]
    for code in np.unique(vals):
        m = vals == code
        out[int(code)] = list(zip(x0[m], (x1 - x0)[m], strict=True))
    return out


def decimate(
    time: np.ndarray, y: np.ndarray, buckets: int = BUCKETS
) -> tuple[np.ndarray, np.ndarray]:
    """Min and max of each of ``buckets`` equal runs of samples, in time order.

    Returns the input unchanged when it has at most :data:`MAX_POINTS` samples.
    NaN samples are ignored; a bucket of NaN only stays a gap.
    """
    n = y.size
    if n <= MAX_POINTS:
        return time, y
    k = math.ceil(n / buckets)
    nb = math.ceil(n / k)
    pad = nb * k - n
    yp = np.concatenate((y, np.full(pad, np.nan))).reshape(nb, k)
    nan = np.isnan(yp)
    lo = np.where(nan, np.inf, yp).argmin(axis=1)
    hi = np.where(nan, -np.inf, yp).argmax(axis=1)
    first = np.minimum(lo, hi)
    second = np.maximum(lo, hi)
    base = np.arange(nb) * k
    idx = np.minimum(np.stack((base + first, base + second), axis=1).ravel(), n - 1)
    yy = y[idx].copy()
    empty = np.repeat(nan.all(axis=1), 2)
    yy[empty] = np.nan
    return time[idx], yy


def _event_table(
    t: np.ndarray, state: np.ndarray, event: np.ndarray
) -> list[tuple[int, float, float, float]]:
    """(event, start, end, over-steer seconds) of every event, from the per-sample columns.

    The over-steer time is the summary's (:mod:`yawq.events`): Σ time[i+1] − time[i]
    over the event's over-steer samples but its last one (a sample lasts until the
    next; the event ends at its last sample)."""
    inside = event >= 0
    if t.size < 2 or not inside.any():
        return []
    dur = np.concatenate((np.diff(t), [0.0]))
    ids = event[inside]
    k = int(ids.max()) + 1
    idx = np.flatnonzero(inside)
    first = np.full(k, -1, np.int64)
    last = np.full(k, -1, np.int64)
    first[ids[::-1]] = idx[::-1]
    last[ids] = idx
    step = dur[inside]
    step[np.searchsorted(idx, last[last >= 0])] = 0.0  # the event's last sample lasts 0
    over = np.bincount(
        ids, weights=np.where(state[inside] == _CODE["over"], step, 0.0), minlength=k
    )
    return [
        (e, float(t[first[e]]), float(t[last[e]]), float(over[e]))
        for e in range(k)
        if first[e] >= 0
    ]


def column_stats(
    t: np.ndarray, y: np.ndarray, columns: int = COLUMNS, min_share: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(column centre, median, minimum, maximum) of the finite values of ``y`` in each
    of ``columns`` equal time columns (NaN where a column has none), vectorised: one
    sort by (column, value). The median only of columns whose finite values are at
    least ``min_share`` of their samples: a column a defined stretch only grazes at its
    edge (ε_n fading through 0) keeps its minimum and maximum, not a median."""
    if t.size < 2 or not t[-1] > t[0]:
        e = np.zeros(0)
        return e, e, e, e
    t0, t1 = float(t[0]), float(t[-1])
    col = np.minimum(((t - t0) / (t1 - t0) * columns).astype(np.int64), columns - 1)
    ok = np.isfinite(y)
    c, v = col[ok], y[ok]
    order = np.lexsort((v, c))
    v = v[order]
    cnt = np.bincount(c, minlength=columns)
    start = np.cumsum(cnt) - cnt
    has = cnt > 0
    med, lo, hi = (np.full(columns, np.nan) for _ in range(3))
    s, k = start[has], cnt[has]
    lo[has] = v[s]
    hi[has] = v[s + k - 1]
    full = has & (cnt >= min_share * np.bincount(col, minlength=columns))
    s, k = start[full], cnt[full]
    med[full] = 0.5 * (v[s + (k - 1) // 2] + v[s + k // 2])
    centre = t0 + (np.arange(columns) + 0.5) * (t1 - t0) / columns
    return centre, med, lo, hi


#: on a long log, a column's median is drawn when at least this share of its samples has
#: a value (ε where the state is defined, Q where reliable)
COLUMN_MIN_SHARE = 0.25


def label_rows(
    events: list[tuple[int, float, float]], t0: float, t1: float, width_px: float,
    rows: int = LABEL_ROWS, char_px: float = 5.5, gap_px: float = 3.0,
) -> list[int | None]:  # fmt: skip
    """The row (0 at the top) of each event's number over an axis ``width_px`` wide,
    first fit: the number goes into the first row where it clears the one before it;
    None where it fits in no row (thinned)."""
    s_per_px = (t1 - t0) / width_px if width_px > 0 and t1 > t0 else 0.0
    end = [-math.inf] * rows
    out: list[int | None] = []
    for e, a, b in events:
        c = 0.5 * (a + b)
        half = 0.5 * (len(str(e)) * char_px + gap_px) * s_per_px
        row = next((r for r in range(rows) if c - half >= end[r]), None)
        if row is not None:
            end[row] = c + half
        out.append(row)
    return out
