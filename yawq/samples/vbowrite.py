"""Writing Racelogic VBOX ``.vbo`` files for the sample and the tests; the reader
(:mod:`yawq.io.formats.vbo`) never imports it.

The sample is what a VBOX 3i at 100 Hz with a CAN module writes: the standard GPS
channels (satellites, UTC time, position, speed over ground, heading, height,
vertical velocity), made consistent with the drive (position and heading integrated
from the velocities and yaw rate), and the module's channels under the names the user
gave them — here yawq's canonical names, in the units of ``[channel units]``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..channels import DEG, G
from ..signals import Signals

#: where and when the sample drive is (a test track at 52° N, 1° W), UTC
LAT0_DEG, LON0_DEG_WEST = 52.0417, 1.0167
START_UTC_S = 10 * 3600 + 35 * 60 + 31.6  # 10:35:31.60
CREATED = "22/10/2025 @ 11:35:31"  # local time (BST) of the logger
EARTH_M = 6_371_000.0
#: the module channels: column → (canonical channel, unit written, factor from SI, format)
MODULE = {
    "steer": ("steer", "deg", 1 / DEG, "{:+.6f}"),
    "v": ("v", "m/s", 1.0, "{:+.6f}"),
    "yaw_rate": ("yaw_rate", "deg/s", 1 / DEG, "{:+.6f}"),
    "ay": ("ay", "g", 1 / G, "{:+.6f}"),
    "fy_front": ("fy_front", "N", 1.0, "{:+.3f}"),
    "fy_rear": ("fy_rear", "N", 1.0, "{:+.3f}"),
}
STANDARD = ("satellites", "time", "latitude", "longitude", "velocity kmh", "heading", "height",
            "vertical velocity kmh")  # fmt: skip
SHORT = ("sats", "time", "lat", "long", "velocity", "heading", "height", "vert-vel")


def _cumtrapz(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))])


def hhmmss(utc_s: np.ndarray) -> np.ndarray:
    """Seconds since UTC midnight as VBOX's ``HHMMSS.SS`` numbers (past 24 h: wrapped)."""
    s = np.mod(utc_s, 86_400.0)
    h = np.floor(s / 3600.0)
    m = np.floor((s - h * 3600.0) / 60.0)
    out: np.ndarray = h * 10_000.0 + m * 100.0 + (s - h * 3600.0 - m * 60.0)
    return out


def vbo_text(sig: Signals, every: int = 10, start_utc_s: float = START_UTC_S) -> str:
    """The drive (canonical signals) as a VBO file's text, every ``every``-th sample."""
    t = sig.time[::every]
    u, v, r = (sig.get(c)[::every] for c in ("u", "v", "yaw_rate"))
    psi = _cumtrapz(r, t)  # rad, counter-clockwise (ISO 8855)
    north = _cumtrapz(u * np.cos(psi) - v * np.sin(psi), t)
    west = _cumtrapz(u * np.sin(psi) + v * np.cos(psi), t)
    lat_min = (LAT0_DEG + np.degrees(north / EARTH_M)) * 60.0
    lon_deg = LON0_DEG_WEST + np.degrees(west / (EARTH_M * math.cos(math.radians(LAT0_DEG))))
    heading = np.mod(np.round(-np.degrees(psi), 2), 360.0)  # compass: clockwise from north
    speed = np.hypot(u, v) * 3.6  # over ground, km/h
    clock = hhmmss(start_utc_s + t)
    cols = [
        [f"{9:03d}"] * t.size,
        [f"{x:09.2f}" for x in clock],
        [f"{x:+013.6f}" for x in lat_min],
        [f"{x * 60.0:+013.6f}" for x in lon_deg],  # minutes, west +
        [f"{x:07.3f}" for x in speed],
        [f"{x:06.2f}" for x in heading],
        [f"{152.58:+09.2f}"] * t.size,
        [f"{0.0:+07.3f}"] * t.size,
    ]
    for _, (channel, _, k, fmt) in MODULE.items():
        cols.append([fmt.format(x) for x in sig.get(channel)[::every] * k])
    rows = "\n".join(" ".join(cells) for cells in zip(*cols, strict=True))
    units = [unit for _, unit, _, _ in MODULE.values()]
    return (
        f"File created on {CREATED}\n\n[header]\n" + "\n".join([*STANDARD, *MODULE]) + "\n\n"
        "[channel units]\n" + "\n".join(units) + "\n\n"
        "[comments]\n(c) yawq sample, written by yawq samples\n<Unit Info>\n"
        "Type   : VBOX 3i (simulated), 100 Hz\nCAN module: steer, v, yaw_rate, ay, fy_front, "
        "fy_rear\n\n"
        "[column names]\n" + " ".join([*SHORT, *MODULE]) + "\n\n[data]\n" + rows + "\n"
    )


def write_vbo(sig: Signals, path: Path, every: int = 10) -> Path:
    """Write :func:`vbo_text` to ``path`` (CRLF line ends, as a VBOX writes); returns it."""
    path.write_bytes(vbo_text(sig, every).replace("\n", "\r\n").encode("ascii"))
    return path
