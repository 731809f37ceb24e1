"""Derived inputs: what real test cars log, turned into what the measures need.

Runs between reading and the measures (Signals → Signals), each step
recorded in ``signals.provenance["derive"]``:

1. sign convention: a log in SAE J670 (y right, z down) is turned into
   ISO 8855 (y left, z up) by flipping every lateral channel together;
2. road-wheel steer from the steering-wheel angle (constant ratio or a
   ratio table), or the mean of the front wheels' angles;
3. lateral velocity from the side-slip angle, V = U·tan β;
4. optional zero-phase low-pass filter of the inputs (Butterworth,
   ``filtfilt``: no delay, so state changes do not move);
and provides the differentiator that ``yawq.forces`` uses for ṙ and a_y when
they are not logged: a Savitzky-Golay derivative (a centred, zero-phase
least-squares polynomial fit, exact for polynomials up to its order).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import InputError
from .signals import Signals
from .vehicle import Vehicle

F64 = NDArray[np.float64]

#: channels that change sign between SAE J670 and ISO 8855 (y and z flip)
LATERAL = (
    "steer", "steer_rear", "v", "yaw_rate", "yaw_acc", "ay", "fy_front", "fy_rear",
    "fy_fl", "fy_fr", "fy_rl", "fy_rr", "steer_fl", "steer_fr", "steer_rl", "steer_rr",
    "steering_wheel", "beta",
)  # fmt: skip
CONVENTIONS = ("iso", "sae")
#: channels the low-pass filter applies to (the inputs of the measures)
FILTERED = ("steer", "steer_rear", "v", "yaw_rate", "fy_front", "fy_rear", "ay", "yaw_acc",
            "fy_fl", "fy_fr", "fy_rl", "fy_rr", "fx_fl", "fx_fr", "fx_rl", "fx_rr")  # fmt: skip


def savgol() -> tuple[Any, Any]:
    """scipy's ``savgol_filter`` and ``savgol_coeffs``, imported only when a log
    needs them (``import scipy.signal`` takes ~0.7 s; ``--help``, ``inspect`` and
    logs with logged accelerations need not pay it)."""
    from scipy.signal import savgol_coeffs, savgol_filter

    return savgol_filter, savgol_coeffs


def uniform_step(time: F64) -> float | None:
    """The sample period if sampling is uniform within 1 %, else None."""
    if time.size < 3:
        return None
    dt = np.diff(time)
    med = float(np.median(dt))
    if med <= 0 or np.max(np.abs(dt - med)) > 0.01 * med:
        return None
    return med


def _on_uniform_grid(time: F64, x: F64, fn: Any) -> F64:
    """Apply ``fn(values, dt)`` on a uniform grid (resampling irregular logs and back)."""
    dt = uniform_step(time)
    if dt is not None:
        return fn(x, dt)
    dt = float(np.median(np.diff(time)))
    span = float(time[-1] - time[0])
    if not span / dt < max(100.0 * time.size, 1e6):  # a huge gap: the grid would not fit
        raise InputError(
            f"time stamps too irregular to resample ({time.size} samples over {span:.6g} s, "
            f"median step {dt:.3g} s)"
        )
    grid = np.arange(time[0], time[-1] + 0.5 * dt, dt)
    return np.interp(time, grid, fn(np.interp(grid, time, x), dt))


def derivative(time: F64, x: F64, window_s: float, order: int = 3) -> F64:
    """dx/dt by a Savitzky-Golay filter of ``window_s`` seconds, polynomial ``order``.

    NaN samples are bridged by interpolation for the fit and stay NaN.
    """
    bad = ~np.isfinite(x)
    if (~bad).sum() < 2:  # nothing to differentiate: undefined everywhere
        return np.full(x.shape, np.nan)
    xf = np.interp(time, time[~bad], x[~bad]) if bad.any() else x

    def sg(values: F64, dt: float) -> F64:
        n = max(order + 2, round(window_s / dt) | 1)  # odd, > order
        if n > values.size:
            raise InputError(
                f"log too short ({values.size} samples) for a {window_s:g} s derivative window"
            )
        if not np.isfinite(values).all():  # overflow while resampling: no fit possible
            return np.gradient(values, dt)
        return savgol()[0](values, n, order, deriv=1, delta=dt, mode="interp")

    out = _on_uniform_grid(time, xf, sg)
    out[bad] = np.nan
    return out


def lowpass(time: F64, x: F64, cutoff_hz: float, order: int = 2) -> F64:
    """Zero-phase Butterworth low-pass (forward-backward, so twice ``order``)."""
    bad = ~np.isfinite(x)
    if bad.all():
        return x

    def filt(values: F64, dt: float) -> F64:
        nyq = 0.5 / dt
        if cutoff_hz >= nyq:
            raise InputError(f"low-pass cut-off {cutoff_hz:g} Hz is not below Nyquist ({nyq:g} Hz)")
        from scipy.signal import butter, sosfiltfilt

        sos = butter(order, cutoff_hz / nyq, output="sos")
        try:
            return sosfiltfilt(sos, values)
        except ValueError:  # fewer samples than the filter's edge padding
            raise InputError(
                f"log too short ({values.size} samples) for the {cutoff_hz:g} Hz low-pass filter"
            ) from None

    xf = np.interp(time, time[~bad], x[~bad]) if bad.any() else x
    out = _on_uniform_grid(time, xf, filt)
    out[bad] = np.nan
    return out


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
    lowpass_hz: float | None = None,
) -> Signals:
    """Return a copy of ``signals`` with everything the measures need derived."""
    ch = dict(signals.channels)
    notes: dict[str, Any] = {"convention": convention}
    t = signals.time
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
    if lowpass_hz:
        for name in FILTERED:
            if name in ch:
                ch[name] = _named(lowpass, signals.source, t, ch[name], lowpass_hz)
        notes["lowpass"] = {"cutoff_hz": lowpass_hz, "filter": "Butterworth order 2, filtfilt"}
    return replace(signals, channels=ch, provenance={**signals.provenance, "derive": notes})


def _named(fn: Any, source: str, *args: Any) -> F64:
    try:
        return fn(*args)
    except InputError as exc:
        raise InputError(exc.problem, source) from None
