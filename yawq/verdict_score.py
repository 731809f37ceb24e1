"""How far an analysed log's states are from the truth's, on one time base.

The truth is the state per sample of a noise-free run (true axle forces and
kinematics), the analysed states those yawq computed from a logged, noisy
version of the same drive. Durations follow ``docs/method.md`` § 6: a
sample's state lasts from its stamp to the next one (the last sample lasts
0 s), so the shares below are of the log's duration on any sampling.

- ``wrong_share``: among the samples that both call decisive (under or
  over), the share where they disagree (one under, the other over). A
  count of samples, not of time.
- ``decisive_recall``: the share of the truth's decisive time (under or
  over) that the analysis calls the same;
- ``cornering_recall``: the same where the truth's |a_y| ≥ 0.5 m/s²
  (:data:`CORNERING_AY`), the time a verdict should be called; straight
  running, where the truth's call hangs on nothing, may be ``uncertain``.
- ``over_share_*``: over-steer time over defined (not ``undefined``) time.
- ``undefined_share_*``: undefined time over the log's duration.
- ``segments_*``: maximal runs of equal state (all four states, as in
  :func:`yawq.segments.find_segments`), and their ratio analysed / truth.

A share whose denominator is empty is NaN.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .arrays import F64
from .errors import InputError
from .measures import OVER, UNDEFINED, UNDER

if TYPE_CHECKING:
    from .pipeline import Result


@dataclass(frozen=True)
class VerdictScore:
    """The figures of one analysed log against its truth (see the module docstring)."""

    n_samples: int
    duration_s: float
    n_both_decisive: int  # samples that both call under or over
    wrong_share: float  # -, of n_both_decisive, one under and the other over
    decisive_recall: float  # -, of the truth's under/over time, called the same
    cornering_recall: float  # -, the same where the truth's |a_y| ≥ CORNERING_AY
    over_share_truth: float  # -, of the truth's defined time
    over_share_analysed: float  # -, of the analysis' defined time
    undefined_share_truth: float  # -, of the duration
    undefined_share_analysed: float  # -, of the duration
    segments_truth: int
    segments_analysed: int
    segment_ratio: float  # segments_analysed / segments_truth

    def to_dict(self) -> dict[str, float | int]:
        """JSON form."""
        return asdict(self)


#: m/s², the lateral acceleration from which a sample counts as cornering
CORNERING_AY = 0.5


def sample_durations(time: F64) -> F64:
    """Seconds each sample's state lasts: to the next stamp, 0 for the last."""
    t = np.asarray(time, dtype=np.float64)
    return np.concatenate((np.diff(t), [0.0])) if t.size else np.zeros(0)


def _ratio(num: float, den: float) -> float:
    return num / den if den > 0 else math.nan


def count_segments(codes: NDArray[np.integer]) -> int:
    """Number of maximal runs of equal state code."""
    c = np.asarray(codes)
    return int(c.size and 1 + np.count_nonzero(c[1:] != c[:-1]))


def score_states(
    time: F64,
    truth: NDArray[np.integer],
    analysed: NDArray[np.integer],
    ay: F64 | None = None,
) -> VerdictScore:
    """Score ``analysed`` state codes against ``truth`` (codes of
    :class:`yawq.measures.State`: UNDER, NEUTRAL, OVER, UNDEFINED), sample by sample;
    ``ay`` is the truth's lateral acceleration (without it ``cornering_recall`` is NaN)."""
    t = np.asarray(time, dtype=np.float64)
    s_t, s_a = np.asarray(truth), np.asarray(analysed)
    if not (t.ndim == s_t.ndim == s_a.ndim == 1 and t.size == s_t.size == s_a.size):
        raise InputError("time, truth and analysed states must be 1-d arrays of one length")
    dur = sample_durations(t)
    dec_t = (s_t == UNDER) | (s_t == OVER)
    dec_a = (s_a == UNDER) | (s_a == OVER)
    both = dec_t & dec_a
    n_both = int(np.count_nonzero(both))
    n_wrong = int(np.count_nonzero(both & (s_t != s_a)))
    total = float(dur.sum())
    def_t, def_a = s_t != UNDEFINED, s_a != UNDEFINED
    seg_t, seg_a = count_segments(s_t), count_segments(s_a)
    corner_recall = math.nan
    if ay is not None:
        corner = dec_t & (np.abs(np.asarray(ay)) >= CORNERING_AY)
        corner_recall = _ratio(float(dur[corner & (s_a == s_t)].sum()), float(dur[corner].sum()))
    return VerdictScore(
        n_samples=int(t.size),
        duration_s=total,
        n_both_decisive=n_both,
        wrong_share=_ratio(n_wrong, n_both),
        decisive_recall=_ratio(float(dur[dec_t & (s_a == s_t)].sum()), float(dur[dec_t].sum())),
        cornering_recall=corner_recall,
        over_share_truth=_ratio(float(dur[s_t == OVER].sum()), float(dur[def_t].sum())),
        over_share_analysed=_ratio(float(dur[s_a == OVER].sum()), float(dur[def_a].sum())),
        undefined_share_truth=_ratio(float(dur[~def_t].sum()), total),
        undefined_share_analysed=_ratio(float(dur[~def_a].sum()), total),
        segments_truth=seg_t,
        segments_analysed=seg_a,
        segment_ratio=_ratio(seg_a, seg_t),
    )


def score_results(truth: Result, analysed: Result) -> VerdictScore:
    """:func:`score_states` of two :func:`yawq.pipeline.analyse` results of one drive."""
    t_t, t_a = truth.signals.time, analysed.signals.time
    if t_t.shape != t_a.shape or not np.allclose(t_t, t_a, rtol=0.0, atol=1e-9):
        raise InputError("the truth and the analysed log are not on the same time base")
    ay = truth.signals.channels.get("ay")
    return score_states(t_t, truth.state, analysed.state, ay)
