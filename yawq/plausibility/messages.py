"""The warnings' words: how a channel is named and the map section to fix, the
evidence quoted, the steer diagnosis (a steering-wheel angle, degrees read as radians,
a ratio), the fix of a longitudinal axis mapped as a_y, and the warnings of the
mistakes found (or, when no single one explains the fits, relation by relation)."""

from __future__ import annotations

import math
import re

from ..io.mapping import ChannelSpec, spec_in_force
from ..signals import Signals
from ..vehicle import Vehicle
from .limits import ACCEL_AXIS_CORR, G
from .mistakes import Mistake, consistent, steer_big
from .relations import Fit

#: a_y ≈ c·U̇ with 1/|c| in this range [m/s²]: the axis mapped as a_y reads in g
G_READ = (0.85 * G, 1.15 * G)
#: an accelerometer field named for its y axis (``linear_acceleration.y``, ``acc_y``,
#: ``ay``, ``AccY``): the head, then the axis letter
_Y_AXIS = re.compile(r"^(.*(?:[._ -]|\ba|acc|accel))(y)$", re.IGNORECASE)


def channel_label(sig: Signals, channel: str) -> tuple[str, str]:
    """How a channel is named in a warning, and the map section(s) to fix."""
    notes = sig.provenance.get("derive", {})
    how = str(notes.get(channel, "")) if isinstance(notes, dict) else ""
    if channel == "steer" and "steering-wheel" in how:
        return f"steer ({how})", "[channels.steering_wheel]"
    if channel == "steer" and "steer_fl" in how:
        return f"steer ({how})", "[channels.steer_fl] and [channels.steer_fr]"
    if channel == "v" and how:
        return f"v ({how})", "[channels.beta]"
    return channel, f"[channels.{channel}]"


def _evidence(fitted: list[Fit], channels: tuple[str, ...] | None = None) -> str:
    """The fits (of ``channels``; all failing ones without) as the warning quotes them."""
    texts: list[str] = []
    for f in fitted:
        if f.state == "skip" or (channels is None and consistent(f, None)):
            continue
        if channels is not None and not any(f.powers.get(c) for c in channels):
            continue
        t = f.text
        if f.state == "uncorrelated":
            t = f"{f.text.split(' ≈')[0]} does not follow {f.regressor} (partial correlation {f.corr:.2f})"
        if t not in texts:
            texts.append(t)
    return "; ".join(texts)


def _spec(sig: Signals, channel: str) -> ChannelSpec | None:
    return spec_in_force(sig.provenance, channel)


def _steer_message(
    sig: Signals, fitted: list[Fit], facts: dict[str, float], vehicle: Vehicle | None = None
) -> str:
    """The steer is k× the Ackermann angle: what that says, with a fix that fits the
    map in force (a unit already set is not suggested again)."""
    head, diag = _steer_parts(sig, fitted, facts, vehicle)
    return f"{head}: {diag}"


def _steer_parts(
    sig: Signals, fitted: list[Fit], facts: dict[str, float], vehicle: Vehicle | None
) -> tuple[str, str]:
    """The steer warning's finding and its diagnosis with the fix."""
    label, where = channel_label(sig, "steer")
    fit = next((f for f in fitted if f.key == "steer_r" and f.state == "value"), None)
    p99 = facts.get("steer_p99", math.nan)
    wheel = "steering_wheel" in where
    spec = _spec(sig, "steering_wheel" if wheel else "steer")
    unit = spec.unit if spec is not None else None
    ratio = vehicle.steering_ratio if vehicle is not None else None
    if fit is None:  # the magnitude alone
        if unit == "deg" or wheel:
            diag = (
                "a steering-wheel angle? (map it as steering_wheel with steering_ratio in "
                "[vehicle])"
                if not wheel
                else f"a wrong steering ratio? (check steering_ratio in [vehicle], now {ratio})"
            )
        else:
            diag = (
                "degrees read as radians, or a steering-wheel angle? "
                f'(set unit = "deg", or scale = 1/steering ratio, in {where})'
            )
        return (
            f"plausibility: {label} reaches {p99:.2f} rad (99th percentile), beyond any "
            "road-wheel angle",
            diag,
        )
    k = fit.value
    ev = f"{fit.text}, expected ≈ 1-2; 99th percentile {p99:.2f} rad"
    if abs(k) < 1:
        return _small_steer(label, where, k, ev, wheel, unit, ratio)
    as_wheel = (
        f"map it as steering_wheel in [channels] (the field as it is; steering_ratio = "
        f"{ratio:g} in [vehicle] then applies)"
        if ratio
        else f"map it as steering_wheel with steering_ratio = {k:.0f} in [vehicle]"
    )
    deg_set = unit == "deg"
    if wheel:  # the road-wheel angle came through the ratio
        if 24 <= k <= 300 and not deg_set:
            now = f', now "{unit}"' if unit else ""
            diag = (
                f'the steering-wheel angle is in degrees but read as radians? (set unit = "deg" '
                f"in {where}{now})"
            )
        else:
            diag = (
                f"the steering ratio is ≈ {k * (ratio or 1):.3g}, not {ratio:g}? (set "
                f"steering_ratio = {k * (ratio or 1):.3g} in [vehicle], or check the unit in "
                f"{where})"
                if ratio
                else f"the steering ratio or the unit in {where} is wrong?"
            )
    elif k < 24 or deg_set:
        scale = "" if ratio else f", or set scale = {1 / k:.3g} in {where}"
        diag = (
            f"a steering-wheel angle, not the road-wheel angle? (steering ratio ≈ {k:.0f}: "
            f"{as_wheel}{scale})"
        )
    elif k <= 40:
        diag = (
            f'degrees read as radians (set unit = "deg" in {where}) or a steering-wheel angle '
            f"(steering ratio ≈ {k:.0f}: {as_wheel})?"
        )
    elif k <= 300:
        diag = f'degrees read as radians? (set unit = "deg" in {where})'
    else:
        diag = (
            "a steering-wheel angle in degrees read as radians? (steering ratio ≈ "
            f'{k / 57.3:.0f}: map it as steering_wheel with unit = "deg" and steering_ratio = '
            f"{k / 57.3:.0f} in [vehicle])"
        )
    return f"plausibility: {label} is {k:.0f}× the Ackermann angle ({ev})", diag


def _small_steer(
    label: str, where: str, k: float, ev: str, wheel: bool, unit: str | None, ratio: float | None
) -> tuple[str, str]:
    """The steer is 1/n of the Ackermann angle: a road-wheel angle divided by a steering
    ratio (mapped as steering_wheel), radians read as degrees, or a wrong scale."""
    head = f"plausibility: {label} is 1/{1 / k:.0f} of the Ackermann angle ({ev})"
    if wheel and ratio and 0.5 <= k * ratio <= 2.0:
        return head, (
            f"a road-wheel angle mapped as steering_wheel? (without the ratio {ratio:g} it is "
            f"≈ {k * ratio:.2g}× the Ackermann angle: map it as steer in [channels], not "
            "steering_wheel)"
        )
    if unit == "deg" and 30.0 <= 1 / k <= 100.0:
        return head, f'radians read as degrees? (remove unit = "deg" from {where})'
    return head, f"check the unit, scale and steering ratio of {where}"


def _what(sig: Signals, m: Mistake, facts: dict[str, float]) -> str:
    """The mistake as the warning names it: ``yaw_rate flipped``."""
    label = " and ".join(channel_label(sig, c)[0] for c in m.channels)
    if m.channel == "steer" and m.kind == "ratio":
        return f"{label} not the road-wheel angle in radians"
    if m.channel == "ay" and m.kind == "axis":
        corr = facts.get("ay_udot_corr", 0.0)
        return (
            f"{label} is the longitudinal acceleration, not the lateral one (it follows u̇, "
            f"correlation {corr:.2f})"
            if abs(corr) >= ACCEL_AXIS_CORR
            else f"{label} is not the lateral acceleration (the wrong axis or channel)"
        )
    return f"{label} {m.what}"


def _fix(
    sig: Signals, m: Mistake, fitted: list[Fit], facts: dict[str, float], vehicle: Vehicle | None
) -> str:
    """The fix of a mistake, for the sections of the map in force."""
    where = " and ".join(channel_label(sig, c)[1] for c in m.channels)
    if m.channel == "steer" and m.kind == "ratio":
        return _steer_parts(sig, fitted, facts, vehicle)[1]
    if m.channel == "ay" and m.kind == "axis":
        return _axis_fix(sig, fitted, where)
    return m.fix.format(where=where)


def _axis_fix(sig: Signals, fitted: list[Fit], where: str) -> str:
    """The fix of a longitudinal axis mapped as a_y. When the field mapped is named for
    the y axis (an IMU mounted turned by 90°, as the F1/10 corpus car's VESC is), the other
    horizontal axis is named, with unit = "g" when a_y ≈ U̇/g says the axis reads in g."""
    spec = _spec(sig, "ay")
    hit = None if spec is None or not spec.field else _Y_AXIS.match(spec.field)
    if spec is None or hit is None:
        return f"map the accelerometer's lateral (y) axis as ay in {where}"
    other = hit.group(1) + ("x" if hit.group(2) == "y" else "X")
    udot = next((f for f in fitted if f.key == "ay_udot"), None)
    in_g = (
        udot is not None
        and spec.unit in (None, "m/s^2")
        and udot.value != 0
        and G_READ[0] <= 1.0 / abs(udot.value) <= G_READ[1]
    )
    unit = ' with unit = "g" (it reads in g: a_y ≈ u̇/g)' if in_g else ""
    return (
        f"'{spec.field}' is the IMU's longitudinal axis here: map its other horizontal axis "
        f"'{other}' as ay in {where}{unit}, and check its sign"
    )


def _message(
    sig: Signals, m: Mistake, fitted: list[Fit], facts: dict[str, float],
    vehicle: Vehicle | None = None,
) -> str:  # fmt: skip
    if m.channel == "steer" and m.kind == "ratio":
        return _steer_message(sig, fitted, facts, vehicle)
    what = _what(sig, m, facts)
    fix = _fix(sig, m, fitted, facts, vehicle)
    return f"plausibility: {what}? ({_evidence(fitted, m.channels)}): {fix}"


def mistake_messages(
    sig: Signals, vehicle: Vehicle | None, found: list[Mistake] | None, fitted: list[Fit],
    facts: dict[str, float],
) -> list[str]:  # fmt: skip
    """The warnings of the mistakes that explain the fits (None: relation by relation)."""
    if found is not None:
        groups = list(dict.fromkeys(m.channels for m in found))
        if len(groups) == 1:
            return [_message(sig, found[0], fitted, facts, vehicle)]
        # several explain the fits alike: all of them, one channel wrong first (likelier
        # than several flipped together), each with its fix
        found = sorted(found, key=lambda m: len(m.also))
        alts = " or ".join(dict.fromkeys(_what(sig, m, facts) for m in found))
        fixes = "; or ".join(dict.fromkeys(_fix(sig, m, fitted, facts, vehicle) for m in found))
        steer_only = {"u", "yaw_rate", "ay"} >= set(sig.channels) - {"time"}
        why = (
            "nothing else logged tells which (a steer or a lateral velocity would)"
            if steer_only
            else "the channels logged fit either alike"
        )
        if {m.channel for m in found} == {"steer", "ay"}:  # mirror images of each other
            why += "; either fix gives the same verdict, the measures being symmetric"
        return [f"plausibility: {alts}? ({_evidence(fitted)}; {why}): {fixes}"]
    out = []  # no single mistake explains it: relation by relation
    if steer_big(facts, fitted):
        out.append(_steer_message(sig, fitted, facts, vehicle))
    for f in fitted:
        if not consistent(f, None):
            out.append(
                f"plausibility: {_evidence([f])} (expected {f.band[0]:.3g}-{f.band[1]:.3g}): "
                f"check the sign, unit and axis of {', '.join(f.powers)}"
            )
    return out
