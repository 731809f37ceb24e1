"""Filters and derivatives: the one implementation every module uses.

``yawq.derive`` (optional low-pass of the inputs), ``yawq.forces`` (ṙ and
a_y when they are not logged, ``docs/method.md`` § 3), ``yawq.plausibility``
(the quasi-steady check, § 9) and ``yawq.metrics`` (the ISO 7401 smoothing
and the under-steer gradient's quasi-steady selection, § 8) all import from
here:

- :func:`sg_coeffs`, :func:`sg_filter`: Savitzky-Golay weights and filter
  (a centred, zero-phase least-squares polynomial fit, exact for
  polynomials up to its order), in numpy with an FFT convolution for long
  windows; :func:`sg_noise_gain`: how much white noise it passes;
- :func:`uniform_step`: the sample period if the time base is uniform;
- :func:`odd_window`: a window of about so many seconds as an odd number
  of samples;
- :func:`derivative`: d/dt by a Savitzky-Golay derivative, with explicit
  rules (``fallback``) for what the fit cannot take as given: NaN samples,
  a non-uniform time base, a window longer than the log;
- :func:`lowpass`: zero-phase Butterworth low-pass (:class:`Butterworth2`,
  :func:`filtfilt2`: scipy's ``sosfiltfilt`` in numpy, block-parallel);
- :func:`noise_sigma`: white-noise σ of a smooth signal;
- :func:`first_order`, :func:`alpha_for`, :func:`rts_smooth`: the first-order
  recursion without a per-sample loop and the zero-phase steady-state RTS
  smoother built on it (``yawq.lateral``'s blend of kinematics and tyre model).

A module of its own rather than part of ``yawq.derive``: ``derive`` turns
logged channels into the channels the measures need (sign convention,
steer, lateral velocity), a pipeline stage; these are numerical tools with
no knowledge of channels, needed by stages before and after it.

Two derivative rules exist because the callers need different things, and
each keeps its numbers (the outputs are compared byte for byte):

- ``fallback="resample"`` (the default; forces, plausibility): the result
  is a channel that must be defined on every finite sample, so NaN samples
  are bridged for the fit (and stay NaN), an irregular log is resampled on
  a uniform grid and back, and a window longer than the log is an error;
  the window has at least ``order + 2`` samples;
- ``fallback="gradient"`` (the under-steer gradient's selection): the
  result only selects samples, so where the fit is not possible as given
  (a non-finite sample, a non-uniform time base, a window that shrunk to
  the log holds fewer than ``min_taps`` samples) central differences on
  the samples (``np.gradient``) are used instead, whose NaN/inf stay local.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal

import numpy as np
from numpy.polynomial import Polynomial
from numpy.typing import NDArray

from .arrays import F64
from .blocks import BLOCK, SAMPLE_BLOCKS, all_finite, median
from .errors import InputError

FFT_MIN_TAPS = 151  # from this window on, FFT convolution beats numpy's direct one
_FFT_CHUNK = 1 << 18  # samples per FFT pass: bounds the temporary memory (~10 MB)

#: a time base is uniform when every step is within this fraction of the median
UNIFORM_RTOL = 0.01


# ---------------------------------------------------------------------------
# Savitzky-Golay


def sg_coeffs(window: int, order: int, *, deriv: int = 0, delta: float = 1.0) -> F64:
    """Savitzky-Golay weights c_k, k = −h..h (h = window // 2): the ``deriv``-th
    derivative at the centre of the least-squares polynomial of ``order``
    through ``window`` samples spaced ``delta`` is Σ c_k·x_{i+k}.

    The same weights as ``scipy.signal.savgol_coeffs(..., use="dot")``.
    """
    h = max(window // 2, 1)
    k = (np.arange(window, dtype=np.float64) - window // 2) / h  # in [-1, 1]: well conditioned
    a = np.vander(k, order + 1, increasing=True)  # a[k, j] = k**j
    weights: F64 = np.linalg.pinv(a)[deriv] * (math.factorial(deriv) / (h * delta) ** deriv)
    return weights


def sg_noise_gain(window: int, order: int) -> float:
    """σ_out/σ_in of white noise through the Savitzky-Golay smoother (√Σc_k²)."""
    return float(np.sqrt(np.sum(sg_coeffs(window, order) ** 2)))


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
        direct: F64 = np.convolve(x, c[::-1], mode="same")
        return direct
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


# ---------------------------------------------------------------------------
# time base and windows


def uniform_step(time: F64, rtol: float = UNIFORM_RTOL) -> float | None:
    """The sample period (median step) if every step is within ``rtol`` of it, else None.

    The steps are taken block by block (:func:`yawq.blocks.median`, exact), not as a
    full-length array: at 10 M samples that array and its copies cost 0.2 s a call."""
    if time.size < 3:
        return None
    n_blocks = -(-(time.size - 1) // BLOCK)

    def steps(i: int) -> F64:
        out: F64 = np.diff(time[i * BLOCK : (i + 1) * BLOCK + 1])
        return out

    med = median(steps, n_blocks)
    if not med > 0:  # also None for NaN steps
        return None
    limit = rtol * med
    for i in range(n_blocks):  # a loop over blocks, not samples
        if not float(np.max(np.abs(steps(i) - med))) <= limit:
            return None
    return med


def odd_window(window_s: float, dt: float, n: int | None = None, minimum: int = 1) -> int | None:
    """About ``window_s`` seconds at step ``dt`` as an odd number of samples.

    ``round(window_s / dt)`` (at least 1), rounded up to odd; with ``n`` at
    most ``n`` (the largest odd number ≤ n); None if below ``minimum``.
    """
    w = max(round(window_s / dt), 1) | 1
    if n is not None and w > n:
        w = n - 1 + n % 2
    return w if w >= minimum else None


def _on_uniform_grid(time: F64, x: F64, fn: Callable[[F64, float], F64], dt: float | None) -> F64:
    """Apply ``fn(values, dt)`` on a uniform grid: on the samples if ``dt`` (the
    uniform step) is given, else on a grid of the median step, interpolated back."""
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
    resampled: F64 = np.interp(time, grid, fn(np.interp(grid, time, x), dt))
    return resampled


def _bridged(time: F64, x: F64) -> tuple[F64, NDArray[np.bool_]] | None:
    """``x`` with its non-finite samples linearly interpolated, and where they
    were; None with fewer than 2 finite samples."""
    bad = ~np.isfinite(x)
    if (~bad).sum() < 2:
        return None
    return (np.interp(time, time[~bad], x[~bad]) if bad.any() else x), bad


# ---------------------------------------------------------------------------
# derivative and low-pass

Fallback = Literal["resample", "gradient"]


def derivative(
    time: F64,
    x: F64,
    window_s: float,
    order: int = 3,
    *,
    fallback: Fallback = "resample",
    rtol: float = UNIFORM_RTOL,
    min_taps: int = 5,
    dt: float | Literal[False] | None = None,
) -> F64:
    """dx/dt [unit of x per s] by a Savitzky-Golay derivative of ``window_s``
    seconds, polynomial ``order``, on a time base uniform to ``rtol``.

    ``fallback`` (see the module docstring): ``"resample"`` bridges NaN
    samples (they stay NaN), resamples an irregular log, and raises
    :class:`~yawq.errors.InputError` for a window longer than the log;
    ``"gradient"`` uses ``np.gradient(x, time)`` where the fit is not
    possible as given (``min_taps``: the fewest samples of a fit).
    ``dt``: the uniform step if the caller has it (``uniform_step(time,
    rtol)``, e.g. to differentiate several channels on one time base),
    ``False`` if it found the time base non-uniform, None: found here.
    Fewer than 2 (finite) samples give NaN everywhere.
    """
    step = uniform_step(time, rtol) if dt is None else (dt or None)
    if fallback == "gradient":
        return _sg_or_gradient(time, x, window_s, order, step, min_taps)
    if fallback != "resample":
        raise ValueError(f"unknown fallback {fallback!r} (use resample or gradient)")
    bridged = _bridged(time, x)
    if bridged is None:  # nothing to differentiate: undefined everywhere
        return np.full(x.shape, np.nan)
    xf, bad = bridged

    def sg(values: F64, delta: float) -> F64:
        n = max(order + 2, odd_window(window_s, delta) or 1)  # odd, > order
        if n > values.size:
            raise InputError(
                f"log too short ({values.size} samples) for a {window_s:g} s derivative window"
            )
        if not np.isfinite(values).all():  # overflow while resampling: no fit possible
            grad: F64 = np.gradient(values, delta)
            return grad
        return sg_filter(values, n, order, deriv=1, delta=delta)

    out = _on_uniform_grid(time, xf, sg, step)
    out[bad] = np.nan
    return out


def _sg_or_gradient(
    time: F64, x: F64, window_s: float, order: int, dt: float | None, min_taps: int
) -> F64:
    """``fallback="gradient"``: the Savitzky-Golay derivative on the samples if
    the step ``dt`` is uniform, every value finite and the window (shrunk to
    the log) at least ``min_taps``; else ``np.gradient(x, time)``."""
    if x.size < 2:
        return np.full(x.shape, np.nan)
    if dt is not None and np.isfinite(x).all():
        w = odd_window(window_s, dt, x.size, min_taps)
        if w is not None:
            return sg_filter(x, w, order, deriv=1, delta=dt)
    grad: F64 = np.gradient(x, time)
    return grad


def lowpass(
    time: F64, x: F64, cutoff_hz: float, *, dt: float | Literal[False] | None = None
) -> F64:
    """Zero-phase Butterworth low-pass: order 2, forward and backward (so 4 in all).

    The same result as ``scipy.signal.sosfiltfilt(butter(2, cutoff_hz / nyq,
    output="sos"), x)`` (odd extension of 9 samples at each end, each pass
    started at rest on its first value), to rounding: see :func:`filtfilt2`.
    NaN samples are bridged by interpolation for the filter and stay NaN;
    an irregular log is filtered on a uniform grid and interpolated back.
    ``dt`` as for :func:`derivative` (the uniform step if the caller has it,
    ``False`` if the time base is not uniform, None: found here).
    """
    bad = None if all_finite(x) else ~np.isfinite(x)  # no full-length mask when all are
    if bad is not None and bad.all():
        return x

    def filt(values: F64, dt: float) -> F64:
        nyq = 0.5 / dt
        if cutoff_hz >= nyq:
            raise InputError(f"low-pass cut-off {cutoff_hz:g} Hz is not below Nyquist ({nyq:g} Hz)")
        if values.size <= _EDGE:
            raise InputError(
                f"log too short ({values.size} samples) for the {cutoff_hz:g} Hz low-pass filter"
            )
        return filtfilt2(values, Butterworth2(cutoff_hz * dt))

    xf = x if bad is None else np.interp(time, time[~bad], x[~bad])
    step = uniform_step(time) if dt is None else (dt or None)
    out = _on_uniform_grid(time, xf, filt, step)
    if bad is not None:
        out[bad] = np.nan
    return out


# ---------------------------------------------------------------------------
# the Butterworth recursion, block-parallel in numpy

#: samples each end of the odd extension (scipy's default padlen: 3 x 3 taps)
_EDGE = 9
_BLOCK = 32  # samples per block of the recursion (16-32: fastest, 64: 1.6x the time at 10 M)
_ROWS = 16384  # blocks per product with the states: a bounded temporary (8 MB)


class Butterworth2:
    """The second-order digital Butterworth low-pass at ``cutoff`` (a fraction
    of the sampling rate, below 0.5): the bilinear transform with the cut-off
    pre-warped, as ``scipy.signal.butter(2, 2 * cutoff)``.

    With K = tan(π·cutoff) and g = 1/(1 + √2·K + K²):
    H(z) = b₀·(1 + z⁻¹)² / ((1 − p·z⁻¹)(1 − p̄·z⁻¹)), b₀ = K²·g, poles
    p = α ± iω = ((1 − K²) ± i·√2·K)·g. Realised in the *coupled form*
    s' = A·s + B·x, y = C·s + D·x with A = r·R(θ) (p = r·e^{iθ}), B = (1, 0):
    A is a scaled rotation, so its powers A^k = r^k·R(kθ) are exact in closed
    form and never grow — unlike the direct forms, whose states cancel each
    other for a cut-off far below the sampling rate (errors ×1e4 at 0.01 Hz
    on a 1 kHz log). Every coefficient is computed from K without differences
    of nearly equal numbers.
    """

    def __init__(self, cutoff: float) -> None:
        k = math.tan(math.pi * cutoff)
        g = 1.0 / (1.0 + math.sqrt(2.0) * k + k * k)
        self.b0 = k * k * g
        self.alpha, self.omega = (1.0 - k * k) * g, math.sqrt(2.0) * k * g
        self.r, self.theta = math.hypot(self.alpha, self.omega), math.atan2(self.omega, self.alpha)
        # C from H(z) − b₀ = (β₁·z⁻¹ + β₂·z⁻²)/(1 + a₁·z⁻¹ + a₂·z⁻²), β₁ = b₁ − a₁·b₀ and
        # β₂ = b₂ − a₂·b₀, with 1 − a₂ = 2√2·K·g and 1 − α = (√2·K + 2K²)·g in closed form
        beta1 = 2.0 * self.b0 * (1.0 + self.alpha)
        beta2 = self.b0 * 2.0 * math.sqrt(2.0) * k * g
        self.c = np.array([beta1, (beta2 + beta1 * self.alpha) / self.omega])
        one_minus_alpha = (math.sqrt(2.0) * k + 2.0 * k * k) * g
        det = one_minus_alpha**2 + self.omega**2
        self.rest = np.array([one_minus_alpha, self.omega]) / det  # (I − A)⁻¹·B: at rest on 1

    def powers(self, k: NDArray[np.int64]) -> tuple[F64, F64]:
        """A^k = r^k·[[cos kθ, −sin kθ], [sin kθ, cos kθ]] as (r^k·cos kθ, r^k·sin kθ)."""
        rk = self.r ** k.astype(np.float64)
        return rk * np.cos(k * self.theta), rk * np.sin(k * self.theta)

    def run(self, x: F64, x0: float, out: F64 | None = None) -> F64:
        """The causal filter over ``x`` (contiguous), at rest on ``x0`` before it
        (input and output constant at x0: ``scipy.signal.sosfilt_zi`` · x0), into
        ``out`` (another array of that size) if given."""
        n, w = x.size, _BLOCK
        cos, sin = self.powers(np.arange(w + 1))
        c1, c2 = self.c
        h = np.empty(w)  # impulse response: h₀ = D, h_k = C·A^(k−1)·B
        h[0], h[1:] = self.b0, c1 * cos[:-2] + c2 * sin[:-2]
        lag = np.subtract.outer(np.arange(w), np.arange(w))
        toeplitz = np.where(lag >= 0, h[np.maximum(lag, 0)], 0.0)  # zero-state response in a block
        from_state = np.stack(
            (c1 * cos[:w] + c2 * sin[:w], c2 * cos[:w] - c1 * sin[:w]), 1
        )  # C·A^j
        to_state = np.stack((cos[w - 1 :: -1], sin[w - 1 :: -1]), 1)  # A^(w−1−i)·B
        nb = n // w
        blocks = x[: nb * w].reshape(nb, w)
        # the state at the start of each block (the last one: the tail's) as s₀ + i·s₁,
        # on which A acts as multiplication by p = r·e^(iθ)
        state = np.empty(nb + 1, dtype=np.complex128)
        pairs = state.view(np.float64).reshape(nb + 1, 2)
        pairs[0] = self.rest * x0
        np.matmul(blocks, to_state, out=pairs[1:])  # each block's own contribution
        # s_k = p^w·s_(k−1) + c_k by doubling: after the pass at lag d each state holds its
        # last 2d terms; stop once |p^(w·d)| is below rounding
        pw, d = complex(cos[w], sin[w]), 1
        while d < nb + 1 and abs(pw) > 1e-18:
            state[d:] += pw * state[:-d]
            pw, d = pw * pw, 2 * d
        out = np.empty(n) if out is None else out
        rows = out[: nb * w].reshape(nb, w)
        np.matmul(blocks, toeplitz.T, out=rows)  # one call: BLAS is slow to start
        starts = pairs[:nb]
        for i in range(0, nb, _ROWS):  # a loop over chunks of blocks, not samples
            rows[i : i + _ROWS] += starts[i : i + _ROWS] @ from_state.T
        tail = n - nb * w
        if tail:
            rest = np.zeros(w)
            rest[:tail] = x[nb * w :]
            out[nb * w :] = (toeplitz @ rest + from_state @ pairs[nb])[:tail]
        return out


def filtfilt2(x: F64, f: Butterworth2) -> F64:
    """``f`` forward then backward over ``x`` (finite, more than 9 samples) extended
    by 9 samples of odd symmetry at each end — ``scipy.signal.sosfiltfilt``'s
    defaults — so the result has no phase lag and no start-up transient.

    Each pass is a linear recursion, computed block-parallel (no loop over
    samples): in blocks of 32 samples, the response to the block's own samples
    is one matrix product with the 32 × 32 Toeplitz matrix of the impulse
    response, and the states at the block starts follow from
    s_k = A^32·s_(k−1) + (the block's own contribution) by a doubling scan,
    log₂ of the filter's memory in blocks steps. Equal to scipy's sequential
    recursion to rounding (≤ 1e-12 relative at 1.5 Hz on 1 kHz, tested).
    """
    n, e = x.size, _EDGE
    ext = np.empty(n + 2 * e)
    ext[:e] = 2.0 * x[0] - x[e:0:-1]
    ext[e : e + n] = x
    ext[e + n :] = 2.0 * x[-1] - x[-2 : -(e + 2) : -1]
    y = f.run(ext, float(ext[0]))
    ext[:] = y[::-1]  # two buffers in all: each pass writes into the other
    f.run(ext, float(ext[0]), out=y)
    ext[:n] = y[::-1][e : e + n]
    out: F64 = ext[:n]
    return out


# ---------------------------------------------------------------------------
# noise


def noise_sigma(*segments: F64) -> float:
    """White-noise σ from the median absolute second difference of the segments.

    For a smooth signal second differences are tiny (y''·dt²); for white
    noise of σ their standard deviation is √6·σ. The MAD (×1.4826, the
    Gaussian consistency factor) ignores steps, kinks and outliers.
    Segments shorter than 3 samples are skipped; 0 with fewer than 2
    differences in all.
    """
    if len(segments) == 1 and segments[0].size - 2 > 2 * SAMPLE_BLOCKS * _D2_BLOCK:
        return _long_noise_sigma(segments[0])
    d = np.concatenate([np.diff(y, 2) for y in segments if y.size >= 3] or [np.zeros(0)])
    if d.size < 2:
        return 0.0
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(6.0))


#: samples per block of the second differences of a long series in :func:`noise_sigma`
#: (from 2·16 blocks on, 2 M samples: below, the full-length arrays are cheaper)
_D2_BLOCK = 1 << 16


def _long_noise_sigma(y: F64) -> float:
    """:func:`noise_sigma` of one long series, the same number, without its
    full-length second difference and the two copies its medians take: the
    second differences are made block by block, twice per median
    (:func:`yawq.blocks.median`)."""
    n2, size = y.size - 2, _D2_BLOCK

    def d2(i: int) -> F64:
        lo = i * size
        return np.diff(y[lo : min(lo + size, n2) + 2], 2)

    n_blocks = -(-n2 // size)
    m = median(d2, n_blocks)
    mad = median(lambda i: np.abs(d2(i) - m), n_blocks)
    return float(1.4826 * np.float64(mad) / math.sqrt(6.0))


def smooth(x: F64, dt: float, cutoff_hz: float) -> F64 | None:
    """Zero-phase low-pass in numpy (no ``scipy.signal``, ~1 s to import): a centred
    moving average over T = 0.32/cutoff_hz s, twice (a triangular kernel; gain
    sinc²(f·T), −3 dB at ``cutoff_hz``, side lobes below −26 dB). NaN samples are
    bridged for the filter and stay NaN; None if the series is shorter than T."""
    w = odd_window(0.32 / cutoff_hz, dt) or 1
    bad = ~np.isfinite(x)
    if w > x.size or bad.all():
        return None
    y = x
    if bad.any():
        idx = np.flatnonzero(~bad)
        y = np.interp(np.arange(x.size, dtype=np.float64), idx.astype(np.float64), x[idx])
    if w > 1:
        y = sg_filter(sg_filter(y, w, 0), w, 0)
    out: F64 = np.where(bad, np.nan, y)
    return out


# --- the zero-phase smoother of a random walk (yawq.lateral's blend) ------------

#: the block length of the first-order recursion keeps α^(−j) below e^BLOCK_LOG
BLOCK_LOG = 100.0


def first_order(x: F64, a: float) -> F64:
    """y[k] = a·y[k−1] + x[k], y[−1] = 0, for 0 ≤ a < 1, without a per-sample loop.

    In blocks of B samples (a^(−B) ≤ e^:data:`BLOCK_LOG`) the recursion has
    the closed form y[j] = a^j·Σ_{i≤j} a^(−i)·x[i] + a^(j+1)·y_in. A block's
    y_in is the previous block's last value, in which the block before that
    has decayed by a^B ≤ e^−100: the previous block's own sum is y_in to
    double precision.
    """
    n = x.size
    if n == 0 or a <= 0.0:
        return x.astype(np.float64, copy=True)
    if not a < 1.0:
        raise ValueError(f"first_order needs 0 <= a < 1, got {a!r}")
    lna = math.log(a)
    block = max(1, min(n, int(BLOCK_LOG / -lna)))
    nb = -(-n // block)
    flat = np.zeros(nb * block)
    flat[:n] = x
    j = np.arange(block, dtype=np.float64)
    local = np.cumsum(flat.reshape(nb, block) * np.exp(-lna * j), axis=1) * np.exp(lna * j)
    if nb > 1:
        carry = np.concatenate(([0.0], local[:-1, -1]))  # y_in of each block
        local += carry[:, None] * np.exp(lna * (j + 1.0))
    out: F64 = local.reshape(-1)[:n]
    return out


def alpha_for(crossover_hz: float, dt: float) -> float:
    """α of the kernel α^|k| whose normalised gain is 1/2 at ``crossover_hz``.

    The gain is (1 − α)²/(1 − 2α·cos ω + α²), ω = 2π·f·dt; it is 1/2 where
    2α(1 − cos ω) = (1 − α)², i.e. α = 1 + c − √((1 + c)² − 1) with
    c = 1 − cos ω.
    """
    c = 1.0 - math.cos(2.0 * math.pi * crossover_hz * dt)
    return 1.0 + c - math.sqrt((1.0 + c) ** 2 - 1.0)


def two_sided(y: F64, alpha: float) -> F64:
    """Σ_j α^|k−j|·y_j."""
    out: F64 = first_order(y, alpha) + first_order(y[::-1], alpha)[::-1] - y
    return out


def rts_smooth(x: F64, weight: F64, alpha: float, norm: F64 | None = None) -> F64:
    """Σ_j α^|k−j|·w_j·x_j / Σ_j α^|k−j|·w_j: in the interior of a log with equal
    weights, the steady-state RTS smoother of a random walk observed with white
    noise (zero phase; gain 1/2 at the crossover of :func:`alpha_for`).

    ``weight`` 0 drops a sample (``x`` must still be finite there); ``norm``:
    the denominator if the caller has it (the same weights and α). NaN where
    no weight is within reach.
    """
    den = two_sided(weight, alpha) if norm is None else norm
    num = two_sided(weight * x, alpha)
    with np.errstate(invalid="ignore", divide="ignore"):
        out: F64 = np.where(den > 1e-300, num / den, np.nan)
    return out
