"""The figure (headless PNG) and the self-contained HTML report."""

from __future__ import annotations

import base64
import io
import json
import os
import re
import subprocess
import sys
import time
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

from tests.conftest import invoke, sim
from yawq.criteria import Check, Criteria
from yawq.criteria import evaluate as _evaluate
from yawq.measures import STATES
from yawq.outputs.annotated import annotated_table, write_parquet
from yawq.outputs.figures import (
    BUCKETS,
    MAX_POINTS,
    MAX_RUNS,
    column_stats,
    decimate,
    figure,
    label_rows,
    png_bytes,
    save_png,
    zoom_pngs,
)
from yawq.outputs.figures.columns import _columns
from yawq.outputs.figures.draw import _interior_limits
from yawq.outputs.figures.reduce import _event_table, _spans
from yawq.outputs.html import ZOOM_IMAGES, html_report, write_html, zoom_choice
from yawq.pipeline import Options, Result, analyse
from yawq.report import EVENT_COLUMNS, summary, summary_from_json


def evaluate(criteria: Criteria, summ: dict[str, Any]) -> list[Check]:
    """The criteria on a summary JSON object (as written, read back, or hand-made)."""
    return _evaluate(criteria, summary_from_json(summ))


PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def sine() -> Result:
    v, s = sim("under", "sine", frequency=0.5, duration=4.0)
    return analyse(s, v)


@pytest.fixture(scope="module")
def over_step() -> Result:
    v, s = sim("over", "step")
    return analyse(s, v)


def pixels(png: bytes) -> np.ndarray:
    import matplotlib.image as mpimg

    return mpimg.imread(io.BytesIO(png), format="png")


# --- figure --------------------------------------------------------------------


@pytest.mark.slow
def test_png_from_annotated_table(sine: Result, over_step: Result) -> None:
    fig = figure(annotated_table(sine))
    png = png_bytes(fig)
    assert png.startswith(PNG_MAGIC)
    img = pixels(png)
    w, h = fig.get_size_inches() * fig.dpi
    assert img.shape[:2] == (round(h), round(w))
    assert img.shape[0] > 600 and img.shape[1] > 800
    # not blank: many distinct colours (lines, four band colours, hatching)
    assert len(np.unique(img.reshape(-1, img.shape[-1]), axis=0)) > 50
    other = pixels(png_bytes(figure(annotated_table(over_step))))
    assert other.shape == img.shape
    assert np.abs(other - img).mean() > 0.01  # different data, different picture


def test_four_panels_labels_and_title(sine: Result) -> None:
    fig = figure(annotated_table(sine))
    axes = fig.axes
    assert len(axes) == 5  # 4 panels + the yaw-rate twin
    labels = " | ".join(ax.get_ylabel() for ax in axes)
    for needle in ("[rad]", "[rad/s]", r"\varepsilon", "clipped to -1…3", "Q_s"):
        assert needle in labels
    assert "[s]" in axes[3].get_xlabel()
    assert "<simulated>" in fig.get_suptitle()
    assert "Table 1" in fig.get_suptitle()  # vehicle name from the table metadata
    # Q panel is clipped to the readable range
    q_lines = [ln for ln in axes[2].get_lines() if ln.get_color() == "black"]
    q = np.concatenate([np.asarray(ln.get_ydata(), float) for ln in q_lines])
    assert np.nanmin(q) >= -1 and np.nanmax(q) <= 3
    assert np.nanmax(np.abs(sine.q)) > 3  # ... although the data go far beyond
    # all panels share the time axis
    assert axes[0].get_xlim() == axes[3].get_xlim() == (0.0, 4.0)
    # every panel has a legend
    assert all(ax.get_legend() is not None for ax in axes[:4])


def test_state_bands_follow_the_segments(sine: Result) -> None:
    """Bands are built from runs: one per segment, in the right colour (state)."""
    cols, _ = _columns(annotated_table(sine))
    bands = _spans(cols["time"], cols["state"], 4)
    for code, state in enumerate(STATES):
        want = [(s.start_s, s.duration_s) for s in sine.segments if s.state == state]
        got = bands.get(code, [])
        assert len(got) == len(want), state
        np.testing.assert_allclose(np.array(got, float).reshape(-1, 2), np.reshape(want, (-1, 2)))


def test_inputs_table_result_dict_and_parquet_agree(sine: Result, tmp_path: Path) -> None:
    table = annotated_table(sine)
    path = tmp_path / "run.yawq.parquet"
    write_parquet(table, path)
    read_back = pq.read_table(path)
    as_dict: dict[str, Any] = {
        "time": sine.signals.time,
        "steer": sine.signals.get("steer"),
        "yaw_rate": sine.signals.get("yaw_rate"),
        "eps_d": sine.eps_d,
        "eps_n": sine.eps_n,
        "q": sine.q,
        "q_s": sine.q_s,
        "q_reliable": sine.q_reliable,
        "confidence": sine.confidence,
        "event": None if sine.events is None else sine.events.sample_event,
        "ay": (sine.forces.front + sine.forces.rear) / sine.vehicle.mass,  # as the events
        "state": np.array(
            [{-1: "under", 0: "neutral", 1: "over", 2: "undefined"}[c] for c in sine.state]
        ),
    }
    ref, _ = _columns(table)
    for data in (read_back, sine, as_dict, {**as_dict, "state": sine.state}):
        cols, _ = _columns(data)
        for k in ref:
            np.testing.assert_array_equal(cols[k], ref[k], err_msg=k)
    png = png_bytes(figure(read_back, title="run.csv"))
    assert png.startswith(PNG_MAGIC)


def test_minimal_and_degenerate_inputs() -> None:
    t = np.linspace(0, 1, 5)
    fig = figure({"time": t, "state": ["undefined"] * 5})
    assert png_bytes(fig).startswith(PNG_MAGIC)
    fig = figure({"time": np.array([0.0]), "state": np.array([0])})
    assert png_bytes(fig).startswith(PNG_MAGIC)
    with pytest.raises(ValueError, match="time"):
        figure({"state": ["under"]})
    with pytest.raises(ValueError, match="has 2 values"):
        figure({"time": t, "state": ["under"] * 5, "q": [1.0, 2.0]})
    with pytest.raises(TypeError):
        figure(42)


def test_save_png_atomic(sine: Result, tmp_path: Path) -> None:
    out = tmp_path / "plots" / "run.png"
    assert save_png(figure(sine), out) == out
    assert out.read_bytes().startswith(PNG_MAGIC)
    assert [p.name for p in out.parent.iterdir()] == ["run.png"]


def test_headless_without_pyplot_or_display(tmp_path: Path) -> None:
    """Importing yawq pulls in no matplotlib; plotting needs no display or pyplot."""
    code = (
        "import sys, numpy as np\n"
        "import yawq, yawq.outputs.figures, yawq.criteria, yawq.outputs.junit, yawq.outputs.html\n"
        "assert 'matplotlib' not in sys.modules, 'imported at import time'\n"
        "from yawq.outputs.figures import figure, png_bytes\n"
        "png = png_bytes(figure({'time': np.arange(10.0), 'state': ['over'] * 10}))\n"
        "assert png[:4] == b'\\x89PNG'\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
        "print('ok')\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "MPLBACKEND")}
    env["MPLBACKEND"] = "TkAgg"  # a GUI default must not matter
    env["MPLCONFIGDIR"] = str(tmp_path)
    root = Path(__file__).resolve().parents[1]
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=root, env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"


# --- decimation ------------------------------------------------------------


def test_decimate_keeps_extremes_and_order() -> None:
    n = MAX_POINTS * 3 + 17
    t = np.arange(n) * 1e-3
    rng = np.random.default_rng(1)
    y = rng.normal(size=n)
    y[123_456] = 50.0
    y[n - 1] = -60.0
    y[1000:30000] = np.nan  # a long gap
    td, yd = decimate(t, y)
    assert td.size <= 2 * BUCKETS + 2
    assert np.all(np.diff(td) >= 0)
    assert np.nanmax(yd) == 50.0 and np.nanmin(yd) == -60.0
    assert np.isnan(yd).any()  # the gap survives
    assert t[0] <= td[0] < td[-1] <= t[-1]
    # small inputs are drawn as they are
    t2, y2 = decimate(t[:MAX_POINTS], y[:MAX_POINTS])
    assert t2.size == MAX_POINTS
    np.testing.assert_array_equal(y2, y[:MAX_POINTS])


def test_many_runs_are_rasterised() -> None:
    n = 400_000
    t = np.arange(n) * 1e-3
    codes = (np.arange(n) % 3).astype(np.int8)  # a new run every sample
    bands = _spans(t, codes, 4)
    total = sum(len(v) for v in bands.values())
    assert total <= BUCKETS < MAX_RUNS
    widths = np.concatenate([np.array(v)[:, 1] for v in bands.values()])
    assert widths.sum() == pytest.approx(t[-1] - t[0])


def test_long_log_plots_fast() -> None:
    n = 3_000_000
    t = np.arange(n) * 1e-3
    rng = np.random.default_rng(2)
    state = np.where(np.sin(t / 20) > 0, -1, 1).astype(np.int8)
    state[rng.random(n) < 0.01] = 2  # many short undefined runs
    data = {
        "time": t,
        "steer": 0.02 * np.sin(t),
        "yaw_rate": 0.06 * np.sin(t - 0.2),
        "eps_d": np.sin(t / 3),
        "eps_n": np.cos(t / 3),
        "q": rng.normal(1, 2, n),
        "q_s": np.where(state == 2, np.nan, state.astype(float)),
        "q_reliable": rng.random(n) > 0.2,
        "state": state,
    }
    t0 = time.perf_counter()
    fig = figure(data, title="long.csv")
    png = png_bytes(fig)
    elapsed = time.perf_counter() - t0
    assert png.startswith(PNG_MAGIC)
    assert elapsed < 30  # a few seconds in practice; generous for slow CI machines
    for ax in fig.axes:
        for line in ax.get_lines():
            # min and max per bucket, plus the breaks where clipped Q jumps a pole
            assert len(line.get_xdata()) <= 4 * BUCKETS + 2
    assert "min/max" in fig.get_suptitle()


# --- HTML ------------------------------------------------------------------


class _Rows(HTMLParser):
    """Collects the rows and cell texts of each table (by id), every id, link, source
    and data-href, and the text."""

    def __init__(self) -> None:
        super().__init__()
        self.table: str | None = None
        self.tables: dict[str, list[list[str]]] = {}
        self.cell: list[str] | None = None
        self.ids: list[str] = []
        self.hrefs: list[str] = []
        self.data_hrefs: list[str] = []
        self.imgs: list[str] = []
        self.srcs: list[str] = []
        self.text: list[str] = []
        self.tags: list[str] = []

    @property
    def rows(self) -> int:
        """Rows of the segment table, its header row included."""
        return len(self.tables.get("segments", []))

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        self.tags.append(tag)
        if a.get("id"):
            self.ids.append(a["id"] or "")
        for k in ("src", "href"):
            if a.get(k) is not None:
                (self.srcs if k == "src" else self.hrefs).append(a[k] or "")
        if a.get("data-href"):
            self.data_hrefs.append(a["data-href"] or "")
        if tag == "table":
            self.table = a.get("id") or ""
            self.tables[self.table] = []
        if tag == "tr" and self.table is not None:
            self.tables[self.table].append([])
        if tag in ("td", "th") and self.table is not None:
            self.cell = []
        if tag == "img":
            self.imgs.append(a.get("src") or "")

    def handle_endtag(self, tag: str) -> None:
        if tag == "table":
            self.table = None
        if tag in ("td", "th") and self.cell is not None and self.table is not None:
            self.tables[self.table][-1].append("".join(self.cell).strip())
            self.cell = None

    def handle_data(self, data: str) -> None:
        self.text.append(data)
        if self.cell is not None:
            self.cell.append(data)


def parse_html(text: str) -> _Rows:
    p = _Rows()
    p.feed(text)
    p.close()
    return p


def no_external_resources(page: str, p: _Rows) -> None:
    """Inline only: every link a fragment of the page, every source a data: URI."""
    assert "http://" not in page and "https://" not in page and "<link" not in page
    assert all(h.startswith("#") for h in p.hrefs), p.hrefs
    assert all(s.startswith("data:") for s in p.srcs), [s[:40] for s in p.srcs]


def test_html_report_content(sine: Result) -> None:
    summ = summary(sine)
    png = png_bytes(figure(sine))
    checks = evaluate(Criteria(max_over=0.05, max_under=1.0), summ)
    text = html_report(summ, png, checks)
    assert text.startswith("<!DOCTYPE html>")
    assert '<img src="data:image/png;base64,' in text
    p = parse_html(text)
    assert len(p.imgs) == 1
    assert base64.b64decode(p.imgs[0].split(",", 1)[1]) == png
    assert p.rows == len(summ["segments"]) + 1  # header row + one per segment
    body = "".join(p.text)
    for needle in (
        "<simulated>",
        "Table 1",
        "4.000 s",
        "share of defined time",
        "1 of 2 failed",
        "FAIL",
        checks[0].message,
        "76.8 %",  # under-steer share of defined time
    ):
        assert needle in body, needle
    no_external_resources(text, p)
    assert text.count("<script>") == 1  # one inline script, no src


def test_html_without_figure_or_checks(sine: Result) -> None:
    summ = summary(sine)
    text = html_report(summ, None)
    assert "data:image/png" not in text and "Criteria" not in text
    assert parse_html(text).rows == len(summ["segments"]) + 1


def test_html_escapes_everything() -> None:
    v, s = sim("over", "step", rate=200.0)
    summ = summary(analyse(s, v))
    summ["file"] = "<script>alert('x')</script>&.csv"
    summ["warnings"] = ['<img src=x onerror="alert(1)">']
    summ["vehicle"]["name"] = "<b>car</b>"
    checks = evaluate(Criteria(max_over=0.1), summ)
    text = html_report(summ, b"\x89PNG fake", checks)
    assert text.count("<script>") == 1  # the page's own script only
    assert "<b>car</b>" not in text and "<img src=x" not in text
    assert "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt;&amp;.csv" in text
    body = "".join(parse_html(text).text)
    assert "<script>alert('x')</script>&.csv" in body  # shown literally
    assert '<img src=x onerror="alert(1)">' in body
    assert parse_html(text).tags.count("img") == 1


def test_html_segment_cap_and_no_defined_time() -> None:
    v, s = sim("under", "step", rate=200.0)
    summ = summary(analyse(s, v, Options(min_speed=100.0)))
    assert summ["defined_s"] == 0
    checks = evaluate(Criteria(max_over_fraction=0.5), summ)
    text = html_report(summ, None, checks)
    assert "could not be assessed" in text and "not assessed" in text
    assert "no sample could be assessed" in text  # the pipeline's warning
    many = dict(summ, segments=summ["segments"] * 30)
    capped = html_report(many, None, max_segments=10)
    assert parse_html(capped).rows == 11
    assert "20 more segment(s) not shown" in capped


def test_write_html_atomic(sine: Result, tmp_path: Path) -> None:
    out = tmp_path / "run.report.html"
    text = html_report(summary(sine), None)
    write_html(out, text)
    assert out.read_text("utf-8") == text
    assert [p.name for p in tmp_path.iterdir()] == ["run.report.html"]


# --- the report of a real track log, to investigate --------------------------------


def test_html_every_event_has_an_anchor_and_every_link_a_target(
    real_report: tuple[str, Path],
) -> None:
    page, out = real_report
    p = parse_html(page)
    events = json.loads((out / "stanford_corners.summary.json").read_text())["events"]
    assert len(events) >= 3
    assert len(set(p.ids)) == len(p.ids)  # ids are unique
    assert {f"event-{i}" for i in range(len(events))} <= set(p.ids)
    targets = p.hrefs + p.data_hrefs
    assert targets and all(t[1:] in p.ids for t in targets), set(targets) - set(p.ids)
    rows = p.tables["events"][1:]
    assert [r[0] for r in rows] == [str(i) for i in range(len(events))]
    assert p.data_hrefs == [f"#event-{i}" for i in range(len(events))]  # one per row
    no_external_resources(page, p)
    # the overview and a zoom per event (fewer than ZOOM_IMAGES here), each a PNG
    assert len(p.imgs) == 1 + min(len(events), ZOOM_IMAGES)
    for src in p.imgs:
        assert base64.b64decode(src.split(",", 1)[1]).startswith(PNG_MAGIC)


def test_html_failing_criteria_link_to_the_event_of_their_span(
    real_report: tuple[str, Path],
) -> None:
    page, out = real_report
    summ = json.loads((out / "stanford_corners.summary.json").read_text())
    failed = [c for c in summ["checks"] if not c["passed"]]
    assert len(failed) == 2
    links = re.findall(r'<a href="#event-(\d+)" class="zoom-link">([\d.]+)–([\d.]+) s', page)
    assert len(links) == len(failed)
    for (n, a, b), c in zip(links, failed, strict=True):
        ev = summ["events"][int(n)]
        assert (float(a), float(b)) == pytest.approx(c["span"], abs=5e-4)  # as printed
        assert ev["start_s"] < c["span"][1] and c["span"][0] < ev["end_s"]  # overlaps


def test_html_events_table_shows_the_markdown_texts(real_report: tuple[str, Path]) -> None:
    """One source for each number: every cell of the Markdown events table is the HTML
    table's (which adds a bar of the shares and the over-steer total, and names the
    longest over-steer segment in full)."""
    page, out = real_report
    md = (out / "stanford_corners.summary.md").read_text("utf-8").splitlines()
    head = next(i for i, line in enumerate(md) if line.startswith("| event |"))
    end = md.index("", head)  # the table ends at the first empty line
    md_rows = [line[2:-2].split(" | ") for line in md[head:end] if line.startswith("| ")]
    assert [md for md, _ in EVENT_COLUMNS if md is not None] == md_rows[0]
    table = parse_html(page).tables["events"]
    heads = table[0]
    shared = [heads.index(h) for md, h in EVENT_COLUMNS if md is not None]
    assert [[r[i] for i in shared] for r in table[1:]] == md_rows[1:] and len(md_rows) > 3
    assert "over-steer total in the event" in heads and "longest over-steer segment" in heads
    # the total is the summary's, and the zoom titles say the same
    summ = json.loads((out / "stanford_corners.summary.json").read_text())
    col = heads.index("over-steer total in the event")
    totals = [r[col] for r in table[1:]]
    assert totals == [f"{e['totals_s']['over']:.2f} s" for e in summ["events"]]
    for total in totals:
        assert f"over-steer total in the event {total}" in page


def test_html_zoom_commands_are_exact(real_report: tuple[str, Path]) -> None:
    """Each zoom names the ``yawq plot`` command for the event ± 1 s; run in the report's
    folder it draws that window."""
    page, out = real_report
    summ = json.loads((out / "stanford_corners.summary.json").read_text())
    cmds = re.findall(r'<code class="cmd">(yawq plot [^<]+)</code>', page)
    assert len(cmds) == len(summ["events"])
    ev = summ["events"][-1]
    want = (
        f"yawq plot stanford_corners.yawq.parquet -o stanford_corners.event-{ev['index']}.png "
        f"--start {np.floor((ev['start_s'] - 1) * 100) / 100:.2f} "
        f"--end {np.ceil((ev['end_s'] + 1) * 100) / 100:.2f}"
    )
    assert cmds[-1] == want
    args = cmds[-1].split()[2:]
    args[0], args[2] = str(out / args[0]), str(out / args[2])
    res = invoke("plot", *args)
    assert res.exit_code == 0, res.output
    assert (out / f"stanford_corners.event-{ev['index']}.png").read_bytes().startswith(PNG_MAGIC)


def test_zoom_choice_puts_the_failing_criteria_first() -> None:
    from yawq.events import Episode, Event

    def ev(i: int, over: float, dev: float | None) -> Event:
        return Event(i, "corner", "left", 10.0 * i, 10.0 * i + 5, 5.0,
                     {"under": 4.0 - over, "neutral": 0.0, "over": over, "undefined": 1.0},
                     Episode(10.0 * i, 10.0 * i + over, "entry") if over else None, dev)  # fmt: skip

    events = [ev(0, 0.0, 0.5), ev(1, 0.2, 2.0), ev(2, 0.9, 1.0), ev(3, 0.0, 3.0)]
    assert zoom_choice(events, None, 2) == [1, 2]  # the most over-steer
    assert zoom_choice(events, None, 3) == [1, 2, 3]  # then the largest |Q − 1|
    fail = Check("max_over", False, 0.3, 0.2, "s", "run.csv: …", (31.0, 31.3))
    assert zoom_choice(events, [fail], 1) == [3]  # the failing criterion's event first
    passed = Check("max_over", True, 0.1, 0.2, "s", "run.csv: …", (31.0, 31.1))
    assert zoom_choice(events, [passed], 1) == [2]
    assert zoom_choice(events, None, 0) == []


def test_zoom_pngs_one_per_event_and_the_over_steer_of_the_summary(over_step: Result) -> None:
    table = annotated_table(over_step)
    cols, _ = _columns(table)
    got = _event_table(cols["time"], cols["state"], cols["event"])
    assert over_step.events is not None and over_step.events.events
    want = [(e.index, e.start_s, e.end_s, e.totals_s["over"]) for e in over_step.events.events]
    assert [g[:3] for g in got] == [w[:3] for w in want]
    # the figure's over-steer seconds are the summary's, to rounding of the summation
    np.testing.assert_allclose([g[3] for g in got], [w[3] for w in want], rtol=1e-12, atol=1e-12)
    pngs = zoom_pngs(table, [(e, a, b, "") for e, a, b, _ in got])
    assert sorted(pngs) == [e for e, *_ in got]
    for png in pngs.values():
        img = pixels(png)
        assert img.shape[:2] == (450, 1100)  # 11 × 4.5 in at 100 dpi


def test_label_rows_never_overlap_and_thin_only_when_crowded() -> None:
    rng = np.random.default_rng(3)
    starts = np.sort(rng.uniform(0, 550, 200))
    events = [(i, a, a + 0.5) for i, a in enumerate(starts)]
    width, char, gap = 900.0, 5.5, 3.0
    rows = label_rows(events, 0.0, 550.0, width, char_px=char, gap_px=gap)
    s_per_px = 550.0 / width
    for r in range(3):
        placed = [(a + b) / 2 for (e, a, b), row in zip(events, rows, strict=True) if row == r]
        halves = [0.5 * (len(str(e)) * char + gap) * s_per_px
                  for (e, _, _), row in zip(events, rows, strict=True) if row == r]  # fmt: skip
        for k in range(1, len(placed)):  # each clears the one before it in its row
            assert placed[k] - halves[k] >= placed[k - 1] + halves[k - 1] - 1e-9
    assert any(r is None for r in rows)  # 200 numbers do not fit in 900 px
    sparse = [(i, 10.0 * i, 10.0 * i + 5) for i in range(50)]
    assert all(r == 0 for r in label_rows(sparse, 0.0, 500.0, 900.0))  # all in one row


def test_column_stats_against_a_per_column_oracle() -> None:
    rng = np.random.default_rng(4)
    t = np.sort(rng.uniform(0, 10, 5000))
    y = rng.normal(size=t.size)
    y[rng.random(t.size) < 0.3] = np.nan
    y[(t > 4) & (t < 5)] = np.nan  # empty columns
    cols = 37
    centre, med, lo, hi = column_stats(t, y, cols, min_share=0.5)
    idx = np.minimum(((t - t[0]) / (t[-1] - t[0]) * cols).astype(int), cols - 1)
    for c in range(cols):
        v = y[idx == c]
        f = v[np.isfinite(v)]
        if f.size == 0:
            assert np.isnan(med[c]) and np.isnan(lo[c]) and np.isnan(hi[c])
            continue
        assert (lo[c], hi[c]) == (f.min(), f.max())
        if f.size >= 0.5 * v.size:
            assert med[c] == pytest.approx(np.median(f), abs=1e-15)
        else:
            assert np.isnan(med[c])
    assert centre[0] == pytest.approx(t[0] + (t[-1] - t[0]) / cols / 2)


def test_interior_limits_ignore_edge_spikes() -> None:
    y = np.sin(np.linspace(0, 6, 1000)) * 0.3
    y[:10] = -50.0  # ε_n through 0 at the event's start: 1 % of the samples
    lo, hi = _interior_limits(y)
    assert -0.5 < lo < -0.3 and 0.3 < hi < 0.5
    assert _interior_limits(np.full(5, np.nan)) is None
