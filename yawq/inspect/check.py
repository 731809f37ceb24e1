"""``yawq inspect`` of any log: the format's report (:mod:`.report`, or the reader's own),
then the log read with the suggested map and checked on the data: all-zero channels
taken out of the map (a message field replaced by the next candidate), units the value
ranges give away put into it, the plausibility review's warnings and notes
(:mod:`yawq.plausibility`), and advice such as ``--exact-kinematics`` when the steer is
large at low speed."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from ..channels import REGISTRY as CHANNELS
from ..channels import UNITS
from ..errors import UsageError, YawqError
from ..io.mapping import parse_channel_map
from ..io.memory import OutOfMemoryError, out_of_memory
from ..io.raw import LogInventory
from ..io.readers import detect_format, get_reader, read_log
from ..plausibility import review
from ..signals import Provenance, Signals
from .report import inspect_messages, inspect_table
from .suggest import _p999, _ranked, range_unit, suggest_name

NO_SPEED_KMH = 500.0  # a "speed" beyond this is neither m/s nor km/h (a motor's rpm, ERPM)
STEERING_WHEEL_DEG = 45.0  # |steer| beyond this many "degrees" is a steering-wheel angle
TYPICAL_STEERING_RATIO = 15.0  # for the checks of a steering-wheel angle without a vehicle file
EXACT_STEER = 0.15  # rad: small-angle slip angles err by > 0.7 % beyond this
EXACT_SPEED = 5.0  # m/s: "low speed" for the exact-kinematics advice
EXACT_MIN_S = 0.5  # s of such samples before the advice is given


def _drop_constant(sig: Signals, info: dict[str, Any]) -> tuple[Signals, list[str]]:
    """``sig`` without the channels of the suggested map that are all zero (read as the
    map reads them: message fields, MDF channels), taken out of the map with a note, and
    those channels; a channel of another constant value is kept, with a note."""
    chans = info["suggested_map"]["channels"]
    flat = []
    for ch, x in sig.channels.items():
        x = x[np.isfinite(x)]
        if ch not in chans or x.size < 2 or float(np.ptp(x)) != 0.0:
            continue
        field = chans[ch].get("field", ch)
        if x[0] != 0:
            info["notes"].append(
                f"{ch}: '{field}' is constant {x[0]:.6g} throughout (proposed: check that it "
                "is the measured channel)"
            )
            continue
        flat.append(ch)
        info["notes"].append(
            f"{ch}: '{field}' is all zero throughout: not proposed (map a channel that varies)"
        )
        del chans[ch]
    if not flat:
        return sig, flat
    return replace(sig, channels={k: x for k, x in sig.channels.items() if k not in flat}), flat


def _read_varying(
    path: str,
    fmt: str,
    info: dict[str, Any],
    ranked: dict[str, list[dict[str, Any]]],
    dbc: str | None,
) -> Signals | None:
    """The log read with the suggested map; a message field found all zero is replaced
    by the next field proposed for its channel (an odometry's unused ``twist.angular.z``
    by the IMU's yaw rate) and the log read again, until none is left to try."""
    chans = info["suggested_map"]["channels"]
    used = dict.fromkeys(ranked, 1)  # candidates of each channel tried so far
    last: Signals | None = None
    swapped: list[str] = []
    while True:
        sig = _read_suggested(path, fmt, info["suggested_map"], True, dbc)
        if sig is None:  # the next candidates cannot be read: the last reading stands
            for ch in swapped:
                del chans[ch]
            return last
        info["notes"] += [
            f"{ch}: proposed '{chans[ch]['field']}' of {chans[ch]['topic']} instead"
            for ch in swapped
        ]
        last, flat = _drop_constant(sig, info)
        swapped = [ch for ch in flat if used.get(ch, 1) < len(ranked.get(ch, []))]
        if not swapped:
            return last
        for ch in swapped:
            chans[ch] = ranked[ch][used[ch]]
            used[ch] += 1


def inspect_log(path: str, dbc: str | None = None) -> dict[str, Any]:
    """Inspect any supported log: the report, with the suggested map checked on the data
    (``dbc``: a raw CAN log's database, when it is not beside the log)."""
    fmt = detect_format(path)
    reader = get_reader(fmt)
    takes_database = getattr(reader, "takes_database", False)
    if dbc is not None and not takes_database:
        raise UsageError(f"--dbc is for raw CAN logs (and MF4 bus logging); this is a {fmt} log")
    with out_of_memory(path):
        inv = reader.inventory(path, dbc) if takes_database else reader.inventory(path)  # type: ignore[call-arg]
    messages = isinstance(inv, LogInventory)
    info = own = reader.report(inv, suggest_name)  # a format's own (MDF: channel groups)
    if info is None:
        info = inspect_messages(inv) if isinstance(inv, LogInventory) else inspect_table(inv)
    info["unit_notes"] = {}
    info["suggestions"] = []
    info.setdefault("notes", [])
    if own is None and isinstance(inv, LogInventory):
        sig = _read_varying(path, fmt, info, _ranked(inv), dbc)
    else:
        sig = _read_suggested(path, fmt, info["suggested_map"], messages, dbc)
        sig = None if sig is None else _drop_constant(sig, info)[0]
    if sig is not None:
        sig = _range_units(sig, info)
        found = review(_derived(sig))
        info["warnings"] += found.warnings
        info["notes"] += found.notes
        info["suggestions"] += _advice(sig)
    return info


def _read_suggested(
    path: str, fmt: str, suggested: dict[str, Any], messages: bool, dbc: str | None = None
) -> Signals | None:
    """The log read with the suggested map (None if it cannot be)."""
    try:
        cmap = parse_channel_map(suggested["channels"], None, "suggested map", dbc)
        if messages and not cmap.channels:
            return None
        return read_log(path, fmt, cmap).signals
    except OutOfMemoryError:  # not a log the map does not fit: the report would be partial
        raise
    except YawqError:
        return None


def _range_units(sig: Signals, info: dict[str, Any]) -> Signals:
    """Units the values give away, put into the suggested map (and applied to ``sig``)."""
    chans = info["suggested_map"]["channels"]
    out = dict(sig.channels)
    if "groups" in info:  # MDF: the file's units are applied by the reader
        return sig
    for ch, spec in list(chans.items()):
        if ch == "time" or "unit" in spec or ch not in out:
            continue
        top = _p999(out[ch]) or 0.0
        if CHANNELS[ch].dimension == "speed" and top > NO_SPEED_KMH:
            info["notes"].append(
                f"{ch}: '{spec.get('field', ch)}' reaches {top:.3g} (99.9th percentile): no "
                "speed in m/s or km/h (a motor speed in rpm or ERPM?): not proposed (map the "
                "vehicle's speed)"
            )
            del chans[ch], out[ch]
            continue
        hint = range_unit(ch, out[ch])
        if hint is None:
            continue
        unit, why = hint
        if ch == "steer" and (_p999(out[ch]) or 0.0) > STEERING_WHEEL_DEG:
            why += "; beyond 45 it is a steering-wheel angle in degrees: map it as steering_wheel"
            why += " and give steering_ratio in [vehicle]"
        chans[ch] = {**spec, "unit": unit}
        info["unit_notes"][ch] = why
        out[ch] = out[ch] * UNITS[CHANNELS[ch].dimension][unit]
    return replace(sig, channels=out)


def _derived(sig: Signals) -> Signals:
    """The road-wheel steer and V the analysis would derive, without a vehicle file (a
    steering-wheel angle through a typical ratio: the checks tolerate 6-40)."""
    ch = dict(sig.channels)
    notes: dict[str, str] = {}
    if "steer" not in ch and "steer_fl" in ch and "steer_fr" in ch:
        ch["steer"] = 0.5 * (ch["steer_fl"] + ch["steer_fr"])
        notes["steer"] = "mean of steer_fl and steer_fr"
    elif "steer" not in ch and "steering_wheel" in ch:
        ch["steer"] = ch["steering_wheel"] / TYPICAL_STEERING_RATIO
        notes["steer"] = f"steering-wheel angle / a typical ratio {TYPICAL_STEERING_RATIO:g}"
    if "v" not in ch and "beta" in ch and "u" in ch:
        ch["v"] = ch["u"] * np.tan(ch["beta"])
        notes["v"] = "u * tan(beta)"
    prov: Provenance = {**sig.provenance, "derive": {**sig.provenance.get("derive", {}), **notes}}
    return replace(sig, channels=ch, provenance=prov)


def _advice(sig: Signals) -> list[str]:
    """Options the data call for: ``--exact-kinematics`` when δ is large at low speed."""
    d = _derived(sig)
    if not (d.has("steer") and d.has("u")) or len(d) < 2:
        return []
    steer, u = np.abs(d.get("steer")), d.get("u")
    with np.errstate(invalid="ignore"):
        slow = (u > 1.0) & (u < EXACT_SPEED) & (steer > EXACT_STEER)
    span = float(d.time[-1] - d.time[0])
    seconds = span * float(slow.mean())
    if seconds < EXACT_MIN_S:
        return []
    top = float(np.percentile(steer[slow], 99))
    err = 100.0 * (1.0 - math.atan(top) / top)
    return [
        f"the steer reaches {top:.2f} rad below {EXACT_SPEED:g} m/s ({seconds:.1f} s of the "
        f"log): the small-angle slip angles err by up to {err:.1f} % there; consider "
        "--exact-kinematics"
    ]
