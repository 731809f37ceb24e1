"""One log's outputs: ``<stem>.yawq.parquet``, ``<stem>.summary.json``,
``<stem>.summary.md`` (and extras such as the figure and the HTML page), all or none."""

from __future__ import annotations

import functools
import hashlib
import json
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from ..criteria import Check, Gate
from ..io.protocol import LoadedLog
from ..pipeline import Result
from ..progress import Progress, quiet
from ..report import markdown, summary_json
from ..summary import Summary
from .annotated import annotated_table, write_parquet
from .atomic import Writer, atomic_outputs, write_any
from .catalog import ANNOTATED, REPORTS, OutputChoice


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


@dataclass(frozen=True)
class Product:
    """What one log's outputs are made of, settled before any is rendered: the
    analysis, its summary (with the outputs' own warnings, :func:`output_warnings`),
    the criteria judged on it, the log as read and its path (None for a library
    caller's own Signals). Frozen: no output changes what another one shows."""

    result: Result
    summary: Summary
    gate: Gate | None = None
    log: LoadedLog | None = None
    path: str | None = None

    @functools.cached_property
    def summary_obj(self) -> dict[str, Any]:
        """The summary JSON object."""
        return summary_json(self.summary, self.gate)

    @functools.cached_property
    def summary_bytes(self) -> bytes:
        """The summary JSON file's bytes."""
        return summary_json_text(self.summary_obj).encode("utf-8")

    @property
    def summary_sha256(self) -> str:
        """Recorded in the annotated files, linking them to the summary beside them."""
        return hashlib.sha256(self.summary_bytes).hexdigest()

    @functools.cached_property
    def annotated(self) -> pa.Table:
        """The annotated table (one for the Parquet and the MCAP written beside it)."""
        return annotated_table(self.result, self.summary_sha256)

    @property
    def checks(self) -> list[Check]:
        """The outcomes of the criteria (none without criteria)."""
        return [] if self.gate is None else self.gate.checks


Content = bytes | str | Writer
#: where each chosen output goes (key → path), for outputs that name their siblings
Paths = dict[str, Path]


def _copies_input(log: LoadedLog | None, c: OutputChoice) -> bool:
    return c.mcap_copy_input and log is not None and log.format == "mcap"


def _mcap_warnings(log: LoadedLog | None, c: OutputChoice) -> list[str]:
    if not c.mcap_copy_input or _copies_input(log, c):
        return []
    fmt = "a library caller's signals" if log is None else log.format
    return [
        f"--mcap-copy-input: the log is not an MCAP file ({fmt}); "
        "its annotated MCAP holds the verdict only"
    ]


def _parquet(p: Product, c: OutputChoice, paths: Paths) -> Content:
    table = p.annotated
    return lambda path: write_parquet(table, path)


def _mcap(p: Product, c: OutputChoice, paths: Paths) -> Content:
    from .mcap_out import result_mcap_writer

    source = p.path if _copies_input(p.log, c) else None
    return result_mcap_writer(p.result, p.summary_obj, source, p.annotated)


def _png(p: Product, c: OutputChoice, paths: Paths) -> Content:
    from .figures import figure, png_bytes

    r = p.result
    return png_bytes(figure(r, title=p.summary.file, epsilon=r.options.epsilon))


def _html(p: Product, c: OutputChoice, paths: Paths) -> Content:
    """The page (its own overview, a zoom per event); its ``yawq plot`` commands name
    the annotated Parquet written beside it."""
    from .html import report_page

    annotated = paths["parquet"].name if "parquet" in paths else None
    return report_page(p.result, p.summary, p.checks, annotated=annotated)


def _markdown(p: Product, c: OutputChoice, paths: Paths) -> Content:
    return markdown(p.summary, p.gate)


def _json(p: Product, c: OutputChoice, paths: Paths) -> Content:
    data = p.summary_bytes
    return lambda path: write_json(data, path)


def _none(log: LoadedLog | None, c: OutputChoice) -> list[str]:
    return []


@dataclass(frozen=True)
class Output:
    """One output file of a log: its key (in the paths :func:`write_outputs` returns),
    suffix, whether the choice asks for it, its content, and the warnings it adds to
    the summary (decided before the log is judged and anything is rendered)."""

    key: str
    suffix: str
    wanted: Callable[[OutputChoice], bool]
    render: Callable[[Product, OutputChoice, Paths], Content]
    warnings: Callable[[LoadedLog | None, OutputChoice], list[str]] = _none


#: every output, in the order they are staged; the summary JSON last, so it is
#: renamed into place last (see :func:`write_outputs`)
OUTPUTS: tuple[Output, ...] = (
    Output("parquet", ANNOTATED["parquet"], lambda c: "parquet" in c.formats_out, _parquet),
    Output("markdown", ".summary.md", lambda c: True, _markdown),
    Output(
        "yawq.mcap", ANNOTATED["mcap"], lambda c: "mcap" in c.formats_out, _mcap, _mcap_warnings
    ),
    Output("png", ".png", lambda c: c.plot, _png),
    Output("report.html", REPORTS["html"], lambda c: c.report == "html", _html),
    Output("json", ".summary.json", lambda c: True, _json),
)


def output_warnings(log: LoadedLog | None, choice: OutputChoice) -> list[str]:
    """What the chosen outputs will say about this log (added to its summary before
    it is judged and the :class:`Product` is made)."""
    return [w for o in OUTPUTS if o.wanted(choice) for w in o.warnings(log, choice)]


#: the outputs whose rendering is drawing (the ``figure`` stage of the progress)
FIGURES = ("png", "report.html")


def write_outputs(
    product: Product,
    choice: OutputChoice,
    out_dir: Path,
    inputs: list[str],
    stem: str,
    progress: Progress | None = None,
) -> dict[str, Path]:
    """Every output ``choice`` asks for in ``out_dir``, all or none (:mod:`.atomic`);
    ``progress`` hears ``figure`` before anything is drawn and ``writing <file name>``
    as each file is written.

    The summary JSON is renamed into place last, and the annotated files record its
    SHA-256 (``yawq.summary_sha256``): if a run is killed between the renames, the
    files it did replace no longer match the summary beside them, and
    :func:`yawq.outputs.annotated.summary_matches` says so."""
    say = progress or quiet
    chosen = [(o, out_dir / f"{stem}{o.suffix}") for o in OUTPUTS if o.wanted(choice)]
    paths = {o.key: path for o, path in chosen}
    if any(o.key in FIGURES for o, _ in chosen):
        say("figure")
    contents = [o.render(product, choice, paths) for o, _ in chosen]  # errors before any file
    with atomic_outputs(inputs) as add:
        for (_, path), content in zip(chosen, contents, strict=True):
            say(f"writing {path.name}")
            add(path, functools.partial(_write_to, content=content))
    return paths


def write_results(
    result: Result,
    summ: Summary,
    out_dir: Path,
    inputs: list[str],
    stem: str | None = None,
    gate: Gate | None = None,
    choice: OutputChoice = OutputChoice(),
) -> dict[str, Path]:
    """:func:`write_outputs` of one analysis (the library's way in): by default
    ``<stem>.yawq.parquet``, ``<stem>.summary.json`` and ``<stem>.summary.md``."""
    stem = stem or output_stem(result.signals.source)
    return write_outputs(Product(result, summ, gate), choice, out_dir, inputs, stem)


def _write_to(path: Path, content: Content) -> None:
    if callable(content):
        content(path)
    else:
        write_any(path, content)
