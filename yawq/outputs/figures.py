"""The time-history figure of one analysed log, in the layout of Mavros' paper.

Four panels share the time axis:

1. steer angle δ [rad] and yaw rate r [rad/s] (twin y axes), the events shaded
   in two alternating tints and numbered (labels that would overlap are thinned);
2. ε_d and ε_n [-];
3. Q = ε_d/ε_n [-], clipped to a readable range, with Q = 1, the neutral band
   1 ± ε, and where Q is unreliable or undefined shaded;
4. the state as coloured bands (under blue, neutral green, over red,
   undefined grey) with Q_s drawn over them.

On a long log (more state runs than :data:`QS_MAX_RUNS`) panels 2 and 3 show the
median of each of :data:`COLUMNS` time columns instead of every sample, with a
marker at the axis edge over every column that has values beyond the axis, and
the state band is drawn taller: it is the decided verdict, the primary view.
:func:`zoom_figure` draws one event (steer, yaw rate, a_y, ε, Q, state) for the
HTML report and the overview's zooms.

Headless: the figure is a plain :class:`matplotlib.figure.Figure` rendered by
the Agg canvas, so no display, no pyplot state and no global backend switch
are involved (importing :mod:`yawq` does not import matplotlib at all).

Long logs are decimated for drawing: above :data:`MAX_POINTS` samples each
line keeps the minimum and the maximum of every bucket of samples (about two
per pixel column), so peaks survive; state bands are built from runs of equal
value, and when there are more runs than :data:`MAX_RUNS` they are rasterised
to the majority state of each pixel column.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import display_text
from ..measures import STATES, state_index

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: Above this many samples lines are min/max-decimated for drawing.
MAX_POINTS = 200_000
#: Buckets (≈ pixel columns) used when decimating.
BUCKETS = 2_000
#: Above this many runs, state bands are rasterised per pixel column.
MAX_RUNS = 20_000
#: Q is drawn clipped to this range.
Q_RANGE = (-1.0, 3.0)

COLORS = {"under": "#1f77b4", "neutral": "#2ca02c", "over": "#d62728", "undefined": "#9e9e9e"}
STEER_C, YAW_C, ED_C, EN_C = "#333333", "#ff7f0e", "#9467bd", "#17becf"
#: events, shaded behind the overview's first panel in two alternating tints (adjacent
#: events stay apart); lavender, so neither is the uncertain yellow nor a state colour
EVENT_CS = ("#e9e2f5", "#d3c6ec")
EVENT_EDGE = "#8e7cc3"  # a thin line at each event's start and end
GREY: dict[str, Any] = {"facecolor": COLORS["undefined"], "alpha": 0.35, "lw": 0}
UNCERTAIN: dict[str, Any] = {"facecolor": "#f2c14e", "alpha": 0.45, "lw": 0}
#: at most this many zooms on events; only on logs at least ZOOM_MIN_LOG_S long
ZOOMS = 3
ZOOM_MIN_LOG_S = 30.0
ZOOM_PAD_S = 1.0  # s shown before and after a zoomed event
#: above this many state runs the band has no Q_s line (it would be a solid block)
QS_MAX_RUNS = 200
#: rows of event numbers over the first panel; a number that would overlap the one
#: before it in every row is left out (the legend says how many are shown)
LABEL_ROWS = 3
#: on a long log ε and Q are drawn as the median of each of this many time columns
COLUMNS = 700
_CODE = {name: i for i, name in enumerate(STATES)}  # under 0, neutral 1, over 2, undefined 3


# --- input normalisation ---------------------------------------------------


def _arrow_column(table: Any, name: str, what: str) -> np.ndarray | None:
    """Column ``name`` (holding ``what``: state, event, ...) as NumPy: nulls NaN, a null
    event -1 (outside events)."""
    import pyarrow as pa

    from ..arrowconv import to_bool, to_f64, to_int64, to_numpy, values

    if name not in table.column_names:
        return None
    col = table.column(name)
    if what == "state" and not pa.types.is_integer(col.type):
        return _arrow_states(col)
    if what == "event" and pa.types.is_integer(col.type):
        ints, nulls = to_int64(col)
        return np.where(nulls, -1, ints)
    if pa.types.is_boolean(col.type):
        return to_bool(col, null=False)
    if pa.types.is_timestamp(col.type):
        ints = col.cast(pa.timestamp("ns")).cast(pa.int64())
        ns = values(ints) if ints.null_count == 0 else to_f64(ints)
        return (ns - ns[0]) / 1e9 if len(ns) else ns.astype(float)
    return to_numpy(col)


def _is_integer_arrow(table: Any, name: str) -> bool:
    import pyarrow as pa

    return bool(pa.types.is_integer(table.schema.field(name).type))


def _arrow_states(col: Any) -> NDArray[np.int8]:
    """A dictionary or string state column → STATES indices, without a per-row loop."""
    import pyarrow as pa
    import pyarrow.compute as pc

    from ..arrowconv import to_int64

    undefined = _CODE["undefined"]
    out = np.full(len(col), undefined, dtype=np.int8)
    pos = 0
    for chunk in col.chunks:
        enc = chunk if pa.types.is_dictionary(chunk.type) else pc.dictionary_encode(chunk)
        names = enc.dictionary.to_pylist()
        lut = np.array([_CODE.get(n, undefined) for n in names] + [undefined], dtype=np.int8)
        idx, nulls = to_int64(enc.indices)
        idx = np.where(nulls, len(names), idx)
        out[pos : pos + len(chunk)] = lut[idx]
        pos += len(chunk)
    return out


def _state_codes(values: Any) -> NDArray[np.int8]:
    """Any state representation → STATES indices (0 under … 3 undefined)."""
    arr = np.asarray(values)
    if arr.dtype.kind in "iu":
        return state_index(arr)
    if arr.dtype.kind in "OUS":
        uniq, inv = np.unique(arr.astype(str), return_inverse=True)
        lut = np.array([_CODE.get(u, _CODE["undefined"]) for u in uniq], dtype=np.int8)
        return lut[inv.reshape(arr.shape)]
    raise TypeError(f"cannot interpret a state column of dtype {arr.dtype}")


def _columns(data: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """(columns as numpy arrays, metadata) from a Table, a Result or a mapping."""
    meta: dict[str, Any] = {}
    cols: dict[str, Any] = {}
    states: NDArray[np.int8] | None = None
    names = ("time", "steer", "yaw_rate", "eps_d", "eps_n", "q", "q_s", "q_reliable", "state",
             "confidence", "event")  # fmt: skip
    if hasattr(data, "signals") and hasattr(data, "q_s"):  # a pipeline Result
        sig = data.signals
        cols = {
            "time": sig.time,
            "steer": sig.get("steer"),
            "yaw_rate": sig.get("yaw_rate"),
            "eps_d": data.eps_d,
            "eps_n": data.eps_n,
            "q": data.q,
            "q_s": data.q_s,
            "q_reliable": data.q_reliable,
            "state": data.state,
            "confidence": data.confidence,
            "event": None if data.events is None else data.events.sample_event,
            "ay": _lateral_acc(data.forces.front, data.forces.rear, data.vehicle.mass),
        }
        meta = {"file": sig.source, "epsilon": data.options.epsilon, "vehicle": data.vehicle.name}
    elif hasattr(data, "column_names") and hasattr(data, "schema"):  # a pyarrow Table
        from .annotated import yawq_columns

        named = yawq_columns(data)
        for n in names:
            cols[n] = _arrow_column(data, named[n], n) if n in named else None
        cols["ay"] = _table_lateral_acc(data, named)
        if cols["state"] is not None and not _is_integer_arrow(data, named["state"]):
            states = cols.pop("state")  # already STATES indices
        raw = data.schema.metadata or {}
        src = raw.get(b"yawq.source")
        eps = raw.get(b"yawq.epsilon")
        if src:
            meta["file"] = src.decode("utf-8", "replace")
        if eps:
            with contextlib.suppress(ValueError):
                meta["epsilon"] = float(eps.decode())
        with contextlib.suppress(KeyError, ValueError, TypeError, AttributeError):
            meta["vehicle"] = json.loads(raw[b"yawq.settings"])["vehicle"]["name"]
    elif isinstance(data, Mapping):
        cols = {n: data.get(n) for n in (*names, "ay")}
    else:
        raise TypeError("figure() takes a pyarrow Table, a yawq Result or a dict of arrays")

    if cols.get("time") is None or (states is None and cols.get("state") is None):
        raise ValueError("figure() needs at least the columns 'time' and 'state'")
    out: dict[str, np.ndarray] = {"time": np.asarray(cols["time"], dtype=np.float64)}
    size = out["time"].size
    out["state"] = states if states is not None else _state_codes(cols["state"])
    for c in ("steer", "yaw_rate", "ay", "eps_d", "eps_n", "q"):
        v = cols.get(c)
        out[c] = np.full(size, np.nan) if v is None else np.asarray(v, dtype=np.float64)
    qs = cols.get("q_s")
    if qs is None:  # derive from the state
        qs = np.array([-1.0, 0.0, 1.0, np.nan])[out["state"]]
    out["q_s"] = np.asarray(qs, dtype=np.float64)
    rel = cols.get("q_reliable")
    out["q_reliable"] = np.ones(size, bool) if rel is None else np.asarray(rel, dtype=bool)
    conf = cols.get("confidence")
    out["confidence"] = np.full(size, np.nan) if conf is None else np.asarray(conf, np.float64)
    ev = cols.get("event")
    out["event"] = np.full(size, -1, np.int64) if ev is None else np.asarray(ev, np.int64)
    for c, v in out.items():
        if v.shape != (size,):
            raise ValueError(f"column '{c}' has {v.size} values, 'time' has {size}")
    return out, meta


def _lateral_acc(front: Any, rear: Any, mass: Any) -> np.ndarray | None:
    """a_y = (F_yf + F_yr)/m, the lateral acceleration the events are found on."""
    if front is None or rear is None or not isinstance(mass, int | float) or mass <= 0:
        return None
    with np.errstate(invalid="ignore"):
        return (np.asarray(front, np.float64) + np.asarray(rear, np.float64)) / float(mass)


def _table_lateral_acc(table: Any, named: dict[str, str]) -> np.ndarray | None:
    """An annotated table's a_y: from its axle forces and the vehicle's mass in its
    metadata (as the analysis had it), else its ``ay`` channel (``named``: the column
    of each role, :func:`yawq.outputs.annotated.yawq_columns`)."""
    from ..io.tabular import META_VEHICLE

    def col(role: str) -> np.ndarray | None:
        return _arrow_column(table, named[role], role) if role in named else None

    mass = None
    with contextlib.suppress(KeyError, ValueError, TypeError, AttributeError):
        mass = json.loads((table.schema.metadata or {})[META_VEHICLE.encode()])["mass"]
    ay = _lateral_acc(col("fy_front"), col("fy_rear"), mass)
    return ay if ay is not None else col("ay")


# --- vectorised helpers ----------------------------------------------------


def runs(codes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Maximal runs of equal value: (first index, first index of the next run, value)."""
    n = codes.size
    if n == 0:
        e = np.zeros(0, dtype=np.int64)
        return e, e, codes[:0]
    starts = np.flatnonzero(np.concatenate(([True], codes[1:] != codes[:-1])))
    nxt = np.concatenate((starts[1:], [n - 1]))
    return starts, nxt, codes[starts]


def _spans(
    time: np.ndarray, codes: np.ndarray, ncodes: int
) -> dict[int, list[tuple[float, float]]]:
    """Per code, the (x0, width) of its bands; a band runs from its first sample to the
    first sample of the next run (the last to the last sample), as segments do."""
    n = time.size
    out: dict[int, list[tuple[float, float]]] = {}
    if n == 0:
        return out
    starts, nxt, vals = runs(codes)
    if starts.size > MAX_RUNS and n > 1 and time[-1] > time[0]:
        # rasterise: majority value of each pixel column
        t0, t1 = time[0], time[-1]
        col = np.minimum(((time - t0) / (t1 - t0) * BUCKETS).astype(np.int64), BUCKETS - 1)
        counts = np.bincount(col * ncodes + codes.astype(np.int64), minlength=BUCKETS * ncodes)
        counts = counts.reshape(BUCKETS, ncodes)
        present = counts.sum(axis=1) > 0
        major = counts.argmax(axis=1)
        edges = t0 + (t1 - t0) * np.arange(BUCKETS + 1) / BUCKETS
        # empty columns take the value of the previous non-empty one
        fill = np.maximum.accumulate(np.where(present, np.arange(BUCKETS), 0))
        major = major[fill]
        cs, _, cv = runs(major)
        x0 = edges[cs]
        x1 = np.concatenate((edges[cs[1:]], [edges[-1]]))
        vals = cv
    else:
        x0, x1 = time[starts], time[nxt]
    for code in np.unique(vals):
        m = vals == code
        out[int(code)] = list(zip(x0[m], (x1 - x0)[m], strict=True))
    return out


def decimate(
    time: np.ndarray, y: np.ndarray, buckets: int = BUCKETS
) -> tuple[np.ndarray, np.ndarray]:
    """Min and max of each of ``buckets`` equal runs of samples, in time order.

    Returns the input unchanged when it has at most :data:`MAX_POINTS` samples.
    NaN samples are ignored; a bucket of NaN only stays a gap.
    """
    n = y.size
    if n <= MAX_POINTS:
        return time, y
    k = math.ceil(n / buckets)
    nb = math.ceil(n / k)
    pad = nb * k - n
    yp = np.concatenate((y, np.full(pad, np.nan))).reshape(nb, k)
    nan = np.isnan(yp)
    lo = np.where(nan, np.inf, yp).argmin(axis=1)
    hi = np.where(nan, -np.inf, yp).argmax(axis=1)
    first = np.minimum(lo, hi)
    second = np.maximum(lo, hi)
    base = np.arange(nb) * k
    idx = np.minimum(np.stack((base + first, base + second), axis=1).ravel(), n - 1)
    yy = y[idx].copy()
    empty = np.repeat(nan.all(axis=1), 2)
    yy[empty] = np.nan
    return time[idx], yy


# --- drawing ---------------------------------------------------------------


def _robust_limits(
    *series: np.ndarray, share: float = 0.99
) -> tuple[tuple[float, float] | None, bool]:
    """y limits covering the central ``share`` of the values when a few spikes
    dominate the range."""
    vals = np.concatenate([s[np.isfinite(s)] for s in series])
    if vals.size == 0:
        return None, False
    lo, hi = float(vals.min()), float(vals.max())
    tail = 50.0 * (1.0 - share)
    plo, phi = (float(x) for x in np.percentile(vals, (tail, 100.0 - tail)))
    plo, phi = min(plo, 0.0), max(phi, 1.0)
    if hi - lo <= 3 * (phi - plo):
        return None, False
    pad = 0.08 * (phi - plo)
    return (plo - pad, phi + pad), True


def _zero_aligned(*series: np.ndarray, pad: float = 0.06) -> list[tuple[float, float]]:
    """y limits for twin axes that all include 0 with the zero lines at one height."""
    ext = []
    for y in series:
        f = y[np.isfinite(y)]
        lo, hi = (float(f.min()), float(f.max())) if f.size else (0.0, 0.0)
        a, b = max(-lo, 0.0), max(hi, 0.0)
        if a + b == 0:
            a = b = 1.0
        ext.append((a, b))
    p = max(a / (a + b) for a, b in ext)  # zero position, a fraction from the bottom
    out = []
    for a, b in ext:
        span = max(a / p if p > 0 else 0.0, b / (1 - p) if p < 1 else 0.0)
        lo, hi = -p * span, (1 - p) * span
        m = pad * (hi - lo)
        out.append((lo - m, hi + m))
    return out


def _break_poles(
    t: np.ndarray, y: np.ndarray, lo: float, hi: float
) -> tuple[np.ndarray, np.ndarray]:
    """Clip ``y`` to [lo, hi] and break the line where it jumps from one bound to the
    other (Q passing through a pole as ε_n changes sign), instead of drawing a wall."""
    c = np.clip(y, lo, hi)
    if c.size < 2:
        return t, c
    jump = ((c[:-1] <= lo) & (c[1:] >= hi)) | ((c[:-1] >= hi) & (c[1:] <= lo))
    at = np.flatnonzero(jump) + 1
    if at.size == 0:
        return t, c
    return np.insert(t, at, t[at]), np.insert(c, at, np.nan)


def _shade(ax: Axes, spans: list[tuple[float, float]], **kw: Any) -> None:
    if spans:
        ax.broken_barh(spans, (0, 1), transform=ax.get_xaxis_transform(), **kw)


def _legend(ax: Axes, handles: list[Any]) -> None:
    """One row of legend entries just above the panel, outside the data."""
    ax.legend(
        handles=handles,
        loc="lower left",
        bbox_to_anchor=(0.0, 1.0),
        ncols=len(handles),
        fontsize=8,
        frameon=False,
        borderaxespad=0.1,
        handlelength=1.8,
    )


def _event_table(
    t: np.ndarray, state: np.ndarray, event: np.ndarray
) -> list[tuple[int, float, float, float]]:
    """(event, start, end, over-steer seconds) of every event, from the per-sample columns.

    The over-steer time is the summary's (:mod:`yawq.events`): Σ time[i+1] − time[i]
    over the event's over-steer samples but its last one (a sample lasts until the
    next; the event ends at its last sample)."""
    inside = event >= 0
    if t.size < 2 or not inside.any():
        return []
    dur = np.concatenate((np.diff(t), [0.0]))
    ids = event[inside]
    k = int(ids.max()) + 1
    idx = np.flatnonzero(inside)
    first = np.full(k, -1, np.int64)
    last = np.full(k, -1, np.int64)
    first[ids[::-1]] = idx[::-1]
    last[ids] = idx
    step = dur[inside]
    step[np.searchsorted(idx, last[last >= 0])] = 0.0  # the event's last sample lasts 0
    over = np.bincount(
        ids, weights=np.where(state[inside] == _CODE["over"], step, 0.0), minlength=k
    )
    return [
        (e, float(t[first[e]]), float(t[last[e]]), float(over[e]))
        for e in range(k)
        if first[e] >= 0
    ]


def _masked(y: np.ndarray, keep: np.ndarray) -> np.ndarray:
    return np.where(keep, y, np.nan)


def column_stats(
    t: np.ndarray, y: np.ndarray, columns: int = COLUMNS, min_share: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(column centre, median, minimum, maximum) of the finite values of ``y`` in each
    of ``columns`` equal time columns (NaN where a column has none), vectorised: one
    sort by (column, value). The median only of columns whose finite values are at
    least ``min_share`` of their samples: a column a defined stretch only grazes at its
    edge (ε_n fading through 0) keeps its minimum and maximum, not a median."""
    if t.size < 2 or not t[-1] > t[0]:
        e = np.zeros(0)
        return e, e, e, e
    t0, t1 = float(t[0]), float(t[-1])
    col = np.minimum(((t - t0) / (t1 - t0) * columns).astype(np.int64), columns - 1)
    ok = np.isfinite(y)
    c, v = col[ok], y[ok]
    order = np.lexsort((v, c))
    v = v[order]
    cnt = np.bincount(c, minlength=columns)
    start = np.cumsum(cnt) - cnt
    has = cnt > 0
    med, lo, hi = (np.full(columns, np.nan) for _ in range(3))
    s, k = start[has], cnt[has]
    lo[has] = v[s]
    hi[has] = v[s + k - 1]
    full = has & (cnt >= min_share * np.bincount(col, minlength=columns))
    s, k = start[full], cnt[full]
    med[full] = 0.5 * (v[s + (k - 1) // 2] + v[s + k // 2])
    centre = t0 + (np.arange(columns) + 0.5) * (t1 - t0) / columns
    return centre, med, lo, hi


#: on a long log, a column's median is drawn when at least this share of its samples has
#: a value (ε where the state is defined, Q where reliable)
COLUMN_MIN_SHARE = 0.25


def _run_starts(m: np.ndarray) -> np.ndarray:
    """Indices where a run of True in ``m`` starts."""
    return np.flatnonzero(m & ~np.concatenate(([False], m[:-1])))


def _clip_marks(
    ax: Axes, t: np.ndarray, lo_v: np.ndarray, hi_v: np.ndarray, lim: tuple[float, float],
    color: str, every: bool = False,
) -> None:  # fmt: skip
    """▲ on the upper edge where values go above the axis, ▼ on the lower where below:
    at every column (``every``) or at the start of each such run of samples."""
    lo, hi = lim
    with np.errstate(invalid="ignore"):
        up, down = hi_v > hi, lo_v < lo
    for m, y, mk in ((up, hi, "^"), (down, lo, "v")):
        at = np.flatnonzero(m) if every else _run_starts(m)
        if at.size:
            ax.plot(t[at], np.full(at.size, y), ls="none", marker=mk, ms=3.5, color=color,
                    clip_on=False, zorder=5)  # fmt: skip


def _interior_limits(
    *series: np.ndarray, share: float = 0.96, pad: float = 0.15
) -> tuple[float, float] | None:
    """y limits covering the central ``share`` of the values (and 0), padded: a few
    spikes at an event's edges (ε_n through 0 as the slip sum fades) do not set them."""
    vals = np.concatenate([s[np.isfinite(s)] for s in series])
    if vals.size == 0:
        return None
    tail = 50.0 * (1.0 - share)
    lo, hi = (float(x) for x in np.percentile(vals, (tail, 100.0 - tail)))
    lo, hi = min(lo, 0.0), max(hi, 0.0)
    if hi - lo <= 0:
        lo, hi = lo - 1.0, hi + 1.0
    m = pad * (hi - lo)
    return lo - m, hi + m


def _draw_eps(
    ax: Axes, t: np.ndarray, cols: dict[str, np.ndarray], defined: np.ndarray, share: float,
    columns: bool = False, lim: tuple[float, float] | None = None,
) -> str:  # fmt: skip
    """ε_d and ε_n where the state is defined, on a robust scale (the central
    ``share`` of the values when spikes dominate, or ``lim``); with ``columns`` the
    median of each time column. Returns what the axis label should add ("" if every
    value is on the axis)."""
    ed, en = _masked(cols["eps_d"], defined), _masked(cols["eps_n"], defined)
    ax.axhline(0.0, color="0.6", lw=0.6)
    if columns:
        stats = [column_stats(t, y, min_share=COLUMN_MIN_SHARE) for y in (ed, en)]
        if lim is None:
            lim = _interior_limits(*(s[1] for s in stats), share=share, pad=0.08)
        for (tc, med, lo, hi), ls in zip(stats, ("-", "--"), strict=True):
            color = ED_C if ls == "-" else EN_C
            if lim is not None:
                ax.plot(tc, np.clip(med, *lim), color=color, lw=1.1, ls=ls)
                _clip_marks(ax, tc, lo, hi, lim, color, every=True)
        if lim is not None:
            ax.set_ylim(*lim)
        step = (t[-1] - t[0]) / COLUMNS if t.size > 1 else 0.0
        return f"\n(median per {step:.2g} s; ▲▼ beyond)"
    given = lim is not None
    trimmed = False
    if lim is None:
        lim, trimmed = _robust_limits(ed, en, share=share)
    for y, ls in ((ed, "-"), (en, "--")):
        color = ED_C if ls == "-" else EN_C
        ty, yy = decimate(t, y)
        if lim is not None:  # no walls where ε_n passes through its pole
            ty, yy = _break_poles(ty, yy, *lim)
            _clip_marks(ax, t, y, y, lim, color)
        ax.plot(ty, yy, color=color, lw=1.1, ls=ls)
    if lim is not None:
        ax.set_ylim(*lim)
    if given:
        return "\n(scaled to the event; ▲▼ beyond)"
    return f"\n(central {100 * share:.0f} %; ▲▼ beyond)" if trimmed else ""


def _draw_q(
    ax: Axes, t: np.ndarray, cols: dict[str, np.ndarray], eps: float | None, unreliable: bool,
    columns: bool = False,
) -> None:  # fmt: skip
    """Q where defined (and, if ``unreliable``, in grey where unreliable), the
    neutral band, undefined and uncertain time shaded; with ``columns`` the median
    of the reliable Q of each time column, ▲▼ where a column has Q beyond the range."""
    state = cols["state"]
    undefined = state == _CODE["undefined"]
    uncertain = undefined & np.isfinite(cols["confidence"])
    shade = np.where(uncertain, 1, undefined.astype(np.int8) * 2).astype(np.int8)
    spans = _spans(t, shade, 3)
    _shade(ax, spans.get(2, []), **GREY)
    _shade(ax, spans.get(1, []), **UNCERTAIN)
    qlo, qhi = Q_RANGE
    if eps:
        ax.axhspan(1 - eps, 1 + eps, color=COLORS["neutral"], alpha=0.2, lw=0)
    ax.axhline(1.0, color=COLORS["neutral"], lw=1.0, ls="--")
    q = _masked(cols["q"], ~undefined)
    rel = cols["q_reliable"]
    if columns:
        tc, med, lo, hi = column_stats(t, _masked(q, rel), min_share=COLUMN_MIN_SHARE)
        ax.plot(tc, np.clip(med, qlo, qhi), color="black", lw=1.1)
        _clip_marks(ax, tc, lo, hi, Q_RANGE, "black", every=True)
    else:
        for keep, color in ((~rel, "0.65"), (rel, "black")):
            if color != "black" and not unreliable:
                continue
            tq, qq = decimate(t, _masked(q, keep))
            ax.plot(*_break_poles(tq, qq, qlo, qhi), color=color, lw=1.1)
    ax.set_ylim(qlo - 0.1, qhi + 0.1)


def _draw_band(ax: Axes, t: np.ndarray, state: np.ndarray, q_s: np.ndarray | None) -> None:
    """The state as coloured bands (and Q_s over them when given)."""
    bands = _spans(t, state, 4)
    for s, code in _CODE.items():
        _shade(ax, bands.get(code, []), facecolor=COLORS[s], alpha=0.6, lw=0)
    if q_s is not None:
        tq, qs = decimate(t, q_s)
        ax.plot(tq, qs, color="black", lw=1.2, drawstyle="steps-post")
        ax.set_ylim(-1.5, 1.5)
        ax.set_yticks([-1, 0, 1], ["−1 under", "0 neutral", "+1 over"])
    else:
        ax.set_yticks([])


def label_rows(
    events: list[tuple[int, float, float]], t0: float, t1: float, width_px: float,
    rows: int = LABEL_ROWS, char_px: float = 5.5, gap_px: float = 3.0,
) -> list[int | None]:  # fmt: skip
    """The row (0 at the top) of each event's number over an axis ``width_px`` wide,
    first fit: the number goes into the first row where it clears the one before it;
    None where it fits in no row (thinned)."""
    s_per_px = (t1 - t0) / width_px if width_px > 0 and t1 > t0 else 0.0
    end = [-math.inf] * rows
    out: list[int | None] = []
    for e, a, b in events:
        c = 0.5 * (a + b)
        half = 0.5 * (len(str(e)) * char_px + gap_px) * s_per_px
        row = next((r for r in range(rows) if c - half >= end[r]), None)
        if row is not None:
            end[row] = c + half
        out.append(row)
    return out


def _shade_events(ax: Axes, events: list[tuple[int, float, float, float]]) -> None:
    """Events in two alternating tints, a thin line at each start and end."""
    for k, tint in enumerate(EVENT_CS):
        _shade(ax, [(a, b - a) for i, (_, a, b, _) in enumerate(events) if i % 2 == k],
               facecolor=tint, lw=0)  # fmt: skip
    if events:
        edges = np.array([(a, b) for _, a, b, _ in events]).ravel()
        ax.vlines(edges, 0, 1, transform=ax.get_xaxis_transform(), color=EVENT_EDGE, lw=0.5)


ROW_STEP = 0.085  # axes fraction between two rows of event numbers


def figure(
    data: Any, title: str | None = None, epsilon: float | None = None, zooms: bool = True
) -> Figure:
    """The figure of one analysed log: an overview of the whole log and, for a long
    log with events (and ``zooms``), zooms on the (up to :data:`ZOOMS`) events with the
    most over-steer.

    The overview's four panels share the time axis: steer and yaw rate (events
    shaded in alternating tints and numbered); ε_d and ε_n where defined, on a robust
    scale; Q where defined (grey where unreliable), clipped, with the neutral band
    1 ± ε and undefined time shaded — in yellow where the verdict was within the
    noise (uncertain); the state as a coloured band under the time axis (with Q_s
    over it on a short log). On a long log ε and Q are the median of each time
    column, with ▲▼ on the axis edge where a column has values beyond it.

    ``data``: the annotated table (:func:`yawq.outputs.annotated.annotated_table`, or
    the ``*.yawq.parquet`` read back), a :class:`yawq.pipeline.Result`, or a
    dict of arrays with the columns time, steer, yaw_rate, ay, eps_d, eps_n, q,
    q_s, q_reliable, state (names ``under``/``neutral``/``over``/
    ``undefined``, or the integer codes of :mod:`yawq.measures`), confidence
    and event. Only time and state are required. ``title`` defaults to the
    source file in the table's metadata; ``epsilon`` (for the neutral band) to
    the recorded ε.
    """
    from matplotlib.figure import Figure

    cols, meta = _columns(data)
    t = cols["time"]
    n = t.size
    eps = epsilon if epsilon is not None else meta.get("epsilon")
    name = display_text(str(title or meta.get("file") or "yawq"))  # one line, drawable
    state = cols["state"]
    defined = state != _CODE["undefined"]
    duration = float(t[-1] - t[0]) if n > 1 else 0.0
    events = _event_table(t, state, cols["event"])
    chosen = sorted((e for e in events if e[3] > 0), key=lambda e: -e[3])[:ZOOMS]
    chosen = sorted(chosen) if zooms and duration >= ZOOM_MIN_LOG_S else []
    long_log = runs(state)[0].size > QS_MAX_RUNS
    columns = long_log and n > 2 * COLUMNS

    fig = Figure(figsize=(11, 16 if chosen else 10.5), dpi=100, layout="constrained")
    top: Any = fig
    bottom: Any = None
    if chosen:
        parts: Any = fig.subfigures(2, 1, height_ratios=[2.6, 1.45])
        top, bottom = parts[0], parts[1]
    ax1, ax2, ax3, ax4 = top.subplots(
        4, 1, sharex=True, gridspec_kw={"height_ratios": [1, 1, 1.1, 0.45 if long_log else 0.55]}
    )
    sub = [f"{n:,} samples"]
    if meta.get("vehicle"):
        sub.insert(0, str(meta["vehicle"]))
    if eps:
        sub.append(f"ε = {eps:g}")
    if n > MAX_POINTS:
        sub.append(f"lines drawn as min/max of every {math.ceil(n / BUCKETS):,} samples")
    if events:
        sub.append(f"{len(events)} event(s)")
    fig.suptitle(f"{name}\n{', '.join(sub)}", fontsize=11)

    t0, t1 = (float(t[0]), float(t[-1])) if n else (0.0, 1.0)
    _panel_steer(ax1, t, cols, events, t0, t1)
    _panel_eps(ax2, t, cols, defined, long_log, columns)
    _panel_q(ax3, t, cols, eps, long_log, columns, duration)
    _panel_state(ax4, t, state, cols, long_log)
    for ax in (ax1, ax2, ax3, ax4):
        ax.grid(True, color="0.9", lw=0.6)
        ax.set_axisbelow(True)
    if n:
        ax4.set_xlim(t0, t1 if t1 > t0 else t0 + 1.0)
    if bottom is not None:
        _zooms(bottom, chosen, t, cols, eps)
    return fig


def _panel_steer(
    ax1: Any, t: np.ndarray, cols: dict[str, Any], events: list[Any], t0: float, t1: float
) -> None:
    """Panel 1: steer and yaw rate, zero lines aligned, events shaded and numbered."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    ax1b = ax1.twinx()
    _shade_events(ax1, events)
    rows = label_rows([(e, a, b) for e, a, b, _ in events], t0, t1, 0.8 * 11 * 100)
    for (e, a, b, _over), r in zip(events, rows, strict=True):
        if r is not None:
            ax1.text((a + b) / 2, 0.985 - r * ROW_STEP, str(e), transform=ax1.get_xaxis_transform(),
                     ha="center", va="top", fontsize=7, color="0.2")  # fmt: skip
    used = max((r for r in rows if r is not None), default=-1) + 1
    ax1.axhline(0.0, color="0.6", lw=0.6)
    ax1.plot(*decimate(t, cols["steer"]), color=STEER_C, lw=1.2)
    ax1b.plot(*decimate(t, cols["yaw_rate"]), color=YAW_C, lw=1.2)
    head = 1.0 - (used * ROW_STEP + 0.02 if used else 0.0)  # the numbers' rows stay clear
    for ax, (lo, hi) in zip((ax1, ax1b), _zero_aligned(cols["steer"], cols["yaw_rate"]),
                            strict=True):  # fmt: skip
        ax.set_ylim(lo, lo + (hi - lo) / head)
    ax1.set_ylabel(r"steer $\delta$ [rad]")
    ax1b.set_ylabel(r"yaw rate $r$ [rad/s]", color=YAW_C)
    ax1b.tick_params(axis="y", colors=YAW_C)
    handles1: list[Artist] = [
        Line2D([], [], color=STEER_C, lw=1.2, label=r"steer $\delta$ (left)"),
        Line2D([], [], color=YAW_C, lw=1.2, label=r"yaw rate $r$ (right)"),
    ]
    if events:
        shown = sum(r is not None for r in rows)
        thinned = "" if shown == len(events) else f", {shown} of {len(events)} numbers shown"
        handles1.append(
            Patch(facecolor=EVENT_CS[0], edgecolor=EVENT_EDGE, label=f"event (numbered{thinned})")
        )
    _legend(ax1, handles1)


def _panel_eps(
    ax2: Any, t: np.ndarray, cols: dict[str, Any], defined: np.ndarray, long_log: bool,
    columns: bool,
) -> None:  # fmt: skip
    """Panel 2: ε_d and ε_n where defined."""
    from matplotlib.lines import Line2D

    share = 0.95 if long_log else 0.99
    how = _draw_eps(ax2, t, cols, defined, share, columns=columns)
    ax2.set_ylabel(r"$\varepsilon$ [-]" + how)
    eps_handles: list[Artist] = [
        Line2D([], [], color=ED_C, lw=1.3, label=r"$\varepsilon_d$ dynamic (eq. 1)"),
        Line2D([], [], color=EN_C, lw=1.3, ls="--", label=r"$\varepsilon_n$ neutral (eq. 15)"),
    ]
    if how:
        eps_handles.append(_beyond())
    _legend(ax2, eps_handles)


def _panel_q(
    ax3: Any, t: np.ndarray, cols: dict[str, Any], eps: float | None, long_log: bool,
    columns: bool, duration: float,
) -> None:  # fmt: skip
    """Panel 3: Q, the neutral band, undefined and uncertain time."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    _draw_q(ax3, t, cols, eps, unreliable=not long_log, columns=columns)
    qlo, qhi = Q_RANGE
    per = f"median per {duration / COLUMNS:.2g} s, " if columns else ""
    ax3.set_ylabel(
        r"$Q = \varepsilon_d/\varepsilon_n$ [-]" + f"\n({per}clipped to {qlo:g}…{qhi:g})"
    )
    handles3: list[Artist] = [
        Line2D([], [], color="black", lw=1.2, label="Q (reliable)" if long_log else "Q"),
        Line2D(
            [],
            [],
            color="0.65",
            lw=1.2,
            label="Q unreliable (|ε_n| small or signs differ)"
            + (": in the zooms" if long_log else ""),
        ),
        Line2D([], [], color=COLORS["neutral"], ls="--", label="Q = 1 (neutral)"),
        Patch(**UNCERTAIN, label="uncertain (within the noise)"),
        Patch(**GREY, label="undefined"),
    ]
    if eps:
        handles3.insert(3, Patch(facecolor=COLORS["neutral"], alpha=0.2, label="1 ± ε"))
    _legend(ax3, handles3)


def _panel_state(
    ax4: Any, t: np.ndarray, state: np.ndarray, cols: dict[str, Any], long_log: bool
) -> None:
    """Panel 4: the state band under the time axis (Q_s over it on a short log)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    _draw_band(ax4, t, state, None if long_log else cols["q_s"])
    ax4.set_ylabel("state" if long_log else r"state, $Q_s$ [-]", rotation=0 if long_log else 90,
                   ha="right" if long_log else "center", va="center")  # fmt: skip
    ax4.set_xlabel(r"time $t$ [s]")
    handles4: list[Artist] = [Patch(facecolor=COLORS[s], alpha=0.6, label=s) for s in STATES]
    if not long_log:
        handles4.append(Line2D([], [], color="black", lw=1.2, label=r"$Q_s$"))
    _legend(ax4, handles4)


def _zooms(
    bottom: Any, chosen: list[Any], t: np.ndarray, cols: dict[str, Any], eps: float | None
) -> None:
    """The zooms under the overview, one column per chosen event."""
    bottom.suptitle("the events with the most over-steer", fontsize=10)
    axes = bottom.subplots(len(ZOOM_RATIOS), len(chosen), squeeze=False, sharex="col",
                           gridspec_kw={"height_ratios": ZOOM_RATIOS})  # fmt: skip
    for j, (e, a, b, over) in enumerate(chosen):
        _draw_zoom(list(axes[:, j]), _zoom_axes(list(axes[:, j]), left=j == 0,
                   right=j == len(chosen) - 1), t, cols, eps, a, b)  # fmt: skip
        axes[0, j].set_title(
            f"event {e}: {a:.2f}–{b:.2f} s\nover-steer total in the event {over:.2f} s",
            fontsize=9,
        )


def _beyond() -> Any:
    """The legend entry of the ▲▼ marks."""
    from matplotlib.lines import Line2D

    return Line2D([], [], ls="none", marker="^", ms=4, color="0.3", label="▲▼ beyond the axis")


#: the rows of a zoom: steer and yaw rate, a_y, ε, Q, state
ZOOM_RATIOS = [1.0, 0.75, 1.0, 1.0, 0.3]
AY_C = "#8c564b"


def _zoom_axes(axs: list[Axes], *, left: bool = True, right: bool = True) -> Axes:
    """Set up a column of five zoom axes (labels, ticks, grid); returns the yaw-rate
    twin of the first. The data go in with :func:`_draw_zoom`. Plain text, no
    mathtext: a zoom is drawn once per event, and mathtext is parsed at every draw."""
    a1, a2, a3, a4, a5 = axs
    a1b = a1.twinx()
    a1b.tick_params(axis="y", colors=YAW_C, labelsize=8)
    from matplotlib.ticker import MaxNLocator

    for ax in (*axs[:4], a1b):  # few y ticks: each is text drawn again for every event
        ax.yaxis.set_major_locator(MaxNLocator(nbins=4))
    for ax in axs:
        ax.tick_params(labelsize=8)
    for ax in axs[:4]:
        ax.grid(True, color="0.9", lw=0.6)
        ax.set_axisbelow(True)
    a5.set_xlabel("t [s]", fontsize=9)
    if left:
        a1.set_ylabel("δ [rad]", fontsize=9)
        a2.set_ylabel("a_y [m/s²]", fontsize=9)
        a3.set_ylabel("ε [-]", fontsize=9)
        a4.set_ylabel("Q [-]", fontsize=9)
    if right:
        a1b.set_ylabel("r [rad/s]", color=YAW_C, fontsize=9)
    return a1b


def _draw_zoom(
    axs: list[Axes], a1b: Axes, t: np.ndarray, cols: dict[str, np.ndarray],
    eps: float | None, a: float, b: float,
) -> None:  # fmt: skip
    """One event [a, b] ± ZOOM_PAD_S down a column of five axes (:func:`_zoom_axes`):
    steer and yaw rate, a_y, ε (scaled to the event's own values, ▲▼ beyond), Q,
    the state band. Every limit is set here, so the axes can be cleared of their
    data and drawn again for the next event."""
    lo = int(np.searchsorted(t, a - ZOOM_PAD_S))
    hi = int(np.searchsorted(t, b + ZOOM_PAD_S, side="right"))
    tw = t[lo:hi]
    cw = {k: v[lo:hi] for k, v in cols.items()}
    defined = cw["state"] != _CODE["undefined"]
    a1, a2, a3, a4, a5 = axs
    for ax in (a1, a2, a3):
        ax.axvspan(a, b, facecolor=EVENT_CS[0], lw=0, zorder=0)
    for ax in (a1, a2):
        ax.axhline(0.0, color="0.6", lw=0.6)
    a1.plot(tw, cw["steer"], color=STEER_C, lw=1.1)
    a1b.plot(tw, cw["yaw_rate"], color=YAW_C, lw=1.1)
    for ax, yl in zip((a1, a1b), _zero_aligned(cw["steer"], cw["yaw_rate"]), strict=True):
        ax.set_ylim(*yl)
    a2.plot(tw, cw["ay"], color=AY_C, lw=1.1)
    a2.set_ylim(*_zero_aligned(cw["ay"])[0])
    inside = (tw >= a) & (tw <= b) & defined
    lim = _interior_limits(cw["eps_d"][inside], cw["eps_n"][inside])
    _draw_eps(a3, tw, cw, defined, 0.99, lim=lim)
    if lim is None:
        a3.set_ylim(-1.0, 1.0)
    _draw_q(a4, tw, cw, eps, unreliable=True)
    _draw_band(a5, tw, cw["state"], None)
    a5.set_ylim(0.0, 1.0)
    for ax in axs:
        ax.axvline(a, color=EVENT_EDGE, lw=0.8)
        ax.axvline(b, color=EVENT_EDGE, lw=0.8)
    if tw.size > 1:
        a5.set_xlim(float(tw[0]), float(tw[-1]))


def _clear_data(ax: Axes) -> None:
    """Remove the lines, collections and patches of an axes, keep its set-up."""
    for artist in [*ax.lines, *ax.collections, *ax.patches]:
        artist.remove()


def _rgba(color: str, alpha: float = 1.0) -> str:
    """A matplotlib colour as CSS ``rgba(…)``."""
    from matplotlib.colors import to_rgba

    r, g, b, a = to_rgba(color, alpha)
    return f"rgba({round(255 * r)}, {round(255 * g)}, {round(255 * b)}, {a:.2f})"


def zoom_legend() -> list[tuple[str, str, str]]:
    """What the zooms of :func:`zoom_pngs` draw, as (label, kind, CSS colour) with kind
    ``line``, ``dashed``, ``marker`` or ``patch``: the HTML report shows it once over
    all zooms (a legend in every PNG costs a third of its drawing time)."""
    return [
        ("steer δ", "line", _rgba(STEER_C)),
        ("yaw rate r (right axis)", "line", _rgba(YAW_C)),
        ("a_y = (F_yf + F_yr)/m", "line", _rgba(AY_C)),
        ("ε_d", "line", _rgba(ED_C)),
        ("ε_n", "dashed", _rgba(EN_C)),
        ("▲▼ beyond the axis", "marker", _rgba("0.3")),
        ("the event", "patch", _rgba(EVENT_CS[0])),
        ("Q", "line", _rgba("black")),
        ("Q unreliable", "line", _rgba("0.65")),
        ("1 ± ε", "patch", _rgba(COLORS["neutral"], 0.2)),
        (
            "uncertain (within the noise)",
            "patch",
            _rgba(UNCERTAIN["facecolor"], UNCERTAIN["alpha"]),
        ),
        ("undefined", "patch", _rgba(GREY["facecolor"], GREY["alpha"])),
        *((s, "patch", _rgba(COLORS[s], 0.6)) for s in STATES[:3]),
    ]


def zoom_pngs(
    data: Any, spans: Sequence[tuple[int, float, float, str]], epsilon: float | None = None,
    dpi: int = 100,
) -> dict[int, bytes]:  # fmt: skip
    """One PNG per event: ``spans`` are (event number, start, end, title); each figure
    shows the event ± :data:`ZOOM_PAD_S` as the overview's zooms do (steer and yaw rate,
    a_y, ε scaled to the event, Q, state) under ``title`` and a legend. ``data`` as
    for :func:`figure`."""
    from matplotlib.figure import Figure

    cols, meta = _columns(data)
    eps = epsilon if epsilon is not None else meta.get("epsilon")
    out: dict[int, bytes] = {}
    if not spans:
        return out
    # one figure, drawn again for each event: set-up (axes, ticks, legend) costs more
    # than the data; fixed margins, as a layout engine costs more still
    titled = any(title for *_, title in spans)
    fig = Figure(figsize=(11, 4.8 if titled else 4.5), dpi=dpi)
    axes = list(fig.subplots(len(ZOOM_RATIOS), 1, sharex=True,
                             gridspec_kw={"height_ratios": ZOOM_RATIOS, "hspace": 0.12,
                                          "left": 0.075, "right": 0.93,
                                          "top": 0.93 if titled else 0.98,
                                          "bottom": 0.09}))  # fmt: skip
    twin = _zoom_axes(axes)
    for e, a, b, title in spans:
        for ax in (*axes, twin):
            _clear_data(ax)
        _draw_zoom(axes, twin, cols["time"], cols, eps, a, b)
        fig.suptitle(display_text(title), fontsize=10)  # "" leaves the room empty
        out[e] = png_bytes(fig, palette=True)
    return out


def png_bytes(fig: Figure, dpi: int | None = None, palette: bool = False) -> bytes:
    """The figure as PNG (Agg, no display needed); ``palette``: 256 colours by octree
    (a third of the bytes of a line figure; flat colours exact, the anti-aliased
    edges a little coarser), from the Agg canvas's pixels: no PNG is made and read
    back in between."""
    buf = io.BytesIO()
    if not palette:
        fig.savefig(buf, format="png", dpi=dpi or fig.dpi)
        return buf.getvalue()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    if dpi is not None:
        fig.set_dpi(dpi)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()  # type: ignore[no-untyped-call]  # matplotlib: the Agg canvas is untyped
    rgba = canvas.buffer_rgba()  # type: ignore[no-untyped-call]
    img = Image.frombuffer("RGBA", (rgba.shape[1], rgba.shape[0]), rgba, "raw", "RGBA", 0, 1)
    img = img.convert("RGB").quantize(colors=256, method=Image.Quantize.FASTOCTREE)
    img.save(buf, format="png", compress_level=6)
    return buf.getvalue()


def save_png(fig: Figure, path: str | Path, inputs: list[str] | None = None) -> Path:
    """Write the PNG atomically (temporary file in the same folder, then rename)."""
    from .atomic import atomic_outputs

    data = png_bytes(fig)
    target = Path(path)
    with atomic_outputs(inputs or []) as add:
        add(target, lambda p: p.write_bytes(data))
    return target


def load_annotated_figure(
    path: str | Path, start: float | None = None, end: float | None = None
) -> Figure:
    """The figure of an annotated ``*.yawq.parquet`` file, optionally of the time
    window [start, end] s only (clear errors otherwise)."""
    from ..errors import InputError
    from ..io.tabular import arrow_path, read_parquet_table

    table, _ = read_parquet_table(str(path))
    import pyarrow as pa
    import pyarrow.parquet as pq

    from .annotated import yawq_columns

    with pa.OSFile(arrow_path(path)) as f:
        meta_table = pq.read_schema(f)
    named = yawq_columns(meta_table)
    missing = [c for c in ("time", "state") if c not in named]
    if missing:
        raise InputError(
            f"not an annotated yawq file: column(s) {', '.join(missing)} missing "
            "(run yawq analyse first; plot reads <stem>.yawq.parquet)",
            path,
        )
    if start is not None or end is not None:
        from ..arrowconv import from_numpy, to_f64

        t = to_f64(
            table.column(named["time"])
        )  # null → NaN: outside every window, as Arrow drops it
        keep = (t >= (-np.inf if start is None else start)) & (
            t <= (np.inf if end is None else end)
        )
        table = table.filter(from_numpy(keep))
        if table.num_rows < 2:
            raise InputError(f"fewer than 2 samples between {start} and {end} s", path)
    return figure(table.replace_schema_metadata(meta_table.metadata))
