"""Plausibility checks that catch flipped channels and unit mistakes.

In quasi-steady cornering (yaw acceleration small, lateral acceleration
clear of zero, speed above walking pace) the steer angle δ, the yaw rate r
and the lateral acceleration a_y share a sign, and a_y ≈ U·r. A road-wheel
steer above ~0.6 rad is not a road-wheel angle of a car at speed: degrees
logged as radians, or a steering-wheel angle. The checks only warn: they
never change the data.
"""

from __future__ import annotations

import numpy as np

from .arrays import F64
from .filters import derivative
from .signals import Signals

#: quasi-steady selection
MIN_SPEED = 5.0  # m/s
MIN_AY = 1.0  # m/s^2
MAX_YAW_ACC = 0.1  # rad/s^2
MIN_SAMPLES = 20
MAX_ROAD_WHEEL = 0.6  # rad


def _steady(sig: Signals) -> np.ndarray | None:
    if not all(sig.has(c) for c in ("u", "yaw_rate")) or len(sig) < 5:
        return None
    r = sig.get("yaw_rate")
    try:
        racc = sig.get("yaw_acc") if sig.has("yaw_acc") else _coarse_derivative(sig.time, r)
    except Exception:  # a log too short to differentiate: no steady check
        return None
    mask = np.isfinite(r) & (sig.get("u") > MIN_SPEED) & (np.abs(racc) < MAX_YAW_ACC)
    mask &= np.abs(r) > 0.02
    if sig.has("ay"):
        mask &= np.abs(sig.get("ay")) > MIN_AY
    return mask if mask.sum() >= MIN_SAMPLES else None


def _coarse_derivative(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """dx/dt over 0.2 s, computed at ~100 Hz and interpolated back (cheap on long logs)."""
    stride = 1
    if t.size > 100_000:
        stride = max(1, int((t.size - 1) / max(float(t[-1] - t[0]), 1e-12) // 100.0))
    if stride == 1:
        return derivative(t, x, 0.2)
    out: F64 = np.interp(t, t[::stride], derivative(t[::stride], x[::stride], 0.2))
    return out


def _agree(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.mean(np.sign(x) == np.sign(y)))


def check(sig: Signals) -> list[str]:
    """Warnings about suspected sign flips and unit mistakes (empty if none)."""
    out: list[str] = []
    if sig.has("steer"):
        d = np.abs(sig.get("steer"))
        d = d[np.isfinite(d)]
        if d.size and np.percentile(d, 99) > MAX_ROAD_WHEEL:
            out.append(
                f"plausibility: road-wheel steer reaches {np.percentile(d, 99):.2f} rad (99th "
                "percentile): degrees logged as radians, or a steering-wheel angle? "
                '(set unit = "deg" or steering_ratio)'
            )
    m = _steady(sig)
    if m is None:
        return out
    r = sig.get("yaw_rate")[m]
    u = sig.get("u")[m]
    if sig.has("steer"):
        agree = _agree(sig.get("steer")[m], r)
        if agree < 0.3:
            out.append(
                f"plausibility: steer and yaw rate have opposite signs in {100 * (1 - agree):.0f} % "
                "of steady cornering: one of them is flipped (sign = -1) or the log is SAE"
            )
    if sig.has("ay"):
        ay = sig.get("ay")[m]
        ratio = float(np.median(ay / (u * r)))
        if ratio < 0:
            out.append(
                f"plausibility: lateral acceleration and u·r have opposite signs (median ratio "
                f"{ratio:.2f}): ay or yaw_rate is flipped"
            )
        ratio = abs(ratio)
        if 40 < ratio < 80:  # r reads 57× too small
            out.append(
                f"plausibility: a_y ≈ {ratio:.0f}·u·r: yaw rate converted from deg/s but "
                "logged in rad/s?"
            )
        elif 1 / 80 < ratio < 1 / 40:  # r reads 57× too large
            out.append(
                f"plausibility: a_y ≈ u·r/{1 / ratio:.0f}: yaw rate logged in deg/s but read "
                'as rad/s? (set unit = "deg/s")'
            )
        elif 0.07 < ratio < 0.14:
            out.append(
                f"plausibility: a_y ≈ u·r/{1 / ratio:.1f}: lateral acceleration logged in g?"
            )
        elif ratio > 3 or ratio < 0.33:
            out.append(
                f"plausibility: a_y = {ratio:.2f}·u·r in steady cornering (expected ≈ 1): check units"
            )
    return out
