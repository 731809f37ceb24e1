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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from .criteria import TOLERANCE
from .errors import InputError, UsageError, YawqError, display_path, display_text
from .events import Event
from .measures import STATES
from .options import neutral_options
from .report import summary_from_json
from .summary import Summary
from .summary_check import check_summary

if TYPE_CHECKING:
    from .batch import RunConfig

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


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f} %"


def _points(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:+.1f} points"


def _runs(s: Side) -> str:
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
    sets = "" if c.a.runs == c.b.runs == 1 else f"; {_runs(c.b)} against {_runs(c.a)}"
    shares = f"{_pct(fa)} → {_pct(fb)}"
    if abs(d) <= TOLERANCE and (share is None or abs(share) <= TOLERANCE):
        return f"B over-steers as long as A{per_run} (0.000 s; {_pct(fb)} of defined time{sets})"
    more = "more" if d > 0 else "less"
    return (
        f"B over-steers {abs(d):.3f} s {more}{per_run} than A "
        f"({_points(share).replace('points', 'percentage points')} of defined time: {shares}{sets})"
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
                    f"over-steer share B − A {_points(share)} of defined time "
                    f"{'<=' if ok else '>'} limit {_points(lim)} "
                    f"(A {_pct(c.a.fraction('over'))}, B {_pct(c.b.fraction('over'))})",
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
        f"the runs' over-steer shares overlap (A {_pct(min(ra))}–{_pct(max(ra))}, "
        f"B {_pct(min(rb))}–{_pct(max(rb))}): the difference is within the run-to-run spread"
    )


# -- JSON and Markdown ---------------------------------------------------------------------


def _episode_json(e: Episode | None) -> dict[str, Any] | None:
    if e is None:
        return None
    return {"file": e.file, "start_s": e.start_s, "end_s": e.end_s, "duration_s": e.duration_s}


def _side_json(s: Side) -> dict[str, Any]:
    return {
        "files": list(s.files),
        "runs": s.runs,
        "excluded": list(s.excluded),
        "duration_s": s.duration_s,
        "defined_s": s.defined_s,
        "totals_s": dict(s.totals_s),
        "per_run_s": {st: s.per_run_s(st) for st in STATES},
        "fractions_of_defined": {st: s.fraction(st) for st in CALLED},
        "run_fractions_of_defined": {st: list(v) for st, v in s.run_fractions.items()},
        "longest_s": {st: _episode_json(s.longest[st]) for st in ("over", "under")},
    }


def comparison_json(c: Comparison) -> dict[str, Any]:
    """The comparison as JSON: every key of ``yawq compare --json`` is spelled here."""
    la, lb = c.a.longest["over"], c.b.longest["over"]
    out: dict[str, Any] = {
        "schema": COMPARE_SCHEMA,
        "a": _side_json(c.a),
        "b": _side_json(c.b),
        "difference": {
            "per_run_s": {st: c.difference_s(st) for st in STATES},
            "fractions_of_defined": {st: c.difference_share(st) for st in CALLED},
            "longest_over_s": (0.0 if lb is None else lb.duration_s)
            - (0.0 if la is None else la.duration_s),
        },
        "verdict": c.verdict,
        "warnings": list(c.warnings),
    }
    if c.events:
        out["events"] = [
            {"a": _event_brief(ea), "b": _event_brief(eb), "matched_by": p.matched_by or None,
             "over_difference_s": _over_s(eb) - _over_s(ea)}
            for p, ea, eb in c.event_rows()
        ]  # fmt: skip
    if not c.limits.is_empty:
        out["limits"] = {
            f.name: getattr(c.limits, f.name)
            for f in fields(c.limits)
            if getattr(c.limits, f.name) is not None
        }
        out["checks"] = [
            {"name": k.name, "passed": k.passed, "measured": k.measured, "limit": k.limit,
             "unit": k.unit, "message": k.message}
            for k in c.checks
        ]  # fmt: skip
        out["passed"] = c.passed
    return out


def _over_s(e: Event | None) -> float:
    return 0.0 if e is None else e.totals_s["over"]


def _longest_over_s(e: Event | None) -> float | None:
    if e is None:
        return None
    return 0.0 if e.longest_over is None else e.longest_over.duration_s


def _event_brief(e: Event | None) -> dict[str, Any] | None:
    """One side of an event pair in the comparison JSON."""
    if e is None:
        return None
    ep = e.longest_over
    return {
        "index": e.index, "kind": e.kind, "direction": e.direction, "start_s": e.start_s,
        "duration_s": e.duration_s, "over_s": e.totals_s["over"], "over_share": e.fraction("over"),
        "longest_over_s": _longest_over_s(e), "longest_over_phase": None if ep is None else ep.phase,
    }  # fmt: skip


#: at most this many event pairs are listed in the Markdown (all are in the JSON)
MAX_EVENT_ROWS = 60


def _event_md(e: Event | None) -> str:
    return "–" if e is None else f"{e.index} {e.kind} {e.direction} at {e.start_s:.2f} s"


def _event_table(c: Comparison) -> list[str]:
    """Matched events side by side: over-steer time and longest episode in each."""
    rows = c.event_rows()
    lines = [
        "",
        f"Events ({len(rows)} pair(s), matched by {rows[0][0].matched_by or 'order'}):",
        "",
        "| A event | B event | A over | B over | B − A | A longest over | B longest over |",
        "|---|---|---|---|---|---|---|",
    ]
    for _, ea, eb in rows[:MAX_EVENT_ROWS]:
        la, lb = _longest_over_s(ea), _longest_over_s(eb)
        lines.append(
            f"| {_event_md(ea)} | {_event_md(eb)} | "
            f"{'–' if ea is None else f'{_over_s(ea):.2f} s'} | "
            f"{'–' if eb is None else f'{_over_s(eb):.2f} s'} | "
            f"{_over_s(eb) - _over_s(ea):+.2f} s | "
            f"{'–' if la is None else f'{la:.2f} s'} | {'–' if lb is None else f'{lb:.2f} s'} |"
        )
    if len(rows) > MAX_EVENT_ROWS:
        lines.append(f"\n… and {len(rows) - MAX_EVENT_ROWS} more pair(s) in --json.")
    return lines


def _files_line(s: Side) -> str:
    names = ", ".join(display_path(f) for f in s.files)
    line = f"- {s.label}: {names}" if s.runs == 1 else f"- {s.label} ({_runs(s)}): {names}"
    if s.excluded:
        left = ", ".join(display_path(f) for f in s.excluded)
        line += f" (left out, no defined time: {left})"
    return line


def _episode_md(e: Episode | None, several: bool) -> str:
    if e is None:
        return "none"
    where = f"{display_path(e.file)}, " if several else ""
    return f"{e.duration_s:.3f} s ({where}{e.start_s:.3f}–{e.end_s:.3f} s)"


def comparison_markdown(c: Comparison) -> str:
    """The comparison for a reader: a table per state, the longest over-steer
    episodes, the verdict, limits and warnings."""
    per_run = " per run" if c.a.runs > 1 or c.b.runs > 1 else ""
    lines = ["# yawq compare", "", _files_line(c.a), _files_line(c.b), ""]
    lines += [
        f"| state | A{per_run} | B{per_run} | B − A | A share | B share | B − A share |",
        "|---|---|---|---|---|---|---|",
    ]
    for st in STATES:
        cells = [st, f"{c.a.per_run_s(st):.3f} s", f"{c.b.per_run_s(st):.3f} s",
                 f"{c.difference_s(st):+.3f} s"]  # fmt: skip
        if st in CALLED:
            cells += [_pct(c.a.fraction(st)), _pct(c.b.fraction(st))]
            cells.append(_points(c.difference_share(st)))
        else:
            cells += ["", "", ""]
        lines.append("| " + " | ".join(cells) + " |")
    several = c.a.runs > 1 or c.b.runs > 1
    lines += [
        "",
        f"Longest over-steer episode: A {_episode_md(c.a.longest['over'], several)}, "
        f"B {_episode_md(c.b.longest['over'], several)}.",
    ]
    if several:
        lines.append(
            "Over-steer share per run: "
            + "; ".join(
                f"{s.label} " + ", ".join(_pct(x) for x in s.run_fractions["over"])
                for s in (c.a, c.b)
            )
            + "."
        )
    lines += ["", f"**{c.verdict}**"]
    if c.events:
        lines += _event_table(c)
    if c.checks:
        lines += ["", "Limits:"]
        lines += [f"- {'PASS' if k.passed else 'FAIL'} {k.message}" for k in c.checks]
    if c.warnings:
        lines += ["", "Warnings:", *(f"- {display_text(w)}" for w in c.warnings)]
    return "\n".join(lines) + "\n"


# -- reading the inputs --------------------------------------------------------------------

#: a file of summaries: one summary JSON, or JSON Lines (``yawq analyse --json``)
SUMMARY_SUFFIXES = (".json", ".jsonl")


def is_summary_file(path: str) -> bool:
    """A summary file (by its name), not a log."""
    return path.lower().endswith(SUMMARY_SUFFIXES)


def load_summaries(path: str) -> list[Summary]:
    """The summaries in a ``.summary.json`` file (or JSON Lines of them)."""
    try:
        text = Path(path).read_text("utf-8")
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the summary ({exc})", path) from None
    try:
        objs = [json.loads(text)]
    except json.JSONDecodeError as first:
        lines = [ln for ln in text.splitlines() if ln.strip()]
        try:
            objs = [json.loads(ln) for ln in lines] if len(lines) > 1 else []
        except json.JSONDecodeError:
            objs = []
        if not objs:
            raise InputError(
                f"not a yawq summary: invalid JSON ({first.msg} at line {first.lineno})", path
            ) from None
    return [_summary(o, path, i, len(objs)) for i, o in enumerate(objs)]


def _summary(obj: Any, path: str, i: int, n: int) -> Summary:
    where = f" (line {i + 1})" if n > 1 else ""
    if not isinstance(obj, dict):
        raise InputError(f"not a yawq summary{where}: a JSON {type(obj).__name__}", path)
    if "error" in obj and "totals_s" not in obj:
        raise InputError(
            f"the summary{where} records a log that could not be read: {obj['error']}", path
        )
    totals = obj.get("totals_s")
    ok = isinstance(totals, dict) and all(
        isinstance(totals.get(s), int | float) and not isinstance(totals.get(s), bool)
        for s in STATES
    )
    if not ok or not isinstance(obj.get("duration_s"), int | float):
        raise InputError(
            f"not a yawq summary{where}: needs duration_s and totals_s with "
            f"{', '.join(STATES)} (the .summary.json yawq analyse writes)",
            path,
        )
    check_summary(obj, path, where)  # NaN, negative or impossible times, wrong types
    # a summary's own gate (criteria, checks) plays no part in a comparison
    own = {k: v for k, v in obj.items() if k not in ("criteria", "checks", "passed")}
    try:
        return summary_from_json(own)
    except (TypeError, ValueError, AttributeError, KeyError) as exc:  # a nested oddity
        raise InputError(
            f"not a yawq summary{where}: {type(exc).__name__}: {str(exc).splitlines()[0]}", path
        ) from None


Analyser = Callable[[list[str]], list[tuple[str, Summary | None, str | None]]]


def load_side(args: Sequence[str], analyse_logs: Analyser) -> tuple[list[Summary], list[str]]:
    """The summaries of one side, in input order, and the errors (one line each):
    summary files are read, every other input is a log for ``analyse_logs``
    (paths → (path, summary or None, error or None) in order)."""
    logs = [a for a in args if not is_summary_file(a)]
    analysed = iter(analyse_logs(logs) if logs else [])
    summaries: list[Summary] = []
    errors: list[str] = []
    for arg in args:
        if is_summary_file(arg):
            try:
                summaries += load_summaries(arg)
            except YawqError as exc:
                errors.append(str(exc))
            continue
        _, summ, err = next(analysed)
        if err is not None:
            errors.append(err)
        elif summ is not None:
            summaries.append(summ)
    return summaries, errors


def split_sides(tokens: Sequence[str]) -> tuple[list[str], list[str]]:
    """``A B`` or ``A... --vs B...`` (``--vs=B`` too) → (A's inputs, B's inputs)."""
    a: list[str] = []
    b: list[str] = []
    target = a
    seen_vs = False
    for tok in tokens:
        if tok == "--vs" or tok.startswith("--vs="):
            if seen_vs:
                raise UsageError("--vs may be given once (B's logs follow it)")
            seen_vs, target = True, b
            if tok.startswith("--vs="):
                b.append(tok[5:])
            continue
        if tok.startswith("--"):
            raise UsageError(f"unknown option {tok} (yawq compare --help lists them)")
        if tok == "-":
            raise UsageError("yawq compare reads files, not standard input (-)")
        target.append(tok)
    if not seen_vs:
        if len(a) != 2:
            raise UsageError(
                f"give two logs (A B) or two sets (A... --vs B...), got {len(a)} input(s)"
            )
        a, b = a[:1], a[1:]
    if not a or not b:
        raise UsageError(f"{'A' if not a else 'B'}: no logs given")
    return a, b


def compare_inputs(
    tokens: Sequence[str],
    config: RunConfig,
    limits: CompareLimits,
    vs_vehicle: str | None = None,
    vs_map: str | None = None,
    jobs: int = 1,
    warn: Callable[[str], None] | None = None,
) -> tuple[Comparison | None, list[str]]:
    """Everything ``yawq compare`` does before printing: split the command line into
    A and B, expand folders and globs, read the summary files, analyse the logs
    (``config``: the options of ``yawq analyse``; B's vehicle and map may differ),
    and compare. Returns the comparison, or None and the errors (one line each):
    a comparison is never made on part of a side."""
    from .batch import expand_inputs, prepare, run_many, tune_allocators

    if jobs < 1:
        raise UsageError("--jobs must be at least 1")
    a_args, b_args = split_sides(tokens)
    config = replace(config, write=False)
    b_config = replace(
        config,
        vehicle_file=vs_vehicle or config.vehicle_file,
        map_file=vs_map or config.map_file,
    )
    preps = {"A": prepare(config), "B": prepare(b_config)}  # fail fast, before any log
    tune_allocators()
    sides: dict[str, list[Summary]] = {}
    errors: list[str] = []
    for label, args in (("A", a_args), ("B", b_args)):
        paths = expand_inputs(list(args), warn)
        prep = preps[label]

        def analysed(
            logs: list[str], prep: Any = prep
        ) -> list[tuple[str, Summary | None, str | None]]:
            return [(r.path, r.summary, r.error) for r in run_many(logs, prep, jobs)]

        sides[label], errs = load_side(paths, analysed)
        errors += errs
        if not errs and not sides[label]:
            errors.append(f"{label}: no logs to compare")
    if errors:
        return None, errors
    return compare(sides["A"], sides["B"], limits), []
