"""Channels that pass the fits but are no measurement: constant or all zero while the
car moves, a lateral velocity that stays near zero while the car corners hard, a
forward speed that holds its value in steps as a set point does."""

from __future__ import annotations

import math

import numpy as np

from ..arrays import F64, Mask
from ..filters import smooth
from ..signals import Signals
from .grid import on_grid
from .limits import HIGHPASS_HZ, LOWPASS_HZ, MIN_SECONDS, MIN_SPEED
from .messages import channel_label

# A channel that never changes (all zero: a filter's state that is never set, an
# unplugged sensor) or that holds its value in steps (a commanded speed) passes the
# fits (relations.py) or makes them skip; it is told by what it looks like, against
# what the other channels say the car does.

HOLD_SHARE = 0.1  # share of samples equal to the one before from which u holds in steps
STILL_V = 0.1  # a v whose variation is below this share of what a_y − u·r says is still
STILL_V_MIN = 0.05  # m/s rms of ∫(a_y − u·r), high-passed, from which V must vary
STILL_V_ABS = 0.02  # m/s rms (high-passed): a v that varies less is "near zero",
STILL_V_P99 = 0.05  # m/s, ... and whose 99th percentile of |v| is within this
MODE_SHARE = 0.05  # share of the samples on one exact value from which u sits on a set point
HARD_AY = 2.0  # m/s², "cornering hard"
HARD_S = 3.0  # s of |a_y| beyond HARD_AY (above walking pace) from which a still v is warned


def channel_faults(sig: Signals) -> list[tuple[str, str]]:
    """(channel, warning) per channel that is constant or all zero while the others say
    the car moves, per lateral velocity that stays (near) zero while the car corners
    hard, and per forward speed that holds its value in steps as a set point does."""
    if not (sig.has("u") and len(sig) >= 8):
        return []
    u = sig.get("u")
    moving = np.isfinite(u) & (u > MIN_SPEED)
    span = float(sig.time[-1] - sig.time[0])
    dt = span / max(len(sig) - 1, 1)
    if not (span > 0 and float(moving.sum()) * dt >= MIN_SECONDS):
        return []
    r = sig.get("yaw_rate") if sig.has("yaw_rate") else None
    ay = sig.get("ay") if sig.has("ay") else None
    hard = 0.0 if ay is None else float((moving & (np.abs(ay) > HARD_AY)).sum()) * dt
    turning = r is not None and bool(
        np.any(r[moving] > 0.05) and np.any(r[moving] < -0.05)  # both ways: not a step
    )
    out: list[tuple[str, str]] = []
    for name in ("steer", "v", "yaw_rate", "ay", "yaw_acc", "fy_front", "fy_rear"):
        if not sig.has(name) or name in _derived_from(sig):
            continue
        whole = sig.get(name)
        if float(np.fmin.reduce(whole)) != float(np.fmax.reduce(whole)):  # varies, or NaN
            continue
        x = whole[moving]
        x = x[np.isfinite(x)]
        if x.size < 8:
            continue
        if name == "steer" and not turning:
            continue  # a step steer holds it
        if name == "v" and hard < HARD_S:
            continue  # a steady turn holds it
        if name in ("yaw_rate", "ay", "yaw_acc", "fy_front", "fy_rear") and not (
            (ay is not None and name != "ay" and float(np.nanstd(ay[moving])) > 0.5)
            or (name == "ay" and turning)
        ):
            continue
        label, where = channel_label(sig, name)
        value = "0" if x[0] == 0 else f"{x[0]:.4g}"
        evidence = (
            f"|a_y| > {HARD_AY:g} m/s² for {hard:.1f} s" if name == "v" or hard >= HARD_S
            else "the yaw rate turns both ways" if turning else "a_y varies"
        )  # fmt: skip
        fix = (
            "remove v from [channels] (yawq then estimates it from a_y, u and r), or map the "
            "measured lateral velocity"
            if name == "v"
            else f"map the field that holds the measured {name} in {where}"
        )
        out.append((
            name,
            f"plausibility: {label} is {value} throughout ({x.size} samples above "
            f"{MIN_SPEED:g} m/s) while {evidence}: a dead or unused channel (a sensor not "
            f"connected, a filter state never set), not a measurement: {fix}",
        ))  # fmt: skip
    if sig.has("v") and "v" not in {c for c, _ in out} and hard >= HARD_S:
        still = _still_v(sig, moving, hard)
        if still:
            out.append(("v", still))
    step = _set_point(sig, u, moving, dt)
    if step:
        out.append(("u", step))
    return out


def _derived_from(sig: Signals) -> set[str]:
    notes = sig.provenance.get("derive", {})
    return {k for k in ("steer", "v") if isinstance(notes, dict) and k in notes}


def _still_v(sig: Signals, moving: Mask, hard: float) -> str | None:
    """A warning when v stays (near) zero while a_y − u·r says V varies."""
    if sig.provenance.get("v_source") == "estimated" or not (sig.has("ay") and sig.has("yaw_rate")):
        return None
    g = on_grid(sig, ["u", "v", "yaw_rate", "ay"])
    if g is None:
        return None
    u, r, ay, v = (g.ch[c] for c in ("u", "yaw_rate", "ay", "v"))
    kin = np.where(np.isfinite(ay) & np.isfinite(u * r), ay - u * r, 0.0)
    integral: F64 = np.cumsum(kin) * g.dt
    vv: F64 = np.where(np.isfinite(v), v, 0.0)
    hp = max(HIGHPASS_HZ, 2.0 / max(v.size * g.dt, g.dt))
    low_i, low_v = smooth(integral, g.dt, hp), smooth(vv, g.dt, hp)
    if low_i is None or low_v is None:
        return None
    sel = np.isfinite(g.ch["u"]) & (g.ch["u"] > MIN_SPEED) & np.isfinite(v)
    edge = int(0.16 / (hp * g.dt))
    sel[:edge] = False
    sel[v.size - edge :] = False
    if int(sel.sum()) < int(MIN_SECONDS / g.dt):
        return None
    rms_kin = math.sqrt(float(np.mean((integral - low_i)[sel] ** 2)))
    rms_v = math.sqrt(float(np.mean((vv - low_v)[sel] ** 2)))
    if not (rms_kin >= STILL_V_MIN and rms_v < min(STILL_V * rms_kin, STILL_V_ABS)):
        return None
    p99 = float(np.percentile(np.abs(g.raw["v"][np.isfinite(g.raw["v"])]), 99))
    if p99 > STILL_V_P99:  # a V that changes slowly (a ramp steer): not still
        return None
    label, _ = channel_label(sig, "v")
    return (
        f"plausibility: {label} stays within ±{p99:.2g} m/s (99th percentile) while the car "
        f"corners hard (|a_y| > {HARD_AY:g} m/s² for {hard:.1f} s) and a_y − u·r says V varies "
        f"by {rms_kin:.2f} m/s rms (v: {rms_v:.3f}): not a measured lateral velocity (a "
        "filter that assumes none?): remove v from [channels] (yawq then estimates it from "
        "a_y, u and r), or map the measured lateral velocity"
    )


def _set_point(sig: Signals, u: F64, moving: Mask, dt: float) -> str | None:
    """A warning when u holds its value in steps, also while it changes fast: a
    commanded speed, not a measured one (a quantised sensor holds only while the speed
    changes by less than a step in a sample)."""
    from ..noise import hold_knots

    x = u[moving]
    x = x[np.isfinite(x)]
    if x.size < 16:
        return None
    dx = np.diff(x)
    held = dx == 0
    share = float(held.mean())
    if share < HOLD_SHARE or held.all() or hold_knots(u) is not None:
        return None  # a measured speed, or a slower sensor held regularly
    step = float(np.percentile(np.abs(dx[~held]), 5))  # the smallest step it makes
    lp = smooth(x, dt, min(LOWPASS_HZ, 0.25 / dt)) if dt > 0 else None
    if lp is None:
        return None
    rate = np.abs(np.gradient(lp, dt))[:-1]
    fast = rate * dt > 2.0 * step  # changing by two steps a sample: a sensor would not hold
    held_fast = float(held[fast].mean()) if float(fast.sum()) * dt >= MIN_SECONDS else 0.0
    values, counts = np.unique(x, return_counts=True)
    mode = float(counts.max()) / x.size  # a measured speed does not sit on one exact value
    if held_fast < HOLD_SHARE and mode < MODE_SHARE:
        return None
    how = (
        f"{100 * held_fast:.0f} % even while it changes by {np.percentile(rate[fast], 50):.2g} m/s²"
        if held_fast >= HOLD_SHARE
        else f"{100 * mode:.0f} % of them exactly {values[np.argmax(counts)]:.4g} m/s"
    )
    label, where = channel_label(sig, "u")
    return (
        f"plausibility: {label} holds its value in steps ({100 * share:.0f} % of its samples "
        f"above {MIN_SPEED:g} m/s repeat the one before, {how}; {values.size} distinct values "
        f"in {x.size}), without a measurement's noise: a commanded or set-point speed, not the "
        f"measured one? map the measured speed (wheel speeds, GNSS, odometry) in {where}"
    )
