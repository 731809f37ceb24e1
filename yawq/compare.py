"""Comparing two setups (``yawq compare``): two logs, or two sets of runs, of the
same manoeuvre — per state the time and the share of defined time in each, the
difference, the longest over-steer episode in each, a verdict line, and limits
on the increase for a CI gate.

A side (A, the baseline, or B, the candidate) is one or more analysed logs,
given as logs (analysed here with the options of ``yawq analyse``) or as the
``.summary.json`` files ``yawq analyse`` wrote (or its ``--json`` lines), so a
comparison needs no re-analysis. A side of several runs is pooled:

* time per state: the mean over the runs (s per run), so sets of different
  sizes compare; for one log, its time;
* share of defined time: the side's total time in the state over its total
  defined time (runs weighted by their defined time);
* longest over-steer episode: the longest over all runs, with its log;
* the spread: each run's share, so a difference can be judged against the
  run-to-run scatter.

A run with no defined time (straight running, a log whose every sample is
undefined) says nothing about the handling: it is left out of its side's
pooling (the means would be diluted by its zero seconds of over-steer), named
in ``excluded`` and in a warning. A side none of whose runs has defined time
cannot be compared: the verdict says so and every limit fails.

Summaries analysed with different options (ε, thresholds, filters: the
settings that change the states), by different yawq versions, or of logs of
very different length are compared anyway, with a warning. Every JSON key of
the comparison is spelled in :func:`comparison_json`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any, Protocol

from .criteria import TOLERANCE
from .errors import UsageError, display_path
from .events import Event
from .measures import STATES
from .options import neutral_options
from .summary import Summary

COMPARE_SCHEMA = 1
SIDES = ("A", "B")
#: options that do not change the states (so may differ between compared summaries)
NEUTRAL_OPTIONS = neutral_options()
#: a side's mean duration this many times the other's is worth a warning
DURATION_RATIO_WARNING = 1.5
#: the states whose times and shares are compared (undefined: time only)
CALLED = STATES[:3]


# -- one side ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Episode:
    """The longest run of one state on a side: which log, when [s from its start]."""

    file: str
    start_s: float
    end_s: float

    @property
    def duration_s(self) -> float:
        """end_s − start_s [s]."""
        return self.end_s - self.start_s


@dataclass(frozen=True)
class Side:
    """One side of a comparison: one log or a set of runs, pooled."""

    label: str  # A | B
    files: tuple[str, ...]  # the runs pooled
    duration_s: float  # all pooled runs
    defined_s: float  # all pooled runs
    totals_s: dict[str, float]  # every state, all pooled runs
    run_fractions: dict[str, tuple[float | None, ...]]  # under / neutral / over, per run
    longest: dict[str, Episode | None]  # every state: the longest over all pooled runs
    #: runs with no defined time, left out because other runs of the side have some
    excluded: tuple[str, ...] = ()

    @property
    def runs(self) -> int:
        """How many logs."""
        return len(self.files)

    def per_run_s(self, state: str) -> float:
        """Mean time in ``state`` per run [s]."""
        return self.totals_s[state] / self.runs

    def fraction(self, state: str) -> float | None:
        """Time in ``state`` / defined time, pooled over the runs (None: no defined time)."""
        return self.totals_s[state] / self.defined_s if self.defined_s > 0 else None

    @property
    def assessed(self) -> bool:
        """Some defined time on this side."""
        return self.defined_s > 0


def side(label: str, summaries: Sequence[Summary]) -> Side:
    """Pool the summaries of one side: the runs with defined time (all runs when
    none has any, so that the side shows its undefined time and cannot pass)."""
    if not summaries:
        raise UsageError(f"{label}: no logs to compare")
    assessed = [s for s in summaries if s.defined_s > 0]
    excluded = tuple(s.file for s in summaries if s.defined_s <= 0) if assessed else ()
    summaries = assessed or list(summaries)
    longest: dict[str, Episode | None] = {}
    for state in STATES:
        best = max(
            ((s.file, seg) for s in summaries if (seg := s.longest.get(state)) is not None),
            key=lambda fs: fs[1].duration_s,
            default=None,
        )
        longest[state] = None if best is None else Episode(best[0], best[1].start_s, best[1].end_s)
    return Side(
        label=label,
        files=tuple(s.file for s in summaries),
        duration_s=sum(s.duration_s for s in summaries),
        defined_s=sum(s.defined_s for s in summaries),
        totals_s={st: sum(s.totals_s.get(st, 0.0) for s in summaries) for st in STATES},
        run_fractions={st: tuple(s.fraction(st) for s in summaries) for st in CALLED},
        longest=longest,
        excluded=excluded,
    )


# -- events --------------------------------------------------------------------------------


class Span(Protocol):
    """Anything with a start and an end [s] (an event of a summary)."""

    @property
    def start_s(self) -> float: ...

    @property
    def end_s(self) -> float: ...


@dataclass(frozen=True)
class EventPair:
    """An event of A and the event of B it is matched with (None: no partner)."""

    a: int | None  # index into A's events
    b: int | None  # index into B's events
    matched_by: str  # "time" (overlap) | "order" | "" (unmatched)


def match_events(a: Sequence[Span], b: Sequence[Span]) -> list[EventPair]:
    """Pair the events of two logs: by time overlap when any A event overlaps any B
    event (each pair the one with the largest overlap over union, one to one,
    greedily), else by order (the i-th with the i-th). Unpaired events are kept,
    alone; pairs come in the order of A's events, B-only events after their
    predecessor in B."""
    overlaps: list[tuple[float, int, int]] = []
    for i, ea in enumerate(a):
        for j, eb in enumerate(b):
            inter = min(ea.end_s, eb.end_s) - max(ea.start_s, eb.start_s)
            if inter > 0:
                union = max(ea.end_s, eb.end_s) - min(ea.start_s, eb.start_s)
                overlaps.append((inter / union, i, j))
    partner: dict[int, int] = {}
    how = "time" if overlaps else "order"
    if overlaps:
        taken: set[int] = set()
        for _, i, j in sorted(overlaps, key=lambda t: (-t[0], t[1], t[2])):
            if i not in partner and j not in taken:
                partner[i] = j
                taken.add(j)
    else:
        partner = {i: i for i in range(min(len(a), len(b)))}
    pairs: list[EventPair] = []
    placed: set[int] = set()
    matched = set(partner.values())
    for i in range(len(a)):
        mate = partner.get(i)
        if mate is not None:
            for k in range(mate):  # B's unmatched events before this one
                if k not in placed and k not in matched:
                    pairs.append(EventPair(None, k, ""))
                    placed.add(k)
            placed.add(mate)
        pairs.append(EventPair(i, mate, how if mate is not None else ""))
    pairs += [EventPair(None, k, "") for k in range(len(b)) if k not in placed]
    return pairs


# -- the comparison ------------------------------------------------------------------------


@dataclass(frozen=True)
class CompareLimits:
    """Limits on how much worse B may be than A; ``None``: not given."""

    max_over_increase: float | None = None  # s per run, B − A over-steer time
    max_over_share_increase: float | None = None  # -, B − A over-steer share of defined time

    UNITS = {"max_over_increase": "s", "max_over_share_increase": "-"}  # noqa: RUF012

    def __post_init__(self) -> None:
        for f in fields(self):
            x = getattr(self, f.name)
            if x is None:
                continue
            if not math.isfinite(x):
                raise UsageError(f"--{f.name.replace('_', '-')} must be finite, got {x!r}")
            if f.name.endswith("share_increase") and not -1 <= x <= 1:
                raise UsageError(
                    f"--{f.name.replace('_', '-')} is a share of defined time and must be "
                    f"between -1 and 1, got {x:g}"
                )

    @property
    def is_empty(self) -> bool:
        """No limit given."""
        return all(getattr(self, f.name) is None for f in fields(self))


@dataclass(frozen=True)
class LimitCheck:
    """One limit applied to the comparison."""

    name: str
    passed: bool
    measured: float | None  # None: could not be assessed
    limit: float
    unit: str
    message: str


@dataclass(frozen=True)
class Comparison:
    """A against B."""

    a: Side
    b: Side
    verdict: str
    warnings: list[str]
    checks: list[LimitCheck] = field(default_factory=list)
    limits: CompareLimits = field(default_factory=CompareLimits)
    events: list[EventPair] = field(default_factory=list)
    events_a: list[Event] = field(default_factory=list)  # A's events (one log a side)
    events_b: list[Event] = field(default_factory=list)

    def event_rows(self) -> list[tuple[EventPair, Event | None, Event | None]]:
        """Each pair with its two events (None where a side has no partner)."""
        return [
            (p, None if p.a is None else self.events_a[p.a],
             None if p.b is None else self.events_b[p.b])
            for p in self.events
        ]  # fmt: skip

    def difference_s(self, state: str) -> float:
        """B − A, time per run in ``state`` [s]."""
        return self.b.per_run_s(state) - self.a.per_run_s(state)

    def difference_share(self, state: str) -> float | None:
        """B − A, share of defined time (None where a side has none)."""
        fa, fb = self.a.fraction(state), self.b.fraction(state)
        return None if fa is None or fb is None else fb - fa

    @property
    def passed(self) -> bool | None:
        """Every limit met; None without limits."""
        return None if self.limits.is_empty else all(c.passed for c in self.checks)


def compare(
    a: Sequence[Summary], b: Sequence[Summary], limits: CompareLimits | None = None
) -> Comparison:
    """Compare the summaries of side A with those of side B."""
    limits = limits or CompareLimits()
    sa, sb = side("A", a), side("B", b)
    pairs = _event_pairs(a, b)
    ea = list(a[0].events) if pairs else []
    eb = list(b[0].events) if pairs else []
    base = Comparison(sa, sb, "", _warnings(a, b, sa, sb), limits=limits, events=pairs)
    return Comparison(sa, sb, _verdict(base), base.warnings, _checks(base, limits), limits,
                      pairs, ea, eb)  # fmt: skip


def _events_of(s: Summary) -> list[Span] | None:
    events = getattr(s, "events", None)
    return None if events is None else list(events)


def _event_pairs(a: Sequence[Summary], b: Sequence[Summary]) -> list[EventPair]:
    """The per-event pairs of one log against one, where their summaries have events."""
    if len(a) != 1 or len(b) != 1:
        return []
    ea, eb = _events_of(a[0]), _events_of(b[0])
    if ea is None or eb is None:
        return []
    return match_events(ea, eb)


def pct_text(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f} %"


def points_text(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:+.1f} points"


def runs_text(s: Side) -> str:
    return f"{s.runs} run{'s' if s.runs != 1 else ''}"


def _verdict(c: Comparison) -> str:
    """The one line a reader wants: does B over-steer more than A, by how much."""
    for s in (c.a, c.b):
        if not s.assessed:
            return (
                f"cannot compare: {s.label} has no defined time (its log"
                f"{'s' if s.runs > 1 else ''} could not be assessed)"
            )
    d = c.difference_s("over")
    share = c.difference_share("over")
    fa, fb = c.a.fraction("over"), c.b.fraction("over")
    per_run = "" if c.a.runs == c.b.runs == 1 else " per run"
    sets = "" if c.a.runs == c.b.runs == 1 else f"; {runs_text(c.b)} against {runs_text(c.a)}"
    shares = f"{pct_text(fa)} → {pct_text(fb)}"
    if abs(d) <= TOLERANCE and (share is None or abs(share) <= TOLERANCE):
        return (
            f"B over-steers as long as A{per_run} (0.000 s; {pct_text(fb)} of defined time{sets})"
        )
    more = "more" if d > 0 else "less"
    return (
        f"B over-steers {abs(d):.3f} s {more}{per_run} than A "
        f"({points_text(share).replace('points', 'percentage points')} of defined time: {shares}{sets})"
    )


def _checks(c: Comparison, limits: CompareLimits) -> list[LimitCheck]:
    out: list[LimitCheck] = []
    unassessed = [s.label for s in (c.a, c.b) if not s.assessed]
    if limits.max_over_increase is not None:
        lim = limits.max_over_increase
        name = "max_over_increase"
        if unassessed:
            out.append(_unassessed_check(name, lim, unassessed))
        else:
            d = c.difference_s("over")
            ok = d <= lim + TOLERANCE
            out.append(
                LimitCheck(
                    name,
                    ok,
                    d,
                    lim,
                    "s",
                    f"over-steer time B − A {d:+.3f} s{_per_run(c)} "
                    f"{'<=' if ok else '>'} limit {lim:+.3f} s "
                    f"(A {c.a.per_run_s('over'):.3f} s, B {c.b.per_run_s('over'):.3f} s)",
                )
            )
    if limits.max_over_share_increase is not None:
        lim = limits.max_over_share_increase
        name = "max_over_share_increase"
        share = c.difference_share("over")
        if unassessed or share is None:
            out.append(_unassessed_check(name, lim, unassessed))
        else:
            ok = share <= lim + TOLERANCE
            out.append(
                LimitCheck(
                    name,
                    ok,
                    share,
                    lim,
                    "-",
                    f"over-steer share B − A {points_text(share)} of defined time "
                    f"{'<=' if ok else '>'} limit {points_text(lim)} "
                    f"(A {pct_text(c.a.fraction('over'))}, B {pct_text(c.b.fraction('over'))})",
                )
            )
    return out


def _per_run(c: Comparison) -> str:
    return "" if c.a.runs == c.b.runs == 1 else " per run"


def _unassessed_check(name: str, limit: float, labels: list[str]) -> LimitCheck:
    unit = CompareLimits.UNITS[name]
    return LimitCheck(
        name, False, None, limit, unit,
        f"{name.replace('_', ' ')} could not be assessed: {' and '.join(labels)} "
        "has no defined time",
    )  # fmt: skip


def _state_options(s: Summary) -> dict[str, Any] | None:
    if s.settings is None:
        return None
    return {k: v for k, v in s.settings.options.items() if k not in NEUTRAL_OPTIONS}


def _warnings(a: Sequence[Summary], b: Sequence[Summary], sa: Side, sb: Side) -> list[str]:
    """What makes the comparison less than like for like."""
    out: list[str] = []
    every = [("A", s) for s in a] + [("B", s) for s in b]
    bare = [s.file for _, s in every if s.settings is None]
    if bare:
        names = ", ".join(display_path(f) for f in bare)
        out.append(f"no analysis settings in the summary of {names}: options not checked")
    opts = [(lab, s, o) for lab, s in every if (o := _state_options(s)) is not None]
    keys = sorted({k for _, _, o in opts for k in o})
    differ = []
    for k in keys:
        values = {
            lab: sorted({json.dumps(o.get(k)) for la, _, o in opts if la == lab}) for lab in SIDES
        }
        if len({v for vs in values.values() for v in vs}) > 1:
            differ.append(
                f"{k} " + " vs ".join(f"{', '.join(values[lab]) or '–'} ({lab})" for lab in SIDES)
            )
    if differ:
        out.append(
            "the logs were analysed with different options, so their states are not "
            f"like for like: {'; '.join(differ)}"
        )
    versions = sorted({s.settings.yawq_version for _, s in every if s.settings is not None})
    if len(versions) > 1:
        out.append(f"the summaries come from different yawq versions: {', '.join(versions)}")
    vehicles = {lab: {json.dumps(s.settings.vehicle, sort_keys=True) for la, s in every
                      if la == lab and s.settings is not None} for lab in SIDES}  # fmt: skip
    if vehicles["A"] and vehicles["B"] and vehicles["A"] != vehicles["B"]:
        out.append("A and B use different vehicle data (expected if the setups differ in it)")
    da, db = sa.duration_s / sa.runs, sb.duration_s / sb.runs
    if min(da, db) > 0 and max(da, db) / min(da, db) > DURATION_RATIO_WARNING:
        per_run = " per run" if sa.runs + sb.runs > 2 else ""
        out.append(
            f"the logs differ in length (A {da:.3f} s, B {db:.3f} s{per_run}): "
            "are they the same manoeuvre?"
        )
    for s in (sa, sb):
        if s.excluded:
            out.append(
                f"{s.label}: {len(s.excluded)} run(s) with no defined time left out of the "
                f"comparison (they could not be assessed): "
                f"{', '.join(display_path(f) for f in s.excluded)}"
            )
    spread = _spread_note(sa, sb)
    if spread:
        out.append(spread)
    return out


def _spread_note(sa: Side, sb: Side) -> str | None:
    """Over-steer shares of the runs of two sets whose ranges overlap."""
    if sa.runs < 2 or sb.runs < 2:
        return None
    ra = [x for x in sa.run_fractions["over"] if x is not None]
    rb = [x for x in sb.run_fractions["over"] if x is not None]
    if not ra or not rb or max(ra) < min(rb) or max(rb) < min(ra):
        return None
    return (
        f"the runs' over-steer shares overlap (A {pct_text(min(ra))}–{pct_text(max(ra))}, "
        f"B {pct_text(min(rb))}–{pct_text(max(rb))}): the difference is within the run-to-run spread"
    )
