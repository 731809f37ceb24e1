"""``yawq compare``: an under-steering A against an over-steering B (simulated logs),
A against itself, sets of runs, summary files instead of logs, the gate's exit codes,
the analysis options, and bad input (one line, exit 2, no comparison)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from yawq.cli_args import split_sides
from yawq.compare import CompareLimits, EventPair, compare, match_events
from yawq.compare_report import comparison_json
from yawq.errors import UsageError
from yawq.io.readers import read_log
from yawq.outputs.logs import write_log
from yawq.pipeline import Options, analyse
from yawq.report import summary_from_json
from yawq.summary import Summary, summarise
from yawq.vehicle import Vehicle, load_vehicle

from .conftest import SAMPLES, invoke, sim, vehicle_toml


def log(d: Path, kind: str, name: str, **kw: float) -> Path:
    """A Parquet log of a Table 1 vehicle on a 0.5 Hz sine (its vehicle embedded)."""
    v, s = sim(kind, steer="sine", rate=200.0, **{"duration": 4.0, **kw})
    p = d / name
    write_log(s, p, v.to_dict())
    return p


def summary_of(p: Path, **options: Any) -> Summary:
    loaded = read_log(str(p))
    assert loaded.embedded_vehicle is not None
    vehicle = Vehicle.from_dict(loaded.embedded_vehicle, str(p))
    return summarise(analyse(loaded.signals, vehicle, Options(**options)))


@pytest.fixture
def logs(tmp_path: Path) -> dict[str, Path]:
    return {
        "under": log(tmp_path, "under", "under.parquet"),
        "over": log(tmp_path, "over", "over.parquet"),
        "under2": log(tmp_path, "under", "under2.parquet", speed=14.0),
        "over2": log(tmp_path, "over", "over2.parquet", speed=14.0),
    }


# ------------------------------------------------------------------ two logs


def test_an_over_steering_b_against_an_under_steering_a(logs) -> None:
    a, b = summary_of(logs["under"]), summary_of(logs["over"])
    res = invoke("compare", logs["under"], logs["over"], "--json")
    assert res.exit_code == 0, res.output
    got = json.loads(res.stdout)
    for st in ("under", "neutral", "over", "undefined"):
        assert got["a"]["totals_s"][st] == a.totals_s[st]
        assert got["b"]["totals_s"][st] == b.totals_s[st]
        assert got["difference"]["per_run_s"][st] == b.totals_s[st] - a.totals_s[st]
    for st in ("under", "neutral", "over"):
        fa, fb = a.fraction(st), b.fraction(st)
        assert fa is not None and fb is not None
        assert got["a"]["fractions_of_defined"][st] == pytest.approx(fa, abs=1e-15)
        assert got["difference"]["fractions_of_defined"][st] == pytest.approx(fb - fa, abs=1e-15)
    lb, la = b.longest["over"], a.longest["over"]
    assert lb is not None and la is not None
    assert got["b"]["longest_s"]["over"]["duration_s"] == lb.duration_s
    assert got["b"]["longest_s"]["over"]["start_s"] == lb.start_s
    assert got["difference"]["longest_over_s"] == lb.duration_s - la.duration_s
    fa, fb = a.fraction("over"), b.fraction("over")
    assert fa is not None and fb is not None
    d = b.totals_s["over"] - a.totals_s["over"]
    assert d > 1.0 and fb - fa > 0.3  # the physics: the over-steer car over-steers far longer
    assert got["verdict"] == (
        f"B over-steers {d:.3f} s more than A ({100 * (fb - fa):+.1f} percentage points of "
        f"defined time: {100 * fa:.1f} % → {100 * fb:.1f} %)"
    )
    assert "checks" not in got  # no limits given
    md = invoke("compare", logs["under"], logs["over"], "-q")
    assert md.exit_code == 0 and md.stderr == ""
    assert f"**{got['verdict']}**" in md.stdout
    row = f"| over | {a.totals_s['over']:.3f} s | {b.totals_s['over']:.3f} s | {d:+.3f} s |"
    assert row in md.stdout


def test_a_against_itself_differs_by_nothing_and_passes(logs) -> None:
    res = invoke("compare", logs["over"], logs["over"], "--json", "--max-over-increase", "0",
              "--max-over-share-increase", "0")  # fmt: skip
    assert res.exit_code == 0, res.output
    got = json.loads(res.stdout)
    assert set(got["difference"]["per_run_s"].values()) == {0.0}
    assert set(got["difference"]["fractions_of_defined"].values()) == {0.0}
    assert got["difference"]["longest_over_s"] == 0.0
    assert got["verdict"].startswith("B over-steers as long as A (0.000 s;")
    assert got["passed"] is True and all(c["passed"] for c in got["checks"])
    assert got["warnings"] == []


def test_b_worse_beyond_a_limit_exits_1(logs) -> None:
    res = invoke("compare", logs["under"], logs["over"], "--max-over-increase", "0.5")
    assert res.exit_code == 1
    assert "- FAIL over-steer time B − A +" in res.stdout
    fails = [ln for ln in res.stderr.splitlines() if ln.startswith("yawq: FAIL")]
    assert len(fails) == 1 and "> limit +0.500 s" in fails[0]
    share = invoke("compare", logs["under"], logs["over"], "--max-over-share-increase", "0.1")
    assert share.exit_code == 1 and "> limit +10.0 points" in share.stderr
    loose = invoke("compare", logs["under"], logs["over"], "--max-over-increase", "100")
    assert loose.exit_code == 0
    better = invoke("compare", logs["over"], logs["under"], "--max-over-increase", "0", "--json")
    assert better.exit_code == 0
    assert " s less than A (-" in json.loads(better.stdout)["verdict"]


def test_a_log_with_no_defined_time_cannot_pass(tmp_path: Path, logs) -> None:
    flat = log(tmp_path, "under", "straight.parquet", amplitude=0.0)  # straight running
    res = invoke("compare", logs["under"], flat, "--max-over-increase", "10", "--json")
    assert res.exit_code == 1
    got = json.loads(res.stdout)
    assert got["verdict"] == "cannot compare: B has no defined time (its log could not be assessed)"
    assert got["checks"][0]["measured"] is None and got["passed"] is False


# ------------------------------------------------------------------ sets and summaries


def test_sets_are_pooled_per_run(logs) -> None:
    res = invoke("compare", logs["under"], logs["under2"], "--vs", logs["over"], logs["over2"],
              "--json")  # fmt: skip
    assert res.exit_code == 0, res.output
    got = json.loads(res.stdout)
    a = [summary_of(logs["under"]), summary_of(logs["under2"])]
    b = [summary_of(logs["over"]), summary_of(logs["over2"])]
    assert got["a"]["runs"] == got["b"]["runs"] == 2
    assert got["a"]["files"] == [str(logs["under"]), str(logs["under2"])]
    over_a = sum(s.totals_s["over"] for s in a)
    over_b = sum(s.totals_s["over"] for s in b)
    assert got["a"]["per_run_s"]["over"] == pytest.approx(over_a / 2, abs=1e-12)
    assert got["difference"]["per_run_s"]["over"] == pytest.approx((over_b - over_a) / 2, 1e-12)
    pooled = over_b / sum(s.defined_s for s in b)
    assert got["b"]["fractions_of_defined"]["over"] == pytest.approx(pooled, abs=1e-12)
    assert got["b"]["run_fractions_of_defined"]["over"] == [s.fraction("over") for s in b]
    runs = [
        (s.longest["over"], str(p)) for s, p in zip(b, (logs["over"], logs["over2"]), strict=True)
    ]
    seg, file = max(runs, key=lambda r: -1.0 if r[0] is None else r[0].duration_s)
    assert seg is not None and runs[0][0] != runs[1][0]
    assert got["b"]["longest_s"]["over"]["duration_s"] == seg.duration_s
    assert got["b"]["longest_s"]["over"]["file"] == file
    assert " per run than A (" in got["verdict"] and "; 2 runs against 2 runs)" in got["verdict"]
    md = invoke("compare", logs["under"], logs["under2"], "--vs", logs["over"], logs["over2"], "-q")
    assert "| state | A per run | B per run |" in md.stdout
    assert "Over-steer share per run: A " in md.stdout


def _summ(over: float, name: str) -> Summary:
    return summary_from_json(
        {"file": name, "duration_s": 10.0, "defined_s": 10.0,
         "totals_s": {"under": 10.0 - over, "neutral": 0.0, "over": over, "undefined": 0.0},
         "fractions_of_defined": {"under": 1 - over / 10, "neutral": 0.0, "over": over / 10}}
    )  # fmt: skip


def test_overlapping_run_spreads_are_noted() -> None:
    c = compare([_summ(1.0, "a1"), _summ(3.0, "a2")], [_summ(2.0, "b1"), _summ(4.0, "b2")])
    assert c.difference_s("over") == pytest.approx(1.0)
    assert any("within the run-to-run spread" in w for w in c.warnings)
    apart = compare([_summ(1.0, "a1"), _summ(1.5, "a2")], [_summ(4.0, "b1"), _summ(4.5, "b2")])
    assert not any("spread" in w for w in apart.warnings)


def test_summary_files_compare_like_their_logs(tmp_path: Path, logs) -> None:
    out = tmp_path / "results"
    for k in ("under", "over"):
        assert invoke("analyse", logs[k], "-o", out, "-q").exit_code == 0
    from_logs = invoke("compare", logs["under"], logs["over"], "--json")
    from_files = invoke("compare", out / "under.summary.json", out / "over.summary.json", "--json")
    assert from_files.exit_code == 0, from_files.output
    assert json.loads(from_files.stdout) == json.loads(from_logs.stdout)
    # the JSON lines of yawq analyse --json, and a log and a summary mixed
    lines = tmp_path / "base.jsonl"
    lines.write_text(
        invoke("analyse", logs["under"], logs["under2"], "--json", "--no-write").stdout
    )
    mixed = invoke("compare", lines, "--vs", logs["over"], out / "over.summary.json", "--json")
    assert mixed.exit_code == 0, mixed.output
    got = json.loads(mixed.stdout)
    assert got["a"]["files"] == [str(logs["under"]), str(logs["under2"])]
    assert got["b"]["runs"] == 2


def test_different_analysis_options_are_a_warning(tmp_path: Path, logs) -> None:
    out = tmp_path / "results"
    assert invoke("analyse", logs["under"], "-o", out, "-q", "--epsilon", "0.1").exit_code == 0
    res = invoke("compare", out / "under.summary.json", logs["over"], "--json")
    assert res.exit_code == 0
    (w,) = [w for w in json.loads(res.stdout)["warnings"] if "different options" in w]
    assert "epsilon 0.1 (A) vs 0.05 (B)" in w
    assert "yawq: warning: the logs were analysed with different options" in res.stderr


def test_the_analysis_options_apply_to_the_logs(tmp_path: Path, logs) -> None:
    res = invoke("compare", logs["under"], logs["over"], "--epsilon", "0.2", "--json")
    got = json.loads(res.stdout)
    a = summary_of(logs["under"], epsilon=0.2)
    assert got["a"]["totals_s"] == a.totals_s
    assert got["a"]["totals_s"] != summary_of(logs["under"]).totals_s
    # B's own vehicle file: --vs-vehicle (the CSV logs carry none)
    va, sa = sim("under", steer="sine", rate=200.0, duration=4.0)
    vb, sb = sim("over", steer="sine", rate=200.0, duration=4.0)
    write_log(sa, tmp_path / "a.csv")
    write_log(sb, tmp_path / "b.csv")
    (tmp_path / "a.toml").write_text(vehicle_toml(va))
    (tmp_path / "b.toml").write_text(vehicle_toml(vb))
    args = ("compare", tmp_path / "a.csv", tmp_path / "b.csv", "--json", "-q")
    res = invoke(*args, "--vehicle", tmp_path / "a.toml", "--vs-vehicle", tmp_path / "b.toml")
    assert res.exit_code == 0, res.output
    got = json.loads(res.stdout)
    b_signals = read_log(str(tmp_path / "b.csv")).signals
    want = summarise(analyse(b_signals, load_vehicle(tmp_path / "b.toml")))
    assert got["b"]["totals_s"] == want.totals_s


# ------------------------------------------------------------------ bad input


def _put(p: Path, text: str) -> Path:
    p.write_text(text)
    return p


BAD = {
    "missing": (lambda d, L: [L["under"], d / "nope.parquet"], "nope.parquet: file not found"),
    "invalid-json": (
        lambda d, L: [L["under"], _put(d / "x.summary.json", "{not json")],
        "x.summary.json: not a yawq summary: invalid JSON",
    ),
    "not-a-summary": (
        lambda d, L: [L["under"], _put(d / "y.json", '{"hello": 1}')],
        "y.json: not a yawq summary: needs duration_s and totals_s",
    ),
    "error-record": (
        lambda d, L: [L["under"], _put(d / "e.json", '{"file": "r.csv", "error": "r.csv: bad"}')],
        "e.json: the summary records a log that could not be read: r.csv: bad",
    ),
    "bad-log": (
        lambda d, L: [L["under"], _put(d / "bad.csv", "time,steer\n0,0\n0.1,0\n")],
        "bad.csv: ",
    ),
    "three": (
        lambda d, L: [L["under"], L["over"], L["over2"]],
        "give two logs (A B) or two sets (A... --vs B...), got 3 input(s)",
    ),
    "empty-b": (lambda d, L: [L["under"], "--vs"], "B: no logs given"),
    "unknown-option": (
        lambda d, L: [L["under"], L["over"], "--max-over-inc", "1"],
        "unknown option --max-over-inc",
    ),
    "share-range": (
        lambda d, L: [L["under"], L["over"], "--max-over-share-increase", "2"],
        "--max-over-share-increase is a share of defined time and must be between -1 and 1",
    ),
    "option-range": (lambda d, L: [L["under"], L["over"], "--epsilon", "5"], "epsilon"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, logs, case: str) -> None:
    make, needle = BAD[case]
    res = invoke("compare", *make(tmp_path, logs))
    assert res.exit_code == 2, res.output
    assert res.stdout == ""  # no comparison on part of the input
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("yawq: error: "), res.stderr
    assert needle in lines[0]
    assert "Traceback" not in res.output


def test_split_sides() -> None:
    assert split_sides(["a", "b"]) == (["a"], ["b"])
    assert split_sides(["a1", "a2", "--vs", "b1", "b2"]) == (["a1", "a2"], ["b1", "b2"])
    assert split_sides(["a1", "--vs=b1", "b2"]) == (["a1"], ["b1", "b2"])
    with pytest.raises(UsageError, match="once"):
        split_sides(["a", "--vs", "b", "--vs", "c"])
    with pytest.raises(UsageError, match="standard input"):
        split_sides(["-", "b"])
    with pytest.raises(UsageError, match="between -1 and 1"):
        CompareLimits(max_over_share_increase=1.5)


# ------------------------------------------------------------------ events


@dataclass(frozen=True)
class Ev:
    start_s: float
    end_s: float


def test_events_are_matched_by_overlap_one_to_one() -> None:
    a = [Ev(0, 2), Ev(3, 5), Ev(8, 9)]
    b = [Ev(0.2, 2.1), Ev(2.9, 3.5), Ev(3.4, 5.2), Ev(6, 7)]
    assert match_events(a, b) == [
        EventPair(0, 0, "time"),
        EventPair(None, 1, ""),  # overlaps A's 2nd event less than B's 3rd does
        EventPair(1, 2, "time"),
        EventPair(2, None, ""),
        EventPair(None, 3, ""),
    ]


def test_events_without_any_overlap_are_matched_by_order() -> None:
    a = [Ev(0, 1), Ev(2, 3)]
    b = [Ev(10, 11), Ev(12, 13), Ev(14, 15)]  # another clock
    assert match_events(a, b) == [
        EventPair(0, 0, "order"), EventPair(1, 1, "order"), EventPair(None, 2, "")
    ]  # fmt: skip
    assert match_events([], b) == [EventPair(None, k, "") for k in range(3)]


def test_comparison_json_keys(logs) -> None:
    c = compare([summary_of(logs["under"])], [summary_of(logs["over"])],
                CompareLimits(max_over_increase=1.0))  # fmt: skip
    got = comparison_json(c)
    assert list(got) == ["schema", "a", "b", "difference", "verdict", "warnings", "limits",
                         "checks", "passed"]  # fmt: skip
    assert got["limits"] == {"max_over_increase": 1.0}
    assert got["checks"][0]["name"] == "max_over_increase" and got["passed"] is False
    json.dumps(got, allow_nan=False)


def test_readme_section_shows_real_output(tmp_path: Path) -> None:
    import shutil

    from .readme_run import matches, shown
    from .readme_run import run as shell

    shutil.copytree(SAMPLES, tmp_path / "sample_logs")
    for command in (
        "yawq compare sample_logs/table1_under_sine.parquet sample_logs/table1_over_sine.parquet "
        "--max-over-increase 0.5",
        "yawq analyse sample_logs/table2_under_izz*.parquet --out base/ -q > /dev/null",
        "yawq analyse sample_logs/table3_over_izz*.parquet --json --no-write -q > cand.jsonl",
        "yawq compare 'base/*.summary.json' --vs cand.jsonl --json -q | jq -r .verdict",
    ):
        got, code = shell(command, tmp_path)
        want, want_code = shown(command)
        assert matches(got.splitlines(), want), got
        assert code == (0 if want_code is None else want_code)


def test_events_of_two_drives_compared_side_by_side(tmp_path: Path) -> None:
    """The same random corners driven by an under- and an over-steering car: every
    corner is matched by time and B over-steers more in each matched pair."""
    from yawq.samples import table1_vehicle
    from yawq.testing import random_drive

    paths = []
    for kind in ("under", "over"):
        v = table1_vehicle(kind)
        d = random_drive(v, steer="corners", seed=5, duration=40.0)
        p = tmp_path / f"{kind}.parquet"
        write_log(d.truth, p, v.to_dict())
        paths.append(p)
    res = invoke("compare", *paths, "--json")
    assert res.exit_code == 0, res.output
    got = json.loads(res.stdout)
    a, b = summary_of(paths[0]), summary_of(paths[1])
    assert a.events and b.events
    rows = got["events"]
    matched = [r for r in rows if r["matched_by"] == "time"]
    assert len(matched) >= min(len(a.events), len(b.events)) - 1
    for r in matched:
        ea, eb = a.events[r["a"]["index"]], b.events[r["b"]["index"]]
        assert r["a"]["over_s"] == ea.totals_s["over"]
        assert r["over_difference_s"] == eb.totals_s["over"] - ea.totals_s["over"]
        assert eb.totals_s["over"] >= ea.totals_s["over"]
    md = invoke("compare", *paths)
    assert "| A event | B event |" in md.stdout
