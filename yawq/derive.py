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

import math
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.polynomial import Polynomial
from numpy.typing import NDArray

from .channels import FILTERED, LATERAL
from .errors import InputError
from .signals import Signals
from .vehicle import Vehicle

F64 = NDArray[np.float64]

CONVENTIONS = ("iso", "sae")


def sg_coeffs(window: int, order: int, *, deriv: int = 0, delta: float = 1.0) -> F64:
    """Savitzky-Golay weights c_k, k = −h..h (h = window // 2): the ``deriv``-th
    derivative at the centre of the least-squares polynomial of ``order``
    through ``window`` samples spaced ``delta`` is Σ c_k·x_{i+k}.

    The same weights as ``scipy.signal.savgol_coeffs(..., use="dot")``.
    """
    h = max(window // 2, 1)
    k = (np.arange(window, dtype=np.float64) - window // 2) / h  # in [-1, 1]: well conditioned
    a = np.vander(k, order + 1, increasing=True)  # a[k, j] = k**j
    return np.linalg.pinv(a)[deriv] * (math.factorial(deriv) / (h * delta) ** deriv)


FFT_MIN_TAPS = 151  # from this window on, FFT convolution beats numpy's direct one
_FFT_CHUNK = 1 << 18  # samples per FFT pass: bounds the temporary memory (~10 MB)


def _correlate_same(x: F64, c: F64) -> F64:
    """out[i] = Σ_k c[h + k]·x[i + k] (zero outside ``x``), for odd ``len(c)``.

    Direct (``np.convolve``) for short kernels; for long ones an overlap-add
    FFT convolution in chunks of ``_FFT_CHUNK`` samples, O(n·log window),
    equal to the direct sum to rounding. Non-finite samples take the direct
    path, where they spoil only the outputs whose window holds them (in an
    FFT they would spoil a whole block).
    """
    w, n = c.size, x.size
    h = w // 2
    if w < FFT_MIN_TAPS or not np.isfinite(x).all():
        return np.convolve(x, c[::-1], mode="same")
    nfft = 1 << max(int(8 * w - 1).bit_length(), 1)
    step = nfft - w + 1  # output samples per block that need no neighbour
    kernel = np.fft.rfft(c[::-1], nfft)
    full = np.zeros(n + w - 1)
    per_chunk = max(_FFT_CHUNK // step, 1) * step
    for start in range(0, n, per_chunk):
        seg = x[start : start + per_chunk]
        nb = -(-seg.size // step)
        blocks = np.zeros((nb, step))
        blocks.reshape(-1)[: seg.size] = seg
        y = np.fft.irfft(np.fft.rfft(blocks, nfft, axis=1) * kernel, nfft, axis=1)
        y = y[:, : step + w - 1]
        out = np.zeros((nb + 1) * step)  # block b's result starts at b·step
        out[: nb * step] += y[:, :step].reshape(-1)
        tails = np.zeros((nb, step))
        tails[:, : w - 1] = y[:, step:]
        out[step:] += tails.reshape(-1)
        m = min(seg.size + w - 1, full.size - start)
        full[start : start + m] += out[:m]
    return full[h : h + n]


def sg_filter(x: F64, window: int, order: int, *, deriv: int = 0, delta: float = 1.0) -> F64:
    """Savitzky-Golay smoothing or derivative, the same result as
    ``scipy.signal.savgol_filter(x, window, order, deriv, delta, mode="interp")``.

    Written with numpy because ``import scipy.signal`` alone costs ~0.7 s, more
    than analysing a short log, and scipy convolves directly, O(n·window): a
    0.25 s derivative window at 1 kHz (251 taps) costs it ~1.5 s per 10 M
    samples. Here the interior is ``_correlate_same`` with ``sg_coeffs``; the
    ``window // 2`` samples at each end come from the polynomial fitted to the
    first and last ``window`` samples ("interp"), as in scipy.
    """
    if window % 2 == 0 or window <= order or window > x.size:
        raise ValueError(f"window {window} must be odd, > order {order} and <= {x.size} samples")
    out = _correlate_same(x, sg_coeffs(window, order, deriv=deriv, delta=delta))
    h = window // 2
    if h == 0:
        return out
    pos = np.arange(window, dtype=np.float64)
    for rows, fit in ((slice(0, h), slice(0, window)), (slice(-h, None), slice(-window, None))):
        poly = Polynomial.fit(pos, x[fit], order).deriv(deriv)
        out[rows] = poly(pos[rows]) / delta**deriv
    return out


def uniform_step(time: F64, rtol: float = 0.01) -> float | None:
    """The sample period (median step) if every step is within ``rtol`` of it, else None."""
    if time.size < 3:
        return None
    dt = np.diff(time)
    med = float(np.median(dt))
    if not (med > 0 and np.max(np.abs(dt - med)) <= rtol * med):  # also None for NaN steps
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
        return sg_filter(values, n, order, deriv=1, delta=dt)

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
