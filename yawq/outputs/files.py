"""One log's outputs: ``<stem>.yawq.parquet``, ``<stem>.summary.json``,
``<stem>.summary.md`` (and extras such as the figure and the HTML page), all or none."""

from __future__ import annotations

import functools
import hashlib
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from ..pipeline import Result
from ..progress import Progress, quiet
from ..report import markdown, summary_json
from ..summary import Summary
from .annotated import annotated_table, write_parquet
from .atomic import Writer, atomic_outputs, write_any


def output_stem(source: str) -> str:
    """``run.csv`` → ``run``, ``logs/run_ros2/`` → ``run_ros2``, ``-`` → ``stdin``."""
    if source == "-":
        return "stdin"
    p = Path(source.rstrip("/\\"))
    return p.stem if p.suffix else p.name


def write_json(data: bytes, path: Path) -> None:
    """The summary JSON file (``data``: :func:`summary_json_text`, UTF-8)."""
    path.write_bytes(data)


#: top-level lists written one element per line (their elements by the C encoder)
LINE_LISTS = ("segments", "events")


def _marker(key: str) -> str:
    """A placeholder value no summary holds, replaced by the list's text afterwards."""
    return f"\x00yawq-{key}\x00"


def _item_json(obj: Any) -> str:
    """One list element as compact JSON, NaN and ±inf as null; by the C encoder,
    with the slow NaN → null pass only for the rare element that needs it."""
    text = json.dumps(obj, ensure_ascii=False)
    if "NaN" in text or "Infinity" in text:
        text = json.dumps(_nan_to_none(obj), ensure_ascii=False, allow_nan=False)
    return text


def _split(obj: dict[str, Any]) -> tuple[dict[str, Any], dict[str, list[Any]]]:
    """``obj`` with its :data:`LINE_LISTS` replaced by markers, and those lists."""
    lists = {k: obj[k] for k in LINE_LISTS if isinstance(obj.get(k), list)}
    return {**obj, **{k: _marker(k) for k in lists}}, lists


#: a lone surrogate: an undecodable byte of a file name as Python holds it (surrogateescape)
_SURROGATE = re.compile("[\ud800-\udfff]")


def json_safe(text: str) -> str:
    """JSON text (``ensure_ascii=False``) with every lone surrogate written as its
    JSON escape (``caf\xe9.csv`` in Latin-1 → ``"caf\\udce9.csv"``), so that the text
    encodes to UTF-8 and ``json.loads`` gives the very name back (``os.fsencode``
    of it the file's bytes). Only string content can hold such a character, so
    the escape is always inside a string."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return _SURROGATE.sub(lambda m: f"\\u{ord(m.group()):04x}", text)
    return text


def summary_json_text(obj: dict[str, Any]) -> str:
    """Indented JSON with one segment and one event per line: readable, and fast
    for logs with many of them (the C encoder does each line; pretty-printing
    thousands through Python's encoder costs seconds)."""
    head, lists = _split(obj)
    text = json.dumps(_nan_to_none(head), indent=2, ensure_ascii=False)
    for key, items in lists.items():
        body = ",\n".join("    " + _item_json(item) for item in items)
        value = "[\n" + body + "\n  ]" if items else "[]"
        text = text.replace(json.dumps(_marker(key)), value, 1)
    return json_safe(text) + "\n"


def _nan_to_none(obj: Any) -> Any:
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _nan_to_none(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_nan_to_none(v) for v in obj]
    return obj


def json_text(obj: dict[str, Any]) -> str:
    """Compact one-line JSON of a summary (NaN as null)."""
    head, lists = _split(obj)
    text = json.dumps(_nan_to_none(head), ensure_ascii=False)
    for key, items in lists.items():
        value = "[" + ", ".join(_item_json(item) for item in items) + "]"
        text = text.replace(json.dumps(_marker(key)), value, 1)
    return json_safe(text)


def write_results(
    result: Result,
    summ: Summary | dict[str, Any],
    out_dir: Path,
    inputs: list[str],
    stem: str | None = None,
    extra: dict[str, bytes | str | Writer] | None = None,
    parquet: bool = True,
    progress: Progress | None = None,
) -> dict[str, Path]:
    """``<stem>.yawq.parquet``, ``<stem>.summary.json``, ``<stem>.summary.md`` and any
    ``extra`` outputs (suffix → content, e.g. ``{".png": b"..."}``, or a writer
    called with the temporary path) in ``out_dir``, all or none; ``parquet=False``:
    no annotated Parquet. ``progress`` is called with ``writing <file name>`` as each
    file is written.

    The summary JSON is renamed into place last, and the annotated Parquet
    records its SHA-256 (``yawq.summary_sha256``): if a run is killed between
    the renames, the files it did replace no longer match the summary beside
    them, and :func:`yawq.outputs.annotated.summary_matches` says so.
    """
    stem = stem or output_stem(result.signals.source)
    paths = {
        "parquet": out_dir / f"{stem}.yawq.parquet",
        "json": out_dir / f"{stem}.summary.json",
        "markdown": out_dir / f"{stem}.summary.md",
    }
    if not parquet:
        del paths["parquet"]
    obj = summary_json(summ) if isinstance(summ, Summary) else summ
    data = summary_json_text(obj).encode("utf-8")
    table = annotated_table(result, hashlib.sha256(data).hexdigest()) if parquet else None
    text = markdown(summ)
    say = progress or quiet
    with atomic_outputs(inputs) as stage:

        def add(target: Path, writer: Writer) -> None:
            say(f"writing {target.name}")
            stage(target, writer)

        if table is not None:
            add(paths["parquet"], lambda p: write_parquet(table, p))
        add(paths["markdown"], lambda p: p.write_text(text, "utf-8"))
        for suffix, content in (extra or {}).items():
            target = out_dir / f"{stem}{suffix}"
            paths[suffix.lstrip(".")] = target
            add(target, functools.partial(_write_to, content=content))
        add(paths["json"], lambda p: write_json(data, p))  # staged last: renamed last
    return paths


def _write_to(path: Path, content: bytes | str | Writer) -> None:
    if callable(content):
        content(path)
    else:
        write_any(path, content)
