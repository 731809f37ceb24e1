"""A self-contained HTML page for one analysed log.

Everything is inline (CSS, the figure as a ``data:image/png;base64`` URI),
so the page can be archived as a CI artefact or mailed as one file. All text
from the summary is escaped.
"""

from __future__ import annotations

import base64
import math
from collections.abc import Sequence
from html import escape
from pathlib import Path
from typing import Any

from ..criteria import Check
from ..errors import display_path
from ..events import Event
from ..measures import STATES
from ..report import assessment_line
from ..summary import SegmentSummary, Summary

#: At most this many segment rows are written (the JSON summary has them all).
MAX_SEGMENT_ROWS = 5_000

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 2em auto;
       max-width: 1150px; padding: 0 1em; color: #222; line-height: 1.4; }
h1 { font-size: 1.4em; word-break: break-all; }
h2 { font-size: 1.15em; margin-top: 1.6em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.5em 0; }
th, td { border: 1px solid #ddd; padding: 0.25em 0.7em; text-align: left; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; }
th { background: #f4f4f4; }
dl { display: grid; grid-template-columns: max-content auto; gap: 0.2em 1.2em; }
dt { font-weight: 600; } dd { margin: 0; }
img { max-width: 100%; height: auto; border: 1px solid #eee; }
.swatch { display: inline-block; width: 0.9em; height: 0.9em; margin-right: 0.4em;
          vertical-align: -0.1em; border-radius: 2px; }
.under { background: #1f77b4; } .neutral { background: #2ca02c; }
.over { background: #d62728; } .undefined { background: #9e9e9e; }
.pass { color: #1a7f37; font-weight: 600; } .fail { color: #c62828; font-weight: 600; }
.warn { background: #fff8e1; border-left: 4px solid #f9a825; padding: 0.4em 0.8em; }
.note { color: #666; font-size: 0.9em; }
.bar { display: flex; width: 12em; height: 0.9em; border: 1px solid #ccc; }
.bar span { display: block; height: 100%; }
"""

#: segments are folded away (a <details> element) when there are more than this
FOLD_SEGMENTS = 200


def _e(x: Any) -> str:
    return escape(str(x), quote=True)


def _s(x: Any, digits: int = 3) -> str:
    """Seconds, or a dash when missing."""
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        return "–"
    return f"{x:.{digits}f} s"


def _pct(x: Any) -> str:
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        return "–"
    return f"{100 * x:.1f} %"


def _when(seg: SegmentSummary | None) -> str:
    """``start–end s`` of a segment, or a dash."""
    return "–" if seg is None else f"{seg.start_s:.3f}–{seg.end_s:.3f} s"


def _vehicle(v: Any) -> str:
    if not isinstance(v, dict):
        return "–"
    name = v.get("name") or "unnamed"
    parts = [
        f"{k} = {v[k]:g} {u}"
        for k, u in (
            ("mass", "kg"),
            ("yaw_inertia", "kg m²"),
            ("a", "m"),
            ("b", "m"),
            ("cf", "N/rad"),
            ("cr", "N/rad"),
        )
        if isinstance(v.get(k), int | float)
    ]
    return f"{name} ({', '.join(parts)})" if parts else str(name)


def _check_value(c: Check, x: float | None) -> str:
    if x is None:
        return "not assessed"
    return _s(x) if c.unit == "s" else _pct(x)


def _checks_html(checks: Sequence[Check]) -> list[str]:
    n_fail = sum(not c.passed for c in checks)
    verdict = (
        '<span class="pass">all passed</span>'
        if n_fail == 0
        else f'<span class="fail">{n_fail} of {len(checks)} failed</span>'
    )
    out = [
        f"<h2>Criteria: {verdict}</h2>",
        "<table><thead><tr><th>criterion</th><th>result</th><th class=num>measured</th>"
        "<th class=num>limit</th><th>where</th><th>message</th></tr></thead><tbody>",
    ]
    for c in checks:
        res = '<span class="pass">pass</span>' if c.passed else '<span class="fail">FAIL</span>'
        where = "–" if c.span is None else f"{c.span[0]:.3f}–{c.span[1]:.3f} s"
        out.append(
            f"<tr><td>{_e(c.name)}</td><td>{res}</td>"
            f"<td class=num>{_e(_check_value(c, c.measured))}</td>"
            f"<td class=num>{_e(_check_value(c, c.limit))}</td>"
            f"<td>{_e(where)}</td><td>{_e(c.message)}</td></tr>"
        )
    out.append("</tbody></table>")
    return out


def _assessment_html(s: Summary) -> list[str]:
    """First on the page: whether the log can support a verdict, and what it rests on."""
    a = s.assessment
    line = f"<p>{_e(assessment_line(a))}</p>"
    if a.assessable:
        return [line]
    return [
        f'<p class="warn"><strong>Not assessable</strong>: {_e(a.why)}. '
        "Every criterion fails on this log.</p>",
        line,
    ]


def html_report(
    summary: Summary | dict[str, Any],
    png: bytes | None = None,
    checks: Sequence[Check] | None = None,
    max_segments: int = MAX_SEGMENT_ROWS,
) -> str:
    """The HTML page: summary, criteria (``checks``; of a summary JSON object, by
    default those it records), warnings, figure, segments."""
    from ..report import gate_from_json, reason_counts, summary_from_json

    if not isinstance(summary, Summary):
        gate = gate_from_json(summary)
        if checks is None and gate is not None:
            checks = gate.checks
        summary = summary_from_json(summary)
    s = summary
    file = display_path(s.file)  # one line, encodable: as in every report
    segments, warnings, st = s.segments, s.warnings, s.settings
    share = f" ({_pct(s.defined_s / s.duration_s)} of the duration)" if s.duration_s > 0 else ""
    facts = [
        ("file", file),
        ("vehicle", _vehicle(None if st is None else st.vehicle)),
        ("ε (neutral margin)", "–" if st is None else st.epsilon),
        ("duration", _s(s.duration_s)),
        (
            "samples",
            f"{s.samples}: {s.called_samples} called, {s.bridged_samples} bridged (state from "
            f"the minimum segment), {s.undefined_samples_total} undefined",
        ),
        ("defined time", f"{_s(s.defined_s)}{share}"),
        ("axle forces", "–" if st is None else st.forces.get("method", "–")),
        ("yawq version", "–" if st is None else st.yawq_version),
    ]
    if any(s.undefined_samples.values()):
        facts.append(("undefined samples, by primary reason", reason_counts(s)))

    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>yawq: {_e(file)}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>yawq report: {_e(file)}</h1>",
        *_assessment_html(s),
        "<dl>",
        *(f"<dt>{_e(k)}</dt><dd>{_e(v)}</dd>" for k, v in facts),
        "</dl>",
    ]

    if checks:
        out += _checks_html(checks)

    if warnings:
        out.append("<h2>Warnings</h2>")
        out += [f'<p class="warn">{_e(w)}</p>' for w in warnings]

    out += [
        "<h2>Time per state</h2>",
        "<table><thead><tr><th>state</th><th class=num>total</th>"
        "<th class=num>share of defined time</th><th class=num>longest segment</th>"
        "<th>when</th></tr></thead><tbody>",
    ]
    for state in STATES:
        seg = s.longest.get(state)
        frac = "" if state == "undefined" else _pct(s.fraction(state))
        out.append(
            f'<tr><td><span class="swatch {state}"></span>{state}</td>'
            f"<td class=num>{_s(s.totals_s.get(state))}</td>"
            f"<td class=num>{frac}</td>"
            f"<td class=num>{_s(seg.duration_s) if seg else '–'}</td>"
            f"<td>{_when(seg)}</td></tr>"
        )
    out.append("</tbody></table>")

    if png:
        data = base64.b64encode(png).decode("ascii")
        out += [
            "<h2>Time histories</h2>",
            f'<img src="data:image/png;base64,{data}" '
            f'alt="steer, yaw rate, ε_d, ε_n, Q and state of {_e(file)}">',
        ]

    out += _events_html(s.events)
    fold = len(segments) > FOLD_SEGMENTS
    out += [
        f"<h2>Segments ({len(segments)})</h2>",
        *(["<details><summary>show the segments</summary>"] if fold else []),
        '<table class="segments"><thead><tr><th class=num>#</th><th>state</th>'
        "<th class=num>start</th><th class=num>end</th><th class=num>duration</th>"
        "<th class=num>samples</th></tr></thead><tbody>",
    ]
    for seg in segments[: max(max_segments, 0)]:
        cls = seg.state if seg.state in STATES else "undefined"
        out.append(
            f"<tr><td class=num>{_e(seg.index)}</td>"
            f'<td><span class="swatch {cls}"></span>{_e(seg.state)}</td>'
            f"<td class=num>{_s(seg.start_s)}</td><td class=num>{_s(seg.end_s)}</td>"
            f"<td class=num>{_s(seg.duration_s)}</td>"
            f"<td class=num>{_e(seg.samples)}</td></tr>"
        )
    out.append("</tbody></table>")
    if fold:
        out.append("</details>")
    if len(segments) > max_segments:
        out.append(
            f'<p class="note">{len(segments) - max_segments} more segment(s) not shown; '
            "the summary JSON lists them all.</p>"
        )
    out += ["</body></html>", ""]
    return "\n".join(out)


def _share_bar(e: Event) -> str:
    """The event's defined time as one stacked bar of its states (the base of the shares
    beside it, in a column of its own)."""
    d = e.defined_s
    if d <= 0:
        return ""
    parts = "".join(
        f'<span class="{st}" style="width:{100 * e.totals_s[st] / d:.1f}%"></span>'
        for st in STATES[:3]
        if e.totals_s[st] > 0
    )
    return f'<div class="bar">{parts}</div>'


def _events_html(events: Sequence[Event]) -> list[str]:
    """The events table: kind, span, peak a_y, the defined time and the share of it in
    each state (a bar and numbers: one base), the longest over-steer episode and where it
    lies."""
    if not events:
        return []
    out = [
        f"<h2>Events ({len(events)})</h2>",
        '<table class="events"><thead><tr><th class=num>#</th><th>kind</th>'
        "<th class=num>start</th><th class=num>duration</th><th class=num>peak a_y</th>"
        "<th class=num>defined</th><th>states, of defined time</th>"
        "<th class=num>under, % of defined</th><th class=num>neutral, % of defined</th>"
        "<th class=num>over, % of defined</th>"
        "<th class=num>longest over</th><th>where</th><th class=num>peak |Q − 1|</th>"
        "</tr></thead><tbody>",
    ]
    for e in events:
        ep = e.longest_over
        out.append(
            f"<tr><td class=num>{e.index}</td><td>{_e(e.kind)} {_e(e.direction)}</td>"
            f"<td class=num>{_s(e.start_s, 2)}</td><td class=num>{_s(e.duration_s, 2)}</td>"
            f"<td class=num>{e.peak_ay:.1f} m/s²</td>"
            f"<td class=num>{_s(max(e.defined_s, 0.0), 2)}</td><td>{_share_bar(e)}</td>"
            f"<td class=num>{_pct(e.fraction('under'))}</td>"
            f"<td class=num>{_pct(e.fraction('neutral'))}</td>"
            f"<td class=num>{_pct(e.fraction('over'))}</td>"
            f"<td class=num>{'–' if ep is None else _s(ep.duration_s, 2)}</td>"
            f"<td>{'–' if ep is None else _e(ep.phase)}</td>"
            f"<td class=num>{'–' if e.peak_q_deviation is None else f'{e.peak_q_deviation:.2f}'}"
            "</td></tr>"
        )
    out.append("</tbody></table>")
    return out


def write_html(path: str | Path, text: str, inputs: Sequence[str] = ()) -> Path:
    """Write the page atomically (temporary file in the same folder, then rename)."""
    from .atomic import atomic_outputs

    target = Path(path)
    data = text.encode("utf-8")
    with atomic_outputs(list(inputs)) as add:
        add(target, lambda p: p.write_bytes(data))
    return target
