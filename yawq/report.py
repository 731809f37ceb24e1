"""Summaries of a :class:`~yawq.pipeline.Result`: the JSON object and the
short Markdown text an engineer reads."""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict
from typing import Any

from .assessment import Assessment, event_assessable
from .criteria import Check, Criteria, Gate
from .errors import display_path, display_text
from .events import Episode, Event
from .laps import Lap
from .measures import STATES
from .pipeline import Result
from .report_classic import classic_json, classic_lines
from .signals import Provenance
from .summary import (
    SCHEMA_VERSION,
    SegmentSummary,
    Settings,
    Summary,
    settings_of,
    summarise,
)

__all__ = [
    "SCHEMA_VERSION",
    "classic_json",
    "combined_table",
    "event_json",
    "gate_from_json",
    "markdown",
    "settings",
    "settings_json",
    "summary",
    "summary_from_json",
    "summary_json",
]


# -- JSON: the only place the summary's keys are spelled ----------------------------------


def settings_json(st: Settings) -> dict[str, Any]:
    """The settings as JSON (also the Parquet ``yawq.settings`` metadata)."""
    return asdict(st)


def settings(result: Result) -> dict[str, Any]:
    """Every choice that changed the result (for JSON and Parquet metadata)."""
    return settings_json(settings_of(result))


def _segment_json(seg: SegmentSummary | None) -> dict[str, Any] | None:
    return None if seg is None else asdict(seg)


def summary_json(s: Summary, gate: Gate | None = None) -> dict[str, Any]:
    """The summary JSON object (times in s); with ``gate``, the criteria judged on
    the log and their outcomes (``criteria``, ``checks``, ``passed``)."""
    out: dict[str, Any] = {"schema": s.schema}
    out.update(settings_json(s.settings) if s.settings is not None else {"file": s.file})
    out.update(
        {
            "samples": s.samples,
            "duration_s": s.duration_s,
            "defined_s": s.defined_s,
            "totals_s": s.totals_s,
            "fractions_of_defined": s.fractions_of_defined,
            "longest_s": {k: _segment_json(v) for k, v in s.longest.items()},
            "undefined_samples": s.undefined_samples,
            "undefined_samples_total": s.undefined_samples_total,
            "bridged_samples": s.bridged_samples,
            "q_unreliable_samples": s.q_unreliable_samples,
            "assessment": s.assessment.to_dict(),
            "classic": s.classic_read_back if s.classic is None else classic_json(s.classic),
            "segments": [asdict(seg) for seg in s.segments],
            "events": [event_json(e) for e in s.events],
            "warnings": s.warnings,
        }
    )
    if s.laps:
        out["laps"] = [lap.to_dict() for lap in s.laps]
    out.update(s.extra)
    if gate is not None:
        out["criteria"] = gate.criteria.to_dict()
        out["checks"] = [c.to_dict() for c in gate.checks]
        out["passed"] = gate.passed
    return out


def summary(result: Result) -> dict[str, Any]:
    """The summary JSON object of one analysis (:func:`summary_json` of
    :func:`yawq.summary.summarise`)."""
    return summary_json(summarise(result))


def event_json(e: Event) -> dict[str, Any]:
    """One event as JSON (times in s)."""
    ep = e.longest_over
    return {
        "index": e.index,
        "kind": e.kind,
        "direction": e.direction,
        "start_s": e.start_s,
        "end_s": e.end_s,
        "duration_s": e.duration_s,
        "peak_ay": e.peak_ay,
        "totals_s": e.totals_s,
        "fractions_of_defined": {k: e.fraction(k) for k in STATES[:3]},
        "longest_over": None if ep is None else {
            "start_s": ep.start_s, "end_s": ep.end_s, "duration_s": ep.duration_s,
            "phase": ep.phase,
        },
        "peak_q_deviation": e.peak_q_deviation,
        "assessable": event_assessable(e),
    }  # fmt: skip


def _event_from_json(d: Any) -> Event | None:
    """An event read back; None unless it has finite start and end times."""
    if not isinstance(d, dict):
        return None
    t0, t1 = _num(d.get("start_s")), _num(d.get("end_s"))
    if t0 is None or t1 is None:
        return None
    totals = d.get("totals_s") or {}
    ep, episode = d.get("longest_over"), None
    if isinstance(ep, dict) and _num(ep.get("start_s")) is not None:
        e0, e1 = _num(ep.get("start_s")) or 0.0, _num(ep.get("end_s")) or 0.0
        episode = Episode(e0, e1, str(ep.get("phase", "mid")))
    idx = d.get("index")
    return Event(
        idx if isinstance(idx, int) else -1, str(d.get("kind", "corner")),
        str(d.get("direction", "")), t0, t1, _num(d.get("peak_ay")) or 0.0,
        {s: _num(totals.get(s)) or 0.0 for s in STATES}, episode,
        _num(d.get("peak_q_deviation")),
    )  # fmt: skip


def _num(x: Any) -> float | None:
    """A finite float, or None (JSON null, NaN, missing, not a number)."""
    if isinstance(x, bool) or not isinstance(x, int | float):
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _segment_from_json(d: Any) -> SegmentSummary | None:
    """A segment read back; None unless it has finite start and end times."""
    if not isinstance(d, dict):
        return None
    t0, t1 = _num(d.get("start_s")), _num(d.get("end_s"))
    if t0 is None or t1 is None:
        return None
    dur = _num(d.get("duration_s"))
    idx, n = d.get("index"), d.get("samples")
    return SegmentSummary(
        idx if isinstance(idx, int) else -1,
        str(d.get("state", "undefined")),
        t0,
        t1,
        t1 - t0 if dur is None else dur,
        n if isinstance(n, int) else 0,
    )


def _settings_from_json(d: dict[str, Any]) -> Settings | None:
    fs = Settings.__dataclass_fields__
    required = [k for k, f in fs.items() if f.default is MISSING]
    if not all(k in d for k in required):
        return None
    return Settings(**{k: d[k] for k in fs if k in d})


_KNOWN = {"schema", "samples", "duration_s", "defined_s", "totals_s", "fractions_of_defined",
          "longest_s", "undefined_samples", "undefined_samples_total", "bridged_samples",
          "q_unreliable_samples", "assessment",
          "classic", "segments", "events", "warnings", "criteria", "checks", "passed",
          *Settings.__dataclass_fields__}  # fmt: skip


def summary_from_json(d: dict[str, Any]) -> Summary:
    """A summary read back from its JSON (or a partial, hand-made one): missing or
    non-finite numbers become None / 0, so that criteria judge what is there."""
    totals = d.get("totals_s") or {}
    tot = {s: _num(totals.get(s)) or 0.0 for s in STATES}
    duration = _num(d.get("duration_s")) or 0.0
    defined = _num(d.get("defined_s"))
    fractions = d.get("fractions_of_defined") or {}
    best = d.get("longest_s") or {}
    return Summary(
        settings=_settings_from_json(d),
        file=str(d.get("file", "<log>")),
        schema=int(d.get("schema", SCHEMA_VERSION)),
        samples=int(d.get("samples") or 0),
        duration_s=duration,
        defined_s=max(duration - tot["undefined"] if defined is None else defined, 0.0),
        totals_s=tot,
        fractions_of_defined={s: _num(fractions.get(s)) for s in STATES[:3]},
        longest={s: _segment_from_json(best.get(s)) for s in STATES},
        undefined_samples=dict(d.get("undefined_samples") or {}),
        undefined_samples_total=int(d.get("undefined_samples_total") or 0),
        bridged_samples=int(d.get("bridged_samples") or 0),
        q_unreliable_samples=int(d.get("q_unreliable_samples") or 0),
        classic=None,
        classic_read_back=d.get("classic"),
        segments=[x for x in map(_segment_from_json, d.get("segments") or []) if x is not None],
        events=[x for x in map(_event_from_json, d.get("events") or []) if x is not None],
        warnings=list(d.get("warnings") or []),
        extra={k: v for k, v in d.items() if k not in _KNOWN},
    )


def gate_from_json(d: dict[str, Any]) -> Gate | None:
    """The criteria and their outcomes recorded in a summary JSON object (None when
    it was judged on none)."""
    if not (isinstance(d.get("criteria"), dict) and isinstance(d.get("checks"), list)):
        return None
    checks = [
        Check(**{**c, "span": None if c.get("span") is None else tuple(c["span"])})
        for c in d["checks"]
    ]
    return Gate(Criteria.from_dict(d["criteria"], str(d.get("file", "<log>"))), checks)


# -- Markdown -----------------------------------------------------------------------------


def _fmt_s(x: float) -> str:
    return f"{x:.3f} s"


def markdown(summ: Summary | dict[str, Any], gate: Gate | None = None) -> str:
    """A short human summary: totals per state, the longest segment of each,
    criteria results (``gate``; of a JSON object, those it records) and warnings."""
    if isinstance(summ, Summary):
        s = summ
    else:
        s, gate = summary_from_json(summ), gate_from_json(summ)
    lines = [f"# yawq summary: {display_path(s.file)}", ""]
    a = s.assessment
    if not a.assessable:
        lines += [f"**Not assessable**: {a.why}. Every criterion fails on this log.", ""]
    if s.settings is not None:
        v, st = s.settings.vehicle, s.settings
        lines += [
            f"- vehicle: {vehicle_text(v)}",
            f"- duration: {_fmt_s(s.duration_s)}, {s.samples} samples, "
            f"ε = {st.epsilon:g}, axle forces: {st.forces['method']}",
            *_filter_line(st.provenance),
            *_threshold_line(st.thresholds),
            *_v_line(st.provenance),
            "",
        ]
    lines += [
        "| state | total | share of defined time | longest segment | when |",
        "|---|---|---|---|---|",
    ]
    for state in STATES:
        frac = s.fraction(state)
        share = "" if frac is None else f"{100 * frac:.1f} %"
        seg = s.longest[state]
        head = f"| {state} | {_fmt_s(s.totals_s[state])} | {share} |"
        if seg is None:
            lines.append(f"{head} – | – |")
        else:
            lines.append(f"{head} {_fmt_s(seg.duration_s)} | {seg.start_s:.3f}–{seg.end_s:.3f} s |")
    lines += ["", sample_counts(s), "", assessment_line(a)]
    lines += ["", f"{len(s.segments)} segment(s), {len(s.events)} event(s)."]
    lines += _event_lines(s.events)
    lines += _lap_lines(s)
    lines += classic_lines(s.classic_read_back if s.classic is None else classic_json(s.classic))
    if gate is not None and gate.checks:
        lines += ["", "Criteria:"]
        lines += [
            f"- {'PASS' if c.passed else 'FAIL'} {display_text(c.message)}" for c in gate.checks
        ]
    if s.warnings:
        lines += ["", "Warnings:", *(f"- {display_text(w)}" for w in s.warnings)]
    if s.extra.get("notes"):  # checks that could not run (yawq.plausibility)
        lines += ["", "Notes:", *(f"- {display_text(n)}" for n in s.extra["notes"])]
    return "\n".join(lines) + "\n"


def assessment_line(a: Assessment) -> str:
    """What the verdict rests on: decided time, assessable events, time outside events."""
    out = ", ".join(f"{k} {v:.2f} s" for k, v in a.outside_events_s.items())
    return (
        f"Assessed: {a.decided_s:.2f} s decided ({100 * a.decided_share:.0f} % of the log), "
        f"{a.decided_in_events_s:.2f} s of it in events; {a.events_assessable} of {a.events} "
        f"event(s) assessable; outside every event: {out}."
    )


def reason_counts(s: Summary) -> str:
    """The undefined samples by primary reason, those that occur (``no_slip 846, ...``)."""
    return ", ".join(f"{k} {n}" for k, n in s.undefined_samples.items() if n)


def sample_counts(s: Summary) -> str:
    """Where the samples went, adding up: called, bridged, undefined (by primary reason)."""
    n = s.undefined_samples_total
    why = reason_counts(s)
    return (
        f"{s.samples} samples: {s.called_samples} called, {s.bridged_samples} bridged "
        f"(state from the minimum segment), {n} undefined"
        + (f" (by primary reason: {why})" if n and why else "")
        + "."
    )


#: at most this many events are listed in the Markdown (all are in the JSON)
MAX_EVENT_ROWS = 100


def _lap_lines(s: Summary) -> list[str]:
    """The laps (a logger's beacon markers): time per state, shares of the lap's defined time."""
    laps = s.laps or [summary_lap(d) for d in s.extra.get("laps") or [] if isinstance(d, dict)]
    if not laps:
        return []
    lines = [
        "",
        "| lap | start | duration | defined | under | neutral | over |",
        "|---|---|---|---|---|---|---|",
    ]
    for lap in laps:
        defined = lap.duration_s - lap.totals_s.get("undefined", 0.0)
        share = {
            k: (lap.totals_s.get(k, 0.0) / defined if defined > 0 else None) for k in STATES[:3]
        }
        lines.append(
            f"| {lap.index} | {lap.start_s:.2f} s | {lap.duration_s:.2f} s | {max(defined, 0.0):.2f} s "
            f"| {_pct(share['under'])} | {_pct(share['neutral'])} | {_pct(share['over'])} |"
        )
    return lines


def summary_lap(d: dict[str, Any]) -> Lap:
    """A lap read back from the summary JSON."""
    totals = d.get("totals_s") or {}
    return Lap(int(d.get("index") or 0), _num(d.get("start_s")) or 0.0, _num(d.get("end_s")) or 0.0,
               {k: _num(totals.get(k)) or 0.0 for k in STATES})  # fmt: skip


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.0f} %"


#: the events table's columns as (Markdown header, HTML header); the two reports show
#: the same text in each (:func:`event_cells`); None: a column of the HTML only
EVENT_COLUMNS: tuple[tuple[str | None, str], ...] = (
    ("event", "event"), ("kind", "kind"), ("start", "start"), ("duration", "duration"),
    ("peak a_y", "peak a_y"), ("defined", "defined"),
    ("under, % of defined", "under, % of defined"),
    ("neutral, % of defined", "neutral, % of defined"),
    ("over, % of defined", "over, % of defined"),
    (None, "over-steer total in the event"),
    ("longest over", "longest over-steer segment"), ("where", "where"),
    ("peak abs(Q−1)", "peak abs(Q−1)"),
)  # fmt: skip


def event_cells(e: Event) -> list[tuple[str, float | None]]:
    """One event's row of the events table: per column of :data:`EVENT_COLUMNS`, the
    text and the number it shows (None for text; the HTML sorts by it)."""
    ep = e.longest_over
    dev = e.peak_q_deviation
    defined = max(e.defined_s, 0.0)
    shares = [(_pct(f), f) for f in (e.fraction(s) for s in ("under", "neutral", "over"))]
    over = e.totals_s.get("over", 0.0)
    return [
        (str(e.index), float(e.index)),
        (f"{e.kind} {e.direction}{'' if event_assessable(e) else ', not assessable'}", None),
        (f"{e.start_s:.2f} s", e.start_s),
        (f"{e.duration_s:.2f} s", e.duration_s),
        (f"{e.peak_ay:.1f} m/s²", e.peak_ay),
        (f"{defined:.2f} s", defined),
        *shares,
        (f"{over:.2f} s", over),
        ("–" if ep is None else f"{ep.duration_s:.2f} s at {ep.start_s:.2f} s",
         0.0 if ep is None else ep.duration_s),
        ("–" if ep is None else ep.phase, None),
        ("–" if dev is None else f"{dev:.2f}", dev),
    ]  # fmt: skip


def _event_lines(events: list[Event]) -> list[str]:
    """The events table: one row per manoeuvre, its defined time and the share of it in
    each state (one base: the event's defined time, as for the log and the criteria),
    its longest over-steer episode."""
    if not events:
        return []
    keep = [md is not None for md, _ in EVENT_COLUMNS]
    heads = [md for md, _ in EVENT_COLUMNS if md is not None]
    lines = ["", "| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for e in events[:MAX_EVENT_ROWS]:
        cells = [text for (text, _), k in zip(event_cells(e), keep, strict=True) if k]
        lines.append("| " + " | ".join(cells) + " |")
    if len(events) > MAX_EVENT_ROWS:
        lines.append(f"\n… and {len(events) - MAX_EVENT_ROWS} more event(s) in the summary JSON.")
    return lines


def _threshold_line(th: dict[str, Any] | None) -> list[str]:
    """The floors the analysis used."""
    if not th:
        return []
    seg = th["min_segment_s"]
    return [
        f"- assessed where |a·F_yf + b·F_yr| ≥ {th['min_moment']:.3g} N·m (a steady "
        f"a_y of {th['min_lateral_acc']:.3g} m/s²) and |α_f + α_r| ≥ {th['min_slip']:.3g} rad; "
        + (f"minimum segment {seg:.3g} s" if seg > 0 else "no minimum segment")
    ]


#: the vehicle's data a report shows: key, symbol, unit (the stiffnesses on request)
_VEHICLE_SHOWN = (("mass", "m", "kg"), ("yaw_inertia", "I_zz", "kg m²"), ("a", "a", "m"),
                  ("b", "b", "m"))  # fmt: skip
_STIFFNESS_SHOWN = (("cf", "C_f", "N/rad"), ("cr", "C_r", "N/rad"))


def vehicle_text(v: dict[str, Any] | None, stiffness: bool = False) -> str:
    """``name (m = 1300 kg, I_zz = 2000 kg m², a = 1.2 m, b = 1.4 m)`` of a vehicle's
    JSON form (the Markdown and the HTML report; ``stiffness``: C_f and C_r too);
    keys a summary read back lacks, or holds as no number, are left out."""
    if not isinstance(v, dict):
        return "–"
    shown = _VEHICLE_SHOWN + (_STIFFNESS_SHOWN if stiffness else ())
    parts = [
        f"{sym} = {v[k]:g} {unit}"
        for k, sym, unit in shown
        if isinstance(v.get(k), int | float) and not isinstance(v.get(k), bool)
    ]
    name = v.get("name") or "unnamed"
    return f"{name} ({', '.join(parts)})" if parts else str(name)


def _filter_line(provenance: Provenance) -> list[str]:
    """How the inputs were filtered, when they were."""
    lp = (provenance.get("derive") or {}).get("lowpass")
    if not lp:
        return []
    how = lp.get("chosen") or "--lowpass-hz"
    return [f"- inputs low-passed at {lp['cutoff_hz']:.2f} Hz ({how})"]


def _v_line(provenance: Provenance) -> list[str]:
    """Says so when the verdict uses an estimated lateral velocity (yawq.lateral)."""
    if provenance.get("v_source") != "estimated":
        return []
    tyre = (provenance.get("lateral") or {}).get("tyre") or {}
    return [
        "- lateral velocity v: estimated, not logged (kinematics and rear-axle tyre model, "
        f"C_r = {tyre.get('c_r_n_per_rad', float('nan')):.0f} N/rad, "
        f"{tyre.get('c_r_source', '')}); the verdict uses the estimate"
    ]


def combined_table(summaries: list[tuple[str, Summary | None, bool | None]]) -> str:
    """One Markdown row per log (its path, its summary — None if it could not be
    read — and whether it met its criteria — None without criteria): duration,
    time and share per state, longest over / under segment, and the verdict."""
    head = (
        "| log | duration s | under s (%) | neutral s (%) | over s (%) | undefined s "
        "| longest over s | longest under s | result |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]
    for path, maybe, passed in summaries:
        if maybe is None:
            lines.append(f"| {_cell(path)} | | | | | | | | ERROR |")
            continue
        s: Summary = maybe

        def cell(state: str, s: Summary = s) -> str:
            f = s.fraction(state)
            return f"{s.totals_s[state]:.3f}" + ("" if f is None else f" ({100 * f:.1f})")

        def long(state: str, s: Summary = s) -> str:
            seg = s.longest[state]
            return "–" if seg is None else f"{seg.duration_s:.3f}"

        result = "–" if passed is None else ("PASS" if passed else "FAIL")
        lines.append(
            f"| {_cell(s.file)} | {s.duration_s:.3f} | {cell('under')} | {cell('neutral')} "
            f"| {cell('over')} | {s.totals_s['undefined']:.3f} | {long('over')} "
            f"| {long('under')} | {result} |"
        )
    return "\n".join(lines) + "\n"


def _cell(path: str) -> str:
    """A path in a Markdown table cell: one line, ``|`` escaped."""
    return display_path(path).replace("|", "\\|")
