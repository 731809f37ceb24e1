"""The log's channels for the plausibility fits: thinned to about 100 Hz (every k-th
sample, irregular stamps onto a uniform grid with the holes left NaN) and low-passed
at 1.5 Hz, zero phase."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..arrays import F64
from ..filters import smooth, uniform_step
from ..signals import Signals
from .limits import GRID_HZ, LOWPASS_HZ, MAX_GRID


@dataclass
class Grid:
    """The log's channels thinned to ~100 Hz on a uniform grid and low-passed."""

    dt: float
    cutoff_hz: float
    ch: dict[str, F64] = field(default_factory=dict)  # low-passed
    raw: dict[str, F64] = field(default_factory=dict)  # thinned, not low-passed

    def d(self, name: str) -> F64:
        """d/dt of a low-passed channel (central differences: it is smooth)."""
        out: F64 = np.gradient(self.ch[name], self.dt)
        return out


def on_grid(sig: Signals, names: list[str]) -> Grid | None:
    t = sig.time
    n = t.size
    if n < 8 or not np.isfinite(t[[0, -1]]).all() or not t[-1] > t[0]:
        return None
    k = max(1, int(1.0 / (GRID_HZ * (float(t[-1] - t[0]) / (n - 1)))), -(-n // MAX_GRID))
    tt = t[::k]  # every k-th sample: a view, nothing copied of a long log
    dt = uniform_step(tt)
    raw = {c: sig.get(c)[::k] for c in names}
    if dt is None:  # irregular stamps or gaps: onto a uniform grid, holes left NaN
        steps = np.diff(tt)
        dt = float(np.median(steps)) if steps.size else 0.0
        if not dt > 0 or (tt[-1] - tt[0]) / dt > 20 * tt.size + 1000:
            return None
        tg = np.arange(tt[0], tt[-1] + 0.5 * dt, dt)
        i = np.clip(np.searchsorted(tt, tg), 1, tt.size - 1)
        hole = (tt[i] - tt[i - 1]) > 3.0 * dt
        raw = {c: np.where(hole, np.nan, np.interp(tg, tt, x)) for c, x in raw.items()}
        tt = tg
    cutoff = min(LOWPASS_HZ, 0.25 / dt)
    ch = {c: smooth(x, dt, cutoff) for c, x in raw.items()}
    if any(x is None for x in ch.values()):  # shorter than the filter: no fit is made
        return None
    return Grid(dt, cutoff, {c: x for c, x in ch.items() if x is not None}, raw)
