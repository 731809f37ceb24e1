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
:func:`zoom_pngs` draws one event (steer, yaw rate, a_y, ε, Q, state) per PNG for
the HTML report; the overview's zooms draw them the same way.

Headless: the figure is a plain :class:`matplotlib.figure.Figure` rendered by
the Agg canvas, so no display, no pyplot state and no global backend switch
are involved (importing :mod:`yawq` does not import matplotlib at all).

Long logs are decimated for drawing: above :data:`MAX_POINTS` samples each
line keeps the minimum and the maximum of every bucket of samples (about two
per pixel column), so peaks survive; state bands are built from runs of equal
value, and when there are more runs than :data:`MAX_RUNS` they are rasterised
to the majority state of each pixel column.

The parts: :mod:`.columns` (the input as NumPy columns), :mod:`.reduce`
(decimation, column medians, runs, events, label rows), :mod:`.draw` (drawing on
one axes), :mod:`.overview` (the figure), :mod:`.zoom` (the zooms),
:mod:`.png` (PNG bytes and files).
"""

from __future__ import annotations

from .draw import COLORS, ED_C, EN_C, EVENT_CS, EVENT_EDGE, GREY, Q_RANGE, STEER_C, UNCERTAIN, YAW_C
from .overview import QS_MAX_RUNS, ROW_STEP, ZOOM_MIN_LOG_S, ZOOMS, figure, load_annotated_figure
from .png import png_bytes, save_png
from .reduce import (
    BUCKETS,
    COLUMN_MIN_SHARE,
    COLUMNS,
    LABEL_ROWS,
    MAX_POINTS,
    MAX_RUNS,
    column_stats,
    decimate,
    label_rows,
    runs,
)
from .zoom import AY_C, ZOOM_PAD_S, ZOOM_RATIOS, zoom_legend, zoom_pngs

__all__ = [
    "AY_C",
    "BUCKETS",
    "COLORS",
    "COLUMNS",
    "COLUMN_MIN_SHARE",
    "ED_C",
    "EN_C",
    "EVENT_CS",
    "EVENT_EDGE",
    "GREY",
    "LABEL_ROWS",
    "MAX_POINTS",
    "MAX_RUNS",
    "QS_MAX_RUNS",
    "Q_RANGE",
    "ROW_STEP",
    "STEER_C",
    "UNCERTAIN",
    "YAW_C",
    "ZOOMS",
    "ZOOM_MIN_LOG_S",
    "ZOOM_PAD_S",
    "ZOOM_RATIOS",
    "column_stats",
    "decimate",
    "figure",
    "label_rows",
    "load_annotated_figure",
    "png_bytes",
    "runs",
    "save_png",
    "zoom_legend",
    "zoom_pngs",
]
