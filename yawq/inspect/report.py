"""The inspect report of a log as read, before any map is tried: a message log's topics
(types, counts, rates, spans, numeric fields) or a table's columns (types, units, rate
and span from the time column, or the one column that increases strictly), with the
suggested map; constant columns are noted and not proposed, a filtered column that lags
its raw sibling gives way to it."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError, YawqError
from ..filters import smooth
from ..io.logger_csv import column_unit, logger_metadata
from ..io.mapping import ChannelSpec
from ..io.raw import LogInventory
from ..io.readers import TableInventory
from ..io.tabular import column_f64
from ..io.timebase import table_time
from ..naming import PREFER_FILTERED, channel_of, split_name
from .suggest import STANDARD_TYPES, _best, _Pick, _topic_picks, _with_name_unit, range_unit


def inspect_messages(inv: LogInventory) -> dict[str, Any]:
    """The inspect report of a message log."""
    topics = []
    pairs: list[_Pick] = []
    for t in inv.topics:
        span = None if t.start_ns is None or t.end_ns is None else (t.end_ns - t.start_ns) * 1e-9
        rate = (t.count - 1) / span if span and t.count > 1 else None
        picks = _topic_picks(t)
        pairs += picks
        found = {p.spec["field"]: p.channel for p in picks}
        custom = not STANDARD_TYPES.match(t.msgtype)
        topics.append({
            "topic": t.topic, "type": t.msgtype, "encoding": t.encoding, "count": t.count,
            "rate_hz": rate, "start_s": None if t.start_ns is None else t.start_ns * 1e-9,
            "span_s": span, "numeric_fields": t.numeric_fields, "suggested": found,
            "custom_type": custom, "yawq_output": t.yawq_output,
        })  # fmt: skip
    return {
        "file": inv.path,
        "format": inv.format,
        "topics": topics,
        "suggested_map": {"channels": _best(pairs)},
        "metadata": sorted(inv.metadata),
        "warnings": list(inv.warnings),
    }


def _increasing(table: Any, name: str, path: str) -> bool:
    try:
        x = column_f64(table, name, path, name)
    except YawqError:
        return False
    return bool(x.size > 1 and np.isfinite(x).all() and np.all(np.diff(x) > 0))


def _lag_s(table: Any, path: str, raw: str, filtered: str, tcol: str | None) -> float | None:
    """The delay [s] of a filtered column against its raw sibling (cross-correlation over
    ±0.5 s of a block of up to 20 000 samples, both low-passed at 2 Hz); None if they are
    not alike (r < 0.9)."""
    try:
        x, y = (column_f64(table, c, path, c) for c in (raw, filtered))
        t = column_f64(table, tcol, path, tcol) if tcol else None
    except YawqError:
        return None
    n = x.size
    start = max(0, n // 2 - 10_000)
    x, y = x[start : start + 20_000], y[start : start + 20_000]
    dt = float(np.median(np.diff(t[start : start + 20_000]))) if t is not None and n > 2 else 0.0
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 50 or not dt > 0:
        return None
    xs, ys = smooth(x, dt, min(2.0, 0.2 / dt)), smooth(y, dt, min(2.0, 0.2 / dt))
    if xs is None or ys is None:  # compare what lies below 2 Hz: a raw ṙ is noise above
        return None
    x, y = xs[ok] - xs[ok].mean(), ys[ok] - ys[ok].mean()
    sx, sy = float(np.std(x)), float(np.std(y))
    if not (sx > 0 and sy > 0):
        return None
    k = min(int(0.5 / dt), x.size // 4)
    lags = np.arange(-k, k + 1)
    corr = np.array([np.mean(x[max(0, -j) : x.size - max(0, j)] * y[max(0, j) : y.size - max(0, -j)])
                     for j in lags]) / (sx * sy)  # fmt: skip
    best = int(np.argmax(corr))
    if corr[best] < 0.9:
        return None
    return float(lags[best]) * dt


def inspect_table(inv: TableInventory) -> dict[str, Any]:
    """The inspect report of a tabular log (CSV, Parquet)."""
    path, fmt, table = inv.path, inv.format, inv.table
    cols = []
    pairs: list[_Pick] = []
    for name in table.column_names:
        hit = channel_of(name)
        ch = None if hit is None else hit[1]
        col: dict[str, Any] = {
            "column": name,
            "type": str(table.column(name).type),
            "suggested": ch,
        }
        cols.append(col)
        if hit is not None:
            pairs.append(_Pick(hit[0], hit[1], _with_name_unit(hit[1], name, {"field": name})))
    info: dict[str, Any] = {"file": path, "format": fmt, "rows": table.num_rows, "columns": cols}
    info["warnings"], info["notes"] = [], []
    logger = logger_metadata(table)  # a data logger's export: its metadata block and units
    if logger is not None:
        info["logger"] = logger
    for c in cols:
        unit = column_unit(table, c["column"])
        if unit is not None:
            c["unit"] = unit
    flat = _constant_columns(table, path, cols)
    for c in cols:  # a constant column is no channel: noted, and not proposed for one
        what = flat.get(c["column"])
        if what is None:
            continue
        ch = c["suggested"]
        dead = what in _DEAD
        c["note"] = f"{what}: not proposed" if dead and ch not in (None, "time") else what
        if dead and ch not in (None, "time"):
            info["notes"].append(
                f"{ch}: '{c['column']}' is {what} throughout: not proposed (map a column "
                "that varies)"
            )
    empty = {k for k, what in flat.items() if what in _DEAD}
    pairs = [p for p in pairs if p.spec["field"] not in empty or p.channel == "time"]
    suggested = _best(pairs)
    for ch in PREFER_FILTERED:  # a filtered copy only if it does not lag its raw sibling
        chosen = suggested.get(ch, {}).get("field")
        raw = [p for p in pairs if p.channel == ch and not split_name(p.spec["field"]).filtered]
        if chosen is None or not split_name(chosen).filtered or not raw:
            continue
        lag = _lag_s(
            table, path, raw[0].spec["field"], chosen, suggested.get("time", {}).get("field")
        )
        if lag is None or lag != 0.0:
            suggested[ch] = raw[0].spec
            why = "it is not a copy" if lag is None else f"it lags by {lag:.3g} s"
            info["warnings"].append(
                f"{ch}: '{chosen}' looks like a filtered '{raw[0].spec['field']}' but {why}: "
                f"the raw column is suggested"
            )
    if "time" not in suggested and table.num_rows > 1:  # the one column that increases
        rising = [c["column"] for c in cols if _increasing(table, c["column"], path)]
        if rising:
            suggested = {"time": {"field": rising[0]}, **suggested}
            info["time_guessed"] = rising[0]
            info["warnings"].append(
                f"time: no column is named like a time stamp; '{rising[0]}' increases "
                "strictly and is taken as the time (check it, and its unit)"
            )
        else:
            info["warnings"].append(
                "time: no column is named like a time stamp and none increases strictly: "
                "name the time column in [channels.time]"
            )
    tcol = suggested.get("time", {}).get("field")
    if tcol and table.num_rows > 1:
        try:  # the same time base as the analysis: units from the type, name or steps
            tb = table_time(table, ChannelSpec("time", tcol), path, column_f64)
            dt = np.diff(tb.t)
            info["span_s"] = float(tb.t[-1] - tb.t[0])
            info["rate_hz"] = float(1.0 / np.median(dt)) if np.median(dt) > 0 else None
            info["time_not_increasing"] = int(np.count_nonzero(dt <= 0))
            info["time_unit"] = tb.unit
            info["warnings"] += tb.warnings
        except InputError as exc:
            info["span_s"] = None
            info["warnings"].append(exc.problem)
    for c in cols:  # units the values give away, also for the columns the map does not use
        ch = c["suggested"]
        if ch in (None, "time") or (ch in suggested and suggested[ch].get("field") == c["column"]):
            continue
        if c["column"] in flat:
            continue
        try:
            hint = range_unit(ch, column_f64(table, c["column"], path, c["column"]))
        except YawqError:
            hint = None
        used = suggested.get(ch, {}).get("field")
        c["note"] = f"not used: the map takes '{used}'" + (f"; in {hint[0]}?" if hint else "")
    info["suggested_map"] = {"channels": suggested}
    return info


def _constant_columns(table: Any, path: str, cols: list[dict[str, Any]]) -> dict[str, str]:
    """The numeric columns whose finite values are all one (column → what it looks like:
    ``all zero``, ``constant 5``, ``no finite value``)."""
    out: dict[str, str] = {}
    if table.num_rows < 2:
        return out
    for c in cols:
        if c["suggested"] == "time":
            continue
        try:
            x = column_f64(table, c["column"], path, c["column"])
        except (YawqError, ValueError):  # not numbers (pyarrow: integers beyond 2**53)
            continue
        x = x[np.isfinite(x)]
        if x.size == 0:
            out[c["column"]] = "no finite value"
        elif float(np.ptp(x)) == 0.0:
            out[c["column"]] = "all zero" if x[0] == 0 else f"constant {x[0]:.6g}"
    return out


#: what a constant column looks like when it holds nothing (not proposed for a channel);
#: another constant (a step steer, a constant-speed test) is proposed with a note
_DEAD = ("all zero", "no finite value")
