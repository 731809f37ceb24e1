"""Pass/fail criteria on summaries, and their JUnit XML."""

from __future__ import annotations

import functools
import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
import xmlschema

from tests.conftest import sim
from yawq.criteria import (
    Check,
    Criteria,
    LogVerdict,
    exit_code,
    load_criteria,
)
from yawq.criteria import evaluate as _evaluate
from yawq.errors import InputError, UsageError
from yawq.outputs.files import json_text
from yawq.outputs.junit import junit_xml, write_junit
from yawq.pipeline import Options, analyse
from yawq.report import summary, summary_from_json


def evaluate(criteria: Criteria, summ: dict[str, Any]) -> list[Check]:
    """The criteria on a summary JSON object (as written, read back, or hand-made)."""
    return _evaluate(criteria, summary_from_json(summ))


MS = 1e-3  # one sample at the 1 kHz of sim()


@pytest.fixture(scope="module")
def sine_summary() -> dict[str, Any]:
    """The under-steer car on a 0.5 Hz sine: under, neutral, over and undefined parts."""
    v, s = sim("under", "sine", frequency=0.5, duration=4.0)
    return summary(analyse(s, v))


@pytest.fixture(scope="module")
def blind_summary() -> dict[str, Any]:
    """A log with no defined time at all (every sample below min_speed)."""
    v, s = sim("under", "step")
    return summary(analyse(s, v, Options(min_speed=100.0)))


def hand_summary(**over: Any) -> dict[str, Any]:
    """A hand-made summary: 2 s, 1.8 s defined, one over segment 1.203–1.615 s."""
    seg = {"index": 1, "state": "over", "start_s": 1.203, "end_s": 1.615, "duration_s": 0.412}
    useg = {"index": 0, "state": "under", "start_s": 0.0, "end_s": 1.203, "duration_s": 1.203}
    nseg = {"index": 2, "state": "undefined", "start_s": 1.615, "end_s": 1.815, "duration_s": 0.2}
    s = {
        "file": "run.csv",
        "duration_s": 2.0,
        "defined_s": 1.8,
        "totals_s": {"under": 1.388, "neutral": 0.0, "over": 0.412, "undefined": 0.2},
        "fractions_of_defined": {"under": 1.388 / 1.8, "neutral": 0.0, "over": 0.412 / 1.8},
        "longest_s": {"under": useg, "neutral": None, "over": seg, "undefined": nseg},
        "segments": [useg, seg, nseg],
    }
    s.update(over)
    return s


def one(criteria: Criteria, summ: dict[str, Any]) -> Check:
    checks = evaluate(criteria, summ)
    assert len(checks) == 1
    return checks[0]


# --- Criteria.from_dict, merged, load ---------------------------------------


def test_from_dict_accepts_numbers_and_skips_none() -> None:
    c = Criteria.from_dict({"max_over": 1, "max_under_fraction": 0.5, "max_under": None}, "x")
    assert c == Criteria(max_over=1.0, max_under_fraction=0.5)
    assert isinstance(c.max_over, float)
    assert not c.is_empty
    assert Criteria.from_dict({}, "x").is_empty
    assert Criteria().is_empty
    assert c.to_dict() == {"max_over": 1.0, "max_under_fraction": 0.5}


@pytest.mark.parametrize(
    ("table", "needle"),
    [
        ({"max_oversteer": 0.3}, "unknown criterion 'max_oversteer'"),
        ({"max_over": "0.3"}, "criteria.max_over must be a number"),
        ({"max_over": True}, "criteria.max_over must be a number"),
        ({"max_over": [0.3]}, "criteria.max_over must be a number"),
        ({"max_under": -0.1}, "criteria.max_under must be >= 0"),
        ({"max_over": float("nan")}, "finite"),
        ({"max_over": float("inf")}, "finite"),
        ({"max_over_fraction": 1.5}, "between 0 and 1"),
        ({"min_defined_fraction": -0.2}, ">= 0"),
        ({"max_under_fraction": 2}, "between 0 and 1"),
    ],
)
def test_from_dict_rejects(table: dict[str, Any], needle: str) -> None:
    with pytest.raises(InputError) as exc:
        Criteria.from_dict(table, "gate.toml")
    assert exc.value.path == "gate.toml"
    assert needle in str(exc.value)
    assert str(exc.value).startswith("gate.toml: ")


def test_from_dict_rejects_non_table() -> None:
    with pytest.raises(InputError, match="must be a table"):
        Criteria.from_dict(0.3, "gate.toml")  # type: ignore[arg-type]


def test_fraction_bounds_inclusive() -> None:
    c = Criteria.from_dict({"max_over_fraction": 0, "min_defined_fraction": 1.0}, "x")
    assert c.max_over_fraction == 0.0 and c.min_defined_fraction == 1.0


def test_merged_cli_overrides_file() -> None:
    file = Criteria(max_over=0.3, max_under=2.0, min_defined_fraction=0.9)
    cli = Criteria(max_over=0.5, max_over_fraction=0.1)
    m = file.merged(cli)
    assert m == Criteria(
        max_over=0.5, max_under=2.0, max_over_fraction=0.1, min_defined_fraction=0.9
    )
    assert file.merged(Criteria()) == file
    assert Criteria().merged(cli) == cli


def test_load_criteria(tmp_path: Path) -> None:
    f = tmp_path / "gate.toml"
    f.write_text("[criteria]\nmax_over = 0.3\nmin_defined_fraction = 0.8\n")
    assert load_criteria(f) == Criteria(max_over=0.3, min_defined_fraction=0.8)
    f.write_text("[vehicle]\nmass = 1\n")
    with pytest.raises(InputError, match=r"no \[criteria\] table"):
        load_criteria(f)
    f.write_text("[criteria]\nmax_over = -1\n")
    with pytest.raises(InputError, match="max_over must be >= 0") as exc:
        load_criteria(f)
    assert exc.value.path == str(f)


def test_vehicle_file_criteria_section(tmp_path: Path) -> None:
    from yawq.vehicle import load_vehicle_file

    f = tmp_path / "car.toml"
    f.write_text(
        "[vehicle]\nmass = 1300.0\nyaw_inertia = 2000.0\na = 1.2\nb = 1.4\n"
        "[criteria]\nmax_over = 0.25\nmax_under_fraction = 0.9\n"
    )
    vf = load_vehicle_file(f)
    assert Criteria.from_dict(vf.criteria, vf.path) == Criteria(
        max_over=0.25, max_under_fraction=0.9
    )


# --- evaluate on simulated runs: at, just below and just above each limit ----


@pytest.mark.parametrize(("name", "state"), [("max_over", "over"), ("max_under", "under")])
def test_longest_segment_limits(sine_summary: dict[str, Any], name: str, state: str) -> None:
    seg = sine_summary["longest_s"][state]
    measured = seg["duration_s"]
    assert measured > 0.05  # the sine run has real over- and under-steer segments
    at = one(Criteria(**{name: measured}), sine_summary)
    assert at.passed and at.measured == measured and at.limit == measured
    assert at.span == (seg["start_s"], seg["end_s"]) and at.unit == "s"
    # a limit one sample longer passes, one sample shorter fails
    assert one(Criteria(**{name: measured + MS}), sine_summary).passed
    below = one(Criteria(**{name: measured - MS}), sine_summary)
    assert not below.passed
    label = f"{state}-steer"
    assert below.message == (
        f"<simulated>: longest {label} segment {measured:.3f} s > limit "
        f"{measured - MS:.3f} s (at {seg['start_s']:.3f}–{seg['end_s']:.3f} s)"
    )
    # round-off of time-stamp differences does not turn "at the limit" into a failure
    assert one(Criteria(**{name: round(measured, 3)}), sine_summary).passed
    assert one(Criteria(**{name: measured - 1e-12}), sine_summary).passed


@pytest.mark.parametrize(
    ("name", "state"), [("max_over_fraction", "over"), ("max_under_fraction", "under")]
)
def test_fraction_limits(sine_summary: dict[str, Any], name: str, state: str) -> None:
    frac = sine_summary["fractions_of_defined"][state]
    assert 0.05 < frac < 0.95
    at = one(Criteria(**{name: frac}), sine_summary)
    assert at.passed and at.measured == pytest.approx(frac) and at.unit == "-"
    assert one(Criteria(**{name: frac + 1e-4}), sine_summary).passed
    above = one(Criteria(**{name: frac - 1e-4}), sine_summary)
    assert not above.passed
    assert above.message.startswith(f"<simulated>: {state}-steer {int(100 * frac)}.")
    assert "of defined time > limit" in above.message
    # the displayed numbers differ although they are close
    shown = re.findall(r"(\d+\.\d+) %", above.message)
    assert len(shown) == 2 and shown[0] != shown[1]


def test_min_defined_fraction_limits(sine_summary: dict[str, Any]) -> None:
    frac = sine_summary["defined_s"] / sine_summary["duration_s"]
    assert 0.9 < frac < 1.0
    at = one(Criteria(min_defined_fraction=frac), sine_summary)
    assert at.passed and at.measured == pytest.approx(frac)
    assert one(Criteria(min_defined_fraction=frac - 1e-4), sine_summary).passed
    fail = one(Criteria(min_defined_fraction=frac + 1e-4), sine_summary)
    assert not fail.passed
    assert "defined time" in fail.message and "< minimum" in fail.message
    und = sine_summary["longest_s"]["undefined"]
    assert fail.span == (und["start_s"], und["end_s"])
    assert one(Criteria(min_defined_fraction=0.0), sine_summary).passed


def test_step_runs_by_kind() -> None:
    """Steady over-steer fails an over-steer limit the under-steer car passes."""
    summaries = {}
    for kind in ("under", "over"):
        v, s = sim(kind, "step")
        summaries[kind] = summary(analyse(s, v))
    gate = Criteria(max_over=0.3, max_over_fraction=0.2)
    assert all(c.passed for c in evaluate(gate, summaries["under"]))
    over = evaluate(gate, summaries["over"])
    assert [c.passed for c in over] == [False, False]
    assert over[0].measured > 2.5  # over-steer from ~0.05 s to the end of the 3 s run


def test_json_round_trip_gives_the_same_checks(sine_summary: dict[str, Any]) -> None:
    """Summaries written by another process (JSON) are judged the same way."""
    gate = Criteria(
        max_over=0.05,
        max_under=1.0,
        max_over_fraction=0.2,
        max_under_fraction=0.5,
        min_defined_fraction=0.99,
    )
    direct = evaluate(gate, sine_summary)
    again = evaluate(gate, json.loads(json_text(sine_summary)))
    assert direct == again
    assert [c.name for c in direct] == [
        "max_over",
        "max_under",
        "max_over_fraction",
        "max_under_fraction",
        "min_defined_fraction",
    ]
    assert [c.passed for c in direct] == [False, True, True, False, False]
    assert json.loads(json.dumps([c.to_dict() for c in direct]))[0]["span"] == list(direct[0].span)


def test_empty_criteria_give_no_checks(sine_summary: dict[str, Any]) -> None:
    assert evaluate(Criteria(), sine_summary) == []


# --- logs that could not be assessed ----------------------------------------


def test_no_defined_time_fails_everything(blind_summary: dict[str, Any]) -> None:
    assert blind_summary["defined_s"] == 0
    assert blind_summary["fractions_of_defined"]["over"] is None
    gate = Criteria(
        max_over=10.0,
        max_under=10.0,
        max_over_fraction=1.0,
        max_under_fraction=1.0,
        min_defined_fraction=0.0,
    )
    checks = evaluate(gate, blind_summary)
    assert len(checks) == 5
    assert not any(c.passed for c in checks)
    by = {c.name: c for c in checks}
    for name in ("max_over_fraction", "max_under_fraction", "max_over", "max_under"):
        assert by[name].measured is None
        assert "could not be assessed" in by[name].message
        assert by[name].message.startswith("<simulated>: ")
    assert by["min_defined_fraction"].measured == 0.0
    assert "could not be assessed" in by["min_defined_fraction"].message
    # also when read back from JSON (NaN/None survive as null)
    again = evaluate(gate, json.loads(json_text(blind_summary)))
    assert [c.passed for c in again] == [False] * 5


def test_fraction_none_fails_even_with_defined_time() -> None:
    s = hand_summary(fractions_of_defined={"under": None, "neutral": None, "over": None})
    c = one(Criteria(max_over_fraction=1.0), s)
    assert not c.passed and "could not be assessed" in c.message


# --- hand-made summaries: message format and edge cases --------------------


def test_message_format_of_the_brief() -> None:
    c = one(Criteria(max_over=0.3), hand_summary())
    assert not c.passed
    assert (
        c.message
        == "run.csv: longest over-steer segment 0.412 s > limit 0.300 s (at 1.203–1.615 s)"
    )
    assert c.span == (1.203, 1.615)
    assert one(Criteria(max_over=0.412), hand_summary()).passed
    assert not one(Criteria(max_over=0.4119), hand_summary()).passed


def test_close_values_are_shown_with_enough_digits() -> None:
    c = one(Criteria(max_over=0.4118), hand_summary())
    assert not c.passed
    assert "0.4120 s > limit 0.4118 s" in c.message


def test_no_segment_of_that_state_passes_with_zero() -> None:
    c = one(Criteria(max_under=0.0), hand_summary(longest_s={"under": None, "over": None}))
    assert c.passed and c.measured == 0.0 and c.span is None
    assert c.message == "run.csv: no under-steer segment (0 s) <= limit 0.000 s"


def test_hand_fractions_and_defined() -> None:
    s = hand_summary()
    assert one(Criteria(max_over_fraction=0.412 / 1.8), s).passed
    over = one(Criteria(max_over_fraction=0.2), s)
    assert not over.passed
    assert over.message.startswith("run.csv: over-steer 22.9 % of defined time > limit 20.0 %")
    assert one(Criteria(min_defined_fraction=0.9), s).passed  # exactly 1.8 / 2.0
    low = one(Criteria(min_defined_fraction=0.95), s)
    assert not low.passed and low.measured == pytest.approx(0.9)
    assert "longest undefined segment 1.615–1.815 s" in low.message


def test_defined_s_missing_is_derived() -> None:
    s = hand_summary()
    del s["defined_s"]
    assert one(Criteria(min_defined_fraction=0.9), s).measured == pytest.approx(0.9)


# --- LogVerdict and exit codes ------------------------------------------------


def _check(name: str, passed: bool, msg: str = "m") -> Check:
    return Check(name, passed, 1.0, 0.5, "s", msg, (0.0, 1.0))


def test_verdict_and_exit_code() -> None:
    ok = LogVerdict("a.csv", [_check("max_over", True)])
    bad = LogVerdict("b.csv", [_check("max_over", True), _check("max_under", False)])
    err = LogVerdict("c.csv", None, "column 'u' missing")
    plain = LogVerdict("d.csv")
    assert ok.passed and plain.passed and not bad.passed and not err.passed
    assert [c.name for c in bad.failures] == ["max_under"]
    assert exit_code([ok, plain]) == 0
    assert exit_code([ok, bad]) == 1
    assert exit_code([ok, bad, err]) == 2
    assert exit_code([]) == 0


# --- JUnit -----------------------------------------------------------------


JUNIT_XSD = Path(__file__).parent / "schemas" / "junit.xsd"


@functools.cache
def _schema() -> xmlschema.XMLSchema:
    return xmlschema.XMLSchema(JUNIT_XSD)


def _parse(text: str) -> ET.Element:
    """Parse a JUnit document after validating it against the schema CI servers use."""
    assert text.startswith('<?xml version="1.0" encoding="UTF-8"?>\n')
    _schema().validate(text)  # raises with the offending path and rule
    return ET.fromstring(text.encode("utf-8"))


def test_junit_structure_and_counts(sine_summary: dict[str, Any]) -> None:
    gate = Criteria(max_over=0.05, max_under=1.0, min_defined_fraction=0.5)
    checks = evaluate(gate, sine_summary)
    verdicts = [
        LogVerdict("logs/run1.csv", checks, elapsed_s=0.3),
        LogVerdict("logs/run2.parquet", [], elapsed_s=0.1),
        LogVerdict("logs/broken.csv", None, "logs/broken.csv: column 'u' missing", 0.01),
    ]
    root = _parse(junit_xml(verdicts))
    assert root.tag == "testsuites"
    suites = root.findall("testsuite")
    assert len(suites) == 1
    suite = suites[0]
    assert suite.get("name") == "yawq"
    cases = suite.findall("testcase")
    assert len(cases) == 5
    names = [(c.get("classname"), c.get("name")) for c in cases]
    assert names == [
        ("yawq.run1", "max_over"),
        ("yawq.run1", "max_under"),
        ("yawq.run1", "min_defined_fraction"),
        ("yawq.run2", "analysed"),
        ("yawq.broken", "read"),
    ]
    failures = suite.findall("testcase/failure")
    errors = suite.findall("testcase/error")
    assert len(failures) == 1 and len(errors) == 1
    assert failures[0].get("type") == "criterion"
    assert failures[0].get("message") == checks[0].message
    assert failures[0].text == checks[0].message
    assert errors[0].get("type") == "input"
    assert errors[0].get("message") == "logs/broken.csv: column 'u' missing"
    assert root.attrib == {}  # the Ant schema allows no attributes on <testsuites>
    assert suite.get("tests") == "5"
    assert suite.get("failures") == "1"
    assert suite.get("errors") == "1"
    assert float(suite.get("time")) == pytest.approx(0.41, abs=2e-3)
    # per-testcase times add up to the suite time
    assert sum(float(c.get("time")) for c in cases) == pytest.approx(0.41, abs=3e-3)
    # schema-required parts (Ant JUnit XSD): properties, system-out, system-err, suite attrs
    assert suite[0].tag == "properties"
    assert [child.tag for child in suite][-2:] == ["system-out", "system-err"]
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d", suite.get("timestamp"))
    assert suite.get("hostname") and suite.get("id") == "0" and suite.get("package") == "yawq"
    for c in cases:
        assert set(c.attrib) == {"classname", "name", "time"}
        assert all(ch.tag in ("failure", "error") for ch in c)
        assert float(c.get("time")) >= 0
    # passed checks are reported in the suite's system-out
    assert checks[1].message in (suite.find("system-out").text or "")


def test_junit_counts_consistent_many(sine_summary: dict[str, Any]) -> None:
    gate = Criteria(max_over=0.05, max_under=0.5, max_over_fraction=0.01)
    checks = evaluate(gate, sine_summary)
    verdicts = [LogVerdict(f"r{i}.csv", checks) for i in range(4)]
    verdicts.append(LogVerdict("x.csv", None, "bad"))
    root = _parse(junit_xml(verdicts))
    suite = root.find("testsuite")
    n_cases = len(suite.findall("testcase"))
    n_fail = len(suite.findall("testcase/failure"))
    n_err = len(suite.findall("testcase/error"))
    assert (n_cases, n_fail, n_err) == (13, 12, 1)
    assert suite.get("tests") == str(n_cases)
    assert suite.get("failures") == str(n_fail) and suite.get("errors") == str(n_err)
    # an error without the path gets the path prefixed
    assert suite.find("testcase/error").get("message") == "x.csv: bad"


def test_junit_escaping_and_odd_names() -> None:
    nasty = "over <script>alert(\"x\")</script> & 'q'\n2nd line \x01\x1b end"
    verdicts = [
        LogVerdict("dir/run.2024-01.csv", [_check("max_over", False, nasty)]),
        LogVerdict("a b/<weird>&.csv", None, "cannot read \x00 file"),
    ]
    text = junit_xml(verdicts)
    assert "<script>" not in text
    root = _parse(text)
    cases = root.findall("testsuite/testcase")
    assert cases[0].get("classname") == "yawq.run_2024-01"
    msg = cases[0].find("failure").get("message")
    assert msg.startswith("over <script>alert(\"x\")</script> & 'q'\n2nd line ")
    assert "\x01" not in msg and "\ufffd" in msg
    assert cases[1].get("classname") == "yawq.<weird>&"
    assert "\x00" not in cases[1].find("error").get("message")


def test_junit_empty_and_fixed_stamp() -> None:
    import datetime as dt

    stamp = dt.datetime(2024, 5, 6, 7, 8, 9, 123456)
    root = _parse(junit_xml([], timestamp=stamp, hostname="ci"))
    suite = root.find("testsuite")
    assert suite.get("tests") == "0" and suite.get("timestamp") == "2024-05-06T07:08:09"
    assert suite.get("hostname") == "ci"


@pytest.mark.parametrize(
    ("edit", "rule"),
    [
        (lambda t: t.replace("<testsuites>", '<testsuites tests="1">'), "testsuites"),
        (lambda t: t.replace(' time="0.000"', "", 1), "time"),
        (lambda t: t.replace(' time="0.000"', ' time="-1.000"', 1), "time"),
        (lambda t: t.replace("<system-err />", ""), "system-err"),
        (lambda t: t.replace(' type="criterion"', ""), "type"),
        (lambda t: t.replace('timestamp="2024-05-06T07:08:09"', 'timestamp="2024-05-06"'), "stamp"),
    ],
)
def test_junit_schema_rejects_what_ci_servers_reject(edit: Any, rule: str) -> None:
    """The schema check can fail: each rule of tests/schemas/junit.xsd, broken once."""
    import datetime as dt

    stamp = dt.datetime(2024, 5, 6, 7, 8, 9)
    good = junit_xml([LogVerdict("a.csv", [_check("max_over", False)])], timestamp=stamp)
    _schema().validate(good)
    bad = edit(good)
    assert bad != good, rule
    with pytest.raises(xmlschema.XMLSchemaValidationError):
        _schema().validate(bad)


def test_write_junit_atomic(tmp_path: Path) -> None:
    text = junit_xml([LogVerdict("a.csv")])
    out = tmp_path / "reports" / "junit.xml"
    assert write_junit(out, text) == out
    assert out.read_text("utf-8") == text
    assert sorted(p.name for p in out.parent.iterdir()) == ["junit.xml"]  # no temp left
    log = tmp_path / "run.csv"
    log.write_text("time\n0\n")
    with pytest.raises(UsageError, match="refusing to overwrite"):
        write_junit(log, text, inputs=[str(log)])
    assert log.read_text() == "time\n0\n"


def junit_measurements(root: ET.Element) -> dict[tuple[str, str], dict[str, str]]:
    """The suite's per-case properties read back: (classname, criterion) →
    {measured, limit, unit, passed}."""
    out: dict[tuple[str, str], dict[str, str]] = {}
    cases = {(c.get("classname"), c.get("name")) for c in root.iter("testcase")}
    for prop in root.find("testsuite/properties"):
        name = prop.get("name")
        if name == "yawq.version":
            continue
        head, what = name.rsplit(".", 1)
        cls, criterion = head.rsplit(".", 1)
        assert (cls, criterion) in cases, name
        out.setdefault((cls, criterion), {})[what] = prop.get("value")
    return out


def test_junit_names_logs_by_their_output_names_and_reports_what_was_measured(
    tmp_path: Path,
) -> None:
    """Two logs ``run.parquet`` in different folders: two classes, named as their
    output files are (``a__run``, ``b__run``), and each case's measured value, limit,
    unit and outcome in the suite's properties — the passing ones too."""
    from tests.conftest import SAMPLES, invoke

    for folder, sample in (("a", "table1_under"), ("b", "table1_over")):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "run.parquet").write_bytes(
            (SAMPLES / f"{sample}.parquet").read_bytes()
        )
    report = tmp_path / "report.xml"
    out = tmp_path / "out"
    res = invoke(
        "analyse", tmp_path / "a" / "run.parquet", tmp_path / "b" / "run.parquet",
        "--max-over", "0.3", "--max-over-fraction", "0.05", "--junit", report, "-o", out, "-q",
    )  # fmt: skip
    assert res.exit_code == 1, res.output
    root = _parse(report.read_text("utf-8"))
    names = [(c.get("classname"), c.get("name")) for c in root.iter("testcase")]
    assert names == [
        ("yawq.a__run", "max_over"), ("yawq.a__run", "max_over_fraction"),
        ("yawq.b__run", "max_over"), ("yawq.b__run", "max_over_fraction"),
    ]  # fmt: skip
    assert len(set(names)) == len(names)
    assert sorted(p.name for p in out.glob("*.summary.json")) == [
        "a__run.summary.json", "b__run.summary.json"
    ]  # fmt: skip
    got = junit_measurements(root)
    assert set(got) == set(names)
    for stem in ("a__run", "b__run"):
        checks = json.loads((out / f"{stem}.summary.json").read_text())["checks"]
        for c in checks:
            m = got[(f"yawq.{stem}", c["name"])]
            assert float(m["measured"]) == c["measured"] and float(m["limit"]) == c["limit"]
            assert m["unit"] == c["unit"] and m["passed"] == ("true" if c["passed"] else "false")
    assert got[("yawq.a__run", "max_over")] == {
        "measured": "0.0", "limit": "0.3", "unit": "s", "passed": "true"
    }  # fmt: skip
    assert got[("yawq.b__run", "max_over")]["measured"] == "2.945"
    lines = (root.find("testsuite/system-out").text or "").splitlines()
    assert [ln.split(":", 1)[0] for ln in lines] == [
        "yawq.a__run max_over", "yawq.a__run max_over_fraction"
    ]  # fmt: skip


def test_junit_names_stay_distinct_where_dots_would_merge_them() -> None:
    checks = [_check("max_over", True)]
    verdicts = [LogVerdict("x/a.b.csv", checks), LogVerdict("y/a_b.csv", checks)]
    root = _parse(junit_xml(verdicts))
    names = [c.get("classname") for c in root.iter("testcase")]
    assert names == ["yawq.a_b", "yawq.a_b~2"]
    unassessed = Check("max_over", False, None, 0.3, "s", "no defined time")
    root = _parse(junit_xml([LogVerdict("r.csv", [unassessed])]))
    assert junit_measurements(root)[("yawq.r", "max_over")]["measured"] == "none"


def test_every_criterion_is_one_registry_entry() -> None:
    """The Criteria fields, the criteria registry and analyse's limit options agree, in
    one order; each criterion's unit is what its checks report."""
    from dataclasses import fields

    from yawq.cli_args import LIMITS
    from yawq.criteria import CRITERIA, Criteria

    names = [f.name for f in fields(Criteria)]
    assert names == list(CRITERIA)
    assert [p.name for p in LIMITS][: len(names)] == names
    for name, c in CRITERIA.items():
        assert c.unit == ("s" if name in {"max_over", "max_under", "max_event_over"} else "-")
        assert c.help and c.what
