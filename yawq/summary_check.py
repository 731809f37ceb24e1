"""Checking a summary read back from JSON (``yawq compare`` of ``.summary.json``
files and ``yawq analyse --json`` lines) before anything is computed from it.

:func:`yawq.report.summary_from_json` is lenient by design: a missing or
non-finite number becomes None or 0, so a partial, hand-made summary can still
be judged. A gate must not be: ``NaN`` read as 0 s of over-steer passes any
limit. :func:`check_summary` refuses what no analysis writes — a key of the
wrong JSON type, a non-finite number (yawq writes ``null`` for those), a
negative time or count, a time longer than the log, a share outside [0, 1] —
with an :class:`~yawq.errors.InputError` naming the file and the key.
Keys it does not know (a newer schema's) are left alone.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any

from .errors import InputError
from .measures import STATES

#: parts may exceed their whole by this much (relative) and still be rounding
RTOL = 1e-6
#: ... or by this much absolute [s]
ATOL = 1e-9

_Kind = Callable[[Any], bool]


def _number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _integer(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _of(*types: type) -> _Kind:
    return lambda x: isinstance(x, types) and not isinstance(x, bool)


def _nullable(kind: _Kind) -> _Kind:
    return lambda x: x is None or kind(x)


#: the JSON type of each top-level key yawq writes: (test, what it should be)
TOP: dict[str, tuple[_Kind, str]] = {
    "schema": (_integer, "an integer"),
    "yawq_version": (_of(str), "a string"),
    "file": (_of(str), "a string"),
    "vehicle": (_of(dict), "an object"),
    "epsilon": (_number, "a number"),
    "options": (_of(dict), "an object"),
    "option_units": (_of(dict), "an object"),
    "forces": (_of(dict), "an object"),
    "gap_threshold_s": (_nullable(_number), "a number or null"),
    "time_origin_s": (_number, "a number"),
    "provenance": (_of(dict), "an object"),
    "thresholds": (_nullable(_of(dict)), "an object or null"),
    "samples": (_integer, "an integer"),
    "duration_s": (_number, "a number"),
    "defined_s": (_nullable(_number), "a number or null"),
    "totals_s": (_of(dict), "an object"),
    "fractions_of_defined": (_nullable(_of(dict)), "an object or null"),
    "longest_s": (_nullable(_of(dict)), "an object or null"),
    "undefined_samples": (_nullable(_of(dict)), "an object or null"),
    "undefined_samples_total": (_integer, "an integer"),
    "bridged_samples": (_integer, "an integer"),
    "q_unreliable_samples": (_integer, "an integer"),
    "classic": (_nullable(_of(dict)), "an object or null"),
    "segments": (_of(list), "a list"),
    "events": (_of(list), "a list"),
    "warnings": (_of(list), "a list"),
    "criteria": (_nullable(_of(dict)), "an object or null"),
    "checks": (_nullable(_of(list)), "a list or null"),
    "passed": (_nullable(_of(bool)), "true, false or null"),
}

LOG = "the log's duration_s"
#: the times of a segment (``segments``, ``longest_s``) and of an event
_SPAN_KEYS = ("start_s", "end_s", "duration_s")


def _shown(x: Any) -> str:
    """A JSON value as the file spells it (``NaN``, ``-100``, ``"x"``)."""
    text = json.dumps(x, ensure_ascii=False)
    return text if len(text) <= 40 else text[:37] + "..."


class _Checker:
    def __init__(self, path: str, where: str) -> None:
        self.path, self.where = path, where

    def fail(self, key: str, problem: str) -> InputError:
        return InputError(f"invalid summary{self.where}: {key} {problem}", self.path)

    def type_of(self, key: str, value: Any, kind: _Kind, what: str) -> None:
        if not kind(value):
            raise self.fail(key, f"must be {what}, got {_shown(value)}")

    def finite(self, key: str, x: Any, *, low: float | None = None, high: float | None = None,
               high_is: str = "", unit: str = " s") -> float:  # fmt: skip
        """A finite number within [low, high] (with rounding slack), else an error;
        ``high_is`` names the bound (e.g. "the log's duration_s")."""
        if not _number(x):
            raise self.fail(key, f"must be a number, got {_shown(x)}")
        v = float(x)
        if not math.isfinite(v):
            raise self.fail(key, f"is {_shown(x)}, not a finite number")
        if low is not None and v < low - ATOL:
            raise self.fail(key, f"is {_shown(x)}: it cannot be below {low:g}{unit}")
        if high is not None and v > high * (1 + RTOL) + ATOL:
            bound = f"{high_is} ({high:g}{unit})" if high_is else f"{high:g}{unit}"
            raise self.fail(key, f"is {_shown(x)}: it cannot exceed {bound}")
        return v

    def count(self, key: str, x: Any) -> None:
        if not _integer(x) or x < 0:
            raise self.fail(key, f"must be a whole number >= 0, got {_shown(x)}")

    def span(self, key: str, d: Any, duration: float) -> None:
        """A segment or event: finite times, end not before start, within the log."""
        if d is None:
            return
        self.type_of(key, d, _of(dict), "an object or null")
        t = {k: self.finite(f"{key}.{k}", d[k]) for k in _SPAN_KEYS if d.get(k) is not None}
        if "duration_s" in t:
            self.finite(f"{key}.duration_s", t["duration_s"], low=0.0, high=duration,
                        high_is=LOG)  # fmt: skip
        if "start_s" in t and "end_s" in t and t["end_s"] < t["start_s"] - ATOL:
            raise self.fail(key, f"ends ({t['end_s']:g} s) before it starts ({t['start_s']:g} s)")


def check_summary(obj: dict[str, Any], path: str, where: str = "") -> None:
    """Raise an :class:`InputError` (``<path>: invalid summary<where>: <key> ...``)
    for the first key of ``obj`` that no analysis writes so; ``where`` says which
    line of a JSON Lines file it is (e.g. ``" (line 2)"``)."""
    c = _Checker(path, where)
    for key, (kind, what) in TOP.items():
        if key in obj:
            c.type_of(key, obj[key], kind, what)
    duration = c.finite("duration_s", obj.get("duration_s"), low=0.0)
    totals = obj["totals_s"]
    tot = {
        s: c.finite(f"totals_s.{s}", totals.get(s), low=0.0, high=duration, high_is=LOG)
        for s in STATES
    }
    if sum(tot.values()) > duration * (1 + RTOL) + ATOL:
        raise c.fail(
            "totals_s", f"add up to {sum(tot.values()):g} s, more than {LOG} ({duration:g} s)"
        )
    called = tot["under"] + tot["neutral"] + tot["over"]
    if obj.get("defined_s") is not None:
        defined = c.finite("defined_s", obj["defined_s"], low=0.0, high=duration, high_is=LOG)
        if called > defined * (1 + RTOL) + ATOL:
            raise c.fail(
                "totals_s",
                f"under + neutral + over ({called:g} s) exceed defined_s ({defined:g} s)",
            )
    for s, x in (obj.get("fractions_of_defined") or {}).items():
        if x is not None:
            c.finite(f"fractions_of_defined.{s}", x, low=0.0, high=1.0, unit="")
    for s, seg in (obj.get("longest_s") or {}).items():
        c.span(f"longest_s.{s}", seg, duration)
    for k in ("epsilon", "time_origin_s", "gap_threshold_s"):
        if obj.get(k) is not None:
            c.finite(k, obj[k])
    for k in ("samples", "undefined_samples_total", "bridged_samples", "q_unreliable_samples"):
        if k in obj:
            c.count(k, obj[k])
    for reason, n in (obj.get("undefined_samples") or {}).items():
        c.count(f"undefined_samples.{reason}", n)
    for i, seg in enumerate(obj.get("segments") or []):
        c.type_of(f"segments[{i}]", seg, _of(dict), "an object")
        c.span(f"segments[{i}]", seg, duration)
    for i, ev in enumerate(obj.get("events") or []):
        key = f"events[{i}]"
        c.type_of(key, ev, _of(dict), "an object")
        c.span(key, ev, duration)
        ev_totals = ev.get("totals_s")
        if ev_totals is not None:
            c.type_of(f"{key}.totals_s", ev_totals, _of(dict), "an object")
            for s, x in ev_totals.items():
                c.finite(f"{key}.totals_s.{s}", x, low=0.0, high=duration, high_is=LOG)
        if ev.get("longest_over") is not None:
            c.span(f"{key}.longest_over", ev["longest_over"], duration)
    for i, w in enumerate(obj.get("warnings") or []):
        c.type_of(f"warnings[{i}]", w, _of(str), "a string")
