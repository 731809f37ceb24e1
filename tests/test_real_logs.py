"""The real-log corpus (tests/real_logs/): each log's expected outcome and each
deliberate map mistake, as tests/real_logs/manifest.toml states them.

What today's yawq does not meet is a strict xfail (the manifest's `xfail` reason), so
it fails as soon as the core meets it: then remove the `xfail` entry. The measurement
itself is scripts/real_logs.py (its Markdown is tests/real_logs/RESULTS.md).
"""

from __future__ import annotations

import tomllib
from functools import cache
from pathlib import Path
from typing import Any

import pytest

from .conftest import ROOT
from .real_log_support import harness

CORPUS = ROOT / "tests" / "real_logs"
#: an excerpt is small: the whole module runs in seconds
MAX_LOG_BYTES = 300_000


H = harness()
LOGS: list[dict[str, Any]] = H.load_manifest()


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
