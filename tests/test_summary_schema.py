"""The JSON Schemas shipped in ``yawq/schemas``: the summary of every sample (with
and without criteria) and the ``yawq compare --json`` outputs of the README's
commands validate against them, every key they carry is a documented property,
and ``docs/summary.md`` is the schemas rendered."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest

from yawq.schemas import NAMES, docs_markdown, key_rows, schema

from .conftest import ROOT, SAMPLES, invoke

jsonschema = pytest.importorskip(
    "jsonschema", reason="jsonschema (in the test extra) validates the summaries"
)


def validate(name: str, obj: dict[str, Any]) -> None:
    """``obj`` against schema ``name``, and every key it carries a listed property of
    its object's schema (map-like objects, which list none, and the open top level
    excepted), so that no key goes undocumented."""
    doc = schema(name)
    errors = list(jsonschema.Draft202012Validator(doc).iter_errors(obj))
    assert not errors, [f"{list(e.absolute_path)}: {e.message}" for e in errors[:5]]
    undocumented: list[str] = []

    def resolve(node: dict[str, Any]) -> list[dict[str, Any]]:
        if "$ref" in node:
            return resolve(doc["$defs"][node["$ref"].rsplit("/", 1)[-1]])
        if "anyOf" in node:
            return [r for alt in node["anyOf"] for r in resolve(alt)]
        return [node]

    def walk(value: Any, node: dict[str, Any], path: str) -> None:
        for n in resolve(node):
            if isinstance(value, dict) and n.get("properties"):
                for k, v in value.items():
                    if k in n["properties"]:
                        walk(v, n["properties"][k], f"{path}.{k}")
                    elif path:  # the top level is open to keys a newer yawq adds
                        undocumented.append(f"{path}.{k}")
            if isinstance(value, list) and isinstance(n.get("items"), dict):
                for v in value:
                    walk(v, n["items"], f"{path}[]")

    walk(obj, doc, "")
    assert not undocumented, sorted(set(undocumented))


def test_the_schemas_are_json_schemas_with_every_key_described() -> None:
    for name in NAMES:
        doc = schema(name)
        jsonschema.Draft202012Validator.check_schema(doc)
        assert doc["additionalProperties"] is True  # open at the top: keys may be added
        rows = key_rows(doc)
        assert rows and all(meaning for _, _, _, meaning in rows)
    with pytest.raises(ValueError, match="no schema 'nope'"):
        schema("nope")


def _lines(text: str) -> list[dict[str, Any]]:
    return [json.loads(line) for line in text.splitlines() if line.strip()]


def test_every_sample_summary_validates(tmp_path: Path) -> None:
    """All bundled samples (tables, MCAP, bags, MDF, a multi-rate run, one table per
    sensor), plain and with criteria (criteria, checks, passed); and the summary
    files written, the same objects."""
    res = invoke("analyse", SAMPLES, "--json", "--no-write", "-q")
    assert res.exit_code == 0, res.output
    plain = _lines(res.stdout)
    assert len(plain) >= 20 and all("error" not in s for s in plain)
    gated = invoke(
        "analyse", SAMPLES / "table1_over.parquet", SAMPLES / "table1_under_sine.csv",
        "-V", SAMPLES / "table1_under_sine.toml", "--max-over", "0.3", "--max-event-over",
        "0.5", "--min-defined-fraction", "0.5", "--json", "-o", tmp_path, "-q",
    )  # fmt: skip
    assert gated.exit_code == 1, gated.output
    with_gate = _lines(gated.stdout)
    assert all({"criteria", "checks", "passed"} <= set(s) for s in with_gate)
    files = [json.loads(p.read_text("utf-8")) for p in sorted(tmp_path.glob("*.summary.json"))]
    assert len(files) == 2
    other = invoke(
        "analyse", SAMPLES / "table1_over.parquet", "--forces", "accel", "--estimate-v",
        "--lowpass-hz", "5", "--min-segment", "0.02", "--json", "--no-write", "-q",
    )  # fmt: skip
    assert other.exit_code == 0, other.output
    every = [*plain, *with_gate, *files, *_lines(other.stdout)]
    for summ in every:
        validate("summary", summ)
    assert any(s["events"] for s in every) and any(s["classic"]["step"] for s in every)
    assert any(s["forces"]["method"] == "accel" for s in every)


def test_compare_json_of_the_readme_commands_validates(tmp_path: Path) -> None:
    from .readme_run import run as shell

    shutil.copytree(SAMPLES, tmp_path / "sample_logs")
    pair = invoke(
        "compare", tmp_path / "sample_logs" / "table1_under_sine.parquet",
        tmp_path / "sample_logs" / "table1_over_sine.parquet", "--max-over-increase", "0.5",
        "--json",
    )  # fmt: skip
    assert pair.exit_code == 1, pair.output
    for command in (
        "yawq analyse sample_logs/table2_under_izz*.parquet --out base/ -q > /dev/null",
        "yawq analyse sample_logs/table3_over_izz*.parquet --json --no-write -q > cand.jsonl",
    ):
        _, code = shell(command, tmp_path)
        assert code == 0
    sets = invoke(
        "compare", *sorted((tmp_path / "base").glob("*.summary.json")), "--vs",
        tmp_path / "cand.jsonl", "--json", "-q",
    )  # fmt: skip
    assert sets.exit_code == 0, sets.output
    steps = invoke(
        "compare", tmp_path / "sample_logs" / "table1_under.parquet",
        tmp_path / "sample_logs" / "table1_over.parquet", "--json", "-q",
    )  # fmt: skip
    outputs = [json.loads(r.stdout) for r in (pair, sets, steps)]
    assert "checks" in outputs[0] and outputs[1]["a"]["runs"] == 3 and "events" in outputs[2]
    for out in outputs:
        validate("compare", out)
    for summ in _lines((tmp_path / "cand.jsonl").read_text("utf-8")):
        validate("summary", summ)


def test_a_value_no_analysis_writes_is_refused() -> None:
    """The schema can fail: a summary with a share above 1 or a state name yawq does
    not use is invalid."""
    res = invoke("analyse", SAMPLES / "table1_over.parquet", "--json", "--no-write", "-q")
    summ = json.loads(res.stdout)
    validate("summary", summ)
    bad = json.loads(res.stdout)
    bad["fractions_of_defined"]["over"] = 1.5
    with pytest.raises(AssertionError, match="fractions_of_defined"):
        validate("summary", bad)
    bad = json.loads(res.stdout)
    bad["segments"][0]["state"] = "sideways"
    with pytest.raises(AssertionError, match="segments"):
        validate("summary", bad)
    bad = json.loads(res.stdout)
    bad["segments"][0]["colour"] = "red"
    with pytest.raises(AssertionError):
        validate("summary", bad)
    summ["future_key"] = {"new": "key"}  # a key a newer yawq adds at the top: allowed
    validate("summary", summ)


def test_docs_page_is_the_schemas_rendered_and_linked() -> None:
    page = (ROOT / "docs" / "summary.md").read_text("utf-8")
    assert page == docs_markdown(), "docs/summary.md is stale: python scripts/summary_docs.py"
    for name in NAMES:
        for path, _, _, _ in key_rows(schema(name)):
            assert f"| `{path}` |" in page
    for key in ("longest_over", "longest_over.phase", "peak_q_deviation", "peak_ay", "direction"):
        assert f"`events[].{key}`" in page
    readme = (ROOT / "README.md").read_text("utf-8")
    assert "docs/summary.md" in readme


def test_the_schemas_ship_with_the_package() -> None:
    """The schema files sit in the package and are package data of a wheel or sdist
    (MANIFEST.in with setuptools' include_package_data)."""
    import yawq.schemas

    folder = Path(yawq.schemas.__file__).parent
    assert sorted(p.name for p in folder.glob("*.schema.json")) == sorted(
        f"{n}.schema.json" for n in NAMES
    )
    manifest = (ROOT / "MANIFEST.in").read_text("utf-8")
    assert "yawq/schemas/*.schema.json" in manifest
