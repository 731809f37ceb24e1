"""JSON Schemas (draft 2020-12) of the JSON yawq writes, shipped with the package:

- ``summary.schema.json`` — ``<stem>.summary.json`` and ``yawq analyse --json``;
- ``compare.schema.json`` — ``yawq compare --json``.

Each property has a ``description`` and, for numbers, an ``x-unit`` annotation
(``-``: dimensionless). Both are open at the top level (a newer yawq may add keys;
a reader ignores what it does not know). ``docs/summary.md`` is rendered from them
by :func:`docs_markdown` (``python scripts/summary_docs.py``), so the page lists
every key the schemas do.
"""

from __future__ import annotations

import json
from importlib.resources import files
from typing import Any

#: the schemas shipped, by name
NAMES = ("summary", "compare")


def schema(name: str) -> dict[str, Any]:
    """The JSON Schema ``name`` (one of :data:`NAMES`) as a dict."""
    if name not in NAMES:
        raise ValueError(f"no schema {name!r}; have: {', '.join(NAMES)}")
    text = files(__name__).joinpath(f"{name}.schema.json").read_text("utf-8")
    doc: dict[str, Any] = json.loads(text)
    return doc


def _resolve(node: dict[str, Any], root: dict[str, Any]) -> dict[str, Any]:
    """``node`` with a ``$ref`` (``#/$defs/name``) or an ``anyOf`` of one schema and
    ``null`` replaced by the schema it names (its own description kept)."""
    if "$ref" in node:
        target = root["$defs"][node["$ref"].rsplit("/", 1)[-1]]
        return {**target, **{k: v for k, v in node.items() if k != "$ref"}}
    alts = node.get("anyOf")
    if isinstance(alts, list):
        typed = [a for a in alts if a.get("type") != "null"]
        if len(typed) == 1 and len(alts) == 2:
            inner = _resolve(typed[0], root)
            types = inner.get("type", "object")
            types = types if isinstance(types, list) else [types]
            return {**inner, "type": [*types, "null"], "description": node.get("description", "")}
    return node


def _type_text(node: dict[str, Any]) -> str:
    if "anyOf" in node and "type" not in node:
        return " or ".join(_type_text(a) for a in node["anyOf"])
    if "$ref" in node:
        return "object"
    typ = node.get("type", "any")
    types = typ if isinstance(typ, list) else [typ]
    words = []
    for t in types:
        if t == "array" and isinstance(node.get("items"), dict):
            words.append(f"array of {_type_text(node['items'])}")
        else:
            words.append(str(t))
    return " or ".join(words)


def key_rows(doc: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """(key path, JSON type, unit, meaning) of every property of ``doc``, depth first
    in schema order; array elements as ``key[]``, map-like objects (keys are names,
    e.g. channels) as ``key.<name>``."""
    rows: list[tuple[str, str, str, str]] = []

    def walk(node: dict[str, Any], path: str, always: bool = True) -> None:
        node = _resolve(node, doc)
        if path:
            unit = node.get("x-unit", "")
            meaning = node.get("description", "")
            if not always:
                meaning += " *(not always present)*"
            rows.append((path, _type_text(node), unit, meaning))
        items = node.get("items")
        if isinstance(items, dict):
            items = _resolve(items, doc)
            if isinstance(items.get("properties"), dict) and items["properties"]:
                walk_props(items, f"{path}[]")
        for alt in node.get("anyOf") or []:  # an object among other alternatives
            alt = _resolve(alt, doc)
            if alt.get("properties"):
                walk_props(alt, path)
        walk_props(node, path)

    def walk_props(node: dict[str, Any], path: str) -> None:
        required = set(node.get("required") or ())
        for key, sub in (node.get("properties") or {}).items():
            walk(sub, f"{path}.{key}" if path else key, key in required)
        extra = node.get("additionalProperties")
        if isinstance(extra, dict) and not node.get("properties"):
            unit = node.get("x-unit", "")
            rows.append((f"{path}.<name>", _type_text(extra), unit, "one entry per name"))

    walk(doc, "")
    return rows


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def docs_markdown() -> str:
    """The text of ``docs/summary.md``: every key of both schemas, its type, unit and
    meaning."""
    out = [
        "# The summary JSON and `yawq compare --json`, key by key",
        "",
        "<!-- rendered from yawq/schemas/*.schema.json by scripts/summary_docs.py;"
        " edit the schemas, then re-run it -->",
        "",
        "`yawq analyse` writes `<stem>.summary.json` per log (and prints the same object"
        " with `--json`, one line per log); `yawq compare --json` prints one object per"
        " comparison. Their JSON Schemas ship with the package"
        " (`yawq/schemas/summary.schema.json`, `yawq/schemas/compare.schema.json`;"
        ' `yawq.schemas.schema("summary")` loads one) and every sample\'s summary is'
        " tested against them. Times are in s from the log's first sample, shares are"
        " fractions 0..1 (`-`), `null` means not defined (nothing to measure). A key"
        " *not always present* says when it is (if given, with criteria, by reader)."
        " Newer versions may add keys at the top level: ignore those you do not know;"
        " `schema` changes when a key changes meaning or goes.",
        "",
        "A log that could not be read gives, in `--json` output, only"
        ' `{"file": ..., "error": ...}` (the one-line error) instead of a summary.',
        "",
    ]
    titles = {"summary": "Summary (`<stem>.summary.json`)", "compare": "`yawq compare --json`"}
    for name in NAMES:
        doc = schema(name)
        out += [f"## {titles[name]}", "", _cell(doc.get("description", "")), ""]
        out += ["| key | type | unit | meaning |", "|---|---|---|---|"]
        for path, typ, unit, meaning in key_rows(doc):
            out.append(f"| `{path}` | {_cell(typ)} | {_cell(unit)} | {_cell(meaning)} |")
        out.append("")
    return "\n".join(out)
