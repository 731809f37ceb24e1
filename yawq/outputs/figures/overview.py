"""The overview figure of one analysed log (:func:`figure`): its four panels and the
zooms under them on a long log, and the figure of an annotated file
(:func:`load_annotated_figure`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import display_text
from ...measures import STATES
from .columns import _CODE, _columns
from .draw import (
    COLORS,
    ED_C,
    EN_C,
    EVENT_CS,
    EVENT_EDGE,
    GREY,
    Q_RANGE,
    STEER_C,
    UNCERTAIN,
    YAW_C,
    _beyond,
    _draw_band,
    _draw_eps,
    _draw_q,
    _legend,
    _shade_events,
    _zero_aligned,
)
from .reduce import BUCKETS, COLUMNS, MAX_POINTS, _event_table, decimate, label_rows, runs
from .zoom import ZOOM_RATIOS, _draw_zoom, _zoom_axes

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.figure import Figure


#: at most this many zooms on events; only on logs at least ZOOM_MIN_LOG_S long
ZOOMS = 3
ZOOM_MIN_LOG_S = 30.0
#: above this many state runs the band has no Q_s line (it would be a solid block)
QS_MAX_RUNS = 200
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


def load_annotated_figure(
    path: str | Path, start: float | None = None, end: float | None = None
) -> Figure:
    """The figure of an annotated ``*.yawq.parquet`` file, optionally of the time
    window [start, end] s only (clear errors otherwise)."""
    from ...errors import InputError
    from ...io.tabular import arrow_path, read_parquet_table

    table, _ = read_parquet_table(str(path))
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..annotated import yawq_columns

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
        from ...arrowconv import from_numpy, to_f64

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
