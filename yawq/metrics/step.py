"""Step steer: detection (:func:`find_step`) and the settings and results shared with
the ISO 7401:2011 yaw-rate step response (:mod:`yawq.metrics.step_response`).

ISO 7401:2011 (*Road vehicles — Lateral transient response test methods —
Open-loop test methods*), step steer input: the yaw-rate *response time*
(from the 50 % steer instant to 90 % of the steady-state yaw-rate change),
the *peak response time* (from the 50 % steer instant to the yaw-rate peak),
the *overshoot* of the yaw rate and the steady-state yaw-rate gain. ISO 7401
takes the instant at which the steer has made 50 % of its change as the time
reference t0; so does this module (``docs/method.md`` § 8).

:func:`find_step` and :func:`~yawq.metrics.step_response.measure_step_response`
take the settings as one :class:`StepOptions`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arrays import F64
from ..blocks import all_finite, median_of
from ..filters import noise_sigma
from ._common import as_f64

#: automatic smoothing: yaw-rate noise above 0.1 % of the response switches on
#: a cubic Savitzky-Golay filter of this window [s] (see :func:`measure_step_response`)
AUTO_SMOOTH_S = 0.1
AUTO_SMOOTH_NOISE = 1e-3
#: the smoothing and the derivatives need a time base uniform to 1e-6 relative
STEP_RTOL = 1e-6


@dataclass(frozen=True)
class StepOptions:
    """Settings of the step detection and the ISO 7401 step response.

    Attributes
    ----------
    min_step : float
        Smallest |steer change| that counts as a step [rad] (0.002 rad road
        wheel ≈ 0.11°, ≈ 2° at the hand wheel for a 16:1 ratio).
    hold_tol : float
        The initial and final holds stay within this fraction of the step of
        their level, plus 5 σ of the steer noise [-].
    max_rise_s : float
        Longest accepted 10-90 % steer rise [s]; ISO 7401 asks for a rise of
        about 0.1 s (0.08-0.15 s); 0.5 s still separates a step from a slow
        ramp or a sine of the usual 0.2-2 Hz.
    min_hold_s : float
        Shortest initial hold (straight running) before the rise [s].
    steady_fraction : float
        The steady state is the mean over this last fraction of the part of
        the log after t0 [-]; in the detection, the median steer over this
        last fraction of the log is the first estimate of the final level.
    steady_window_s : float or None
        The steady state over the last so many seconds instead [s].
    settle_tol : float
        In the steady window the yaw-rate drift (line fit) and its variation
        beyond noise must each stay below this fraction of the yaw-rate
        change [-].
    min_overshoot : float
        Overshoot below this fraction is reported as 0, no peak [-].
    smooth_s : float or None
        Savitzky-Golay window for the yaw rate [s]; None automatic, 0 none.
    initial_steer : float or None
        Initial steer of a declared step [rad]; None: the median steer
        before t0, else 0.
    """

    min_step: float = 0.002
    hold_tol: float = 0.05
    max_rise_s: float = 0.5
    min_hold_s: float = 0.1
    steady_fraction: float = 0.2
    steady_window_s: float | None = None
    settle_tol: float = 0.02
    min_overshoot: float = 1e-4
    smooth_s: float | None = None
    initial_steer: float | None = None


@dataclass(frozen=True)
class StepInfo:
    """A step steer found in (or declared for) a log.

    Attributes
    ----------
    t0 : float
        Time reference [s]: the instant the steer has made 50 % of its change
        (ISO 7401), or the declared step time.
    steer_initial, steer_final : float
        Median steer of the initial and final holds [rad].
    rise_time : float or None
        Steer rise time, 10 % to 90 % of the change [s]; None for a declared
        step (not measured).
    hold_end : float
        Last instant of the initial hold [s]: samples at or before it are the
        initial straight running (for a declared step: samples before t0).
    declared : bool
        True when ``t0`` was given rather than detected.
    notes : tuple of str
        How the step was found, and any assumption made.
    """

    t0: float
    steer_initial: float
    steer_final: float
    rise_time: float | None
    hold_end: float
    declared: bool = False
    notes: tuple[str, ...] = ()

    @property
    def steer_step(self) -> float:
        """Steer change δ_final − δ_initial [rad]."""
        return self.steer_final - self.steer_initial


@dataclass(frozen=True)
class StepDetection:
    """The outcome of :func:`find_step`: the step, or why there is none.

    Attributes
    ----------
    step : StepInfo or None
        None when the log is not a step.
    reason : str or None
        Why ``step`` is None (a sentence starting "no step"); None otherwise.
    """

    step: StepInfo | None
    reason: str | None = None


@dataclass(frozen=True)
class StepMetrics:
    """ISO 7401 step-steer metrics of the yaw rate (None: not determined).

    Attributes
    ----------
    response_time : float or None
        From t0 to 90 % of the steady-state yaw-rate change [s].
    peak_response_time : float or None
        From t0 to the yaw-rate peak [s]; None for a response without a peak.
    overshoot : float or None
        (r_peak − r_0)/(r_ss − r_0) − 1 [-]; 0 when there is no peak.
    yaw_rate_gain : float or None
        Steady-state yaw-rate gain (r_ss − r_0)/(δ_ss − δ_0) [1/s].
    yaw_rate_initial : float
        r_0, median yaw rate of the initial hold [rad/s].
    yaw_rate_steady : float or None
        r_ss, mean yaw rate over the steady window [rad/s]; None if the window
        is not steady.
    yaw_rate_peak : float or None
        Peak yaw rate [rad/s].
    steer_steady : float
        δ_ss, mean steer over the steady window [rad].
    speed : float
        Mean forward speed after t0 [m/s].
    steady_window : tuple of float
        The window [s] the steady state is averaged over.
    settled : bool
        The steady window passed the steadiness check.
    yaw_rate_noise : float
        Estimated white-noise σ of the yaw rate [rad/s].
    smoothing_s : float or None
        Savitzky-Golay window applied to the yaw rate [s], None if none.
    notes : list of str
        Why a metric is None, and any assumption made.
    """

    response_time: float | None
    peak_response_time: float | None
    overshoot: float | None
    yaw_rate_gain: float | None
    yaw_rate_initial: float
    yaw_rate_steady: float | None
    yaw_rate_peak: float | None
    steer_steady: float
    speed: float
    steady_window: tuple[float, float]
    settled: bool
    yaw_rate_noise: float
    smoothing_s: float | None
    notes: list[str] = field(default_factory=list)


# ---------------------------------------------------------------------------
# crossings


def _crossings(t: F64, y: F64, level: float) -> F64:
    """Times [s] at which ``y`` crosses ``level`` upwards, linearly interpolated.

    A crossing is a pair of neighbours with ``y[i] < level <= y[i+1]``; its
    time is the linear interpolation between them.
    """
    d = y - level
    i = np.flatnonzero((d[:-1] < 0) & (d[1:] >= 0))
    frac = -d[i] / (d[i + 1] - d[i])
    times: F64 = t[i] + frac * (t[i + 1] - t[i])
    return times


def crossing(t: F64, y: F64, level: float) -> tuple[float | None, int]:
    """The median upward crossing time of ``level`` and the number of crossings.

    With a clean signal there is one crossing. With noise a signal passing a
    level crosses it a few times; their median is an unbiased estimate of
    the crossing of the underlying signal (the first crossing is biased
    early).
    """
    c = _crossings(t, y, level)
    if c.size == 0:
        return None, 0
    return float(np.median(c)), int(c.size)


# ---------------------------------------------------------------------------
# step detection


def find_step(
    time: ArrayLike,
    steer: ArrayLike,
    options: StepOptions | None = None,
    *,
    t0: float | None = None,
) -> StepDetection:
    """Find a step steer in a log, or describe a declared one.

    A *step* is: the steer holds a near-constant initial value for at least
    ``min_hold_s``, rises (or falls) by at least ``min_step`` with a 10-90 %
    rise time of at most ``max_rise_s``, and then holds a near-constant final
    value to the end of the log. *Near-constant* means within
    ``hold_tol``·|step| + 5·σ of the hold's level, σ being the steer's white
    noise estimated from its second differences (median absolute
    deviation).

    Procedure: the initial level is the median steer over the first
    ``min_hold_s``, the final level the median over the last
    ``steady_fraction`` of the log; the rise is bracketed by the last sample
    within the initial band before the first 90 % sample and the first sample
    within the final band after it; the levels are then refined as the medians
    of the two holds. Crossing times of the 10, 50 and 90 % levels are
    interpolated linearly between samples (median of the crossings if noise
    makes several).

    Parameters
    ----------
    time : array_like
        Time [s], strictly increasing.
    steer : array_like
        Road-wheel steer angle [rad] (any sign).
    options : StepOptions, optional
        The thresholds (defaults: :class:`StepOptions`).
    t0 : float, optional
        A declared step time [s]: no detection; the initial steer is
        ``options.initial_steer``, else the median steer before ``t0``, else
        0 (a log that starts at the step, e.g. a simulated one, from straight
        running); the final steer is the median over the last
        ``steady_fraction`` of the log; the rise time is not measured.

    Returns
    -------
    StepDetection
        ``step`` None, with the ``reason``, when the log is not a step (too
        small a change, no flat initial or final hold, too slow a rise, e.g.
        a sine or a ramp).
    """
    opts = options or StepOptions()
    t, d = as_f64(time), as_f64(steer)
    if t.shape != d.shape or t.ndim != 1:
        raise ValueError("time and steer must be 1-D arrays of the same length")
    if t.size < 5 or not (all_finite(t) and all_finite(d)):
        return StepDetection(None, "no step: fewer than 5 samples or non-finite time/steer values")
    n_end = max(3, math.ceil(opts.steady_fraction * t.size))
    if t0 is not None:
        return StepDetection(_declared_step(t, d, t0, opts.initial_steer, n_end))
    found = _detected_step(t, d, opts, n_end)
    return StepDetection(None, found) if isinstance(found, str) else StepDetection(found)


def _declared_step(t: F64, d: F64, t0: float, initial_steer: float | None, n_end: int) -> StepInfo:
    """The declared step at ``t0`` (see :func:`find_step`)."""
    notes = ["declared step: t0 given, not detected; steer rise not measured"]
    before = t < t0
    if initial_steer is not None:
        d0 = float(initial_steer)
        notes.append("initial steer given")
    elif before.any():
        d0 = float(np.median(d[before]))
        notes.append("initial steer: median steer before t0")
    else:
        d0 = 0.0
        notes.append(
            "the log starts at the declared step: initial steer taken as 0 "
            "(straight running), initial yaw rate as the value at t0"
        )
    return StepInfo(
        t0=float(t0),
        steer_initial=d0,
        steer_final=float(np.median(d[-n_end:])),
        rise_time=None,
        hold_end=float(t0),
        declared=True,
        notes=tuple(notes),
    )


def _detected_step(t: F64, d: F64, opts: StepOptions, n_end: int) -> StepInfo | str:
    """The step detected in ``d``, or why there is none (the steer's noise σ only
    once there is a change of at least ``min_step`` to hold it against)."""
    sigma: float | None = None
    lim = t[0] + opts.min_hold_s  # the samples at or before it, in order, block by block
    first = np.concatenate([d[i : i + _SCAN][t[i : i + _SCAN] <= lim]
                            for i in range(0, d.size, _SCAN)])  # fmt: skip
    lo, hi = float(np.median(first)), median_of(d[-n_end:])
    seen: tuple[int, int] | None = None
    for _ in range(2):  # first pass from the robust levels, second from the hold means
        if sigma is None and not abs(hi - lo) < opts.min_step:  # else _holds needs no σ
            sigma = noise_sigma(d)
        holds = _holds(d, lo, hi, 0.0 if sigma is None else sigma, opts)
        if isinstance(holds, str):
            return holds
        ia, ib, tol = holds
        if (ia, ib) != seen:  # the same holds give the same medians
            # medians: robust to the few rise samples that fall inside the bands
            lo, hi = median_of(d[: ia + 1]), median_of(d[ib:])
        seen = (ia, ib)
    return _checked_step(t, d, (lo, hi), (ia, ib), tol, opts)


#: samples per block of the scans below: they stop at the first block that answers
_SCAN = 1 << 16


def _first(d: F64, lo: float, step: float, test: Callable[[F64], NDArray[np.bool_]],
           start: int = 0, stop: int | None = None) -> int | None:  # fmt: skip
    """The first index in ``start:stop`` where ``test((d − lo)/step)`` holds, or None;
    scanned block by block, so the cost is proportional to how far it is."""
    stop = d.size if stop is None else stop
    for i in range(start, stop, _SCAN):
        hit = test((d[i : min(i + _SCAN, stop)] - lo) / step)
        if hit.any():
            return i + int(np.argmax(hit))
    return None


def _last(d: F64, lo: float, step: float, test: Callable[[F64], NDArray[np.bool_]],
          stop: int) -> int | None:  # fmt: skip
    """The last index before ``stop`` where ``test((d − lo)/step)`` holds, or None;
    scanned block by block backwards from ``stop``."""
    for j in range(stop, 0, -_SCAN):
        i = max(j - _SCAN, 0)
        hit = test((d[i:j] - lo) / step)
        if hit.any():
            return i + int(np.flatnonzero(hit)[-1])
    return None


def _holds(
    d: F64, lo: float, hi: float, sigma: float, opts: StepOptions
) -> tuple[int, int, float] | str:
    """The last sample of the initial hold, the first of the final hold and
    the band (fraction of the step) for levels ``lo`` → ``hi``; or why not.

    With ``s = (d − lo)/step``: the first sample at 90 % of the step, the last
    one within the initial band before it and the first one within the final
    band after it, each found by a scan that stops there."""
    step = hi - lo
    if abs(step) < opts.min_step:
        return (
            f"no step: steer change {step:.3g} rad is smaller than min_step {opts.min_step:g} rad"
        )
    tol = opts.hold_tol + 5.0 * sigma / abs(step)
    if tol >= 0.4:
        return f"no step: steer noise σ = {sigma:.3g} rad is too large for the step"
    i90 = _first(d, lo, step, lambda s: s >= 0.9)
    if i90 is None:
        return "no step: the steer never reaches 90 % of its final value"
    ia = _last(d, lo, step, lambda s: np.abs(s) <= tol, i90)
    if ia is None:
        return "no step: no initial hold before the rise"
    ib = _first(d, lo, step, lambda s: np.abs(s - 1.0) <= tol, i90)
    if ib is None:
        return "no step: the steer does not settle at a final value"
    return ia, ib, tol


def _checked_step(
    t: F64,
    d: F64,
    levels: tuple[float, float],
    holds: tuple[int, int],
    tol: float,
    opts: StepOptions,
) -> StepInfo | str:
    """The step between the refined ``levels`` if both holds stay in their
    band, the initial one is long enough and the rise fast enough; or why not.
    Each test computes ``s = (d − lo)/step`` over the samples it reads only."""
    (lo, hi), (ia, ib) = levels, holds
    step = hi - lo
    if _first(d, lo, step, lambda s: np.abs(s) > tol, 0, ia + 1) is not None:
        return (
            f"no step: the steer is not constant before t = {t[ia]:.4g} s "
            f"(varies by more than {tol:.3g} of the step)"
        )
    if _first(d, lo, step, lambda s: np.abs(s - 1.0) > tol, ib) is not None:
        return (
            f"no step: the steer does not hold its final value after t = {t[ib]:.4g} s "
            f"(varies by more than {tol:.3g} of the step)"
        )
    if t[ia] - t[0] < opts.min_hold_s:
        return (
            f"no step: initial hold {t[ia] - t[0]:.3g} s is shorter than min_hold_s "
            f"{opts.min_hold_s:g} s"
        )
    seg = slice(ia, ib + 1)
    s = (d[seg] - lo) / step
    t10, _ = crossing(t[seg], s, 0.1)
    t50, n50 = crossing(t[seg], s, 0.5)
    t90, _ = crossing(t[seg], s, 0.9)
    if t10 is None or t50 is None or t90 is None:  # pragma: no cover - bracketed above
        return "no step: the steer rise has no 10/50/90 % crossings"
    rise = t90 - t10
    if rise > opts.max_rise_s:
        return f"no step: steer rise time {rise:.3g} s exceeds max_rise_s {opts.max_rise_s:g} s"
    notes = [f"step detected: {step:+.4g} rad, 10-90 % rise {rise:.4g} s, t0 = {t50:.6g} s"]
    if n50 > 1:
        notes.append(f"the steer crosses 50 % {n50} times (noise): median crossing used")
    return StepInfo(
        t0=t50,
        steer_initial=lo,
        steer_final=hi,
        rise_time=rise,
        hold_end=float(t[ia]),
        declared=False,
        notes=tuple(notes),
    )
