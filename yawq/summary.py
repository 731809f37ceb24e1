"""The typed per-log summary: what a log came to, independent of how it is shown.

:class:`Summary` is built from a :class:`~yawq.pipeline.Result` by
:func:`summarise`; the JSON object, the Markdown text and the HTML page are
rendered from it (:mod:`yawq.report` is the only module that spells JSON
keys, including the reverse direction :func:`yawq.report.summary_from_json`
for summaries read back from files). Criteria evaluate a Summary.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from . import __version__
from .assessment import Assessment, assess
from .events import Event
from .laps import Lap, laps_of
from .measures import STATES
from .segments import Segment, longest
from .signals import Provenance

if TYPE_CHECKING:
    from .metrics.classic import ClassicMetrics
    from .pipeline import Result

SCHEMA_VERSION = 1


@dataclass(frozen=True)
class SegmentSummary:
    """One segment as reported: a run of equal state, times in s."""

    index: int
    state: str  # under | neutral | over | undefined
    start_s: float
    end_s: float
    duration_s: float
    samples: int

    @classmethod
    def of(cls, seg: Segment) -> SegmentSummary:
        """From a :class:`~yawq.segments.Segment` of the analysis."""
        return cls(seg.index, seg.state, seg.start_s, seg.end_s, seg.duration_s, seg.n_samples)

    @property
    def span(self) -> tuple[float, float]:
        """(start_s, end_s)."""
        return (self.start_s, self.end_s)


@dataclass(frozen=True)
class Settings:
    """Every choice that changed the result (also the Parquet ``yawq.settings``)."""

    yawq_version: str
    file: str
    vehicle: dict[str, Any]  # Vehicle.to_dict()
    epsilon: float
    options: dict[str, Any]  # Options.to_dict()
    option_units: dict[str, str]
    forces: dict[str, Any]  # method and its details
    gap_threshold_s: float | None
    time_origin_s: float
    provenance: Provenance
    thresholds: dict[str, Any] | None = None  # Thresholds.to_dict(): the floors used


@dataclass
class Summary:
    """One analysed log: totals, shares, longest runs, segments, reasons, warnings."""

    settings: Settings | None  # None for a partial summary read back from JSON
    samples: int
    duration_s: float
    defined_s: float
    totals_s: dict[str, float]  # every state, seconds
    fractions_of_defined: dict[str, float | None]  # under / neutral / over
    longest: dict[str, SegmentSummary | None]  # every state
    #: undefined samples by primary reason (yawq.pipeline.PRIMARY_REASONS): they add up
    #: to undefined_samples_total
    undefined_samples: dict[str, int]
    undefined_samples_total: int
    q_unreliable_samples: int
    classic: ClassicMetrics | None
    segments: list[SegmentSummary]
    warnings: list[str]
    events: list[Event] = field(default_factory=list)
    file: str = "<log>"
    schema: int = SCHEMA_VERSION
    classic_read_back: dict[str, Any] | None = None  # the JSON entry of a summary read back
    extra: dict[str, Any] = field(default_factory=dict)  # JSON keys of a newer schema, kept
    #: samples with a state from the minimum-segment rule, not their own (``bridged``)
    bridged_samples: int = 0
    laps: list[Lap] = field(default_factory=list)  # from a logger's beacon markers

    @property
    def called_samples(self) -> int:
        """Samples with a state of their own: neither bridged nor undefined."""
        return self.samples - self.bridged_samples - self.undefined_samples_total

    def fraction(self, state: str) -> float | None:
        """Time in ``state`` / defined time (None where not defined)."""
        return self.fractions_of_defined.get(state)

    @property
    def assessment(self) -> Assessment:
        """Whether the log can support a verdict (:func:`yawq.assessment.assess`)."""
        return assess(self)


def settings_of(result: Result) -> Settings:
    """The settings of one analysis."""
    sig = result.signals
    gap = result.gap_threshold_s
    return Settings(
        yawq_version=__version__,
        file=sig.source,
        vehicle=result.vehicle.to_dict(),
        epsilon=result.options.epsilon,
        options=result.options.to_dict(),
        option_units=dict(result.options.UNITS),
        forces={"method": result.forces.method, **result.forces.details},
        gap_threshold_s=gap if np.isfinite(gap) else None,
        time_origin_s=sig.time_origin,
        provenance=sig.provenance,
        thresholds=None if result.thresholds is None else result.thresholds.to_dict(),
    )


def summarise(result: Result) -> Summary:
    """The summary of one analysis (times in s)."""
    tot = result.totals_s
    duration = result.duration_s
    defined = duration - tot["undefined"]
    best = longest(result.segments)
    n = len(result.signals)
    # Q is flagged on the called samples only: called = reliable + unreliable (q_reliable
    # is false wherever a sample is bridged or undefined)
    called = n - result.n_undefined - result.n_bridged
    summ = Summary(
        settings=settings_of(result),
        file=result.signals.source,
        samples=n,
        duration_s=duration,
        defined_s=defined,
        totals_s=tot,
        fractions_of_defined={s: (tot[s] / defined if defined > 0 else None) for s in STATES[:3]},
        longest={s: (None if seg is None else SegmentSummary.of(seg)) for s, seg in best.items()},
        undefined_samples=dict(result.undefined_counts),
        undefined_samples_total=result.n_undefined,
        bridged_samples=result.n_bridged,
        q_unreliable_samples=called - int(np.count_nonzero(result.q_reliable)),
        classic=result.classic,
        segments=[SegmentSummary.of(s) for s in result.segments],
        warnings=list(result.warnings),
        events=[] if result.events is None else list(result.events.events),
        extra={"notes": list(result.notes)},  # checks that could not run (yawq.plausibility)
        laps=laps_of(result),
    )
    a = summ.assessment
    if not a.assessable:  # first, where every output lists the warnings
        summ.warnings.insert(0, f"not assessable: {a.why}; every criterion fails on this log")
    return summ
