"""A table holding sensors at several rates (an outer join of their rows, or the
map's ``[align]``): why it is one, each channel as a series of its own finite
samples aligned onto one grid, the columns as logged on that grid, and the warning
that says so (``docs/inputs.md``, "Multi-rate tables")."""

from __future__ import annotations

from typing import Any

import numpy as np
import pyarrow as pa

from ..arrowconv import take
from ..blocks import all_finite
from ..errors import InputError
from ..signals import Logged, Provenance, Series, Signals, align, logged_on_grid
from .logger_csv import with_file_unit
from .mapping import ChannelMap, ChannelSpec
from .timebase import TableTime, median_step, row_desc


def multirate_signals(
    table: pa.Table, tt: TableTime, tspec: ChannelSpec, channels: dict[str, np.ndarray],
    passthrough: dict[str, Any], units: dict[str, str], source: str, cmap: ChannelMap,
    sort_time: bool, read: set[str], warnings: list[str], provenance: Provenance,
    multirate: str,
) -> Signals:  # fmt: skip
    """A table holding sensors at several rates: each channel aligned onto one grid,
    the columns as logged on it, the reason in the warnings and the provenance."""
    sig, rows = _aligned_table(tt, channels, passthrough, source, cmap, sort_time)
    sig.units = {c: u for c, u in units.items() if c in sig.passthrough}
    specs = {n: with_file_unit(cmap.spec(n), table, [], source) for n in channels}
    sig.logged = {
        **_aligned_clock(
            table, tspec.field if tspec.field in read else "", tt.unit, rows, len(sig)
        ),
        **logged_on_grid(
            sig.channels,
            {n: (s.field, s.logged_unit, s.factor, s.offset) for n, s in specs.items()},
        ),
    }
    sig.warnings[:0] = warnings
    if not cmap.align.given:
        sig.warnings.append(_multirate_warning(multirate, sig))
    sig.provenance = {**provenance, **sig.provenance, "multirate": multirate}
    return sig


#: a channel whose samples are spaced this many times wider than the rows is sampled at a
#: lower rate than the table: the table is an outer join of sensors (NaN between samples)
SPARSE_STEP_RATIO = 1.5


def multirate_reason(t: np.ndarray, channels: dict[str, np.ndarray]) -> str | None:
    """Why a table holds sensors at different rates, or None for an ordinary table.

    Multi-rate: a channel's finite samples are spaced more than
    :data:`SPARSE_STEP_RATIO` times wider than the rows (an outer join: NaN where
    the sensor had no sample), or rows repeat a stamp to hold different channels
    (a stack of sensors: no channel has two values at one stamp). A channel with
    only isolated NaN keeps the ordinary handling (those samples are undefined).
    """
    if not all_finite(t):
        return None  # missing stamps: check_time reports them
    holed = [n for n, v in channels.items() if not all_finite(v)]
    if not holed:
        return None
    row_step = median_step(t)
    if row_step <= 0:
        return None
    sparse = []
    for name in holed:
        finite = np.isfinite(channels[name])
        tf = t[finite]
        if tf.size >= 2 and median_step(tf) > SPARSE_STEP_RATIO * row_step:
            sparse.append(name)
    if sparse:
        return f"{', '.join(sparse)} sampled more sparsely than the rows"
    dt = np.diff(t)
    repeat = dt == 0
    if repeat.any() and not (dt < 0).any():
        group = np.concatenate(([0], np.cumsum(~repeat)))
        if all(np.bincount(group, weights=np.isfinite(v)).max() <= 1 for v in channels.values()):
            return f"{int(repeat.sum())} repeated stamp(s) holding different channels"
    return None


def _multirate_warning(reason: str, sig: Signals) -> str:
    by_rate: dict[str, list[str]] = {}
    for name, rate in sig.provenance.get("rates_hz", {}).items():
        by_rate.setdefault(f"{rate:.4g} Hz", []).append(name)
    listed = "; ".join(f"{', '.join(names)} {rate}" for rate, names in by_rate.items())
    how = sig.provenance["align"]["base"]
    return (
        f"multi-rate table ({reason}): each channel interpolated from its own samples "
        f"onto the {how} ({listed}); set [align] in the map to choose the time base"
    )


def _aligned_table(
    tt: TableTime,
    channels: dict[str, np.ndarray],
    passthrough: dict[str, Any],
    source: str,
    cmap: ChannelMap,
    sort_time: bool,
) -> tuple[Signals, np.ndarray | None]:
    """A multi-rate table aligned like a message log: each channel's finite samples are a
    series of its own, put on one time base (:func:`yawq.signals.align`). Passthrough
    columns are kept at the rows of the base channel; on a uniform grid they are dropped.
    Also returns those rows (None on a uniform grid)."""
    t = tt.t
    bad = ~np.isfinite(t)
    if bad.any():
        raise InputError(
            f"{int(bad.sum())} time stamp(s) are missing or not finite, "
            f"first at {row_desc(source, int(np.argmax(bad)))}",
            source,
        )
    back = np.diff(t) < 0
    if back.any() and not sort_time:
        row = int(np.argmax(back)) + 1
        raise InputError(
            f"time stamps go backward: {int(back.sum())} backward step(s), first at "
            f"{row_desc(source, row)} (t = {t[row]:.9g}); rejected (use --sort-time to sort them)",
            source,
        )
    t_ns = np.round(t * 1e9).astype(np.int64)
    series: dict[str, Series] = {}
    rows: dict[str, np.ndarray] = {}
    for name, values in channels.items():
        idx = np.flatnonzero(np.isfinite(values))
        if idx.size == 0:
            raise InputError(
                f"column '{cmap.spec(name).field}' ({name}) has no finite value", source
            )
        series[name] = Series(t_ns[idx], values[idx])
        rows[name] = idx
    a = cmap.align
    base = a.base
    if a.rate_hz is None and base is None:
        base = most_samples(series)
    sig = align(series, source, a.rate_hz, base, a.max_gap_s)
    sig.time_origin += tt.origin
    sig.provenance["rates_hz"] = {k: rate_hz(s.t_ns) for k, s in series.items()}
    rows_on_grid = None
    if a.rate_hz is None and base is not None:
        idx = rows[base]
        stamps = t_ns[idx]
        order = np.argsort(stamps, kind="stable")
        idx, stamps = idx[order], stamps[order]
        keep = np.concatenate(([True], np.diff(stamps) > 0))
        start, end = sig.provenance["align"]["span_ns"]
        keep &= (stamps >= start) & (stamps <= end)
        idx = idx[keep]
        sig.passthrough = {k: take(v, idx) for k, v in passthrough.items()}
        rows_on_grid = idx
    elif passthrough:
        sig.warnings.append(
            f"columns not mapped to a channel are left out of the annotated output "
            f"(the table is resampled at {a.rate_hz:g} Hz): {', '.join(passthrough)}"
        )
    return sig, rows_on_grid


def _aligned_clock(
    table: pa.Table, field: str, unit: str, rows: np.ndarray | None, n: int
) -> dict[str, Logged]:
    """The table's own time column at the ``rows`` of the grid (``n`` samples), where the
    grid is the stamps of one channel's rows (none on a uniform grid: the annotated
    output then has the grid's stamps only)."""
    if rows is None or field not in table.column_names or len(rows) != n:
        return {}
    return {field: Logged(take(table.column(field), rows), unit, "time")}


def most_samples(series: dict[str, Series]) -> str:
    """The channel with the most samples in the span all of them cover (the default
    time base of :func:`yawq.signals.align`)."""
    start = max(int(s.t_ns.min()) for s in series.values())
    end = min(int(s.t_ns.max()) for s in series.values())
    return max(
        series,
        key=lambda k: int(np.count_nonzero((series[k].t_ns >= start) & (series[k].t_ns <= end))),
    )


def rate_hz(t_ns: np.ndarray) -> float:
    step = median_step(np.sort(t_ns).astype(np.float64) * 1e-9)
    return 1.0 / step if step > 0 else 0.0
