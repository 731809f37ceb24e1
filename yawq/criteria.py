"""Pass/fail criteria for CI gates, evaluated on a typed :class:`~yawq.summary.Summary`.

A ``[criteria]`` table (in the vehicle file or a criteria file) or command
line options give optional limits::

    [criteria]
    max_over = 0.3               # s, longest over-steer segment
    max_under = 2.0              # s, longest under-steer segment
    max_over_fraction = 0.10     # -, over-steer time / defined time (0..1)
    max_under_fraction = 0.80    # -, under-steer time / defined time (0..1)
    min_defined_fraction = 0.90  # -, defined time / duration (data quality)
    max_event_over = 0.3         # s, longest over-steer episode within any event (corner)
    max_event_over_fraction = 0.2  # -, largest over-steer share of an event's defined time
    max_warnings = 0             # -, warnings the log may get (--strict: none)

A limit is met when the measured value is <= the limit (>= for
``min_defined_fraction``); exactly at the limit passes (within 1e-9, the
round-off of differences of time stamps). A log that cannot support a verdict
(:mod:`yawq.assessment`: no defined time, too little of it decided) is not
assessable, so *every* criterion fails on it: yawq never passes data it could
not assess. The per-event criteria judge the assessable events only, and fail
on a log without one.

:func:`evaluate` works only from the summary (or its JSON, read back), so
logs analysed in other processes can be judged too.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .assessment import EVENT_MIN_DECIDED_SHARE, event_assessable
from .errors import InputError, check_keys, display_path

if TYPE_CHECKING:
    from .summary import Summary

#: Measured and limit values closer than this count as equal (s or -).
TOLERANCE = 1e-9

_LABEL = {"over": "over-steer", "under": "under-steer"}


@dataclass(frozen=True)
class Criteria:
    """Optional limits; ``None`` means not given."""

    max_over: float | None = None  # s, longest over-steer segment
    max_under: float | None = None  # s, longest under-steer segment
    max_over_fraction: float | None = None  # -, over time / defined time
    max_under_fraction: float | None = None  # -, under time / defined time
    min_defined_fraction: float | None = None  # -, defined time / duration
    max_event_over: float | None = None  # s, longest over-steer episode within any event
    max_event_over_fraction: float | None = None  # -, largest over share of an event
    max_warnings: float | None = None  # -, how many warnings a log may get (0: --strict)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str | Path) -> Criteria:
        """Validate a ``[criteria]`` table (``None`` values are skipped).

        Raises :class:`~yawq.errors.InputError` naming ``source`` for unknown
        keys, non-numbers, non-finite or negative values and fractions > 1.
        """
        if not isinstance(data, dict):
            raise InputError("[criteria] must be a table", source)
        check_keys(data, [f.name for f in fields(cls)], "criterion", source)
        clean: dict[str, float] = {}
        for key, value in data.items():
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f"criteria.{key} must be a number, got {value!r}", source)
            x = float(value)
            if not math.isfinite(x):
                raise InputError(f"criteria.{key} must be a finite number, got {value!r}", source)
            if x < 0:
                raise InputError(
                    f"criteria.{key} must be >= 0 ({CRITERIA[key].unit}), got {x:g}", source
                )
            if key.endswith("_fraction") and x > 1:
                raise InputError(
                    f"criteria.{key} is a fraction and must be between 0 and 1, got {x:g}", source
                )
            clean[key] = x
        return cls(**clean)

    def merged(self, other: Criteria) -> Criteria:
        """``self`` with every limit ``other`` gives replacing it (``file.merged(cli)``)."""
        given = {f.name: getattr(other, f.name) for f in fields(other)}
        return replace(self, **{k: v for k, v in given.items() if v is not None})

    @property
    def is_empty(self) -> bool:
        """No limit given."""
        return all(getattr(self, f.name) is None for f in fields(self))

    def to_dict(self) -> dict[str, float]:
        """The given limits (JSON form)."""
        return {k: v for k, v in asdict(self).items() if v is not None}

    def given(self) -> list[tuple[Criterion, float]]:
        """Each given limit with its :class:`Criterion`, in the order of the fields."""
        limits = ((CRITERIA[f.name], getattr(self, f.name)) for f in fields(self))
        return [(c, limit) for c, limit in limits if limit is not None]


def load_criteria(path: str | Path) -> Criteria:
    """The ``[criteria]`` table of a TOML file (a criteria file or a vehicle file)."""
    from .vehicle import SECTIONS, read_toml

    data = read_toml(path, "criteria")
    check_keys(data, SECTIONS, "section", path)  # a vehicle file may serve as one
    if "criteria" not in data:
        raise InputError("no [criteria] table", path)
    return Criteria.from_dict(data["criteria"], path)


@dataclass(frozen=True)
class Check:
    """The outcome of one criterion on one log."""

    name: str  # the Criteria field, e.g. "max_over"
    passed: bool
    measured: float | None  # None: could not be assessed
    limit: float
    unit: str  # "s" or "-" (a fraction 0..1)
    message: str  # one line, naming the log
    span: tuple[float, float] | None = None  # start_s, end_s of the worst segment

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        d = asdict(self)
        d["span"] = None if self.span is None else list(self.span)
        return d


@dataclass
class Gate:
    """The criteria applied to one log and their outcomes (beside its
    :class:`~yawq.summary.Summary`, which they were judged on)."""

    criteria: Criteria
    checks: list[Check]

    @property
    def passed(self) -> bool:
        """Every criterion met."""
        return all(c.passed for c in self.checks)


@dataclass
class LogVerdict:
    """What one log came to, for JUnit and exit codes.

    ``checks`` is None (or empty) when no criteria were given, ``error`` the
    one-line problem when the log could not be read or analysed (an input
    error), ``elapsed_s`` the wall-clock time spent on it (JUnit ``time``).
    """

    path: str
    checks: list[Check] | None = None
    error: str | None = None
    elapsed_s: float = 0.0

    @property
    def passed(self) -> bool:
        """Read, and no criterion failed."""
        return self.error is None and all(c.passed for c in self.checks or [])

    @property
    def failures(self) -> list[Check]:
        """The checks that failed."""
        return [c for c in self.checks or [] if not c.passed]


def exit_code(verdicts: list[LogVerdict]) -> int:
    """2 if a log could not be read, else 1 if a criterion failed, else 0."""
    if any(v.error is not None for v in verdicts):
        return 2
    return 1 if any(not v.passed for v in verdicts) else 0


# --- evaluation ------------------------------------------------------------


def _pair(measured: float, limit: float, decimals: int, scale: float = 1.0) -> tuple[str, str]:
    """Format two numbers with enough decimals that different values look different."""
    m, lim = measured * scale, limit * scale
    d = decimals
    while True:
        a, b = f"{m:.{d}f}", f"{lim:.{d}f}"
        if a != b or abs(measured - limit) <= TOLERANCE or d >= 12:
            return a, b
        d += 1


def _unassessed(c: Criterion, limit: float, s: Summary, why: str) -> Check:
    msg = f"{display_path(s.file)}: {c.what} could not be assessed: {why}"
    return Check(c.name, False, None, limit, c.unit, msg)


def _longest(state: str, c: Criterion, limit: float, s: Summary) -> Check:
    name, label = c.name, _LABEL[state]
    seg = s.longest.get(state)
    measured = 0.0 if seg is None else seg.duration_s
    passed = measured <= limit + TOLERANCE
    m, lim = _pair(measured, limit, 3)
    if seg is None:
        msg = f"{display_path(s.file)}: no {label} segment (0 s) <= limit {lim} s"
    else:
        op = "<=" if passed else ">"
        msg = (
            f"{display_path(s.file)}: longest {label} segment {m} s {op} limit {lim} s "
            f"(at {seg.start_s:.3f}–{seg.end_s:.3f} s)"
        )
    return Check(name, passed, measured, limit, "s", msg, None if seg is None else seg.span)


def _fraction(state: str, c: Criterion, limit: float, s: Summary) -> Check:
    name, label = c.name, _LABEL[state]
    measured = s.fraction(state)
    if measured is None:  # a summary read back without it
        return _unassessed(c, limit, s, "the summary gives no share of defined time")
    passed = measured <= limit + TOLERANCE
    m, lim = _pair(measured, limit, 1, 100.0)
    op = "<=" if passed else ">"
    seg = s.longest.get(state)
    where = "" if seg is None else f", longest at {seg.start_s:.3f}–{seg.end_s:.3f} s"
    msg = (
        f"{display_path(s.file)}: {label} {m} % of defined time {op} limit {lim} % "
        f"({s.totals_s[state]:.3f} s of {s.defined_s:.3f} s{where})"
    )
    return Check(name, passed, measured, limit, "-", msg, None if seg is None else seg.span)


def _defined(c: Criterion, limit: float, s: Summary) -> Check:
    name = c.name
    seg = s.longest.get("undefined")
    span = None if seg is None else seg.span
    where = (
        "" if seg is None else f", longest undefined segment {seg.start_s:.3f}–{seg.end_s:.3f} s"
    )
    _, lim = _pair(0.0, limit, 1, 100.0)
    if s.defined_s <= 0 or s.duration_s <= 0:
        msg = (
            f"{display_path(s.file)}: no defined time: the log could not be assessed "
            f"(defined 0 % of {s.duration_s:.3f} s < minimum {lim} %{where})"
        )
        return Check(name, False, 0.0, limit, "-", msg, span)
    measured = min(s.defined_s / s.duration_s, 1.0)
    passed = measured >= limit - TOLERANCE
    m, lim = _pair(measured, limit, 1, 100.0)
    op = ">=" if passed else "<"
    msg = (
        f"{display_path(s.file)}: defined time {m} % of the duration {op} minimum {lim} % "
        f"({s.defined_s:.3f} s of {s.duration_s:.3f} s{where})"
    )
    return Check(name, passed, measured, limit, "-", msg, span)


def _event_over(share: bool, c: Criterion, limit: float, s: Summary) -> Check:
    """The worst event: its longest over-steer episode, or (``share``) its over-steer
    share."""
    name, file = c.name, display_path(s.file)
    if not s.events:
        return _unassessed(c, limit, s, "no event (no corner) found in the log")
    events = [e for e in s.events if event_assessable(e)]
    if not events:
        why = (
            f"none of the {len(s.events)} event(s) is assessable (each needs "
            f"{100 * EVENT_MIN_DECIDED_SHARE:.0f} % of its time decided)"
        )
        return _unassessed(c, limit, s, why)
    if share:
        values = [e.fraction("over") or 0.0 for e in events]
    else:
        values = [0.0 if e.longest_over is None else e.longest_over.duration_s for e in events]
    k = max(range(len(values)), key=values.__getitem__)
    e, measured = events[k], values[k]
    passed = measured <= limit + TOLERANCE
    op = "<=" if passed else ">"
    where = f"event {e.index} ({e.kind} {e.direction}, {e.start_s:.3f}–{e.end_s:.3f} s)"
    if share:
        m, lim = _pair(measured, limit, 1, 100.0)
        msg = f"{file}: over-steer {m} % of {where} {op} limit {lim} % (worst of {len(values)})"
        return Check(name, passed, measured, limit, "-", msg, e.span)
    m, lim = _pair(measured, limit, 3)
    ep = e.longest_over
    span = e.span if ep is None else (ep.start_s, ep.end_s)
    at = "" if ep is None else f" at {ep.start_s:.3f}–{ep.end_s:.3f} s ({ep.phase})"
    msg = f"{file}: longest over-steer episode in an event {m} s {op} limit {lim} s in {where}{at}"
    return Check(name, passed, measured, limit, "s", msg, span)


def _warnings(c: Criterion, limit: float, s: Summary) -> Check:
    """How many warnings the log got (``--strict``: none allowed)."""
    n = len(s.warnings)
    passed = n <= limit + TOLERANCE
    file = display_path(s.file)
    if n == 0:
        msg = f"{file}: no warning <= limit {limit:g}"
    else:
        op = "<=" if passed else ">"
        msg = f"{file}: {n} warning(s) {op} limit {limit:g} (first: {s.warnings[0]})"
    return Check("max_warnings", passed, float(n), limit, "-", msg)


Judge = Callable[["Criterion", float, "Summary"], Check]


def _never(s: Summary) -> bool:
    return False


def _undefined(s: Summary) -> bool:
    return s.defined_s <= 0


@dataclass(frozen=True)
class Criterion:
    """One pass/fail criterion: the :class:`Criteria` field of its ``name``, its
    unit, what it measures (messages), its ``--help`` text and how it is judged.

    ``on_any_log``: judged even on a log that cannot support a verdict (else such a
    log fails it as not assessable, :mod:`yawq.assessment`)."""

    name: str
    unit: str  # "s", or "-" (a fraction 0..1, or a count)
    what: str
    help: str
    judge: Judge
    on_any_log: Callable[[Summary], bool] = _never

    def check(self, limit: float, summary: Summary) -> Check:
        """The outcome of this criterion at ``limit`` on one log."""
        a = summary.assessment
        if not a.assessable and not self.on_any_log(summary):
            return _unassessed(self, limit, summary, a.why)
        return self.judge(self, limit, summary)


def _criteria(*items: Criterion) -> dict[str, Criterion]:
    return {c.name: c for c in items}


#: every criterion, in the order of the :class:`Criteria` fields (and of ``--help``)
CRITERIA = _criteria(
    Criterion(
        "max_over", "s", "longest over-steer segment",
        "Limit on the longest over-steer segment [s].", functools.partial(_longest, "over"),
    ),
    Criterion(
        "max_under", "s", "longest under-steer segment",
        "Limit on the longest under-steer segment [s].", functools.partial(_longest, "under"),
    ),
    Criterion(
        "max_over_fraction", "-", "over-steer share of defined time",
        "Limit on over-steer time / defined time [0..1].", functools.partial(_fraction, "over"),
    ),
    Criterion(
        "max_under_fraction", "-", "under-steer share of defined time",
        "Limit on under-steer time / defined time [0..1].",
        functools.partial(_fraction, "under"),
    ),
    Criterion(
        "min_defined_fraction", "-", "defined time",
        "Minimum defined time / duration [0..1] (data quality).", _defined,
        on_any_log=_undefined,  # no defined time at all: its own message
    ),
    Criterion(
        "max_event_over", "s", "longest over-steer episode in an event",
        "Limit on the longest over-steer episode within any event [s].",
        functools.partial(_event_over, False),
    ),
    Criterion(
        "max_event_over_fraction", "-", "over-steer share of an event",
        "Limit on the over-steer share of any event's defined time [0..1].",
        functools.partial(_event_over, True),
    ),
    Criterion(
        "max_warnings", "-", "warnings", "Limit on the number of warnings a log may get.",
        _warnings, on_any_log=lambda s: True,  # a warning is about the data: any log
    ),
)  # fmt: skip


def evaluate(criteria: Criteria, summary: Summary) -> list[Check]:
    """One :class:`Check` per given limit, in the order of the Criteria fields.

    ``summary``: a :class:`~yawq.summary.Summary` (one read back from its JSON
    file, or a partial one: :func:`yawq.report.summary_from_json`).
    """
    return [c.check(limit, summary) for c, limit in criteria.given()]
