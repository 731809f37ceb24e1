"""Segments: maximal runs of equal state, with durations from the time stamps.

Segments tile the log: each runs from its first sample to the first sample
of the next segment (the last one to the last sample), so the per-state
totals add up to the log's duration whatever the sampling.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .blocks import BLOCK
from .measures import STATE_NAMES, STATES
from .measures import UNDEFINED as UNDEFINED_CODE


@dataclass(frozen=True)
class Segment:
    """One run of equal state."""

    index: int
    state: str  # under | neutral | over | undefined
    start_s: float
    end_s: float
    first_sample: int
    n_samples: int

    @property
    def duration_s(self) -> float:
        """end_s − start_s [s]."""
        return self.end_s - self.start_s

    def to_dict(self) -> dict[str, float | int | str]:
        """JSON form (times in s)."""
        return {
            "index": self.index,
            "state": self.state,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "duration_s": self.duration_s,
            "samples": self.n_samples,
        }


def segment_ids(codes: NDArray[np.integer]) -> NDArray[np.int64]:
    """Segment number of every sample (0-based), a new one at each change of code."""
    n = codes.size
    ids = np.zeros(n, dtype=np.int64)
    # a running count of the changes, straight into the result, a block at a time (a
    # cumsum of booleans into int64 casts its whole input first: 8 bytes per sample)
    carry = 0
    for lo in range(1, n, BLOCK):
        hi = min(lo + BLOCK, n)
        out = ids[lo:hi]
        np.cumsum(codes[lo:hi] != codes[lo - 1 : hi - 1], out=out)
        out += carry
        carry = int(out[-1])
    return ids


def find_segments(time: NDArray[np.float64], codes: NDArray[np.integer]) -> list[Segment]:
    """Maximal runs of equal state code (see :data:`yawq.measures.STATE_NAMES`)."""
    n = codes.size
    if n == 0:
        return []
    starts = np.flatnonzero(np.concatenate(([True], codes[1:] != codes[:-1])))
    ends = np.concatenate((starts[1:], [n - 1]))
    counts = np.diff(np.concatenate((starts, [n])))
    t_start, t_end = time[starts], time[ends]
    return [
        Segment(i, STATE_NAMES[int(codes[s])], float(t0), float(t1), int(s), int(c))
        for i, (s, t0, t1, c) in enumerate(zip(starts, t_start, t_end, counts, strict=True))
    ]


def totals(segments: list[Segment]) -> dict[str, float]:
    """Seconds spent in each state (all four keys always present)."""
    out = dict.fromkeys(STATES, 0.0)
    for seg in segments:
        out[seg.state] += seg.duration_s
    return out


def longest(segments: list[Segment]) -> dict[str, Segment | None]:
    """The longest segment of each state (the first one on ties), or None."""
    best: dict[str, Segment | None] = dict.fromkeys(STATES)
    for seg in segments:
        cur = best[seg.state]
        if cur is None or seg.duration_s > cur.duration_s:
            best[seg.state] = seg
    return best


def debounce(
    time: NDArray[np.float64],
    codes: NDArray[np.integer],
    min_s: float,
    bridgeable: NDArray[np.bool_] | None = None,
    firm: NDArray[np.bool_] | None = None,
) -> NDArray[np.int8]:
    """Merge runs shorter than ``min_s`` seconds into the preceding run.

    A short under / neutral / over run takes the state of the last run that
    is at least ``min_s`` long (or kept), if that run is defined — unless one
    of its samples is ``firm`` (called well beyond the noise): such a run is
    kept however short. Undefined runs are kept unless every sample of a
    short one is ``bridgeable`` (undefined only because the verdict was within
    the noise or a yaw moment / slip sum crossed zero): such a run takes the
    preceding state like a short defined one. The same rule the other way: a
    short, not firm call after an undefined run whose samples are all
    ``bridgeable`` (a stretch where the verdict cannot be decided) becomes
    undefined too — a call briefer than ``min_s`` inside it is not resolved.
    Undefined runs of any other reason (a gap, missing data) are never spread.
    Vectorised over runs.
    """
    codes8: NDArray[np.int8] = np.asarray(codes, dtype=np.int8)
    codes = codes8
    n = codes.size
    if n == 0 or min_s <= 0:
        return codes8
    starts = np.flatnonzero(np.concatenate(([True], codes[1:] != codes[:-1])))
    ends = np.concatenate((starts[1:], [n - 1]))
    dur = time[ends] - time[starts]
    run_code = codes[starts]
    undefined = run_code == UNDEFINED_CODE
    short = dur < min_s
    movable = short & ~undefined
    if firm is not None:
        movable &= ~_any_in_run(firm, starts)
    undecided = np.zeros(starts.size, dtype=bool)  # undefined runs within the noise
    if bridgeable is not None:
        undecided = undefined & ~_any_in_run(~bridgeable, starts)
        movable |= short & undecided
    k = np.arange(starts.size)
    src = np.maximum.accumulate(np.where(~movable, k, -1))
    take = movable & (src >= 0)
    from_src = np.maximum(src, 0)
    # a defined state spreads over short runs; an undecided stretch over short calls only
    take &= (run_code[from_src] != UNDEFINED_CODE) | (undecided[from_src] & ~undefined)
    new = np.where(take, run_code[from_src], run_code)
    lengths = np.diff(np.append(starts, n))
    merged: NDArray[np.int8] = np.repeat(new.astype(np.int8), lengths)
    return merged


def _any_in_run(mask: NDArray[np.bool_], starts: NDArray[np.intp]) -> NDArray[np.bool_]:
    """Per run (given by its first samples): does any of its samples have ``mask``?"""
    out: NDArray[np.bool_] = np.logical_or.reduceat(mask, starts)
    return out
