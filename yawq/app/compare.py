"""``yawq compare``: each side's inputs read (``.summary.json`` files and ``yawq
analyse --json`` lines as they are, logs analysed with the options of ``yawq
analyse``), then compared (:func:`compare_inputs`); the comparison itself and its
JSON and Markdown are :mod:`yawq.compare` and :mod:`yawq.compare_report`.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..compare import CompareLimits, Comparison, compare
from ..errors import InputError, YawqError
from ..measures import STATES
from ..report import summary_from_json
from ..summary import Summary
from ..summary_check import check_summary
from .inputs import Warn, expand_inputs
from .parallel import Runner
from .settings import Prepared, RunConfig, prepare

#: a file of summaries: one summary JSON, or JSON Lines (``yawq analyse --json``)
SUMMARY_SUFFIXES = (".json", ".jsonl")


def is_summary_file(path: str) -> bool:
    """A summary file (by its name), not a log."""
    return path.lower().endswith(SUMMARY_SUFFIXES)


def load_summaries(path: str) -> list[Summary]:
    """The summaries in a ``.summary.json`` file (or JSON Lines of them)."""
    try:
        text = Path(path).read_text("utf-8")
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the summary ({exc})", path) from None
    try:
        objs = [json.loads(text)]
    except json.JSONDecodeError as first:
        lines = [ln for ln in text.splitlines() if ln.strip()]
        try:
            objs = [json.loads(ln) for ln in lines] if len(lines) > 1 else []
        except json.JSONDecodeError:
            objs = []
        if not objs:
            raise InputError(
                f"not a yawq summary: invalid JSON ({first.msg} at line {first.lineno})", path
            ) from None
    return [_summary(o, path, i, len(objs)) for i, o in enumerate(objs)]


def _summary(obj: Any, path: str, i: int, n: int) -> Summary:
    where = f" (line {i + 1})" if n > 1 else ""
    if not isinstance(obj, dict):
        raise InputError(f"not a yawq summary{where}: a JSON {type(obj).__name__}", path)
    if "error" in obj and "totals_s" not in obj:
        raise InputError(
            f"the summary{where} records a log that could not be read: {obj['error']}", path
        )
    totals = obj.get("totals_s")
    ok = isinstance(totals, dict) and all(
        isinstance(totals.get(s), int | float) and not isinstance(totals.get(s), bool)
        for s in STATES
    )
    if not ok or not isinstance(obj.get("duration_s"), int | float):
        raise InputError(
            f"not a yawq summary{where}: needs duration_s and totals_s with "
            f"{', '.join(STATES)} (the .summary.json yawq analyse writes)",
            path,
        )
    check_summary(obj, path, where)  # NaN, negative or impossible times, wrong types
    # a summary's own gate (criteria, checks) plays no part in a comparison
    own = {k: v for k, v in obj.items() if k not in ("criteria", "checks", "passed")}
    try:
        return summary_from_json(own)
    except (TypeError, ValueError, AttributeError, KeyError) as exc:  # a nested oddity
        raise InputError(
            f"not a yawq summary{where}: {type(exc).__name__}: {str(exc).splitlines()[0]}", path
        ) from None


Analyser = Callable[[list[str]], list[tuple[str, Summary | None, str | None]]]


def load_side(args: Sequence[str], analyse_logs: Analyser) -> tuple[list[Summary], list[str]]:
    """The summaries of one side, in input order, and the errors (one line each):
    summary files are read, every other input is a log for ``analyse_logs``
    (paths → (path, summary or None, error or None) in order)."""
    logs = [a for a in args if not is_summary_file(a)]
    analysed = iter(analyse_logs(logs) if logs else [])
    summaries: list[Summary] = []
    errors: list[str] = []
    for arg in args:
        if is_summary_file(arg):
            try:
                summaries += load_summaries(arg)
            except YawqError as exc:
                errors.append(str(exc))
            continue
        _, summ, err = next(analysed)
        if err is not None:
            errors.append(err)
        elif summ is not None:
            summaries.append(summ)
    return summaries, errors


def compare_inputs(
    a_args: Sequence[str],
    b_args: Sequence[str],
    config: RunConfig,
    limits: CompareLimits,
    runner: Runner,
    vs_vehicle: str | None = None,
    vs_map: str | None = None,
    warn: Warn | None = None,
) -> tuple[Comparison | None, list[str]]:
    """Everything ``yawq compare`` does before printing, for A's inputs ``a_args`` and
    B's ``b_args``: expand folders and globs, read the summary files, analyse the logs
    (``config``: the options of ``yawq analyse``; B's vehicle and map may differ;
    ``runner``: the processes that analyse them), and compare. Returns the
    comparison, or None and the errors (one line each): a comparison is never made
    on part of a side."""
    config = replace(config, write=False)
    b_config = replace(
        config,
        vehicle_file=vs_vehicle or config.vehicle_file,
        map_file=vs_map or config.map_file,
    )
    preps = {"A": prepare(config), "B": prepare(b_config)}  # fail fast, before any log
    sides: dict[str, list[Summary]] = {}
    errors: list[str] = []
    for label, args in (("A", a_args), ("B", b_args)):
        paths = expand_inputs(list(args), warn)
        prep = preps[label]

        def analysed(
            logs: list[str], prep: Prepared = prep
        ) -> list[tuple[str, Summary | None, str | None]]:
            return [(r.path, r.summary, r.error) for r in runner.reports(logs, prep)]

        sides[label], errs = load_side(paths, analysed)
        errors += errs
        if not errs and not sides[label]:
            errors.append(f"{label}: no logs to compare")
    if errors:
        return None, errors
    return compare(sides["A"], sides["B"], limits), []
