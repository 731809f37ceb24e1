"""Laps from a data logger's beacon markers: the time per state in each lap.

A logger export (AiM, MoTeC: :mod:`yawq.io.logger_csv`) lists the times at which
the car crossed the beacon, in the log's own clock. Lap k runs from marker k − 1
(the log's start for the first) to marker k; what is left after the last marker is
not a lap. A sample's state lasts from its stamp to the next one
(``docs/method.md`` § 6), and counts in the lap its stamp lies in. Laps are kept
beside the events, not among them: an event is a corner within a lap.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .measures import STATES, State

if TYPE_CHECKING:
    from .pipeline import Result
    from .signals import Provenance


@dataclass(frozen=True)
class Lap:
    """One lap: its span (s, on the analysis' time base) and seconds per state."""

    index: int
    start_s: float
    end_s: float
    totals_s: dict[str, float]

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {"index": self.index, "start_s": self.start_s, "end_s": self.end_s,
                "duration_s": self.duration_s, "totals_s": self.totals_s}  # fmt: skip


def beacon_markers(provenance: Provenance) -> list[float]:
    """The beacon markers [s, the log's own clock] a logger export gave, if any."""
    logger = provenance.get("logger")
    markers = logger.get("Beacon Markers") if isinstance(logger, dict) else None
    if not isinstance(markers, list):
        return []
    return [float(m) for m in markers if isinstance(m, int | float) and not isinstance(m, bool)]


def laps_of(result: Result) -> list[Lap]:
    """The laps of an analysed log (empty without beacon markers)."""
    sig = result.signals
    markers = beacon_markers(sig.provenance)
    t = sig.time
    if not markers or t.size < 2:
        return []
    edges = np.array([t[0], *sorted(m - sig.time_origin for m in markers)])
    edges = edges[(edges >= t[0]) & (edges <= t[-1])]
    if edges.size < 2:
        return []
    dur = np.diff(t, append=t[-1])
    lap_of = np.searchsorted(edges, t, side="right") - 1  # the lap a stamp lies in
    laps = []
    for k in range(edges.size - 1):
        inside = lap_of == k
        totals = {
            name: float(dur[inside & (result.state == int(code))].sum())
            for code, name in zip(State, STATES, strict=True)
        }
        laps.append(Lap(k + 1, float(edges[k]), float(edges[k + 1]), totals))
    return laps
