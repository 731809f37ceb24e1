"""The comparison of ``yawq compare`` (:class:`~yawq.compare.Comparison`) as JSON
(:func:`comparison_json`, where every key of ``yawq compare --json`` is spelled)
and as Markdown for a reader (:func:`comparison_markdown`)."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from .compare import (
    CALLED,
    COMPARE_SCHEMA,
    Comparison,
    Episode,
    Side,
    pct_text,
    points_text,
    runs_text,
)
from .errors import display_path, display_text
from .events import Event
from .measures import STATES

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
    line = f"- {s.label}: {names}" if s.runs == 1 else f"- {s.label} ({runs_text(s)}): {names}"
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
            cells += [pct_text(c.a.fraction(st)), pct_text(c.b.fraction(st))]
            cells.append(points_text(c.difference_share(st)))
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
                f"{s.label} " + ", ".join(pct_text(x) for x in s.run_fractions["over"])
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
