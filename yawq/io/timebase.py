"""The time column of a table → float seconds re-based on the first stamp.

Where the stamps' unit comes from, in order:

1. an Arrow ``timestamp`` / ``duration`` type carries its own unit;
2. ``unit`` (or a ``scale`` other than 1) in the channel map;
3. an ISO-like unit suffix of the column name: ``time_ms``, ``t_us``,
   ``timestamp_ns``, ``Time[ms]``, ``Time (s)``;
4. integer stamps (also whole-number floats that make no sense as seconds):
   the unit that makes the median step a vehicle-log sample rate
   (1 Hz–100 kHz) and the span a plausible log length (up to
   :data:`MAX_SPAN_S`); epoch-like magnitudes decide outright; a log that
   fits two units equally well (5–20 Hz against 5–20 kHz) is refused;
5. otherwise seconds.

Anything not given by the type or the map is said in a warning. Integer stamps
are re-based on the first stamp in integer arithmetic before they become
float seconds, so epoch nanoseconds keep their precision; stamps beyond the
range of int64 nanoseconds (years 1678–2262) are refused, as are unit and
scale that make the sample steps shorter than 1 ns.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyarrow as pa
from numpy.typing import NDArray

from ..arrowconv import to_int64
from ..channels import UNITS
from ..errors import InputError
from .mapping import ChannelSpec

#: the largest |time stamp| yawq accepts, s: the range of int64 nanoseconds
NS_RANGE_S = float(np.iinfo(np.int64).max) * 1e-9
#: the sample rates and spans a vehicle log can plausibly have
MIN_RATE_HZ, MAX_RATE_HZ = 1.0, 1e5
MAX_SPAN_S = 7 * 86400.0
#: within the plausible rates, the usual ones; two units both usual is ambiguous
USUAL_RATE_HZ = (5.0, 2e4)
#: epoch-like stamps: 2000-01-01 to 2100-01-01 in s
EPOCH_S = (946_684_800.0, 4_102_444_800.0)
MIN_STEP_S = 1e-9

_SUFFIX = re.compile(
    r"(?:[\s_.\-]|[\[(])\s*"
    r"(?P<unit>s|sec|secs|seconds?|ms|msec|millis|milliseconds?|us|µs|μs|usec|micros"
    r"|microseconds?|ns|nsec|nanos|nanoseconds?)\s*[\])]?\s*$",
    re.IGNORECASE,
)
_SUFFIX_UNIT = {"s": "s", "sec": "s", "secs": "s", "second": "s", "seconds": "s",
                "ms": "ms", "msec": "ms", "millis": "ms", "millisecond": "ms",
                "milliseconds": "ms", "us": "us", "µs": "us", "μs": "us", "usec": "us",
                "micros": "us", "microsecond": "us", "microseconds": "us", "ns": "ns",
                "nsec": "ns", "nanos": "ns", "nanosecond": "ns", "nanoseconds": "ns"}  # fmt: skip


@dataclass
class TableTime:
    """Time in s relative to ``origin`` (s in the log's own clock); NaN where missing."""

    t: NDArray[np.float64]
    origin: float
    unit: str
    unit_from: str  # type | map | column name | inferred | default
    warnings: list[str] = field(default_factory=list)

    def provenance(self) -> dict[str, Any]:
        """JSON-able description for the summary's provenance."""
        return {"unit": self.unit, "unit_from": self.unit_from}


def unit_from_name(name: str) -> str | None:
    """The time unit an ISO-like suffix of a column name gives, or None."""
    m = _SUFFIX.search(name)
    return None if m is None else _SUFFIX_UNIT[m["unit"].lower()]


def _err(spec: ChannelSpec, problem: str, source: str) -> InputError:
    return InputError(f"column '{spec.field}' (time) {problem}", source)


def _year(seconds: float) -> str:
    return f"{1970 + seconds / 31_557_600:.0f}"


def _check_range(
    lo: float, hi: float, factor: float, what: str, spec: ChannelSpec, src: str
) -> None:
    """Refuse stamps whose magnitude or span exceeds int64 nanoseconds."""
    factor = abs(factor)
    if max(abs(lo), abs(hi)) * factor > NS_RANGE_S or (hi - lo) * factor > NS_RANGE_S:
        far = hi if abs(hi) >= abs(lo) else lo
        raise _err(
            spec,
            f"has a stamp {far:.6g} {what} (≈ year {_year(far * factor)}) beyond the range of "
            "nanosecond time stamps (years 1678–2262): a wrong unit, or a placeholder date?",
            src,
        )


def _int_values(col: pa.ChunkedArray, spec: ChannelSpec, src: str) -> tuple[np.ndarray, np.ndarray]:
    """int64 values (nulls → 0) and the null mask of an integer / timestamp column."""
    typ = col.type
    if pa.types.is_unsigned_integer(typ) and typ.bit_width == 64:
        import pyarrow.compute as pc  # lazy: ~40 ms to import, for uint64 stamps only

        top = pc.max(col).as_py()
        if top is not None and top > np.iinfo(np.int64).max:
            raise _err(spec, f"has a stamp {top} beyond the range of int64", src)
    return to_int64(col.cast(pa.int64()))


#: the median step of a long log is taken over this many evenly spread steps
MEDIAN_SAMPLE = 100_001


def median_step(v: np.ndarray) -> float:
    """Median positive step of the stamps in row order (0 if none)."""
    if v.size > MEDIAN_SAMPLE:
        at = np.linspace(0, v.size - 2, MEDIAN_SAMPLE).astype(np.intp)
        d = v[at + 1] - v[at]
    else:
        d = np.diff(v)
    d = d[d > 0]
    return float(np.median(d)) if d.size else 0.0


def _describe(step: float, span: float, unit: str) -> str:
    f = UNITS["time"][unit]
    rate = 1.0 / (step * f) if step > 0 else float("inf")
    return f"{_hz(rate)}, {span * f:.4g} s"


def _hz(rate: float) -> str:
    if rate >= 1e3:
        return f"{rate / 1e3:.4g} kHz"
    return f"{rate:.4g} Hz"


def infer_unit(v: np.ndarray, spec: ChannelSpec, src: str) -> tuple[str, str]:
    """The unit of integer stamps ``v`` (valid ones only) and a warning saying why."""
    step = median_step(v)
    lo, hi = float(v.min()), float(v.max())
    span = hi - lo
    if step <= 0:  # no increasing step: nothing to infer from; check_time rejects it
        return "s", ""
    plausible = []
    epoch = None
    for unit, f in UNITS["time"].items():
        if max(abs(lo), abs(hi)) * f > NS_RANGE_S:
            continue
        rate = 1.0 / (step * f)
        if MIN_RATE_HZ <= rate <= MAX_RATE_HZ and span * f <= MAX_SPAN_S:
            plausible.append(unit)
            if EPOCH_S[0] <= lo * f and hi * f <= EPOCH_S[1]:
                epoch = unit
    fix = f'set unit = "{{}}" in [channels.time] (field = "{spec.field}") to silence this'
    head = f"time: no unit given; integer stamps with median step {step:.6g}"
    if epoch is not None:
        return epoch, (
            f"{head} and epoch-like values ({lo:.4g}) read as {epoch} "
            f"({_describe(step, span, epoch)}); " + fix.format(epoch)
        )
    usual = [
        u
        for u in plausible
        if USUAL_RATE_HZ[0] <= 1 / (step * UNITS["time"][u]) <= USUAL_RATE_HZ[1]
    ]
    if len(plausible) == 1 or (len(plausible) > 1 and len(usual) == 1):
        unit = plausible[0] if len(plausible) == 1 else usual[0]
        others = [u for u in plausible if u != unit]
        alt = f", rather than {others[0]} ({_describe(step, span, others[0])})" if others else ""
        return unit, f"{head} read as {unit} ({_describe(step, span, unit)}{alt}); " + fix.format(
            unit
        )
    every = "; ".join(f"{u}: {_describe(step, span, u)}" for u in UNITS["time"])
    if plausible:
        which = " or ".join(f"{u} ({_describe(step, span, u)})" for u in plausible)
        raise _err(
            spec,
            f"has integer stamps (median step {step:.6g}) and no unit: ambiguous, {which}; "
            f'give unit = "{plausible[0]}" (or "{plausible[1]}") in [channels.time]',
            src,
        )
    raise _err(
        spec,
        f"has integer stamps (median step {step:.6g}) and no unit, and no unit makes them a "
        f"plausible vehicle log (1 Hz–100 kHz, up to 7 days; {every}); "
        "give unit (s | ms | us | ns) in [channels.time]",
        src,
    )


def _from_ints(
    values: np.ndarray, nulls: np.ndarray, factor: float, what: str, spec: ChannelSpec, src: str
) -> tuple[np.ndarray, float]:
    """Integer stamps → (float s re-based on the first valid stamp, origin s)."""
    any_null = bool(nulls.any())
    valid = values[~nulls] if any_null else values
    if valid.size == 0:
        return np.full(values.shape, np.nan), 0.0
    first, last = valid[0], valid[-1]
    _check_range(float(valid.min()), float(valid.max()), factor, what, spec, src)
    _check_step(float(last) - float(first), valid.size, factor, spec, src)
    rel = (values - first).astype(np.float64) * factor  # exact in int64, then to s
    if any_null:
        rel[nulls] = np.nan
    return rel, float(first) * factor


def table_time(table: pa.Table, spec: ChannelSpec, source: str, as_f64: Any) -> TableTime:
    """Read the time column of ``table`` named by ``spec``.

    ``as_f64(table, column, source, what)`` reads a non-integer column as
    float64 (it rejects text and booleans).
    """
    col = table.column(spec.field)
    typ = col.type
    warnings: list[str] = []
    if pa.types.is_timestamp(typ) or pa.types.is_duration(typ):
        values, nulls = _int_values(col, spec, source)
        t, origin = _from_ints(values, nulls, UNITS["time"][typ.unit], typ.unit, spec, source)
        if spec.unit is not None or spec.scale != 1.0:
            warnings.append(
                f"time: column '{spec.field}' is of type {typ}, which carries its unit; "
                "the map's unit and scale for it are ignored"
            )
        out = TableTime(t, origin, typ.unit, "type", warnings)
    elif spec.unit is not None or spec.scale != 1.0:
        unit = spec.unit or "s"
        factor = UNITS["time"][unit] * spec.scale
        if not np.isfinite(factor) or abs(factor) < np.finfo(np.float64).tiny:
            raise _err(
                spec,
                f"unit {unit} and scale {spec.scale:g} give {factor:.3g} s per count, "
                "which is not a normal float64 number: check scale in [channels.time]",
                source,
            )
        if pa.types.is_integer(typ):
            values, nulls = _int_values(col, spec, source)
            t, origin = _from_ints(values, nulls, factor, unit, spec, source)
        else:
            t, origin = _from_floats(
                as_f64(table, spec.field, source, "time"), factor, unit, spec, source
            )
        out = TableTime(t, origin, unit, "map", warnings)
    else:
        out = _unit_unknown(table, col, spec, source, as_f64)
    return out


def _from_floats(
    values: np.ndarray, factor: float, what: str, spec: ChannelSpec, src: str
) -> tuple[np.ndarray, float]:
    finite = np.isfinite(values)
    fin = values if finite.all() else values[finite]
    if fin.size == 0:
        return values * factor, 0.0
    _check_range(float(fin.min()), float(fin.max()), factor, what, spec, src)
    _check_step(float(fin[-1]) - float(fin[0]), fin.size, factor, spec, src)
    origin = float(fin[0]) * factor
    if factor == 1.0:
        return values - origin, origin
    return values * factor - origin, origin


def _unit_unknown(
    table: pa.Table, col: pa.ChunkedArray, spec: ChannelSpec, src: str, as_f64: Any
) -> TableTime:
    """No unit from the type or the map: the column name, else the stamps, else s."""
    named = unit_from_name(spec.field)
    if pa.types.is_integer(col.type):
        values, nulls = _int_values(col, spec, src)
        if named is not None:
            t, origin = _from_ints(values, nulls, UNITS["time"][named], named, spec, src)
            return TableTime(t, origin, named, "column name", _named_warning(t, named, spec))
        return _inferred(values, nulls, spec, src, "integer")
    floats = as_f64(table, spec.field, src, "time")
    if named is not None:
        t, origin = _from_floats(floats, UNITS["time"][named], named, spec, src)
        return TableTime(t, origin, named, "column name", _named_warning(t, named, spec))
    span, mean_step, _ = _extent(floats)
    if span <= MAX_SPAN_S and mean_step <= 1.0 / MIN_RATE_HZ:  # the usual case: seconds
        t, origin = _from_floats(floats, 1.0, "s", spec, src)
        return TableTime(t, origin, "s", "default")
    whole, nulls = _whole_numbers(floats)
    if whole is not None:  # e.g. integer ms that a missing value turned into floats
        return _inferred(whole, nulls, spec, src, "whole-number")
    t, origin = _from_floats(floats, 1.0, "s", spec, src)
    warning = (
        f"time: no unit given; read as s, but a mean step of {mean_step:.4g} s over "
        f"{span:.4g} s is implausible for a vehicle log; set unit (s | ms | us | ns) in "
        f'[channels.time] (field = "{spec.field}")'
    )
    return TableTime(t, origin, "s", "default", [warning])


def _inferred(
    values: np.ndarray, nulls: np.ndarray, spec: ChannelSpec, src: str, kind: str
) -> TableTime:
    valid = values[~nulls] if nulls.any() else values
    unit, warning = infer_unit(valid, spec, src) if valid.size else ("s", "")
    t, origin = _from_ints(values, nulls, UNITS["time"][unit], unit, spec, src)
    if not warning:
        return TableTime(t, origin, unit, "default")
    return TableTime(t, origin, unit, "inferred", [warning.replace("integer", kind, 1)])


def _named_warning(t: np.ndarray, unit: str, spec: ChannelSpec) -> list[str]:
    if unit == "s":
        return []
    span, mean_step, _ = _extent(t)
    rate = _hz(1.0 / mean_step) if mean_step > 0 else "no increasing step"
    return [
        f"time: no unit given; the column name '{spec.field}' says {unit}: read as {unit} "
        f'({rate}, {span:.4g} s); set unit = "{unit}" in [channels.time] to silence this'
    ]


def _extent(x: np.ndarray) -> tuple[float, float, int]:
    """(last - first, mean step, count) over the finite values, in row order."""
    finite = np.isfinite(x)
    n = int(np.count_nonzero(finite))
    if n < 2:
        return 0.0, 0.0, n
    first = float(x[int(np.argmax(finite))])
    last = float(x[x.size - 1 - int(np.argmax(finite[::-1]))])
    return last - first, (last - first) / (n - 1), n


def _whole_numbers(floats: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
    """int64 values and null mask when every finite value is a whole number in range."""
    finite = np.isfinite(floats)
    nulls = ~finite
    if not finite.any():
        return None, nulls
    fin = floats[finite] if nulls.any() else floats
    if np.abs(fin).max() >= 2.0**63 or not np.array_equal(fin, np.round(fin)):
        return None, nulls
    return np.where(finite, floats, 0.0).astype(np.int64), nulls


def _check_step(span: float, n: int, factor: float, spec: ChannelSpec, src: str) -> None:
    """Refuse a unit and scale that make the sample steps shorter than 1 ns."""
    if n < 2:
        return
    mean_step = abs(span * factor) / (n - 1)
    if 0 < mean_step < MIN_STEP_S:
        raise _err(
            spec,
            f"steps are {mean_step:.3g} s on average after unit and scale, below 1 ns: "
            "check unit and scale in [channels.time]",
            src,
        )


def origin_ns(table: pa.Table, spec: ChannelSpec, tt: TableTime) -> int:
    """The first stamp of ``tt`` in integer nanoseconds of the log's own clock: exact for
    integer stamps whose unit is a whole number of ns (epoch ns, us, ms), else rounded.

    Tables read together (one per sensor) are put on one clock with it, so that epoch
    stamps keep their nanoseconds (``tt.origin``, a float, keeps about 0.2 us of them).
    """
    col = table.column(spec.field)
    scale = spec.scale if tt.unit_from == "map" else 1.0
    per = UNITS["time"][tt.unit] * 1e9 * scale
    valid = col.drop_null()
    if len(valid) and per >= 1 and abs(per - round(per)) <= 1e-9 * per:
        temporal = pa.types.is_timestamp(col.type) or pa.types.is_duration(col.type)
        first = valid[0].cast(pa.int64()) if temporal else valid[0]
        value = first.as_py()
        if isinstance(value, int) or (isinstance(value, float) and value.is_integer()):
            return int(value) * round(per)
    return round(tt.origin * 1e9)


def row_desc(source: str, row: int) -> str:
    """Row ``row`` (0-based) of a table as an error names it: its line too in a CSV."""
    if source.lower().endswith(".csv") or source == "-":
        return f"row {row + 1} (line {row + 2})"
    return f"row {row + 1}"
