"""Measurement noise estimated from the log itself, and the low-pass it calls for.

Real logs carry white sensor noise that dominates the per-sample verdict
(``docs/method.md`` § 11). It is told apart from the signal by differences:
for white noise of standard deviation σ, first differences have σ·√2 and
second differences σ·√6 (ratio √3); for a signal that is smooth at the
sampling rate, second differences are much smaller than first differences
(ratio ≈ 2π·f·dt ≪ 1). So a channel is *noisy* when the robust ratio
MAD(Δ²x) / MAD(Δx) exceeds :data:`NOISY_RATIO`; its σ is then
1.4826·MAD(Δ²x)/√6 (:func:`yawq.filters.noise_sigma`).

The manoeuvre's bandwidth comes from the steer, the driver's input: the
frequency below which :data:`BANDWIDTH_SHARE` of its variance above the
white-noise floor lies (averaged periodogram). The default low-pass
(``Options.lowpass_hz = None``, "auto") filters the inputs at
:data:`BANDWIDTH_FACTOR` × that bandwidth, within
[:data:`MIN_CUTOFF_HZ`, a quarter of the sampling rate], when any input
channel is noisy — and not at all when none is, so a clean log (a
simulation, an already filtered export) is analysed untouched.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from .arrays import F64
from .channels import FILTERED
from .filters import noise_sigma
from .signals import Signals

#: MAD(Δ²x)/MAD(Δx) above this: white noise dominates the sample-to-sample change
#: (√3 ≈ 1.73 for pure white noise; ≈ 2π·f·dt, far below 1, for a smooth signal)
NOISY_RATIO = 1.0
#: share of the steer's variance (above its noise floor) that defines the bandwidth
BANDWIDTH_SHARE = 0.99
#: the auto cut-off is this many times the manoeuvre bandwidth (zero-phase, order 2
#: forward-backward: at the bandwidth the gain is 1/(1 + 3⁻⁴) = 0.988)
BANDWIDTH_FACTOR = 3.0
#: a grid of at most this many steps over the channel's range is a quantiser's (16 bit);
#: finer "grids" are the floating-point resolution (float32: 2^24 steps and more)
QUANT_LEVELS = 1 << 16
#: the share of the nonzero steps that must be whole multiples of the grid step
QUANT_SHARE = 0.99
QUANT_MIN_STEPS = 64  # nonzero steps needed to call the values a grid
#: the share of the steps that a hold or a step back follows: a quantiser holds a
#: level or dithers between two, a linear ramp (an arithmetic grid too) does neither
QUANT_EVIDENCE = 0.1
#: a sample-and-hold: the median run of repeated values at least this long ...
HOLD_MIN_RUN = 2
#: ... over at least this many runs ...
HOLD_MIN_RUNS = 64
#: ... this share of which are within one sample of the median (a forward fill from a
#: slower rate repeats each value the same number of times, ±1 for a ratio that is
#: not whole; a quantiser's holds, which last as long as the signal stays within a
#: step, spread widely)
HOLD_REGULAR = 0.9
#: a periodogram bin is signal when its power exceeds this many times the largest one of
#: the upper half band (white noise only, by assumption): with 2 averaged segments a
#: noise bin passes 1.5 x the largest of ~1000 others with a chance of ~1e-5, with 16
#: never; a manoeuvre's steer lies decades above its noise floor
SIGNAL_OVER_NOISE = 1.5
MIN_CUTOFF_HZ = 1.0  # Hz, never smooth a handling manoeuvre below this
SEGMENT_S = 40.0  # s, periodogram segment length (resolution 1/40 Hz)
MAX_SEGMENTS = 16  # at most this many periodogram segments, evenly spaced
BLOCK = 4096  # samples per block of a long log's noise estimate
#: samples per sub-block of the check that the noise is the same along the log (10 s
#: at 100 Hz; σ from one sub-block to ~5 %)
SUB_BLOCK = 1024
#: a sub-block's σ above this many times the whole log's: the noise is not one noise
#: (the stationary scatter is ~5 %, a real track log's noise varies with speed and
#: road by up to 2x; 3x is noise that starts, stops or steps partway)
VARYING_FACTOR = 3.0
#: ... and above this share of the channel's largest magnitude: not rounding (float32
#: storage resolves 6e-8 of it; real sensor noise is 1e-4 of the range and more)
VARYING_FLOOR = 1e-5
SAMPLE_BLOCKS = 16  # blocks (65 536 samples, σ to ~0.5 %) the estimate of a long log uses


@dataclass(frozen=True)
class ChannelNoise:
    """The noise of one channel."""

    sigma: float  # estimated white-noise standard deviation, SI units
    ratio: float  # MAD(Δ²x)/MAD(Δx): ≈ 1.73 white noise, ≪ 1 smooth
    noisy: bool  # ratio > NOISY_RATIO
    #: σ of the whole log when the noise varies along it (``sigma`` is then the worst
    #: sub-block's); None: one noise throughout
    overall: float | None = None
    #: the quantisation step when it, not white noise, limits the channel (its σ,
    #: step/√12, is then in ``sigma``); 0: none found, or well within the noise
    quantum: float = 0.0


@dataclass(frozen=True)
class NoiseEstimate:
    """Noise per input channel, the manoeuvre bandwidth and the cut-off they give."""

    channels: dict[str, ChannelNoise]
    bandwidth_hz: float | None  # None: no steer, too short a log, or only noise
    cutoff_hz: float | None  # None: no channel is noisy (no filter)
    rate_hz: float = 0.0  # the sampling rate (1 / median step; 0: not known)
    #: the channels found sample-and-held (:func:`unhold`): their own rate [Hz]
    held_hz: dict[str, float] = field(default_factory=dict)

    @property
    def noisy(self) -> list[str]:
        """The channels where white noise dominates."""
        return [k for k, c in self.channels.items() if c.noisy]

    @property
    def warnings(self) -> list[str]:
        """What the estimate found that a reader of the verdict must know."""
        out = [
            f"{k} is sample-and-held at about {f:.3g} Hz in a {self.rate_hz:.3g} Hz log: "
            "interpolated between its distinct samples (its noise taken at that rate)"
            for k, f in self.held_hz.items()
        ]
        for k, c in self.channels.items():
            if c.quantum:
                out.append(
                    f"{k} is quantised in steps of {c.quantum:.3g} (SI units): its σ "
                    f"{c.quantum / math.sqrt(12.0):.3g} is added to the noise for the "
                    "low-pass and the confidence"
                )
            if c.overall is not None:
                out.append(
                    f"noise on {k} varies along the log (σ up to {c.sigma:.3g} in "
                    f"{SUB_BLOCK}-sample blocks, {c.overall:.3g} overall): the largest is "
                    "used for the low-pass and the confidence"
                )
        return out

    def to_dict(self) -> dict[str, object]:
        """JSON form (recorded under ``provenance.noise``)."""
        out: dict[str, object] = {
            "sigma": {k: c.sigma for k, c in self.channels.items()},
            "noisy": self.noisy,
            "bandwidth_hz": self.bandwidth_hz,
            "cutoff_hz": self.cutoff_hz,
        }
        if self.held_hz:
            out["held_hz"] = dict(self.held_hz)
        return out


def _blocks(y: F64) -> list[F64]:
    """``y`` itself, or :data:`SAMPLE_BLOCKS` evenly spaced contiguous blocks of
    :data:`BLOCK` samples of it for a long log: differences need neighbours,
    not the whole log, and the medians then cost the same for any length."""
    if y.size <= SAMPLE_BLOCKS * BLOCK:
        return [y[np.isfinite(y)]]
    starts = np.linspace(0, y.size - BLOCK, SAMPLE_BLOCKS).astype(np.int64)
    return [b[np.isfinite(b)] for b in y[starts[:, None] + np.arange(BLOCK)]]


def channel_noise(x: F64) -> ChannelNoise:
    """σ and the white-noise test of one channel (finite samples only); a
    quantisation step that limits the channel more than its white noise does
    (:func:`quantum`) adds its σ; noise that grows partway (:func:`_worst_block`)
    gives the worst block's σ."""
    parts = _blocks(x)
    if sum(b.size for b in parts) < 8:
        return ChannelNoise(0.0, 0.0, False)
    d1 = np.concatenate([np.diff(b) for b in parts])
    mad1 = float(np.median(np.abs(d1 - np.median(d1))))
    sigma = noise_sigma(*parts)
    ratio = 0.0 if mad1 == 0.0 else sigma * math.sqrt(6.0) / (1.4826 * mad1)
    q = quantum(parts)
    if q / math.sqrt(12.0) > sigma:  # the steps, not the noise, limit the channel
        return ChannelNoise(math.hypot(sigma, q / math.sqrt(12.0)), ratio, True, quantum=q)
    worst = _worst_block(parts)
    if worst is not None and worst[0] > VARYING_FACTOR * sigma:
        scale = max(float(np.max(np.abs(b))) for b in parts if b.size)
        if worst[0] > VARYING_FLOOR * scale:
            return ChannelNoise(worst[0], worst[1], True, sigma)
    return ChannelNoise(sigma, ratio, ratio > NOISY_RATIO)


def quantum(parts: list[F64]) -> float:
    """The step of the grid the values lie on (a quantiser's: at most
    :data:`QUANT_LEVELS` steps over the range), 0 if there is none: the smallest
    nonzero first difference, when :data:`QUANT_SHARE` of them are whole multiples of
    it and :data:`QUANT_EVIDENCE` of them are followed by a hold or a step back."""
    diffs = [np.diff(b) for b in parts]
    moves = sum(int(np.count_nonzero(x[:-1])) for x in diffs)
    held = sum(int(np.count_nonzero((x[:-1] != 0) & ~(x[:-1] * x[1:] > 0))) for x in diffs)
    if not held >= QUANT_EVIDENCE * moves:
        return 0.0
    d = np.abs(np.concatenate(diffs))
    d = d[d > 0]
    if d.size < QUANT_MIN_STEPS:
        return 0.0
    q = float(d.min())
    span = max(float(np.ptp(b)) for b in parts if b.size)
    if not span / q <= QUANT_LEVELS:
        return 0.0
    k = d / q
    on_grid = float(np.mean(np.abs(k - np.round(k)) < 1e-3))
    return q if on_grid >= QUANT_SHARE else 0.0


def _mad(x: F64) -> F64:
    """The median absolute deviation of each row."""
    out: F64 = np.median(np.abs(x - np.median(x, axis=1, keepdims=True)), axis=1)
    return out


def _worst_block(parts: list[F64]) -> tuple[float, float] | None:
    """σ and ratio of the noisiest sub-block of :data:`SUB_BLOCK` samples that passes
    the white-noise test, None if none does (or there are fewer than two)."""
    rows = [b[: b.size // SUB_BLOCK * SUB_BLOCK].reshape(-1, SUB_BLOCK) for b in parts]
    blocks = np.concatenate(rows) if rows else np.zeros((0, SUB_BLOCK))
    if blocks.shape[0] < 2:
        return None
    mad1 = _mad(np.diff(blocks, axis=1))
    sigma = 1.4826 * _mad(np.diff(blocks, 2, axis=1)) / math.sqrt(6.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(mad1 > 0, sigma * math.sqrt(6.0) / (1.4826 * mad1), 0.0)
    noisy = np.flatnonzero(ratio > NOISY_RATIO)
    if noisy.size == 0:
        return None
    i = noisy[int(np.argmax(sigma[noisy]))]
    return float(sigma[i]), float(ratio[i])


def median_step(time: F64) -> float:
    """The median step between stamps [s] (of a sample of the steps for a long log)."""
    m = time.size - 1  # steps
    if m <= 0:
        return 0.0
    k = max(1, m // (SAMPLE_BLOCKS * BLOCK))  # every k-th step, made alone: no np.diff(time)
    return float(np.median(time[1::k] - time[:-1:k]))


def bandwidth(
    time: F64, x: F64, share: float = BANDWIDTH_SHARE, dt: float | None = None
) -> float | None:
    """The frequency [Hz] below which ``share`` of the variance of ``x`` above its
    white-noise floor lies (Hann-windowed periodogram averaged over segments of
    :data:`SEGMENT_S`; the floor is the median power of the upper half band), at most
    the highest frequency whose power stands clear of the noise
    (:data:`SIGNAL_OVER_NOISE`); None when none does (e.g. a steady circle: the steer
    is constant plus white noise, whose scatter above the floor spreads to Nyquist)."""
    ok = np.isfinite(x)
    if ok.sum() < 64 or time.size < 2:
        return None
    dt = median_step(time) if dt is None else dt
    if not dt > 0:
        return None
    y = np.interp(time, time[ok], x[ok]) if not ok.all() else x
    # the periodogram needs a uniform step: a log with samples missing (dropped at random,
    # a dropout) spans more than its samples at the median step, and is read at the
    # instants of that uniform grid (interpolated, the segments' samples only), not as
    # if its samples were evenly spaced (which shifted everything after each hole)
    span = float(time[-1] - time[0])
    grid = round(span / dt) + 1 if math.isfinite(span) else y.size
    uniform = grid <= y.size
    size = y.size if uniform else grid
    seg = min(size, 1 << max(math.ceil(math.log2(SEGMENT_S / dt)), 6))
    k = size // seg
    starts = np.linspace(0, size - seg, min(k, MAX_SEGMENTS)).astype(np.int64)
    at = starts[:, None] + np.arange(seg)
    blocks = y[at] if uniform else np.interp(time[0] + at * dt, time, y)
    blocks = blocks - blocks.mean(axis=1, keepdims=True)
    power = (np.abs(np.fft.rfft(blocks * np.hanning(seg), axis=1)) ** 2).mean(axis=0)[1:]
    freqs = np.fft.rfftfreq(seg, dt)[1:]
    upper = power[power.size // 2 :]
    floor = float(np.median(upper))
    excess = np.maximum(power - floor, 0.0)
    total = float(excess.sum())
    signal = np.flatnonzero(power > SIGNAL_OVER_NOISE * float(upper.max()))
    if total <= 0.0 or signal.size == 0:  # nothing but the white noise
        return None
    cum = np.cumsum(excess) / total
    share_at = freqs[min(int(np.searchsorted(cum, share)), freqs.size - 1)]
    # the noise's own scatter above the floor is no bandwidth: never beyond the highest
    # frequency whose power stands clear of every bin of the (noise-only) upper half band
    return float(min(share_at, freqs[signal[-1]]))


def hold_knots(x: F64) -> NDArray[np.intp] | None:
    """Where a sample-and-held channel takes each new value (the first sample of
    each run of repeats), or None when ``x`` is not one (see :data:`HOLD_MIN_RUN`,
    :data:`HOLD_MIN_RUNS`, :data:`HOLD_REGULAR`; a channel with a non-finite sample
    is left as it is)."""
    if x.size < HOLD_MIN_RUN * HOLD_MIN_RUNS or not np.isfinite(x).all():
        return None
    knots = np.flatnonzero(np.concatenate(([True], x[1:] != x[:-1])))
    runs = np.diff(knots)  # every run but the last, which the log may cut short
    if runs.size < HOLD_MIN_RUNS:
        return None
    m = float(np.median(runs[1:]))  # the first may be cut short too
    if m < HOLD_MIN_RUN or np.mean(np.abs(runs[1:] - m) <= 1.0) < HOLD_REGULAR:
        return None
    return knots


def unhold(signals: Signals) -> tuple[Signals, dict[str, NDArray[np.intp]]]:
    """``signals`` with every sample-and-held filtered input channel linearly
    interpolated between the samples where it takes a new value (held after the
    last), and those samples per channel; ``signals`` itself when there is none."""
    found = {}
    for name in FILTERED:
        if signals.has(name):
            knots = hold_knots(signals.get(name))
            if knots is not None:
                found[name] = knots
    if not found:
        return signals, found
    ch = dict(signals.channels)
    for name, knots in found.items():
        t = signals.time[knots]
        ch[name] = np.interp(signals.time, t, ch[name][knots])
    return replace(signals, channels=ch), found


def estimate(signals: Signals, held: dict[str, NDArray[np.intp]] | None = None) -> NoiseEstimate:
    """The noise of every filtered input channel of ``signals`` and the auto cut-off.

    ``held``: the channels :func:`unhold` interpolated, with their knots: their noise is
    taken on the knots and stated as the white noise of the log's rate with the same
    low-frequency power, σ·√(n/k) for k knots in n samples."""
    held = held or {}
    chans = {}
    for n in FILTERED:
        if not signals.has(n):
            continue
        x = signals.get(n)
        if n in held:
            c = channel_noise(x[held[n]])
            chans[n] = replace(c, sigma=c.sigma * math.sqrt(x.size / held[n].size))
        else:
            chans[n] = channel_noise(x)
    dt = median_step(signals.time)
    bw = bandwidth(signals.time, signals.get("steer"), dt=dt) if signals.has("steer") else None
    cutoff = None
    if any(c.noisy for c in chans.values()) and dt > 0:
        want = MIN_CUTOFF_HZ if bw is None else BANDWIDTH_FACTOR * bw
        cutoff = float(min(max(want, MIN_CUTOFF_HZ), 0.25 / dt))
    span = float(signals.time[-1] - signals.time[0]) if len(signals) > 1 else 0.0
    held_hz = {k: (v.size - 1) / span for k, v in held.items() if span > 0}
    return NoiseEstimate(chans, bw, cutoff, 1.0 / dt if dt > 0 else 0.0, held_hz)
