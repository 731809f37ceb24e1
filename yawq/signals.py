"""The canonical channel set on one time base (:class:`Signals`), its checks,
and the alignment of multi-rate message-log series onto one time base.

Every reader ends here: whatever the format, the pipeline sees float64 SI
arrays named as in the README's channel table and a strictly increasing ``time`` in
seconds relative to the log start.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any, TypedDict

import numpy as np
from numpy.typing import NDArray

from .arrays import F64
from .errors import InputError


class Provenance(TypedDict, total=False):
    """How a log's signals were produced, for the summary and the outputs' metadata
    (JSON as it is): each key is written by one stage, and every reader of a key
    names it here, so a misspelt key is a type error, not a silent ``None``."""

    reader: str  # table | tables | mdf | can | a message-log format
    map: dict[str, Any]  # the channel map in force (ChannelMap.to_dict())
    columns: list[str]  # the input's columns or fields (for messages naming them)
    files: dict[str, str]  # a run of tables: each channel's file
    time: dict[str, Any]  # the time column(s): field, unit, how it was decided
    logger: dict[str, Any]  # a logger export's metadata block (yawq.io.logger_csv)
    multirate: str  # a multi-rate table: why it was aligned
    rates_hz: dict[str, float]  # each channel's own rate
    align: dict[str, Any]  # the alignment of series onto one grid (base, span_ns, ...)
    clocks: dict[str, str]  # message logs: the clock of each channel (header, log time)
    mdf_version: str
    channels: dict[str, Any]  # MDF: each channel's name, group and unit
    can_database: str  # raw CAN: the database the frames were decoded with
    derive: dict[str, Any]  # yawq.derive: conventions, derived channels, the low-pass
    noise: dict[str, Any]  # yawq.noise: the noise estimate (NoiseEstimate.to_dict())
    v_source: str  # logged | beta | estimated (yawq.lateral)
    lateral: dict[str, Any]  # yawq.lateral: how V was estimated
    simulated: dict[str, Any]  # yawq.sim / yawq.testing: the manoeuvre


def lowpass_cutoff(provenance: Provenance) -> float | None:
    """The cut-off of the low-pass the conditioning applied [Hz], None for none."""
    lp = (provenance.get("derive") or {}).get("lowpass") or {}
    cutoff = lp.get("cutoff_hz")
    return None if cutoff is None else float(cutoff)


@dataclass(frozen=True)
class Logged:
    """One input column as the log holds it, on the analysis grid, for the annotated
    output: the values before unit conversion, sign flips and the low-pass.

    ``values`` is the table's own column (an Arrow array, the very values read) where
    the grid is the log's rows; on a grid yawq resampled it is the channel interpolated
    onto the grid in SI (float64), and :meth:`column` turns it back into the log's
    unit and sign (``(values - offset) / factor``: the numbers the log would hold at
    those instants, to within rounding), so no second copy is held while analysing."""

    values: Any
    unit: str  # as the map or the file gives it; "" where neither says
    channel: str  # the canonical channel it is mapped to (``time`` for the clock)
    factor: float = 1.0  # logged number x factor + offset = the SI value in ``values``
    offset: float = 0.0

    def column(self) -> Any:
        """The values in the log's own unit and sign (Arrow, or float64 NumPy)."""
        if self.factor == 1.0 and self.offset == 0.0:
            return self.values
        x = np.asarray(self.values, dtype=np.float64)
        return (x - self.offset) / self.factor if self.offset else x / self.factor

    def take(self, index: NDArray[np.intp]) -> Logged:
        """The rows ``index`` of it."""
        from .arrowconv import take

        return Logged(take(self.values, index), self.unit, self.channel, self.factor, self.offset)


def logged_on_grid(
    channels: dict[str, F64], sources: dict[str, tuple[str, str, float, float]]
) -> dict[str, Logged]:
    """The :class:`Logged` columns of channels aligned onto a grid: ``sources`` gives, per
    channel, ``(input name, unit, factor, offset)`` (logged number x factor + offset =
    SI). A name mapped to several channels is one column (the first); a channel whose
    factor is 0 cannot be turned back and is left out."""
    out: dict[str, Logged] = {}
    for channel, (name, unit, factor, offset) in sources.items():
        if channel in channels and name not in out and factor != 0.0:
            out[name] = Logged(channels[channel], unit, channel, factor, offset)
    return out


@dataclass
class Signals:
    """Canonical channels of one log, all of the same length as ``time``."""

    time: F64  # s, relative to ``time_origin``
    channels: dict[str, F64]
    source: str  # the file they came from
    time_origin: float = 0.0  # s, the first time stamp in the log's own clock
    #: other columns of a tabular log (Arrow or NumPy arrays, any type), carried
    #: through to the annotated output
    passthrough: dict[str, Any] = field(default_factory=dict)
    #: the input columns yawq mapped to channels (the clock too), as logged, by their
    #: input names (:class:`Logged`), for the annotated output
    logged: dict[str, Logged] = field(default_factory=dict)
    #: the unit of each passthrough column where the file says (a logger export's units row)
    units: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    #: how the signals were produced (reader, mapping, alignment), for metadata
    provenance: Provenance = field(default_factory=lambda: Provenance())

    def __len__(self) -> int:
        return int(self.time.shape[0])

    def has(self, name: str) -> bool:
        """True when channel ``name`` is present."""
        return name in self.channels

    def get(self, name: str, default: float | None = None) -> F64:
        """Channel ``name``; a constant array of ``default`` if absent and a default is given."""
        if name in self.channels:
            return self.channels[name]
        if default is None:
            raise KeyError(name)
        return np.full(len(self), default, dtype=np.float64)

    def require(self, names: list[str] | tuple[str, ...]) -> None:
        """Raise an :class:`InputError` listing what the log has if a channel is missing."""
        missing = [n for n in names if n not in self.channels]
        if not missing:
            return
        cols = self.provenance.get("columns")
        have = ", ".join(cols if cols else sorted(self.channels))
        what = "column" if cols else "channel"
        raise InputError(
            f"{what}{'s' if len(missing) > 1 else ''} {', '.join(repr(m) for m in missing)} "
            f"missing (have: {have})",
            self.source,
        )

    def take(self, index: NDArray[np.intp]) -> Signals:
        """A copy restricted / reordered to ``index`` (time is re-based)."""
        t = self.time[index]
        t0 = float(t[0]) if t.size else 0.0
        passthrough = {}
        if self.passthrough:  # Arrow columns, or NumPy ones from a library caller
            from .arrowconv import take

            passthrough = {k: take(v, index) for k, v in self.passthrough.items()}
        return Signals(
            time=t - t0,
            channels={k: v[index] for k, v in self.channels.items()},
            source=self.source,
            time_origin=self.time_origin + t0,
            passthrough=passthrough,
            logged={k: v.take(index) for k, v in self.logged.items()},
            units=dict(self.units),
            warnings=list(self.warnings),
            provenance=Provenance(**self.provenance),
        )


def check_time(
    t: F64, source: str, sort: bool, what: str = "row"
) -> tuple[NDArray[np.intp] | None, list[str]]:
    """Check that time stamps are finite and strictly increasing.

    Returns ``(index, warnings)``: ``index`` is None when the time is already
    fine, else the row order that sorts it and drops repeated stamps (only
    with ``sort=True``; otherwise the problem is an :class:`InputError` that
    counts the offending steps and names the first one).
    """
    bad = ~np.isfinite(t)
    if bad.any():
        first = int(np.argmax(bad))
        raise InputError(
            f"{int(bad.sum())} time stamp(s) are missing or not finite, first at {what} {first + 1}",
            source,
        )
    if t.size < 2:
        return None, []
    dt = np.diff(t)
    back = dt < 0
    dup = dt == 0
    if not (back.any() or dup.any()):
        return None, []
    n_back, n_dup = int(back.sum()), int(dup.sum())
    first = int(np.argmax(back | dup)) + 1
    desc = f"{n_back} backward step(s) and {n_dup} repeated stamp(s)"
    if not sort:
        raise InputError(
            f"time stamps are not strictly increasing: {desc}, first at {what} {first + 1} "
            f"(t = {t[first]:.9g}); rejected (use --sort-time to sort them and drop repeats)",
            source,
        )
    order = np.argsort(t, kind="stable")
    ts = t[order]
    keep = np.concatenate(([True], np.diff(ts) > 0))
    index = order[keep]
    dropped = int((~keep).sum())
    return index, [f"time stamps sorted ({desc}); {dropped} repeated stamp(s) dropped"]


@dataclass
class Series:
    """One channel as logged: integer-nanosecond stamps and SI values."""

    t_ns: NDArray[np.int64]
    values: F64


def _clean_series(name: str, s: Series, source: str) -> tuple[Series, list[str]]:
    """Sort by time, drop repeated stamps (keeping the first) and non-finite stamps."""
    warnings: list[str] = []
    t, v = np.asarray(s.t_ns, dtype=np.int64), np.asarray(s.values, dtype=np.float64)
    if t.size == 0:
        raise InputError(f"channel '{name}' has no samples", source)
    if np.any(np.diff(t) < 0):
        order = np.argsort(t, kind="stable")
        t, v = t[order], v[order]
        warnings.append(f"channel '{name}': messages out of time order were sorted")
    keep = np.concatenate(([True], np.diff(t) > 0))
    if not keep.all():
        warnings.append(f"channel '{name}': {int((~keep).sum())} repeated time stamp(s) dropped")
        t, v = t[keep], v[keep]
    return Series(t, v), warnings


#: warn when the common span loses more than this share of a channel's own span
SPAN_LOSS_WARN = 0.05


def _span_loss(clean: dict[str, Series], start: int, end: int) -> list[str]:
    """A warning when the span all channels share is much shorter than a channel's
    own: clocks that disagree (one topic stamped seconds off) silently cut the
    analysis to the overlap. Says how much is lost and which channels limit it."""
    own = {k: int(s.t_ns[-1] - s.t_ns[0]) for k, s in clean.items()}
    longest = max(own, key=lambda k: own[k])
    lost = own[longest] - (end - start)
    if own[longest] <= 0 or lost <= SPAN_LOSS_WARN * own[longest]:
        return []
    late = max(clean, key=lambda k: int(clean[k].t_ns[0]))
    early = min(clean, key=lambda k: int(clean[k].t_ns[-1]))
    t0 = min(int(s.t_ns[0]) for s in clean.values())
    spans = ", ".join(
        f"{k} {(s.t_ns[0] - t0) * 1e-9:.3f}–{(s.t_ns[-1] - t0) * 1e-9:.3f} s"
        for k, s in clean.items()
    )
    return [
        f"the channels share only {(end - start) * 1e-9:.3f} s of the {own[longest] * 1e-9:.3f} s "
        f"that '{longest}' covers ({100 * lost / own[longest]:.0f} % not analysed): '{late}' "
        f"starts last and '{early}' ends first ({spans}); do their clocks disagree? "
        "(check each channel's time = header | log | publish)"
    ]


#: an ``[align] rate_hz`` grid has at least this many samples over the common span
#: (fewer when no channel has that many there)
MIN_ALIGNED_SAMPLES = 20
#: ... and is at most this many times the fastest channel's rate (median step)
MAX_RATE_FACTOR = 10.0
#: peak memory of an analysis per aligned sample [bytes] (about 185 measured at
#: 10 M samples, README "Speed and memory"), for the grid's memory bound
BYTES_PER_SAMPLE = 200


def rounded(x: float, up: bool, digits: int = 3) -> float:
    """``x`` rounded up (or down) to ``digits`` significant digits: a bound quoted in
    an error message that, given back, passes the check."""
    if not (math.isfinite(x) and x > 0):
        return x
    q = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    return (math.ceil(x / q) if up else math.floor(x / q)) * q


def physical_memory() -> int | None:
    """This machine's physical memory [bytes] (None where it cannot be told)."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def check_rate(rate_hz: float, clean: dict[str, Series], start: int, end: int, source: str) -> None:
    """Refuse an ``[align] rate_hz`` that makes nonsense of this log: a grid of a few
    samples (0.5 Hz on a 3 s log: 2 samples, all neutral), far faster than any
    channel (1e9 Hz: 24 GB of interpolated copies), or more samples than the
    machine's memory can analyse. Decided from the channels' own stamps."""
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise InputError(f"align.rate_hz must be a positive finite number, got {rate_hz!r}", source)
    span_s = (end - start) * 1e-9
    n = math.floor(min(span_s * rate_hz, 2.0**62) + 1e-9) + 1  # the grid's samples
    densest = max(
        int(np.count_nonzero((s.t_ns >= start) & (s.t_ns <= end))) for s in clean.values()
    )
    need = min(MIN_ALIGNED_SAMPLES, densest)
    if n < need:
        raise InputError(
            f"align.rate_hz {rate_hz:g} Hz gives {n} sample(s) over the {span_s:.3f} s the "
            f"channels share: at least {need} are needed to assess anything (use at least "
            f"{rounded((need - 1) / span_s, up=True):g} Hz)",
            source,
        )
    rates = {
        name: 1e9 / step
        for name, s in clean.items()
        if s.t_ns.size > 1 and (step := float(np.median(np.diff(s.t_ns)))) > 0
    }
    if rates:
        fastest = max(rates, key=lambda k: rates[k])
        if rate_hz > MAX_RATE_FACTOR * rates[fastest]:
            raise InputError(
                f"align.rate_hz {rate_hz:g} Hz is more than {MAX_RATE_FACTOR:g} times the "
                f"fastest channel's rate ('{fastest}', {rates[fastest]:.4g} Hz): resampling "
                f"faster adds no information (use at most "
                f"{rounded(MAX_RATE_FACTOR * rates[fastest], up=False):g} Hz)",
                source,
            )
    memory = physical_memory()
    if memory is not None and n * BYTES_PER_SAMPLE > memory:
        raise InputError(
            f"align.rate_hz {rate_hz:g} Hz gives {n:,} samples, which would need about "
            f"{n * BYTES_PER_SAMPLE / 1e9:.3g} GB to analyse, more than this machine's "
            f"{memory / 1e9:.3g} GB (use at most "
            f"{rounded(memory / BYTES_PER_SAMPLE / span_s, up=False):g} Hz)",
            source,
        )


def align(
    series: dict[str, Series],
    source: str,
    rate_hz: float | None = None,
    base: str | None = None,
    max_gap_s: float | None = None,
) -> Signals:
    """Put multi-rate channels on one time base over the span all of them cover.

    - time base: ``rate_hz`` (a uniform grid), or the stamps of channel
      ``base``, or by default the stamps of the channel with the most samples
      in the common span;
    - linear interpolation, no extrapolation (the span is the intersection);
    - a base instant whose bracketing samples of a channel are more than
      ``max_gap_s`` apart (default: 3 median sample periods of that channel)
      is NaN in that channel — it becomes an undefined sample, never an
      interpolated one;
    - stamps are integer nanoseconds until they are re-based on the start of
      the span; only then are they converted to float seconds.
    """
    warnings: list[str] = []
    clean: dict[str, Series] = {}
    for name, s in series.items():
        clean[name], w = _clean_series(name, s, source)
        warnings += w
    start = max(int(s.t_ns[0]) for s in clean.values())
    end = min(int(s.t_ns[-1]) for s in clean.values())
    if end <= start:
        spans = ", ".join(
            f"{k} {s.t_ns[0] * 1e-9:.3f}–{s.t_ns[-1] * 1e-9:.3f} s" for k, s in clean.items()
        )
        raise InputError(f"the channels share no common time span ({spans})", source)
    warnings += _span_loss(clean, start, end)
    if base is not None and base not in clean:
        raise InputError(f"align.base '{base}' is not one of the mapped channels", source)
    if rate_hz is not None:
        check_rate(rate_hz, clean, start, end, source)
        step = 1e9 / rate_hz
        n = int(np.floor((end - start) / step + 1e-9)) + 1
        grid = start + np.round(np.arange(n) * step).astype(np.int64)
        base_desc = f"uniform {rate_hz:g} Hz"
    else:
        if base is None:
            base = max(
                clean,
                key=lambda k: int(
                    np.count_nonzero((clean[k].t_ns >= start) & (clean[k].t_ns <= end))
                ),
            )
        tb = clean[base].t_ns
        grid = tb[(tb >= start) & (tb <= end)]
        base_desc = f"stamps of '{base}'"
    rel = (grid - start).astype(np.float64) * 1e-9
    channels: dict[str, F64] = {}
    gaps: dict[str, float] = {}
    for name, s in clean.items():
        ts = (s.t_ns - start).astype(np.float64) * 1e-9
        periods = np.diff(ts)
        gap = (
            max_gap_s
            if max_gap_s is not None
            else 3.0 * float(np.median(periods))
            if periods.size
            else np.inf
        )
        gaps[name] = gap
        values = np.interp(rel, ts, s.values)
        if periods.size:
            # the source interval [ts[hi-1], ts[hi]] that holds each base instant
            hi = np.searchsorted(ts, rel, side="right").clip(1, ts.size - 1)
            on_sample = (ts[hi - 1] == rel) | (ts[hi] == rel)
            holes = (periods[hi - 1] > gap) & ~on_sample
            values[holes] = np.nan
            if holes.any():
                warnings.append(
                    f"channel '{name}': {int(holes.sum())} sample(s) fall in gaps longer than "
                    f"{gap:.4g} s and are undefined"
                )
        channels[name] = values
    return Signals(
        time=rel,
        channels=channels,
        source=source,
        time_origin=start * 1e-9,
        warnings=warnings,
        provenance={
            "align": {
                "base": base_desc,
                "interpolation": "linear, no extrapolation",
                "span_ns": [start, end],
                "max_gap_s": gaps,
                "samples": int(grid.size),
            }
        },
    )
