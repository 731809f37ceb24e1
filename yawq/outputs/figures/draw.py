"""Drawing on one axes, shared by the overview and the zooms: the colours, robust and
zero-aligned limits, ε and Q (clipped, broken at poles, ▲▼ where beyond the axis), the
state band, shaded spans and events, the one-row legends."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .columns import _CODE
from .reduce import COLUMN_MIN_SHARE, COLUMNS, _spans, column_stats, decimate

if TYPE_CHECKING:
    from matplotlib.axes import Axes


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


def _masked(y: np.ndarray, keep: np.ndarray) -> np.ndarray:
    return np.where(keep, y, np.nan)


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


def _shade_events(ax: Axes, events: list[tuple[int, float, float, float]]) -> None:
    """Events in two alternating tints, a thin line at each start and end."""
    for k, tint in enumerate(EVENT_CS):
        _shade(ax, [(a, b - a) for i, (_, a, b, _) in enumerate(events) if i % 2 == k],
               facecolor=tint, lw=0)  # fmt: skip
    if events:
        edges = np.array([(a, b) for _, a, b, _ in events]).ravel()
        ax.vlines(edges, 0, 1, transform=ax.get_xaxis_transform(), color=EVENT_EDGE, lw=0.5)


def _beyond() -> Any:
    """The legend entry of the ▲▼ marks."""
    from matplotlib.lines import Line2D

    return Line2D([], [], ls="none", marker="^", ms=4, color="0.3", label="▲▼ beyond the axis")
