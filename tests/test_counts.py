"""Counts that add up: samples called, bridged and undefined; one primary reason per
undefined sample; one base for the shares of a table."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from yawq.events import Event
from yawq.measures import UNDEFINED, UNDER
from yawq.outputs.annotated import annotated_table
from yawq.outputs.html import html_report
from yawq.pipeline import PRIMARY_REASONS, Options, analyse
from yawq.report import event_json, markdown, summary_from_json, summary_json
from yawq.summary import summarise

from .conftest import sim


def overlapping_log():
    """The Table 1 under-steer step at 100 Hz (201 samples) with undefined stretches
    whose reasons overlap, and what each sample's primary reason is."""
    v, s = sim("under", duration=2.0, rate=100.0)
    s = s.take(np.arange(len(s)))  # a copy of its own
    ch = s.channels
    ch["u"][:20] = 0.5  # low_speed ...
    ch["fy_front"][:5] = ch["fy_rear"][:5] = 0.0  # ... and no_moment on 5 of them
    ch["v"][30:35] = np.nan  # missing
    for c in ("steer", "v", "yaw_rate", "fy_front", "fy_rear"):
        ch[c][60:80] = 0.0  # straight running: no_slip and no_moment
    ch["fy_front"][100:110] = ch["fy_rear"][100:110] = 0.0  # no_moment alone
    ch["v"][149] = np.nan  # missing, and ...
    s.time[150:] += 1.0  # ... a 1 s hole after it: gap
    want = {"gap": 1, "missing": 5, "low_speed": 20, "no_slip": 20, "no_moment": 10,
            "overflow": 0, "uncertain": 0}  # fmt: skip
    return v, s, want


def test_undefined_reasons_add_up_to_the_total_in_json_markdown_and_html() -> None:
    v, s, want = overlapping_log()
    res = analyse(s, v)
    assert res.thresholds is not None and res.thresholds.min_segment_s == 0.0  # no bridging
    overlapping = {k: int(m.sum()) for k, m in _masks(res).items()}
    assert sum(overlapping.values()) == 56 + 5 + 20 + 1  # no_moment ∩ low_speed, no_slip, gap
    summ = summarise(res)
    obj = summary_json(summ)
    assert list(obj["undefined_samples"]) == list(PRIMARY_REASONS)
    assert obj["undefined_samples"] == want
    assert sum(obj["undefined_samples"].values()) == obj["undefined_samples_total"] == 56
    assert obj["bridged_samples"] == 0
    assert int((res.state == UNDEFINED).sum()) == 56
    back = summary_from_json(obj)  # read back (compare, criteria) the same
    assert back.undefined_samples == want and back.called_samples == 201 - 56
    line = (
        "201 samples: 145 called, 0 bridged (state from the minimum segment), 56 undefined "
        "(by primary reason: gap 1, missing 5, low_speed 20, no_slip 20, no_moment 10)."
    )
    assert line in markdown(summ).splitlines()
    page = html_report(summ)
    assert (
        "<dd>201: 145 called, 0 bridged (state from the minimum segment), 56 undefined</dd>" in page
    )
    assert (
        "<dt>undefined samples, by primary reason</dt>"
        "<dd>gap 1, missing 5, low_speed 20, no_slip 20, no_moment 10</dd>"
    ) in page


def _masks(res):
    from yawq.pipeline import UNDEFINED_REASONS

    return {k: (res.reason_bits & (1 << i)) != 0 for i, k in enumerate(UNDEFINED_REASONS)}


def test_bridged_samples_are_flagged_and_counted_apart() -> None:
    """A 30 ms zero crossing of the yaw moment inside an under-steer run, with a 50 ms
    minimum segment: its 3 samples take the state around them (bridged); 3 samples with
    a missing input are never bridged."""
    v, s = sim("under", duration=2.0, rate=100.0)
    s = s.take(np.arange(len(s)))
    ch = s.channels
    ch["fy_front"][100:103] = ch["fy_rear"][100:103] = 0.0  # no_moment: bridgeable
    ch["v"][150:153] = np.nan  # missing: never bridged
    res = analyse(s, v, Options(min_segment_s=0.05))
    want = np.zeros(len(s), dtype=bool)
    want[100:103] = True
    np.testing.assert_array_equal(res.bridged, want)
    assert (res.state[100:103] == UNDER).all() and np.isnan(res.eps_d[100:103]).all()
    assert (res.state[150:153] == UNDEFINED).all()
    assert res.undefined_counts["no_moment"] == 0 and res.undefined_counts["missing"] == 3
    summ = summarise(res)
    assert (summ.bridged_samples, summ.undefined_samples_total, summ.called_samples) == (
        3,
        3,
        len(s) - 6,
    )
    # Q is flagged on the called samples only: called = reliable + unreliable
    assert summ.q_unreliable_samples == summ.called_samples - int(res.q_reliable.sum())
    assert not (res.q_reliable & res.bridged).any()
    table = annotated_table(res)
    assert table.schema.field("yawq_bridged").type == pa.bool_()
    assert table.column("yawq_bridged").to_pylist() == want.tolist()
    assert "195 called, 3 bridged" in markdown(summ)


def test_event_shares_have_one_base_the_defined_time() -> None:
    """An event of 2 s: 1 s under, 0.5 s over, 0.5 s undefined. Its shares are of the
    1.5 s defined (67 %, 33 %), as the log's and the criteria's; the undefined time is
    not a share of another base beside them (it was 25 % of the event)."""
    ev = Event(0, "corner", "left", 0.5, 2.5, 3.0,
               {"under": 1.0, "neutral": 0.0, "over": 0.5, "undefined": 0.5}, None, None)  # fmt: skip
    assert ev.defined_s == 1.5 and ev.fraction("over") == pytest.approx(1 / 3)
    summ = summary_from_json({"file": "run.csv", "duration_s": 3.0, "samples": 301,
                              "totals_s": {"under": 1.0, "neutral": 0.5, "over": 0.5,
                                           "undefined": 1.0},
                              "events": [event_json(ev)]})  # fmt: skip
    lines = markdown(summ).splitlines()
    head = next(x for x in lines if x.startswith("| event |"))
    assert "| defined | under, % of defined | neutral, % of defined | over, % of defined |" in head
    assert "undefined" not in head.replace("% of defined", "")
    row = lines[lines.index(head) + 2]
    assert (
        row
        == "| 0 | corner left | 0.50 s | 2.00 s | 3.0 m/s² | 1.50 s | 67 % | 0 % | 33 % | – | – | – |"
    )
    page = html_report(summ)
    assert '<span class="under" style="width:66.7%"></span>' in page
    assert '<span class="over" style="width:33.3%"></span>' in page
    assert '<span class="undefined"' not in page.split("<h2>Events")[1]
    # the Markdown's texts, the exact share to sort by
    assert '<td class=num data-v="1.5">1.50 s</td>' in page
    assert f'<td class=num data-v="{2 / 3!r}">67 %</td>' in page
