"""The real-log corpus (tests/real_logs/): each log's expected outcome and each
deliberate map mistake, as tests/real_logs/manifest.toml states them.

What today's yawq does not meet is a strict xfail (the manifest's `xfail` reason), so
it fails as soon as the core meets it: then remove the `xfail` entry. The measurement
itself is scripts/real_logs.py (its Markdown is tests/real_logs/RESULTS.md).
"""

from __future__ import annotations

import csv
import tomllib
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from yawq.io.formats.rosbag.bag import read_bag
from yawq.io.raw import FieldRequest

from .conftest import ROOT
from .real_log_support import harness, recipe

CORPUS = ROOT / "tests" / "real_logs"
#: an excerpt is small: the whole module runs in seconds
MAX_LOG_BYTES = 300_000


H = harness()
LOGS: list[dict[str, Any]] = H.load_manifest()
#: the logs converted from another entry's excerpt (a bag written from a CSV export)
CONVERTED = [x for x in LOGS if "same_data_as" in x]


@cache
def correct(name: str) -> Any:
    return H.run(next(x for x in LOGS if x["name"] == name))


def _mark(entry: dict[str, Any]) -> list[pytest.MarkDecorator]:
    reason = entry.get("xfail")
    return [pytest.mark.xfail(strict=True, reason=reason)] if reason else []


def _size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*")) if path.is_dir() else path.stat().st_size


@pytest.mark.parametrize("log", LOGS, ids=[x["name"] for x in LOGS])
def test_corpus_entry_is_complete(log: dict[str, Any]) -> None:
    """Every log ships its excerpt (small), its vehicle file and its SOURCE.md with the
    licence; every mistake says what must be caught."""
    d = CORPUS / log["name"]
    assert (d / log["log"]).exists()
    assert _size(d / log["log"]) <= MAX_LOG_BYTES
    with (d / log["vehicle"]).open("rb") as f:
        doc = tomllib.load(f)
    assert {"mass", "yaw_inertia", "a", "b"} <= set(doc["vehicle"])
    assert "channels" in doc
    source = (d / "SOURCE.md").read_text(encoding="utf-8")
    assert log["licence"] in source
    assert "commit" in source.lower()
    assert len(log["mistake"]) >= 5
    assert len({m["id"] for m in log["mistake"]}) == len(log["mistake"])
    for m in log["mistake"]:
        assert m["warn_channels"] and (m.get("channels") or m.get("drop"))


def test_corpus_spans_sources() -> None:
    """At least six logs from at least four public sources."""
    assert len(LOGS) >= 6
    assert len({x["source"].split(" ")[0] for x in LOGS}) >= 4


@pytest.mark.parametrize(
    "log",
    [pytest.param(x, id=x["name"], marks=_mark(x)) for x in LOGS],
)
def test_log_outcome(log: dict[str, Any]) -> None:
    """With the correct map: assessable or not as expected, and when assessable, the
    verdict class (the state holding at least half of the defined time)."""
    r = correct(log["name"])
    assert r.exit_code in (0, 2), r.error
    assert r.assessable == log["assessable"], (r.totals_s, r.warnings, r.error)
    if log["assessable"]:
        assert r.verdict == log["verdict"], r.fractions


@pytest.mark.parametrize(
    "log",
    [pytest.param(x, id=x["name"]) for x in LOGS if x["assessable"]],
)
def test_correct_map_is_quiet(log: dict[str, Any]) -> None:
    """The correct map of an assessable log draws no plausibility warning (else the
    mistakes' warnings below would prove nothing)."""
    r = correct(log["name"])
    assert [w for w in r.warnings if "plausibility" in w] == []


@pytest.mark.parametrize(
    ("log", "mistake"),
    [
        pytest.param(x, m, id=f"{x['name']}-{m['id']}", marks=_mark(m))
        for x in LOGS
        for m in x["mistake"]
    ],
)
def test_mistake_is_caught(log: dict[str, Any], mistake: dict[str, Any]) -> None:
    """A mistaken map gives a plausibility warning naming the channel, or (where the
    manifest accepts it) the log declared not assessable; never a silent verdict."""
    r = H.run(log, mistake)
    assert r.exit_code in (0, 2), r.error
    assert H.mistake_caught(r, mistake), (r.totals_s, r.warnings, r.error)


def test_harness_reads_the_summary_fields() -> None:
    """The harness's numbers add up: the four states tile the log, and the excitation
    is at most the duration (tolerance 1 ms, the stamps' resolution here)."""
    r = correct("stanford_corners")
    assert abs(sum(r.totals_s.values()) - r.duration_s) < 1e-3
    assert 0 < r.excitation_s[2.0] <= r.excitation_s[0.5] <= r.duration_s + 1e-3
    assert "| stanford_corners |" in H.markdown([(dict(LOGS[0], mistake=[]), r, [])])


@pytest.mark.parametrize("log", CONVERTED, ids=[x["name"] for x in CONVERTED])
def test_converted_log_gives_its_sources_outcome(log: dict[str, Any]) -> None:
    """A log converted from another entry's excerpt holds the same data: the same
    verdict, and each state's seconds within 1 % of the log's duration of the source's."""
    r, src = correct(log["name"]), correct(log["same_data_as"])
    assert r.exit_code == src.exit_code == 0, (r.error, src.error)
    assert r.verdict == src.verdict == log["verdict"]
    tol = 0.01 * src.duration_s
    assert abs(r.duration_s - src.duration_s) <= tol
    for state in ("under", "neutral", "over", "undefined"):
        assert abs(r.totals_s[state] - src.totals_s[state]) <= tol, (state, r.totals_s)


def _csv_columns(path: Path) -> dict[str, list[str]]:
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: [r[k] for r in rows] for k in rows[0]}


@pytest.mark.parametrize("decoder", ["bulk", "library"])
@pytest.mark.parametrize("log", CONVERTED, ids=[x["name"] for x in CONVERTED])
def test_bag_holds_the_csv_values_on_the_csv_stamps(log: dict[str, Any], decoder: str) -> None:
    """Each field the recipe wrote reads back bit for bit as the CSV text parsed as a
    double, on header stamps equal to the CSV's stamp_ns; the receive time (clock
    'log') is those stamps plus the recipe's stated latency, so a reader that took it
    for the header stamp would fail here."""
    cut = recipe()
    src = log["same_data_as"]
    bag = CORPUS / log["name"] / log["log"]
    for topic, fname, _type, _frame, columns in cut.FRICTIONMAPS_TOPICS:
        table = _csv_columns(CORPUS / src / src / fname)
        stamps = np.array([int(s) for s in table["stamp_ns"]], dtype=np.int64)
        reqs = [FieldRequest(topic, path) for path in columns]
        log_clock = FieldRequest(topic, next(iter(columns)), clock="log")
        got = read_bag(bag, [*reqs, log_clock], warnings=[], decoder=decoder)
        for req in reqs:
            series = got[req]
            assert series.clock_used == "header"
            assert np.array_equal(series.t_ns, stamps), (topic, req.field)
            want = np.array([float(x) for x in table[columns[req.field]]])
            assert np.array_equal(series.values, want), (topic, req.field)
        late = got[log_clock].t_ns - stamps
        assert np.all(late == cut.FRICTIONMAPS_BAG_LATENCY_NS), topic


def _files(path: Path) -> list[Path]:
    """The files of a bag folder (relative), or [Path()] for a bag file."""
    return sorted(p.relative_to(path) for p in path.rglob("*")) if path.is_dir() else [Path()]


def test_bags_are_reproduced_by_their_recipe(tmp_path: Path) -> None:
    """scripts/cut_real_logs.py writes the committed bags again byte for byte from the
    committed CSV excerpts, message definitions included: an Ackermann command reads
    back with rosbags from the bag alone (an empty typestore)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    cut = recipe()
    cut.write_frictionmaps_bags(str(CORPUS), tmp_path)
    for name in cut.FRICTIONMAPS_BAGS:
        log = next(x for x in CONVERTED if x["name"] == name)
        ours, theirs = tmp_path / name / log["log"], CORPUS / name / log["log"]
        files = _files(ours)
        assert files and files == _files(theirs)
        for rel in files:
            assert (ours / rel).read_bytes() == (theirs / rel).read_bytes(), (name, rel)
        with AnyReader([theirs], default_typestore=get_typestore(Stores.EMPTY)) as reader:
            conn = next(c for c in reader.connections if c.topic == "/ackermann_cmd")
            _, _, raw = next(reader.messages([conn]))
            msg = reader.deserialize(raw, conn.msgtype)
        first = _csv_columns(CORPUS / log["same_data_as"] / log["same_data_as"] / "commandData.csv")
        assert msg.drive.steering_angle == float(first["delta"][0])
        assert msg.drive.speed == float(first["V"][0])


def _readme_corpus_rows() -> dict[str, list[str]]:
    """The README's corpus table: log name → its cells."""
    rows = {}
    for line in (ROOT / "README.md").read_text("utf-8").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 7 and cells[0] in {x["name"] for x in LOGS}:
            rows[cells[0]] = cells
    return rows


def test_readme_corpus_table_is_todays_result() -> None:
    """The README lists every log of the corpus with what yawq says of it now: its
    under / over / undefined seconds (to the table's 0.1 s, ±0.05 s for rounding) and
    its verdict or 'not assessable'."""
    rows = _readme_corpus_rows()
    assert set(rows) == {x["name"] for x in LOGS}
    for log in LOGS:
        r, cells = correct(log["name"]), rows[log["name"]]
        shown = [float(x) for x in cells[4].split(" / ")]
        for state, value in zip(("under", "over", "undefined"), shown, strict=True):
            assert abs(r.totals_s[state] - value) <= 0.05 + 1e-9, (log["name"], state)
        assert cells[5] == (r.verdict if r.assessable else "not assessable"), log["name"]
        expected = log["verdict"] if log["assessable"] else "not assessable"
        assert cells[6] == expected, log["name"]
