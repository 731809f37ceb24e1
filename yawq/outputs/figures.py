"""The time-history figure of one analysed log, in the layout of Mavros' paper.

Four panels share the time axis:

1. steer angle δ [rad] and yaw rate r [rad/s] (twin y axes);
2. ε_d and ε_n [-];
3. Q = ε_d/ε_n [-], clipped to a readable range, with Q = 1, the neutral band
   1 ± ε, and where Q is unreliable or undefined shaded;
4. the state as coloured bands (under blue, neutral green, over red,
   undefined grey) with Q_s drawn over them.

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
from collections.abc import Mapping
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
EVENT_C = "#fff3c4"  # events, shaded behind the overview's first panel and the zooms
GREY: dict[str, Any] = {"facecolor": COLORS["undefined"], "alpha": 0.35, "lw": 0}
UNCERTAIN: dict[str, Any] = {"facecolor": "#f2c14e", "alpha": 0.45, "lw": 0}
#: at most this many zooms on events; only on logs at least ZOOM_MIN_LOG_S long
ZOOMS = 3
ZOOM_MIN_LOG_S = 30.0
ZOOM_PAD_S = 1.0  # s shown before and after a zoomed event
#: above this many state runs the band has no Q_s line (it would be a solid block)
QS_MAX_RUNS = 200
#: above this many events only the zoomed ones are numbered
MAX_EVENT_LABELS = 30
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
        }
        meta = {"file": sig.source, "epsilon": data.options.epsilon, "vehicle": data.vehicle.name}
    elif hasattr(data, "column_names") and hasattr(data, "schema"):  # a pyarrow Table
        from .annotated import yawq_columns

        named = yawq_columns(data)
        for n in names:
            cols[n] = _arrow_column(data, named[n], n) if n in named else None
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
        cols = {n: data.get(n) for n in names}
    else:
        raise TypeError("figure() takes a pyarrow Table, a yawq Result or a dict of arrays")

    if cols.get("time") is None or (states is None and cols.get("state") is None):
        raise ValueError("figure() needs at least the columns 'time' and 'state'")
    out: dict[str, np.ndarray] = {"time": np.asarray(cols["time"], dtype=np.float64)}
    size = out["time"].size
    out["state"] = states if states is not None else _state_codes(cols["state"])
    for c in ("steer", "yaw_rate", "eps_d", "eps_n", "q"):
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
    """(event, start, end, over-steer seconds) of every event, from the per-sample columns."""
    inside = event >= 0
    if t.size < 2 or not inside.any():
        return []
    dur = np.concatenate((np.diff(t), [0.0]))
    ids = event[inside]
    k = int(ids.max()) + 1
    over = np.bincount(
        ids, weights=np.where(state[inside] == _CODE["over"], dur[inside], 0.0), minlength=k
    )
    idx = np.flatnonzero(inside)
    first = np.full(k, -1, np.int64)
    last = np.full(k, -1, np.int64)
    first[ids[::-1]] = idx[::-1]
    last[ids] = idx
    return [
        (e, float(t[first[e]]), float(t[last[e]]), float(over[e]))
        for e in range(k)
        if first[e] >= 0
    ]


def _masked(y: np.ndarray, keep: np.ndarray) -> np.ndarray:
    return np.where(keep, y, np.nan)


def _draw_eps(
    ax: Axes, t: np.ndarray, cols: dict[str, np.ndarray], defined: np.ndarray, share: float
) -> bool:
    """ε_d and ε_n where the state is defined, on a robust scale (the central
    ``share`` of the values when spikes dominate); True if trimmed."""
    ed, en = _masked(cols["eps_d"], defined), _masked(cols["eps_n"], defined)
    ax.axhline(0.0, color="0.6", lw=0.6)
    lim, trimmed = _robust_limits(ed, en, share=share)
    for y, ls in ((ed, "-"), (en, "--")):
        ty, yy = decimate(t, y)
        if lim is not None:  # no walls where ε_n passes through its pole
            ty, yy = _break_poles(ty, yy, *lim)
        ax.plot(ty, yy, color=ED_C if ls == "-" else EN_C, lw=1.1, ls=ls)
    if lim is not None:
        ax.set_ylim(*lim)
    return trimmed


def _draw_q(
    ax: Axes, t: np.ndarray, cols: dict[str, np.ndarray], eps: float | None, unreliable: bool
) -> None:
    """Q where defined (and, if ``unreliable``, in grey where unreliable), the
    neutral band, undefined and uncertain time shaded."""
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


def figure(data: Any, title: str | None = None, epsilon: float | None = None) -> Figure:
    """The figure of one analysed log: an overview of the whole log and, for a long
    log with events, zooms on the (up to :data:`ZOOMS`) events with the most over-steer.

    The overview's four panels share the time axis: steer and yaw rate (events
    shaded and numbered); ε_d and ε_n where defined, on a robust scale; Q where
    defined (grey where unreliable), clipped, with the neutral band 1 ± ε and
    undefined time shaded — in yellow where the verdict was within the noise
    (uncertain); the state as a coloured band under the time axis (with Q_s
    over it on a short log).

    ``data``: the annotated table (:func:`yawq.outputs.annotated.annotated_table`, or
    the ``*.yawq.parquet`` read back), a :class:`yawq.pipeline.Result`, or a
    dict of arrays with the columns time, steer, yaw_rate, eps_d, eps_n, q,
    q_s, q_reliable, state (names ``under``/``neutral``/``over``/
    ``undefined``, or the integer codes of :mod:`yawq.measures`), confidence
    and event. Only time and state are required. ``title`` defaults to the
    source file in the table's metadata; ``epsilon`` (for the neutral band) to
    the recorded ε.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    cols, meta = _columns(data)
    t = cols["time"]
    n = t.size
    eps = epsilon if epsilon is not None else meta.get("epsilon")
    name = display_text(str(title or meta.get("file") or "yawq"))  # one line, drawable
    state = cols["state"]
    defined = state != _CODE["undefined"]
    duration = float(t[-1] - t[0]) if n > 1 else 0.0
    events = _event_table(t, state, cols["event"])
    zooms = sorted((e for e in events if e[3] > 0), key=lambda e: -e[3])[:ZOOMS]
    zooms = sorted(zooms) if duration >= ZOOM_MIN_LOG_S else []
    long_log = runs(state)[0].size > QS_MAX_RUNS

    fig = Figure(figsize=(11, 13.5 if zooms else 10.5), dpi=100, layout="constrained")
    top: Any = fig
    bottom: Any = None
    if zooms:
        parts: Any = fig.subfigures(2, 1, height_ratios=[2.6, 1])
        top, bottom = parts[0], parts[1]
    ax1, ax2, ax3, ax4 = top.subplots(
        4, 1, sharex=True, gridspec_kw={"height_ratios": [1, 1, 1.1, 0.25 if long_log else 0.55]}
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

    # (1) steer and yaw rate, zero lines aligned, events shaded
    ax1b = ax1.twinx()
    _shade(ax1, [(a, b - a) for _, a, b, _ in events], facecolor=EVENT_C, lw=0)
    label_all = len(events) <= MAX_EVENT_LABELS
    for e, a, b, _over in events:
        if label_all or any(z[0] == e for z in zooms):
            ax1.text((a + b) / 2, 0.98, str(e), transform=ax1.get_xaxis_transform(),
                     ha="center", va="top", fontsize=7, color="0.35")  # fmt: skip
    ax1.axhline(0.0, color="0.6", lw=0.6)
    ax1.plot(*decimate(t, cols["steer"]), color=STEER_C, lw=1.2)
    ax1b.plot(*decimate(t, cols["yaw_rate"]), color=YAW_C, lw=1.2)
    lim1, lim1b = _zero_aligned(cols["steer"], cols["yaw_rate"])
    ax1.set_ylim(*lim1)
    ax1b.set_ylim(*lim1b)
    ax1.set_ylabel(r"steer $\delta$ [rad]")
    ax1b.set_ylabel(r"yaw rate $r$ [rad/s]", color=YAW_C)
    ax1b.tick_params(axis="y", colors=YAW_C)
    handles1: list[Artist] = [
        Line2D([], [], color=STEER_C, lw=1.2, label=r"steer $\delta$ (left)"),
        Line2D([], [], color=YAW_C, lw=1.2, label=r"yaw rate $r$ (right)"),
    ]
    if events:
        handles1.append(Patch(facecolor=EVENT_C, label="event (number above)"))
    _legend(ax1, handles1)

    # (2) eps_d and eps_n where defined
    share = 0.95 if long_log else 0.99
    trimmed = _draw_eps(ax2, t, cols, defined, share)
    central = f"\n(central {100 * share:.0f} % shown)" if trimmed else ""
    ax2.set_ylabel(r"$\varepsilon$ [-]" + central)
    eps_handles: list[Artist] = [
        Line2D([], [], color=ED_C, lw=1.3, label=r"$\varepsilon_d$ dynamic (eq. 1)"),
        Line2D([], [], color=EN_C, lw=1.3, ls="--", label=r"$\varepsilon_n$ neutral (eq. 15)"),
    ]
    _legend(ax2, eps_handles)

    # (3) Q
    _draw_q(ax3, t, cols, eps, unreliable=not long_log)
    qlo, qhi = Q_RANGE
    ax3.set_ylabel(r"$Q = \varepsilon_d/\varepsilon_n$ [-]" + f"\n(clipped to {qlo:g}…{qhi:g})")
    handles3: list[Artist] = [
        Line2D([], [], color="black", lw=1.2, label="Q"),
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

    # (4) the state band under the time axis
    _draw_band(ax4, t, state, None if long_log else cols["q_s"])
    ax4.set_ylabel("state" if long_log else r"state, $Q_s$ [-]", rotation=0 if long_log else 90,
                   ha="right" if long_log else "center", va="center")  # fmt: skip
    ax4.set_xlabel(r"time $t$ [s]")
    handles4: list[Artist] = [Patch(facecolor=COLORS[s], alpha=0.6, label=s) for s in STATES]
    if not long_log:
        handles4.append(Line2D([], [], color="black", lw=1.2, label=r"$Q_s$"))
    _legend(ax4, handles4)

    for ax in (ax1, ax2, ax3, ax4):
        ax.grid(True, color="0.9", lw=0.6)
        ax.set_axisbelow(True)
    if n:
        t0, t1 = float(t[0]), float(t[-1])
        ax4.set_xlim(t0, t1 if t1 > t0 else t0 + 1.0)
    if bottom is not None:
        _zoom_panels(bottom, t, cols, eps, zooms)
    return fig


def _zoom_panels(
    sub: Any, t: np.ndarray, cols: dict[str, np.ndarray], eps: float | None,
    zooms: list[tuple[int, float, float, float]],
) -> None:  # fmt: skip
    """One column per event: ε, Q and the state band over the event ± ZOOM_PAD_S."""
    sub.suptitle("the events with the most over-steer", fontsize=10)
    axes = sub.subplots(3, len(zooms), squeeze=False, sharex="col",
                        gridspec_kw={"height_ratios": [1, 1, 0.3]})  # fmt: skip
    for j, (e, a, b, over) in enumerate(zooms):
        lo = int(np.searchsorted(t, a - ZOOM_PAD_S))
        hi = int(np.searchsorted(t, b + ZOOM_PAD_S, side="right"))
        w = slice(lo, hi)
        tw = t[w]
        cw = {k: v[w] for k, v in cols.items()}
        defined = cw["state"] != _CODE["undefined"]
        ae, aq, ab = axes[0, j], axes[1, j], axes[2, j]
        _draw_eps(ae, tw, cw, defined, 0.99)
        _draw_q(aq, tw, cw, eps, unreliable=True)
        _draw_band(ab, tw, cw["state"], None)
        for ax in (ae, aq):
            ax.axvspan(a, b, facecolor=EVENT_C, lw=0, zorder=0)
            ax.grid(True, color="0.9", lw=0.6)
        ae.set_title(f"event {e}: {a:.1f}–{b:.1f} s, over-steer {over:.2f} s", fontsize=9)
        ab.set_xlabel(r"$t$ [s]")
        if j == 0:
            ae.set_ylabel(r"$\varepsilon$ [-]")
            aq.set_ylabel("Q [-]")
        if tw.size > 1:
            ab.set_xlim(float(tw[0]), float(tw[-1]))


def png_bytes(fig: Figure, dpi: int | None = None) -> bytes:
    """The figure as PNG (Agg, no display needed)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi or fig.dpi)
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
