"""Derived inputs: what real test cars log, turned into what the measures need.

Runs between reading and the measures (Signals → Signals), each step
recorded in ``signals.provenance["derive"]``:

1. sign convention: a log in SAE J670 (y right, z down) is turned into
   ISO 8855 (y left, z up) by flipping every lateral channel together;
2. road-wheel steer from the steering-wheel angle (constant ratio or a
   ratio table), or the mean of the front wheels' angles;
3. lateral velocity from the side-slip angle, V = U·tan β;
4. optional zero-phase low-pass filter of the inputs (Butterworth,
   ``filtfilt``: no delay, so state changes do not move).

The filters and derivatives live in :mod:`yawq.filters` (shared with
``yawq.forces``, ``yawq.plausibility`` and ``yawq.metrics``).
"""

from __future__ import annotations

import functools
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from .arrays import F64
from .channels import FILTERED, LATERAL
from .errors import InputError
from .filters import lowpass, uniform_step
from .options import CONVENTIONS
from .signals import Provenance, Signals

if TYPE_CHECKING:
    from .noise import NoiseEstimate
from .vehicle import Vehicle

__all__ = ["condition", "derive", "lowpass_inputs", "steer_from_wheel"]


def steer_from_wheel(sw: F64, vehicle: Vehicle) -> tuple[F64, str]:
    """Road-wheel steer [rad] from the steering-wheel angle [rad]."""
    if vehicle.steering_table_deg:
        table = np.asarray(vehicle.steering_table_deg, dtype=np.float64)
        sw_deg = np.degrees(np.abs(sw))
        road = np.interp(sw_deg, table[:, 0], table[:, 1], right=np.nan)
        return np.sign(sw) * np.radians(road), "steering-wheel angle through the steering table"
    if vehicle.steering_ratio:
        return (
            sw / vehicle.steering_ratio,
            f"steering-wheel angle / ratio {vehicle.steering_ratio:g}",
        )
    raise InputError(
        "the log has a steering-wheel angle but no road-wheel steer: give steering_ratio "
        "or steering_table_deg in [vehicle]"
    )


def derive(
    signals: Signals,
    vehicle: Vehicle,
    convention: str = "iso",
) -> Signals:
    """Return a copy of ``signals`` with everything the measures need derived
    (the low-pass is :func:`condition`'s)."""
    ch = dict(signals.channels)
    notes: dict[str, Any] = {"convention": convention}
    if convention not in CONVENTIONS:
        raise InputError(f"unknown convention '{convention}' (use iso or sae)", signals.source)
    if convention == "sae":
        for name in LATERAL:
            if name in ch:
                ch[name] = -ch[name]
        notes["flipped_to_iso"] = [n for n in LATERAL if n in ch]
    if "steer" not in ch:
        if "steering_wheel" in ch:
            try:
                ch["steer"], notes["steer"] = steer_from_wheel(ch["steering_wheel"], vehicle)
            except InputError as exc:
                raise InputError(exc.problem, signals.source) from None
        elif "steer_fl" in ch and "steer_fr" in ch:
            ch["steer"] = 0.5 * (ch["steer_fl"] + ch["steer_fr"])
            notes["steer"] = "mean of steer_fl and steer_fr"
    if "v" not in ch and "beta" in ch and "u" in ch:
        ch["v"] = ch["u"] * np.tan(ch["beta"])
        notes["v"] = "u * tan(beta)"
    prov: Provenance = {**signals.provenance, "derive": notes}
    return replace(signals, channels=ch, provenance=prov)


def condition(signals: Signals, lowpass_hz: float | None) -> tuple[Signals, NoiseEstimate]:
    """Estimate the noise (:func:`yawq.noise.estimate`) and low-pass the inputs:
    at ``lowpass_hz`` when given (0: not at all), else at the cut-off the noise
    calls for, or not at all on a clean log. Both recorded (``provenance.noise``,
    ``provenance.derive.lowpass``)."""
    from .noise import estimate, unhold

    signals, held = unhold(signals)
    est = estimate(signals, held)
    prov: Provenance = {**signals.provenance, "noise": est.to_dict()}
    cutoff = est.cutoff_hz if lowpass_hz is None else (lowpass_hz or None)
    out = replace(signals, provenance=prov, warnings=[*signals.warnings, *est.warnings])
    if cutoff is None:
        return out, est
    basis = "3 x the steer bandwidth" if est.bandwidth_hz is not None else "no steer bandwidth"
    how = None if lowpass_hz else f"auto: white noise on {', '.join(est.noisy)}; {basis}"
    return lowpass_inputs(out, cutoff, how), est


def lowpass_inputs(signals: Signals, cutoff_hz: float, chosen: str | None = None) -> Signals:
    """Every filtered input channel through the zero-phase low-pass (recorded,
    with how the cut-off was ``chosen`` when it was not given)."""
    ch = dict(signals.channels)
    dt = uniform_step(signals.time) or False  # one time base for every channel
    for name in FILTERED:
        if name in ch:
            ch[name] = _named(
                functools.partial(lowpass, dt=dt), signals.source, signals.time, ch[name], cutoff_hz
            )
    notes = dict(signals.provenance.get("derive", {}))
    notes["lowpass"] = {"cutoff_hz": cutoff_hz, "filter": "Butterworth order 2, filtfilt"}
    if chosen:
        notes["lowpass"]["chosen"] = chosen
    prov: Provenance = {**signals.provenance, "derive": notes}
    return replace(signals, channels=ch, provenance=prov)


def _named(fn: Any, source: str, *args: Any) -> F64:
    try:
        out: F64 = fn(*args)
        return out
    except InputError as exc:
        raise InputError(exc.problem, source) from None
