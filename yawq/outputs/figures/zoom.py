"""The zooms on one event (steer and yaw rate, a_y, ε, Q, state, the event ±
:data:`ZOOM_PAD_S`): the axes set up once and drawn again per event, one PNG per event
for the HTML report (:func:`zoom_pngs`) and the legend it shows once over all of them
(:func:`zoom_legend`)."""

from __future__ import annotations

from collections.abc import Sequence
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
    STEER_C,
    UNCERTAIN,
    YAW_C,
    _draw_band,
    _draw_eps,
    _draw_q,
    _interior_limits,
    _zero_aligned,
)
from .png import png_bytes

if TYPE_CHECKING:
    from matplotlib.axes import Axes


ZOOM_PAD_S = 1.0  # s shown before and after a zoomed event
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
