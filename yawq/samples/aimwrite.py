"""Writing an AiM Race Studio CSV export for the sample and the tests; the reader
(:mod:`yawq.io.logger_csv`) never imports it.

The layout is what Race Studio's CSV export writes (the real excerpt in the test
corpus has it): a quoted metadata block opened by ``"Format","AiM CSV File"`` (session,
vehicle, date, sample rate, beacon markers, segment times), a blank line, the names
row, the units row, a blank line and the quoted data rows. AiM's signs are its own:
steering, yaw rate and lateral acceleration positive to the right (the map flips them).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..channels import DEG, G
from ..signals import Signals

#: the export's columns: name → (canonical channel, unit written, factor from SI, sign)
COLUMNS = {
    "GPS Speed": ("u", "km/h", 3.6, 1.0),
    "Steering Angle": ("steer", "deg", 1 / DEG, -1.0),  # road wheel, a math channel
    "LateralAcc": ("ay", "g", 1 / G, -1.0),
    "YawRate": ("yaw_rate", "deg/s", 1 / DEG, -1.0),
    "YawAcc": ("yaw_acc", "deg/s^2", 1 / DEG, -1.0),  # a math channel: d(YawRate)/dt
    "Lat Velocity": ("v", "m/s", 1.0, -1.0),  # from a GPS/INS module
}


def _quoted(values: list[str]) -> str:
    return ",".join(f'"{v}"' for v in values)


def aim_text(sig: Signals, laps: int = 2) -> str:
    """The drive (canonical signals) as an AiM CSV export, with ``laps`` beacon
    markers splitting it into equal laps."""
    t = sig.time - sig.time[0]
    duration = float(t[-1])
    rate = round(1.0 / float(np.median(np.diff(t))))
    beacons = [f"{duration * (k + 1) / laps:.3f}" for k in range(laps)]
    lap = [f"0:{duration / laps:06.3f}"] * laps
    head = [
        ["Format", "AiM CSV File"],
        ["Session", "yawq sample"],
        ["Vehicle", "Mavros 2007 Table 1, under-steer"],
        ["Racer", "yawq"],
        ["Championship", ""],
        ["Comment", "simulated: linear bicycle model, 0.5 Hz sine steer"],
        ["Date", "Wednesday, October 22, 2025"],
        ["Time", "11:35 AM"],
        ["Sample Rate", str(rate)],
        ["Duration", f"{duration:.3f}"],
        ["Segment", "Session"],
        ["Beacon Markers", *beacons],
        ["Segment Times", *lap],
    ]
    names = ["Time", *COLUMNS]
    units = ["s", *(unit for _, unit, _, _ in COLUMNS.values())]
    cols = [np.char.mod("%.3f", t)]
    for channel, _, factor, sign in COLUMNS.values():
        cols.append(np.char.mod("%.9g", sign * factor * sig.get(channel) + 0.0))  # no -0
    body = cols[0]
    for col in cols[1:]:  # column by column: "a","b",...
        body = np.char.add(np.char.add(body, '","'), col)
    rows = np.char.add(np.char.add('"', body), '"')
    lines = [_quoted(row) for row in head] + ["", _quoted(names), _quoted(units), ""]
    return "\n".join([*lines, *rows.tolist()]) + "\n"


def write_aim(sig: Signals, path: Path) -> Path:
    """:func:`aim_text` into ``path``."""
    path.write_text(aim_text(sig), "utf-8")
    return path


#: the map of the sample (units from the export's units row, AiM's signs flipped)
AIM_MAP = {
    "channels": {
        "time": {"field": "Time"},
        **{
            channel: {"field": name, **({"sign": -1} if sign < 0 else {})}
            for name, (channel, _, _, sign) in COLUMNS.items()
        },
    }
}
