"""Whether a log, and each of its events, can support a verdict.

A verdict is only as good as the time it rests on. Where the noise and the
constant errors (:mod:`yawq.uncertainty`) leave too little decided — a
highway drive in a straight line, a straight on a track — the shares of
under- and over-steer are the shares of a few stray seconds, and a CI gate
that passed on them would mean nothing. So a log is **assessable** when

- at least :data:`MIN_DECIDED_S` of it is decided (under, neutral or over), and
- that is at least :data:`MIN_DECIDED_SHARE` of its duration, or at least
  :data:`MIN_DECIDED_IN_EVENTS_S` of decided time lies inside its events
  (a long log with few corners is still judged on its corners);

an event is assessable when at least :data:`EVENT_MIN_DECIDED_SHARE` of it is
decided. A log that is not assessable says so first in every output, and
every criterion on it fails (:mod:`yawq.criteria`); the per-event criteria
judge the assessable events only.

Everything here is computed from a :class:`~yawq.summary.Summary`, so a
summary read back from its JSON is judged the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .events import Event
    from .summary import Summary

MIN_DECIDED_S = 1.0  # s
MIN_DECIDED_SHARE = 0.25  # of the duration
MIN_DECIDED_IN_EVENTS_S = 10.0  # s
EVENT_MIN_DECIDED_SHARE = 0.3  # of the event's duration

#: the decided states (yawq.measures.STATES[:3], spelt here: criteria import this module
#: at the command line's start-up, which loads no numpy)
DECIDED = ("under", "neutral", "over")


def event_assessable(e: Event) -> bool:
    """At least :data:`EVENT_MIN_DECIDED_SHARE` of the event is decided."""
    return e.duration_s > 0 and e.defined_s >= EVENT_MIN_DECIDED_SHARE * e.duration_s


@dataclass(frozen=True)
class Assessment:
    """What a log's verdict rests on (times in s)."""

    assessable: bool
    reasons: tuple[str, ...]  # why not (empty when assessable)
    decided_s: float
    decided_share: float  # of the duration
    decided_in_events_s: float
    events: int
    events_assessable: int
    #: decided time outside every event, per state: straight running and links
    outside_events_s: dict[str, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {
            "assessable": self.assessable,
            "reasons": list(self.reasons),
            "decided_s": self.decided_s,
            "decided_share": self.decided_share,
            "decided_in_events_s": self.decided_in_events_s,
            "events": self.events,
            "events_assessable": self.events_assessable,
            "outside_events_s": self.outside_events_s,
        }

    @property
    def why(self) -> str:
        """The reasons as one phrase."""
        return "; ".join(self.reasons)


def assess(s: Summary) -> Assessment:
    """The assessment of one summarised log (see the module docstring)."""
    duration = max(s.duration_s, 0.0)
    decided = max(s.defined_s, 0.0)
    share = decided / duration if duration > 0 else 0.0
    in_events = {k: sum(e.totals_s.get(k, 0.0) for e in s.events) for k in DECIDED}
    decided_in_events = sum(in_events.values())
    outside = {k: max(s.totals_s.get(k, 0.0) - in_events[k], 0.0) for k in DECIDED}
    n_ok = sum(event_assessable(e) for e in s.events)
    reasons: list[str] = []
    if decided <= 0:
        reasons.append("no defined time (every sample is undefined)")
    elif decided < MIN_DECIDED_S:
        reasons.append(f"only {decided:.2f} s decided (needs {MIN_DECIDED_S:g} s)")
    elif share < MIN_DECIDED_SHARE and decided_in_events < MIN_DECIDED_IN_EVENTS_S:
        reasons.append(
            f"only {100 * share:.0f} % of the {duration:.1f} s decided (needs "
            f"{100 * MIN_DECIDED_SHARE:.0f} %, or {MIN_DECIDED_IN_EVENTS_S:g} s decided in "
            f"corners: {decided_in_events:.1f} s in {len(s.events)} event(s)); too little "
            "cornering beyond the noise and the tolerances"
        )
    return Assessment(
        assessable=not reasons,
        reasons=tuple(reasons),
        decided_s=decided,
        decided_share=share,
        decided_in_events_s=decided_in_events,
        events=len(s.events),
        events_assessable=n_ok,
        outside_events_s=outside,
    )
