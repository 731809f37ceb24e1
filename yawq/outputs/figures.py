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
_CODE = {name: i for i, name in enumerate(STATES)}  # under 0, neutral 1, over 2, undefined 3


# --- input normalisation ---------------------------------------------------


def _arrow_column(table: Any, name: str) -> np.ndarray | None:
    import pyarrow as pa
    import pyarrow.compute as pc

    if name not in table.column_names:
        return None
    col = table.column(name)
    if name == "state" and not pa.types.is_integer(col.type):
        return _arrow_states(col)
    if pa.types.is_boolean(col.type):
        return pc.fill_null(col, False).to_numpy()
    if pa.types.is_timestamp(col.type):
        ns = col.cast(pa.timestamp("ns")).cast(pa.int64()).to_numpy()
        return (ns - ns[0]) / 1e9 if len(ns) else ns.astype(float)
    return col.to_numpy()


def _is_integer_arrow(table: Any, name: str) -> bool:
    import pyarrow as pa

    return bool(pa.types.is_integer(table.schema.field(name).type))


def _arrow_states(col: Any) -> NDArray[np.int8]:
    """A dictionary or string state column → STATES indices, without a per-row loop."""
    import pyarrow as pa
    import pyarrow.compute as pc

    undefined = _CODE["undefined"]
    out = np.full(len(col), undefined, dtype=np.int8)
    pos = 0
    for chunk in col.chunks:
        enc = chunk if pa.types.is_dictionary(chunk.type) else pc.dictionary_encode(chunk)
        names = enc.dictionary.to_pylist()
        lut = np.array([_CODE.get(n, undefined) for n in names] + [undefined], dtype=np.int8)
        idx = pc.fill_null(enc.indices, len(names)).to_numpy().astype(np.int64)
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
    names = ("time", "steer", "yaw_rate", "eps_d", "eps_n", "q", "q_s", "q_reliable", "state")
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
        }
        meta = {"file": sig.source, "epsilon": data.options.epsilon, "vehicle": data.vehicle.name}
    elif hasattr(data, "column_names") and hasattr(data, "schema"):  # a pyarrow Table
        for n in names:
            cols[n] = _arrow_column(data, n)
        if cols["state"] is not None and not _is_integer_arrow(data, "state"):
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


def _robust_limits(*series: np.ndarray) -> tuple[tuple[float, float] | None, bool]:
    """y limits covering the central 99 % when a few spikes dominate the range."""
    vals = np.concatenate([s[np.isfinite(s)] for s in series])
    if vals.size == 0:
        return None, False
    lo, hi = float(vals.min()), float(vals.max())
    plo, phi = (float(x) for x in np.percentile(vals, (0.5, 99.5)))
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


def figure(data: Any, title: str | None = None, epsilon: float | None = None) -> Figure:
    """The four-panel figure of one analysed log.

    ``data``: the annotated table (:func:`yawq.outputs.annotated.annotated_table`, or
    the ``*.yawq.parquet`` read back), a :class:`yawq.pipeline.Result`, or a
    dict of arrays with the columns time, steer, yaw_rate, eps_d, eps_n, q,
    q_s, q_reliable and state (names ``under``/``neutral``/``over``/
    ``undefined``, or the integer codes of :mod:`yawq.measures`). Only time and
    state are required. ``title`` defaults to the source file in the table's
    metadata; ``epsilon`` (for the neutral band) to the recorded ε.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    cols, meta = _columns(data)
    t = cols["time"]
    n = t.size
    eps = epsilon if epsilon is not None else meta.get("epsilon")
    name = title or meta.get("file") or "yawq"

    fig = Figure(figsize=(11, 10.5), dpi=100, layout="constrained")
    ax1, ax2, ax3, ax4 = fig.subplots(
        4, 1, sharex=True, gridspec_kw={"height_ratios": [1, 1, 1.1, 0.55]}
    )
    sub = [f"{n:,} samples"]
    if meta.get("vehicle"):
        sub.insert(0, str(meta["vehicle"]))
    if eps:
        sub.append(f"ε = {eps:g}")
    if n > MAX_POINTS:
        sub.append(f"lines drawn as min/max of every {math.ceil(n / BUCKETS):,} samples")
    fig.suptitle(f"{name}\n{', '.join(sub)}", fontsize=11)

    # (1) steer and yaw rate, zero lines aligned
    ax1b = ax1.twinx()
    steer_c, yaw_c = "#333333", "#ff7f0e"
    ax1.axhline(0.0, color="0.6", lw=0.6)
    ax1.plot(*decimate(t, cols["steer"]), color=steer_c, lw=1.2)
    ax1b.plot(*decimate(t, cols["yaw_rate"]), color=yaw_c, lw=1.2)
    lim1, lim1b = _zero_aligned(cols["steer"], cols["yaw_rate"])
    ax1.set_ylim(*lim1)
    ax1b.set_ylim(*lim1b)
    ax1.set_ylabel(r"steer $\delta$ [rad]")
    ax1b.set_ylabel(r"yaw rate $r$ [rad/s]", color=yaw_c)
    ax1b.tick_params(axis="y", colors=yaw_c)
    _legend(
        ax1,
        [
            Line2D([], [], color=steer_c, lw=1.2, label=r"steer $\delta$ (left)"),
            Line2D([], [], color=yaw_c, lw=1.2, label=r"yaw rate $r$ (right)"),
        ],
    )

    # (2) eps_d and eps_n
    ed_c, en_c = "#9467bd", "#17becf"
    ax2.axhline(0.0, color="0.6", lw=0.6)
    ax2.plot(*decimate(t, cols["eps_d"]), color=ed_c, lw=1.3)
    ax2.plot(*decimate(t, cols["eps_n"]), color=en_c, lw=1.3, ls="--")
    lim, trimmed = _robust_limits(cols["eps_d"], cols["eps_n"])
    if lim is not None:
        ax2.set_ylim(*lim)
    ax2.set_ylabel(r"$\varepsilon$ [-]" + ("\n(central 99 % shown)" if trimmed else ""))
    _legend(
        ax2,
        [
            Line2D([], [], color=ed_c, lw=1.3, label=r"$\varepsilon_d$ dynamic (eq. 1)"),
            Line2D([], [], color=en_c, lw=1.3, ls="--", label=r"$\varepsilon_n$ neutral (eq. 15)"),
        ],
    )

    # (3) Q, clipped, with unreliable and undefined regions
    state = cols["state"]
    undefined = state == _CODE["undefined"]
    unreliable = ~cols["q_reliable"] & ~undefined
    shade = np.where(undefined, 2, unreliable.astype(np.int8)).astype(np.int8)
    spans = _spans(t, shade, 3)
    grey: dict[str, Any] = {"facecolor": COLORS["undefined"], "alpha": 0.35, "lw": 0}
    hatch: dict[str, Any] = {"facecolor": "none", "edgecolor": "0.6", "hatch": "///", "lw": 0}
    _shade(ax3, spans.get(2, []), **grey)
    _shade(ax3, spans.get(1, []), **hatch)
    qlo, qhi = Q_RANGE
    if eps:
        ax3.axhspan(1 - eps, 1 + eps, color=COLORS["neutral"], alpha=0.2, lw=0)
    ax3.axhline(1.0, color=COLORS["neutral"], lw=1.0, ls="--")
    tq, qq = decimate(t, cols["q"])
    ax3.plot(*_break_poles(tq, qq, qlo, qhi), color="black", lw=1.2)
    ax3.set_ylim(qlo - 0.1, qhi + 0.1)
    ax3.set_ylabel(r"$Q = \varepsilon_d/\varepsilon_n$ [-]" + f"\n(clipped to {qlo:g}…{qhi:g})")
    handles3: list[Artist] = [
        Line2D([], [], color="black", lw=1.2, label="Q"),
        Line2D([], [], color=COLORS["neutral"], ls="--", label="Q = 1 (neutral)"),
        Patch(**hatch, label="Q unreliable (|ε_n| small or signs differ)"),
        Patch(**grey, label="undefined"),
    ]
    if eps:
        handles3.insert(2, Patch(facecolor=COLORS["neutral"], alpha=0.2, label="1 ± ε"))
    _legend(ax3, handles3)

    # (4) state bands and Q_s
    bands = _spans(t, state, 4)
    for s, code in _CODE.items():
        _shade(ax4, bands.get(code, []), facecolor=COLORS[s], alpha=0.45, lw=0)
    tq, qs = decimate(t, cols["q_s"])
    ax4.plot(tq, qs, color="black", lw=1.2, drawstyle="steps-post")
    ax4.set_ylim(-1.5, 1.5)
    ax4.set_yticks([-1, 0, 1], ["−1 under", "0 neutral", "+1 over"])
    ax4.set_ylabel(r"state, $Q_s$ [-]")
    ax4.set_xlabel(r"time $t$ [s]")
    handles4: list[Artist] = [Patch(facecolor=COLORS[s], alpha=0.45, label=s) for s in STATES]
    handles4.append(Line2D([], [], color="black", lw=1.2, label=r"$Q_s$"))
    _legend(ax4, handles4)

    for ax in (ax1, ax2, ax3, ax4):
        ax.grid(True, color="0.9", lw=0.6)
        ax.set_axisbelow(True)
    if n:
        t0, t1 = float(t[0]), float(t[-1])
        ax4.set_xlim(t0, t1 if t1 > t0 else t0 + 1.0)
    return fig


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
    from ..io.tabular import read_parquet_table

    table, _ = read_parquet_table(str(path))
    import pyarrow.parquet as pq

    meta_table = pq.read_schema(str(path))
    missing = [c for c in ("time", "state") if c not in table.column_names]
    if missing:
        raise InputError(
            f"not an annotated yawq file: column(s) {', '.join(missing)} missing "
            "(run yawq analyse first; plot reads <stem>.yawq.parquet)",
            path,
        )
    if start is not None or end is not None:
        import pyarrow.compute as pc

        t = table.column("time")
        keep = pc.and_(
            pc.greater_equal(t, -np.inf if start is None else start),
            pc.less_equal(t, np.inf if end is None else end),
        )
        table = table.filter(keep)
        if table.num_rows < 2:
            raise InputError(f"fewer than 2 samples between {start} and {end} s", path)
    return figure(table.replace_schema_metadata(meta_table.metadata))
