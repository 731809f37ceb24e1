"""Events: the manoeuvres of a log, each with its own verdict (``docs/method.md`` § 14).

A long log is a sequence of manoeuvres; thousands of short segments say
little, the share of each state *per corner* says a lot. Events are found
on the lateral acceleration a_y = (F_yf + F_yr)/m of the analysis (so for
any force source), smoothed over :data:`SMOOTH_S`:

- a **corner** is a stretch where |a_y| stays above half the corner threshold
  with one sign and reaches the threshold (``Options.event_ay``, default
  1 m/s²), lasting at least :data:`MIN_CORNER_S`; corners of one sign closer
  than :data:`MERGE_GAP_S` are one corner;
- a **reversal** is a corner entered within :data:`REVERSAL_GAP_S` of the end
  of one of the other sign — the second half of a lane change, an S-bend, a
  slalom, where transient over-steer shows at the entry;
- a **step** is the corner that a step steer (found or declared by the
  classic metrics) starts, from the step time on.

Events never overlap; every sample carries the number of its event in the
annotated table's ``event`` column (−1 outside every event). Per event:
the time and share of each state, the longest over-steer episode within it
and where it lies (entry / mid / exit third, or throughout), the peak |Q − 1| of the
reliable samples and the peak |a_y|.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .arrays import F64
from .blocks import all_finite, blockwise, median
from .measures import OVER, STATE_NAMES, STATES

SMOOTH_S = 0.2  # s, moving-average window on a_y before the thresholds
MIN_CORNER_S = 0.5  # s, a shorter excursion is not a corner
MERGE_GAP_S = 0.5  # s, corners of one sign closer than this are one corner
REVERSAL_GAP_S = 1.0  # s, opposite corners closer than this form a reversal
OFF_SHARE = 0.5  # a corner lasts while |a_y| stays above this share of the threshold


@dataclass(frozen=True)
class Episode:
    """The longest over-steer run within an event."""

    start_s: float
    end_s: float
    phase: str  # entry | mid | exit: the third of the event its middle lies in; throughout
    # when it covers more than two thirds of the event

    @property
    def duration_s(self) -> float:
        """end_s − start_s [s]."""
        return self.end_s - self.start_s


@dataclass(frozen=True)
class Event:
    """One manoeuvre and what the verdict was during it (times in s)."""

    index: int
    kind: str  # corner | reversal | step
    direction: str  # left | right (ISO: a_y > 0 is a left turn)
    start_s: float
    end_s: float
    peak_ay: float  # m/s², the largest |a_y| (smoothed)
    totals_s: dict[str, float]  # every state
    longest_over: Episode | None
    peak_q_deviation: float | None  # max |Q − 1| over the reliable samples, None if none

    @property
    def duration_s(self) -> float:
        """end_s − start_s [s]."""
        return self.end_s - self.start_s

    @property
    def defined_s(self) -> float:
        """Time in a defined state [s]."""
        return self.duration_s - self.totals_s["undefined"]

    def fraction(self, state: str) -> float | None:
        """Time in ``state`` / defined time of the event (None where nothing is defined)."""
        d = self.defined_s
        return self.totals_s[state] / d if d > 0 else None

    @property
    def span(self) -> tuple[float, float]:
        """(start_s, end_s)."""
        return (self.start_s, self.end_s)


@dataclass(frozen=True)
class Events:
    """The events of a log and the event number of every sample."""

    events: list[Event]
    sample_event: NDArray[np.int32]  # event index per sample, −1 outside


def moving_average(time: F64, x: F64, window_s: float, *, overwrite_input: bool = False) -> F64:
    """Centred moving average over ``window_s`` (NaN counts as absent), via cumulative sums.

    Sample i averages the finite samples ``i − h … i + h`` (clipped to the log),
    h = round(window_s / median step / 2). The window sums are differences of
    one cumulative sum: on a long finite log (:data:`_BLOCKED_FROM` samples) it is
    made block by block, each block beside the one before it (the window reaches
    back one block at most), so no full-length sum exists; otherwise a whole one
    is kept, with the counts of finite samples beside it where some are not.
    ``overwrite_input``: the averages may be written over ``x`` (each sample is
    read into the sums before its average is written).
    """
    n = x.size
    if n < 3 or window_s <= 0:
        return x.copy()
    dt = _median_step(time)
    half = round(window_s / dt / 2) if dt > 0 else 0
    if half < 1:
        return x.copy()
    if n >= _BLOCKED_FROM and n > 2 * half and all_finite(x):
        return _blocked_average(x, half, x if overwrite_input else np.empty(n))
    out = x if overwrite_input else np.empty(n)
    ok = np.isfinite(x)
    finite = bool(ok.all())
    if not finite:  # out holds the finite values, 0 elsewhere, until it holds the averages
        np.copyto(out, x)
        out[~ok] = 0.0
    cs = np.empty(n + 1)
    cs[0] = 0.0
    np.cumsum(x if finite else out, out=cs[1:])
    cn: NDArray[np.intp] | None = None
    if not finite:
        cn = np.empty(n + 1, dtype=np.intp)
        cn[0] = 0
        np.cumsum(ok, out=cn[1:])
    w = 2 * half + 1
    if n > 2 * half:  # interior: the whole window inside the log
        inner = slice(half, n - half)
        np.subtract(cs[w:], cs[: n + 1 - w], out=out[inner])
        if cn is None:
            out[inner] /= w
        else:
            cnt = cn[w:] - cn[: n + 1 - w]
            with np.errstate(invalid="ignore", divide="ignore"):
                out[inner] = np.where(cnt > 0, out[inner] / cnt, np.nan)
    # the ends: windows clipped to the log (every sample when there is no interior)
    edge = np.arange(n) if n <= 2 * half else np.r_[0:half, n - half : n]
    lo = np.clip(edge - half, 0, n)
    hi = np.clip(edge + half + 1, 0, n)
    ecnt = (hi - lo) if cn is None else (cn[hi] - cn[lo])
    with np.errstate(invalid="ignore", divide="ignore"):
        out[edge] = np.where(ecnt > 0, (cs[hi] - cs[lo]) / ecnt, np.nan)
    return out


def _median_step(time: F64) -> float:
    """``float(np.median(np.diff(time)))``, the steps made and counted block by block."""
    m = time.size - 1
    return median(lambda i: np.diff(time[i * _BLOCK : min((i + 1) * _BLOCK, m) + 1]),
                  -(-m // _BLOCK))  # fmt: skip


def _blocked_average(x: F64, half: int, out: F64) -> F64:
    """:func:`moving_average` of a finite ``x`` longer than the window ``w = 2·half + 1``.

    cs[k] = x[0] + … + x[k−1], summed in sample order as one np.cumsum does, is made
    a block of B ≥ w samples at a time after the block before it, in one buffer
    ``buf`` holding cs[base … base + 2B] (base = the block's start − B): the interior
    average of sample k − half − 1 is (cs[k] − cs[k − w]) / w, and k − w lies in
    the buffer. The clipped windows of the first and last ``half`` samples use the
    first and last w + 1 sums, kept aside. ``out`` may be ``x``: a block's averages
    go to samples before its end, whose values are in the sums already.
    """
    n, w = x.size, 2 * half + 1
    size = max(_BLOCK, w)
    buf = np.empty(2 * size + 1)
    head = tail = buf[:0]
    for lo in range(0, n, size):
        hi = min(lo + size, n)
        base = lo - size  # buf[j] is cs[base + j]
        cur = buf[size : size + hi - lo + 1]  # cs[lo … hi]
        if lo == 0:
            cur[0] = 0.0
            np.cumsum(x[:hi], out=cur[1:])  # cs[1] is x[0] itself, as in one cumsum
            head = cur[: w + 1].copy()
        else:  # the carry cs[lo] (already at cur[0]) added first, then the block in order
            cur[1:] = x[lo:hi]
            np.cumsum(cur, out=cur)
        k0 = max(lo + 1, w)  # the new sums cs[k0 … hi] that close an interior window
        if k0 <= hi:
            dst = out[k0 - half - 1 : hi - half]
            np.subtract(buf[k0 - base : hi - base + 1], buf[k0 - w - base : hi - w - base + 1],
                        out=dst)  # fmt: skip
            dst /= w
        if hi == n:
            tail = buf[n - w - base : n - base + 1].copy()  # cs[n − w … n]
        else:
            buf[: size + 1] = buf[size:]  # this block's sums become the ones before
    # the ends: the first half windows clipped at 0, the last at n (cs[n] = tail[-1])
    j = np.arange(half)
    np.divide(head[j + half + 1] - head[0], (j + half + 1).astype(np.intp), out=out[:half])
    jj = np.arange(n - half, n)
    lo_k = jj - half  # cs index of each window's start, in [n − w + 1, n − half)
    np.divide(tail[-1] - tail[lo_k - (n - w)], (n - lo_k).astype(np.intp), out=out[n - half :])
    return out


def _changes(x: NDArray[np.int8] | NDArray[np.bool_]) -> NDArray[np.intp]:
    """The samples i ≥ 1 where x[i] ≠ x[i − 1], found block by block (no full-length mask)."""
    n = x.size
    found = [np.flatnonzero(x[lo : min(lo + _BLOCK, n)] != x[lo - 1 : min(lo + _BLOCK, n) - 1]) + lo
             for lo in range(1, n, _BLOCK)]  # fmt: skip
    return np.concatenate(found) if found else np.zeros(0, dtype=np.intp)


def _runs(code: NDArray[np.int8]) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.int8]]:
    """(first sample, last sample, code) of each maximal run of equal non-zero code."""
    n = code.size
    if n == 0:
        e = np.zeros(0, dtype=np.intp)
        return e, e, code[:0]
    starts = np.concatenate(([0], _changes(code)))
    ends = np.concatenate((starts[1:], [n])) - 1
    keep = code[starts] != 0
    return starts[keep], ends[keep], code[starts[keep]]


def find_corners(
    time: F64, ay: F64, threshold: float
) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.int8], F64]:
    """Corners: (first sample, last sample, sign, peak |a_y|) of each, in time order."""
    return _corners(time, moving_average(time, ay, SMOOTH_S), threshold)


def _corners(
    time: F64, s: F64, threshold: float
) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.int8], F64]:
    """:func:`find_corners` of the smoothed a_y ``s``."""
    off = OFF_SHARE * threshold
    finite = all_finite(s)
    if off > 0 and finite:  # the usual case: two comparisons, block by block

        def kernel(b: F64) -> NDArray[np.int8]:
            out: NDArray[np.int8] = (b >= off).view(np.int8) - (b <= -off).view(np.int8)
            return out

        code: NDArray[np.int8] = blockwise(kernel, s, dtypes=(np.int8,))
    else:
        mag = np.where(np.isfinite(s), np.abs(s), 0.0)
        sign = np.sign(np.where(np.isfinite(s), s, 0.0)).astype(np.int8)
        code = np.where(mag >= off, sign, 0).astype(np.int8)
    i0, i1, sg = _runs(code)
    if i0.size == 0:
        return i0, i1, sg, np.zeros(0)
    # merge runs of one sign separated by short gaps (a brief dip below the off level)
    gap = time[i0[1:]] - time[i1[:-1]]
    join = (sg[1:] == sg[:-1]) & (gap < MERGE_GAP_S)
    first = np.flatnonzero(np.concatenate(([True], ~join)))
    last = np.concatenate((first[1:], [i0.size])) - 1
    i0, i1, sg = i0[first], i1[last], sg[first]
    # between a span's end and the next span's start |a_y| is below the off level, so the
    # maximum up to the next start is the span's own peak; and within a span of one sign,
    # where the samples of the other sign stay below the off level, the largest |a_y| is the
    # largest (left) or the smallest (right) a_y: no |a_y| array (non-finite counts as 0)
    at = i0 - i0[0]
    tail = s[i0[0] :]
    if finite or all_finite(tail):
        peak = np.where(sg > 0, np.maximum.reduceat(tail, at), -np.minimum.reduceat(tail, at))
    else:
        mag = np.where(np.isfinite(tail), np.abs(tail), 0.0)
        peak = np.maximum.reduceat(mag, at)
    keep = (peak >= threshold) & (time[i1] - time[i0] >= MIN_CORNER_S)
    return i0[keep], i1[keep], sg[keep], peak[keep]


def _direction(sign: int) -> str:
    return "left" if sign > 0 else "right"


def find_events(
    time: F64,
    ay: F64,
    state: NDArray[np.int8],
    q: F64,
    q_reliable: NDArray[np.bool_],
    threshold: float,
    step_time: float | None = None,
    *,
    overwrite_ay: bool = False,
) -> Events:
    """The events of one analysed log (see the module docstring).

    The cost beyond the smoothing and thresholding of a_y is proportional to
    what is found: the per-state times come from cumulative sums over each
    state's own samples, taken only at the events' ends, and the |Q − 1| peak
    from each event's own samples. ``overwrite_ay``: the smoothed a_y may be
    written over ``ay`` (the pipeline's own array: no second one).
    """
    n = time.size
    smooth = moving_average(time, ay, SMOOTH_S, overwrite_input=overwrite_ay)
    i0, i1, sg, peak = _corners(time, smooth, threshold)
    # a corner entered straight from one of the other sign is (the second half of) a reversal
    gap = time[i0[1:]] - time[i1[:-1]]
    reversal = np.concatenate(([False], (sg[1:] != sg[:-1]) & (gap <= REVERSAL_GAP_S)))[: i0.size]
    spans = [
        (int(a), int(b), "reversal" if rev else "corner", _direction(int(g)), float(p))
        for a, b, g, p, rev in zip(i0, i1, sg, peak, reversal, strict=True)
    ]
    if step_time is not None and n:
        spans = _mark_step(time, smooth, spans, step_time)
    sample_event = np.full(n, -1, dtype=np.int32)
    if not spans:
        return Events([], sample_event)
    ends = np.array([(a, b) for a, b, *_ in spans], dtype=np.intp)
    cum = _state_time_at(time, state, ends.ravel())
    over_first, over_last = _over_runs(state)
    events: list[Event] = []
    for idx, (a, b, kind, direction, pk) in enumerate(spans):
        sample_event[a : b + 1] = idx
        totals = {s: float(cum[s][2 * idx + 1] - cum[s][2 * idx]) for s in STATES}
        ep = _longest_over(time, a, b, over_first, over_last)
        dev = np.abs(q[a : b + 1][q_reliable[a : b + 1]] - 1.0)
        peak_dev = float(np.nanmax(dev)) if np.isfinite(dev).any() else None
        events.append(
            Event(idx, kind, direction, float(time[a]), float(time[b]), pk, totals, ep, peak_dev)
        )
    return Events(events, sample_event)


#: samples per block of :func:`_state_time_at`, the moving average and the scans
_BLOCK = 1 << 16
#: from this length on the moving average sums block by block: its full-length sum
#: (16 MB and more) would cost more in fresh pages than the blocks in copies
_BLOCKED_FROM = 1 << 21


def _state_time_at(time: F64, state: NDArray[np.int8], at: NDArray[np.intp]) -> dict[str, F64]:
    """Per state, the time spent in it before each sample of ``at``: Σ over the samples
    i < k of that state of time[i+1] − time[i] (the last sample lasts 0).

    Summed in sample order over the state's own samples, block by block, each
    block's sum carried into the next: the same numbers as a cumulative sum over
    the whole log with zeros elsewhere (adding 0.0 changes nothing), with no
    temporary larger than a block.
    """
    n = time.size
    order = np.argsort(at, kind="stable")
    where = at[order]
    carry = dict.fromkeys(STATE_NAMES, 0.0)
    found = {code: np.zeros(at.size) for code in STATE_NAMES}
    dur = np.empty(_BLOCK)
    for lo in range(0, n, _BLOCK):
        hi = min(lo + _BLOCK, n)
        d = dur[: hi - lo]
        m = min(hi, n - 1) - lo  # steps within the log; the last sample lasts 0
        np.subtract(time[lo + 1 : lo + 1 + m], time[lo : lo + m], out=d[:m])
        d[m:] = 0.0
        a, b = np.searchsorted(where, (lo, hi))
        blk = state[lo:hi]
        for code in STATE_NAMES:
            idx = np.flatnonzero(blk == code)
            cs = np.empty(idx.size + 1)
            cs[0] = carry[code]
            np.cumsum(np.concatenate(([carry[code]], d[idx])), out=cs)
            if b > a:
                found[code][order[a:b]] = cs[np.searchsorted(idx, where[a:b] - lo)]
            carry[code] = float(cs[-1])
    return {name: found[code] for code, name in STATE_NAMES.items()}


def _mark_step(
    time: F64, ay: F64, spans: list[tuple[int, int, str, str, float]], step_time: float
) -> list[tuple[int, int, str, str, float]]:
    """The corner a step steer starts becomes a ``step`` event from the step time on;
    a step whose response stays below the corner threshold is an event of its own,
    up to the next event or the end of the log."""
    n = time.size
    t0 = min(int(np.searchsorted(time, step_time)), n - 1)
    for i, (a, b, kind, direction, pk) in enumerate(spans):
        if b >= t0 and time[a] - step_time <= MIN_CORNER_S * 2 and kind == "corner":
            prev_end = spans[i - 1][1] if i > 0 else -1
            spans[i] = (max(min(a, t0), prev_end + 1), b, "step", direction, pk)
            return spans
    after = [i for i, sp in enumerate(spans) if sp[0] > t0]
    if any(sp[0] <= t0 <= sp[1] for sp in spans):
        return spans  # inside another event
    end = spans[after[0]][0] - 1 if after else n - 1
    if end <= t0:
        return spans
    window = ay[t0 : end + 1]
    finite = window[np.isfinite(window)]
    mean = float(finite.mean()) if finite.size else 0.0
    peak = float(np.abs(finite).max()) if finite.size else 0.0
    spans.append((t0, end, "step", "left" if mean >= 0 else "right", peak))
    spans.sort()
    return spans


def _over_runs(state: NDArray[np.int8]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """(first sample, first sample after) of each over-steer run."""
    n = state.size
    if n == 0:
        e = np.zeros(0, dtype=np.intp)
        return e, e
    is_over: NDArray[np.bool_] = blockwise(lambda b: b == OVER, state, dtypes=(bool,))
    at = _changes(is_over)  # where a run starts or ends
    up = is_over[at]
    first, after = at[up], at[~up]
    if is_over[0]:
        first = np.concatenate(([0], first))
    if is_over[-1]:
        after = np.concatenate((after, [n]))
    return first, after


def _longest_over(
    time: F64, a: int, b: int, first: NDArray[np.intp], after: NDArray[np.intp]
) -> Episode | None:
    """The longest over-steer run within samples a..b (runs clipped to the event), or None.

    A run lasts from its first sample to the first sample after it (the tiling
    rule of segments), clipped to the event's span.
    """
    lo = int(np.searchsorted(after, a, side="right"))
    hi = int(np.searchsorted(first, b, side="left"))
    if hi <= lo:
        return None
    f = np.maximum(first[lo:hi], a)
    e = np.minimum(after[lo:hi], b)
    d = time[e] - time[f]
    if not (d > 0).any():
        return None
    k = int(np.argmax(d))
    t_a, t_b = float(time[f[k]]), float(time[e[k]])
    span = float(time[b] - time[a])
    rel = ((t_a + t_b) / 2.0 - float(time[a])) / span if span > 0 else 0.5
    if span > 0 and (t_b - t_a) > 2.0 / 3.0 * span:
        phase = "throughout"
    else:
        phase = "entry" if rel < 1.0 / 3.0 else ("exit" if rel > 2.0 / 3.0 else "mid")
    return Episode(t_a, t_b, phase)
