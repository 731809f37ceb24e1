"""The plausibility checks run in order: the dead and set-point channels, the fits and
the notes of those that could not run, the single mistake that explains them, and on
a consistent map the calibration: :func:`review` (warnings and notes), :func:`check`."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..signals import Signals
from ..vehicle import Vehicle
from .calibration import Offsets, calibration
from .faults import channel_faults
from .messages import mistake_messages
from .mistakes import explain
from .notes import skip_notes
from .relations import fits


@dataclass
class Review:
    """What the checks found: ``warnings`` of a suspected mistake (each naming the
    channel and the fix), and ``notes``, one line per check that could not run and why
    (little cornering, a short log): not a mistake, but nothing was checked there."""

    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    #: the constant errors the calibration measured on a consistent map
    offsets: Offsets = field(default_factory=Offsets)


def check(sig: Signals, vehicle: Vehicle | None = None, calibrate: bool = True) -> list[str]:
    """Warnings about suspected sign flips, unit and axis mistakes, dead or set-point
    channels (empty if none); on a consistent map (and ``calibrate``), about a steer
    scale or offset, a yaw-rate bias or a lag between steer and yaw rate
    (:func:`calibration`). The warnings of :func:`review`, without its notes.

    ``vehicle`` gives the wheelbase and the expected axle-force scale (without
    it: 2.7 m, and only the signs of the forces are checked).
    """
    return review(sig, vehicle, calibrate).warnings


def review(sig: Signals, vehicle: Vehicle | None = None, calibrate: bool = True) -> Review:
    """:func:`check`'s warnings, and a note for each check that could not run (too
    little cornering, too short a log, a channel not logged) saying which and why."""
    out = Review()
    with np.errstate(all="ignore"):
        faults = channel_faults(sig)
        out.warnings += [w for _, w in faults]
        dead = {c for c, _ in faults if c != "u"}  # a set-point u still tells the signs
        if dead:  # a dead channel is checked no further
            sig = replace(sig, channels={k: x for k, x in sig.channels.items() if k not in dead})
        fitted, facts = fits(sig, vehicle)
        out.notes += skip_notes(sig, fitted, facts)
        found = explain(fitted, facts, set(sig.channels))
        if found == []:
            if calibrate:
                notes: list[str] = []
                cal = calibration(sig, vehicle, notes)
                out.warnings += cal.warnings
                out.offsets = cal.offsets
                if not any(n.startswith("plausibility: not checked") for n in out.notes):
                    out.notes += notes
            return out
        out.warnings += mistake_messages(sig, vehicle, found, fitted, facts)
    return out
