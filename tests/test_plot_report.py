"""The figure (headless PNG) and the self-contained HTML report."""

from __future__ import annotations

import base64
import io
import os
import subprocess
import sys
import time
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

from tests.conftest import sim
from yawq.criteria import Check, Criteria
from yawq.criteria import evaluate as _evaluate
from yawq.measures import STATES
from yawq.outputs.annotated import annotated_table, write_parquet
from yawq.outputs.figures import (
    BUCKETS,
    MAX_POINTS,
    MAX_RUNS,
    _columns,
    _spans,
    decimate,
    figure,
    png_bytes,
    save_png,
)
from yawq.outputs.html import html_report, write_html
from yawq.pipeline import Options, Result, analyse
from yawq.report import summary, summary_from_json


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
    """Collects segment-table rows, img sources and text."""

    def __init__(self) -> None:
        super().__init__()
        self.in_segments = False
        self.rows = 0
        self.imgs: list[str] = []
        self.text: list[str] = []
        self.tags: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        self.tags.append(tag)
        if tag == "table":
            self.in_segments = a.get("class") == "segments"
        if tag == "tr" and self.in_segments:
            self.rows += 1
        if tag == "img":
            self.imgs.append(a.get("src") or "")

    def handle_endtag(self, tag: str) -> None:
        if tag == "table":
            self.in_segments = False

    def handle_data(self, data: str) -> None:
        self.text.append(data)


def parse_html(text: str) -> _Rows:
    p = _Rows()
    p.feed(text)
    p.close()
    return p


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
    # inline only: no external resources
    assert "http://" not in text and "https://" not in text and "<link" not in text
    assert "<script" not in text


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
    assert "<script>" not in text and "<b>car</b>" not in text and "<img src=x" not in text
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
