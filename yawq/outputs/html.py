"""A self-contained HTML page for one analysed log, to investigate it in a browser.

Everything is inline (CSS, a small script, the figures as ``data:image/png;base64``
URIs): no network, so the page can be archived as a CI artefact or mailed as one
file. All text from the summary is escaped. What the page offers:

- every table sorts by a click on a column header (by the number a cell shows);
- the segment table pages (:data:`PAGE_ROWS` rows) and filters by state and minimum
  duration; cells never wrap, a wide table scrolls sideways;
- every event row, and every criterion whose worst span lies in an event, links to
  that event's zoom (``#event-N``): steer, yaw rate, a_y, ε (scaled to the event), Q
  and the state, drawn for up to :data:`ZOOM_IMAGES` events (those a failing
  criterion points to, then the most over-steer), with the ``yawq plot`` command that
  draws any event, or any span, at full size.

Without a script the page still reads: every row is shown and the links still jump.
"""

from __future__ import annotations

import base64
import math
import shlex
from collections.abc import Mapping, Sequence
from html import escape
from pathlib import Path
from typing import Any

from ..criteria import Check
from ..errors import display_path, display_text
from ..events import Event
from ..measures import STATES
from ..report import EVENT_COLUMNS, assessment_line, event_cells
from ..summary import SegmentSummary, Summary
from .html_assets import CSS, JS

#: At most this many segment rows are written (the JSON summary has them all).
MAX_SEGMENT_ROWS = 5_000
#: segment rows per page (the script pages the table; all rows are in the file)
PAGE_ROWS = 50
#: at most this many events get a zoom image (each costs about 0.15 s to draw and
#: 21 kB); every event has its section, numbers and ``yawq plot`` command
ZOOM_IMAGES = 30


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


def _check_value(c: Check, x: float | None) -> str:
    if x is None:
        return "not assessed"
    return _s(x) if c.unit == "s" else _pct(x)


def _v(x: Any) -> str:
    """A ``data-v`` attribute: the number a cell shows, for sorting ("" if none)."""
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        return ' data-v=""'
    return f' data-v="{x!r}"'


def _td(text: str, x: Any) -> str:
    """A numeric cell: its text, and the number for sorting."""
    return f"<td class=num{_v(x)}>{_e(text)}</td>"


def event_of(span: tuple[float, float] | None, events: Sequence[Event]) -> Event | None:
    """The event that holds most of ``span`` (None: none overlaps it)."""
    if span is None:
        return None
    a, b = span
    best, most = None, -1.0
    for e in events:
        lap = min(b, e.end_s) - max(a, e.start_s)
        if lap > most and (lap > 0 or e.start_s <= a <= e.end_s):
            best, most = e, lap
    return best


def _checks_html(checks: Sequence[Check], events: Sequence[Event]) -> list[str]:
    n_fail = sum(not c.passed for c in checks)
    verdict = (
        '<span class="pass">all passed</span>'
        if n_fail == 0
        else f'<span class="fail">{n_fail} of {len(checks)} failed</span>'
    )
    out = [
        f"<h2>Criteria: {verdict}</h2>",
        '<div class="scroll"><table class="sortable" id="criteria"><thead><tr><th>criterion</th>'
        "<th>result</th><th class=num>measured</th><th class=num>limit</th><th>where</th>"
        "<th>message</th></tr></thead><tbody>",
    ]
    for c in checks:
        res = '<span class="pass">pass</span>' if c.passed else '<span class="fail">FAIL</span>'
        where = "–" if c.span is None else f"{c.span[0]:.3f}–{c.span[1]:.3f} s"
        ev = event_of(c.span, events)
        if ev is not None:  # the worst span lies in an event: its zoom
            where = (
                f'<a href="#event-{ev.index}" class="zoom-link">{_e(where)}, event {ev.index}</a>'
            )
        else:
            where = _e(where if c.span is None else f"{where}, outside every event")
        out.append(
            f"<tr><td>{_e(c.name)}</td><td>{res}</td>"
            f"{_td(_check_value(c, c.measured), c.measured)}"
            f"{_td(_check_value(c, c.limit), c.limit)}"
            f"<td>{where}</td><td>{_e(c.message)}</td></tr>"
        )
    out.append("</tbody></table></div>")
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


def plot_command(annotated: str, start: float, end: float, out: str) -> str:
    """The ``yawq plot`` command that draws [start, end] s of an annotated file."""
    return (
        f"yawq plot {shlex.quote(annotated)} -o {shlex.quote(out)} "
        f"--start {math.floor(start * 100) / 100:.2f} --end {math.ceil(end * 100) / 100:.2f}"
    )


def event_title(e: Event) -> str:
    """An event's zoom title: what and when, over-steer total and longest segment
    (the texts of the events table)."""
    cells = dict(zip(_HEADS, (t for t, _ in event_cells(e)), strict=True))
    return (
        f"event {e.index} ({cells['kind']}), {e.start_s:.2f}–{e.end_s:.2f} s: "
        f"over-steer total in the event {cells['over-steer total in the event']}, "
        f"longest over-steer segment {cells['longest over-steer segment']}"
    )


def zoom_choice(
    events: Sequence[Event], checks: Sequence[Check] | None = None, limit: int = ZOOM_IMAGES
) -> list[int]:
    """The events that get a zoom image, at most ``limit``: those a failing criterion
    points to, then the most over-steer, then the largest peak |Q − 1| (in event order)."""
    pointed = {
        ev.index
        for c in checks or ()
        if not c.passed and (ev := event_of(c.span, events)) is not None
    }

    def rank(e: Event) -> tuple[bool, float, float, int]:
        dev = e.peak_q_deviation
        return (e.index not in pointed, -e.totals_s.get("over", 0.0),
                -(dev if dev is not None else -1.0), e.index)  # fmt: skip

    return sorted(e.index for e in sorted(events, key=rank)[: max(limit, 0)])


#: how a legend key of each kind of :func:`yawq.outputs.figures.zoom_legend` is coloured
_KEY_STYLE = {"line": "border-color", "dashed": "border-color", "patch": "background",
              "marker": "color"}  # fmt: skip


def _legend_html() -> str:
    """The zooms' legend, once over all of them (their PNGs have none)."""
    from .figures import zoom_legend

    items = "".join(
        f'<span><span class="k {kind}" style="{_KEY_STYLE[kind]}:{color}">'
        f"{'▲▼' if kind == 'marker' else ''}</span>{_e(label.removeprefix('▲▼ '))}</span>"
        for label, kind, color in zoom_legend()
    )
    return f'<div class="legend">{items}</div>'


def _zooms_html(
    events: Sequence[Event], zooms: Mapping[int, bytes], annotated: str | None, stem: str
) -> list[str]:
    """One folded section per event (``id="event-N"``): its title, its zoom image if
    drawn, the command for a full-size zoom."""
    from .figures import ZOOM_PAD_S

    if not events:
        return []
    out = [
        f"<h2>Event zooms ({len(zooms)} of {len(events)} drawn)</h2>",
        '<p class="note">Each event ± '
        f"{ZOOM_PAD_S:g} s. Drawn: the events a failing criterion points to, then the most "
        f"over-steer (at most {ZOOM_IMAGES}); the command under each draws it, or any span, "
        "at full size with every panel of the overview.</p>",
    ]
    if zooms:
        out.append(_legend_html())
    name = annotated or f"{stem}.yawq.parquet"
    for e in events:
        png = zooms.get(e.index)
        cmd = plot_command(name, e.start_s - ZOOM_PAD_S, e.end_s + ZOOM_PAD_S,
                           f"{stem}.event-{e.index}.png")  # fmt: skip
        cmd = display_text(cmd)  # a name that is not UTF-8 printed escaped, as everywhere
        body = (
            f'<img src="data:image/png;base64,{base64.b64encode(png).decode("ascii")}" '
            f'alt="{_e(event_title(e))}" loading="lazy">'
            if png
            else '<p class="note">Not drawn here (see above); the command draws it.</p>'
        )
        where = "" if annotated else f" (it needs the annotated {name} of yawq analyse)"
        out += [
            f'<details class="zoom" id="event-{e.index}"><summary>{_e(event_title(e))}</summary>',
            body,
            f'<p class="note">A full-size zoom, in the folder of this report{where}:</p>',
            f'<code class="cmd">{_e(cmd)}</code>',
            "</details>",
        ]
    return out


def _facts(s: Summary) -> list[tuple[str, Any]]:
    """The page's head: what was analysed, with what, and where the samples went."""
    from ..report import reason_counts, vehicle_text

    file = display_path(s.file)  # one line, encodable: as in every report
    st = s.settings
    share = f" ({_pct(s.defined_s / s.duration_s)} of the duration)" if s.duration_s > 0 else ""
    facts = [
        ("file", file),
        ("vehicle", vehicle_text(None if st is None else st.vehicle, stiffness=True)),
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

    return facts


def _states_html(s: Summary) -> list[str]:
    """The time per state table."""
    out: list[str] = []
    out += [
        "<h2>Time per state</h2>",
        '<div class="scroll"><table class="sortable" id="states"><thead><tr><th>state</th>'
        "<th class=num>total</th><th class=num>share of defined time</th>"
        "<th class=num>longest segment</th><th>when</th></tr></thead><tbody>",
    ]
    for state in STATES:
        seg = s.longest.get(state)
        frac = None if state == "undefined" else s.fraction(state)
        out.append(
            f'<tr><td><span class="swatch {state}"></span>{state}</td>'
            f"{_td(_s(s.totals_s.get(state)), s.totals_s.get(state))}"
            f"{_td('' if state == 'undefined' else _pct(frac), frac)}"
            f"{_td(_s(seg.duration_s) if seg else '–', seg.duration_s if seg else None)}"
            f"<td>{_when(seg)}</td></tr>"
        )
    out.append("</tbody></table></div>")

    return out


def _segments_html(segments: Sequence[SegmentSummary], max_segments: int) -> list[str]:
    """The segment table (paged and filtered by the page's script), at most
    ``max_segments`` rows."""
    out: list[str] = []
    shown = segments[: max(max_segments, 0)]
    options = "".join(f'<option value="{st_}">{st_}</option>' for st_ in STATES)
    out += [
        f"<h2>Segments ({len(segments)})</h2>",
        '<div class="controls" id="segment-controls" hidden>'
        f'<label>state <select id="seg-state"><option value="">all</option>{options}</select>'
        '</label><label>minimum duration [s] <input id="seg-min" type="number" min="0" '
        'step="0.01" value="0" size="6"></label>'
        '<label>rows per page <select id="seg-size">'
        + "".join(f'<option value="{n}">{n}</option>' for n in (PAGE_ROWS, 200, 1000))
        + '<option value="all">all</option></select></label>'
        '<button type="button" id="seg-prev">‹ previous</button>'
        '<button type="button" id="seg-next">next ›</button>'
        '<span id="seg-info"></span></div>',
        '<div class="scroll"><table class="segments sortable" id="segments"><thead><tr>'
        "<th class=num>#</th><th>state</th><th class=num>start</th><th class=num>end</th>"
        "<th class=num>duration</th><th class=num>samples</th></tr></thead><tbody>",
    ]
    for seg in shown:
        cls = seg.state if seg.state in STATES else "undefined"
        out.append(
            f'<tr data-state="{_e(cls)}">{_td(str(seg.index), seg.index)}'
            f'<td><span class="swatch {cls}"></span>{_e(seg.state)}</td>'
            f"{_td(_s(seg.start_s), seg.start_s)}{_td(_s(seg.end_s), seg.end_s)}"
            f"{_td(_s(seg.duration_s), seg.duration_s)}{_td(str(seg.samples), seg.samples)}</tr>"
        )
    out.append("</tbody></table></div>")
    if len(segments) > max_segments:
        out.append(
            f'<p class="note">{len(segments) - max_segments} more segment(s) not shown; '
            "the summary JSON lists them all.</p>"
        )
    return out


def html_report(
    summary: Summary | dict[str, Any],
    png: bytes | None = None,
    checks: Sequence[Check] | None = None,
    max_segments: int = MAX_SEGMENT_ROWS,
    zooms: Mapping[int, bytes] | None = None,
    annotated: str | None = None,
) -> str:
    """The HTML page: summary, criteria (``checks``; of a summary JSON object, by
    default those it records), warnings, figure (``png``), events and their zooms
    (``zooms``: PNG per event number, :func:`yawq.outputs.figures.zoom_pngs`),
    segments. ``annotated``: the annotated Parquet's name beside the page, for the
    ``yawq plot`` commands."""
    from ..report import gate_from_json, summary_from_json
    from .files import output_stem

    if not isinstance(summary, Summary):
        gate = gate_from_json(summary)
        if checks is None and gate is not None:
            checks = gate.checks
        summary = summary_from_json(summary)
    s = summary
    file = display_path(s.file)  # one line, encodable: as in every report
    warnings = s.warnings
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>yawq: {_e(file)}</title>",
        f"<style>{CSS}</style></head><body>",
        f"<h1>yawq report: {_e(file)}</h1>",
        *_assessment_html(s),
        "<dl>",
        *(f"<dt>{_e(k)}</dt><dd>{_e(v)}</dd>" for k, v in _facts(s)),
        "</dl>",
    ]

    if checks:
        out += _checks_html(checks, s.events)

    if warnings:
        out.append("<h2>Warnings</h2>")
        out += [f'<p class="warn">{_e(w)}</p>' for w in warnings]

    out += _states_html(s)
    if png:
        data = base64.b64encode(png).decode("ascii")
        out += [
            "<h2>Time histories</h2>",
            f'<img src="data:image/png;base64,{data}" '
            f'alt="steer, yaw rate, ε_d, ε_n, Q and state of {_e(file)}">',
        ]

    stem = annotated.removesuffix(".yawq.parquet") if annotated else output_stem(s.file)
    out += _events_html(s.events)
    out += _zooms_html(s.events, zooms or {}, annotated, stem)
    out += _segments_html(s.segments, max_segments)
    out += [f"<script>{JS}</script>", "</body></html>", ""]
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


#: the events table's columns that hold text, not numbers
_TEXT_COLUMNS = {"kind", "where"}
#: the events table's HTML headers
_HEADS = [html for _, html in EVENT_COLUMNS]


def _events_html(events: Sequence[Event]) -> list[str]:
    """The events table: the Markdown report's columns and texts (:func:`event_cells`),
    the states' shares also as a bar; a click on a row opens its zoom."""
    if not events:
        return []
    heads = "".join(
        f"<th{'' if c in _TEXT_COLUMNS else ' class=num'}>{_e(c)}</th>"
        + ("<th>states, of defined time</th>" if c == "defined" else "")
        for c in _HEADS
    )
    out = [
        f"<h2>Events ({len(events)})</h2>",
        '<p class="note">A click on a row opens its zoom.</p>',
        f'<div class="scroll"><table class="events sortable" id="events"><thead><tr>{heads}'
        "</tr></thead><tbody>",
    ]
    for e in events:
        cells = []
        for c, (text, x) in zip(_HEADS, event_cells(e), strict=True):
            if c == "event":
                cells.append(f'<td class=num{_v(x)}><a href="#event-{e.index}">{_e(text)}</a></td>')
            elif c in _TEXT_COLUMNS:
                cells.append(f"<td>{_e(text)}</td>")
            else:
                cells.append(_td(text, x))
            if c == "defined":
                cells.append(f"<td>{_share_bar(e)}</td>")
        out.append(f'<tr data-href="#event-{e.index}">{"".join(cells)}</tr>')
    out.append("</tbody></table></div>")
    return out


def report_page(
    result: Any, summary: Summary, checks: Sequence[Check] | None = None,
    annotated: str | None = None, zoom_images: int = ZOOM_IMAGES,
) -> str:  # fmt: skip
    """The page of an analysed log (a :class:`yawq.pipeline.Result` and its summary):
    the overview figure without zooms, a zoom image for each event of
    :func:`zoom_choice`, everything else from the summary."""
    from .figures import figure, png_bytes, zoom_pngs

    eps = result.options.epsilon
    png = png_bytes(figure(result, title=summary.file, epsilon=eps, zooms=False))
    chosen = set(zoom_choice(summary.events, checks, zoom_images))
    spans = [(e.index, e.start_s, e.end_s, "") for e in summary.events if e.index in chosen]
    zooms = zoom_pngs(result, spans, eps)
    return html_report(summary, png, checks, zooms=zooms, annotated=annotated)


def write_html(path: str | Path, text: str, inputs: Sequence[str] = ()) -> Path:
    """Write the page atomically (temporary file in the same folder, then rename)."""
    from .atomic import atomic_outputs

    target = Path(path)
    data = text.encode("utf-8")
    with atomic_outputs(list(inputs)) as add:
        add(target, lambda p: p.write_bytes(data))
    return target
