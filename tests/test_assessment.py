"""Assessability (yawq.assessment): a log or event that cannot support a verdict
says so first in every output, and no criterion passes on it.

The real cases are the corpus's straight (14 s of a track's back straight, a real
car's INS and IMU) and a corner of the same log; the rules are checked on
hand-made summaries whose decided time is known exactly.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest

from yawq.assessment import (
    EVENT_MIN_DECIDED_SHARE,
    MIN_DECIDED_IN_EVENTS_S,
    MIN_DECIDED_S,
    MIN_DECIDED_SHARE,
    assess,
)
from yawq.criteria import Criteria, evaluate
from yawq.report import markdown, summary_from_json

from .conftest import ROOT, invoke

CORPUS = ROOT / "tests" / "real_logs"
ALL_CRITERIA = Criteria(
    max_over=100.0, max_under=100.0, max_over_fraction=1.0, max_under_fraction=1.0,
    min_defined_fraction=0.0, max_event_over=100.0, max_event_over_fraction=1.0,
)  # fmt: skip


def event(index: int, start: float, end: float, under: float, over: float) -> dict[str, Any]:
    undefined = end - start - under - over
    return {
        "index": index, "kind": "corner", "direction": "left", "start_s": start, "end_s": end,
        "peak_ay": 3.0, "totals_s": {"under": under, "neutral": 0.0, "over": over,
                                     "undefined": undefined},
        "longest_over": {"start_s": start, "end_s": start + over, "duration_s": over,
                         "phase": "entry"} if over else None,
    }  # fmt: skip


def summary(duration: float, under: float, over: float, events: list[dict[str, Any]]) -> Any:
    undefined = duration - under - over
    defined = under + over
    return summary_from_json({
        "file": "run.csv", "duration_s": duration, "defined_s": defined,
        "totals_s": {"under": under, "neutral": 0.0, "over": over, "undefined": undefined},
        "fractions_of_defined": {"under": under / defined if defined else None, "neutral": 0.0,
                                 "over": over / defined if defined else None},
        "events": events,
    })  # fmt: skip


@pytest.mark.parametrize(
    ("duration", "decided", "in_events", "assessable"),
    [
        (40.0, 0.9 * MIN_DECIDED_S, 0.0, False),  # too little decided at all
        (40.0, 1.1 * MIN_DECIDED_S, 0.0, False),  # 3 % of the log, not in corners
        (40.0, MIN_DECIDED_SHARE * 40.0 + 0.1, 0.0, True),  # a quarter of the log
        (400.0, MIN_DECIDED_IN_EVENTS_S + 0.1, MIN_DECIDED_IN_EVENTS_S + 0.1, True),  # corners
        (400.0, MIN_DECIDED_IN_EVENTS_S - 0.1, MIN_DECIDED_IN_EVENTS_S - 0.1, False),
    ],
)
def test_the_rule_at_its_limits(
    duration: float, decided: float, in_events: float, assessable: bool
) -> None:
    events = [event(0, 0.0, in_events, in_events, 0.0)] if in_events else []
    s = summary(duration, decided, 0.0, events)
    a = assess(s)
    assert a.assessable is assessable
    assert a.decided_s == pytest.approx(decided)
    assert a.decided_in_events_s == pytest.approx(in_events)
    assert a.outside_events_s["under"] == pytest.approx(decided - in_events)
    checks = evaluate(ALL_CRITERIA, s)
    assert len(checks) == 7
    if not assessable:
        assert all(not c.passed and "could not be assessed" in c.message for c in checks)
        assert markdown(s).splitlines()[2].startswith("**Not assessable**: ")


def test_event_criteria_judge_the_assessable_events_only() -> None:
    """A 2 s event with 0.3 s decided (all over) is not assessable; the worst
    assessable event is the one the gate reports."""
    low = event(0, 0.0, 2.0, 0.0, 0.3 * 2.0 * EVENT_MIN_DECIDED_SHARE)  # below its share
    good = event(1, 10.0, 30.0, 19.0, 0.5)
    s = summary(60.0, 29.0, 0.18 + 0.5, [low, good])
    assert assess(s).events_assessable == 1
    (c,) = evaluate(Criteria(max_event_over=0.4), s)
    assert not c.passed and c.measured == pytest.approx(0.5) and "event 1" in c.message
    (c,) = evaluate(Criteria(max_event_over_fraction=0.5), s)
    assert c.passed and c.measured == pytest.approx(0.5 / 19.5)
    only_low = summary(60.0, 29.0, 0.18, [low])
    (c,) = evaluate(Criteria(max_event_over=0.4), only_low)
    assert not c.passed and "none of the 1 event(s) is assessable" in c.message


def test_a_real_straight_is_not_assessable_in_every_output(tmp_path: Path) -> None:
    """14 s of straight running on a real car: before, 6.4 s under and 3.9 s over
    with no word, and a gate on it passed."""
    log = CORPUS / "stanford_straight" / "stanford_straight.parquet"
    car = CORPUS / "stanford_straight" / "vehicle.toml"
    out = tmp_path / "out"
    res = invoke(
        "analyse", str(log), "--vehicle", str(car), "--out", str(out), "--report", "html",
        "--max-over-fraction", "1.0", "--junit", str(tmp_path / "junit.xml"),
    )  # fmt: skip
    assert res.exit_code == 1, res.output
    assert "not assessable: " in res.stderr
    summ = json.loads((out / "stanford_straight.summary.json").read_text())
    assert summ["assessment"]["assessable"] is False
    assert summ["warnings"][0].startswith("not assessable: ")
    assert summ["passed"] is False and "could not be assessed" in summ["checks"][0]["message"]
    md = (out / "stanford_straight.summary.md").read_text().splitlines()
    assert md[2].startswith("**Not assessable**: ")
    html = (out / "stanford_straight.report.html").read_text()
    assert html.index("Not assessable") < html.index("<dl>")
    case = ET.parse(tmp_path / "junit.xml").getroot().find(".//testcase")
    assert case is not None
    failure = case.find("failure")
    assert failure is not None and "could not be assessed" in (failure.get("message") or "")


def test_a_real_corner_is_assessable_and_gated() -> None:
    log = CORPUS / "stanford_corners" / "stanford_corners.parquet"
    car = CORPUS / "stanford_corners" / "vehicle.toml"
    res = invoke("analyse", str(log), "--vehicle", str(car), "--no-write", "--json",
                 "--max-over-fraction", "0.5")  # fmt: skip
    assert res.exit_code == 0, res.output
    summ = json.loads(res.stdout)
    a = summ["assessment"]
    assert a["assessable"] is True and a["reasons"] == []
    assert a["decided_s"] == pytest.approx(summ["defined_s"])
    outside = sum(a["outside_events_s"].values())
    assert outside == pytest.approx(a["decided_s"] - a["decided_in_events_s"], abs=1e-9)
    assert summ["passed"] is True


def test_the_decided_states_are_the_measures_own() -> None:
    """Spelt in yawq.assessment so that the CLI's start-up loads no numpy."""
    from yawq.assessment import DECIDED
    from yawq.measures import STATES

    assert tuple(STATES[:3]) == DECIDED
