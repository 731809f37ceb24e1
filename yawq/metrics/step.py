"""Step steer: detection, and the ISO 7401:2011 yaw-rate step response.

ISO 7401:2011 (*Road vehicles — Lateral transient response test methods —
Open-loop test methods*), step steer input: the yaw-rate *response time*
(from the 50 % steer instant to 90 % of the steady-state yaw-rate change),
the *peak response time* (from the 50 % steer instant to the yaw-rate peak),
the *overshoot* of the yaw rate and the steady-state yaw-rate gain. ISO 7401
takes the instant at which the steer has made 50 % of its change as the time
reference t0; so does this module (``docs/method.md`` § 8).

Noise (:func:`measure_step_response`): the yaw-rate white-noise σ is
estimated from the second differences over the initial hold and the steady
window. With ``smooth_s=None`` (automatic) a yaw rate noisier than 0.1 % of
the response is smoothed with a zero-phase cubic Savitzky-Golay filter of
0.1 s before the crossing and the peak are located (a cubic filter passes
the response's shape: on the Table 1 step responses, time constants
≥ 0.1 s, it moves T_r and T_p by < 0.1 ms); ``smooth_s=0`` disables
smoothing, a positive value sets the window. Several 90 % crossings (noise)
give their median. A peak counts only if it exceeds the steady state by
more than ``min_overshoot`` and 5 σ of the (smoothed) noise, and lies
before the steady window.

:func:`find_step` and :func:`measure_step_response` take the settings as one
:class:`StepOptions`; :func:`detect_step` and :func:`step_response` are the
keyword-argument forms.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arrays import F64
from ..blocks import all_finite, median_of
from ..filters import noise_sigma, odd_window, sg_filter, sg_noise_gain, uniform_step
from ._common import as_f64

#: automatic smoothing: yaw-rate noise above 0.1 % of the response switches on
#: a cubic Savitzky-Golay filter of this window [s] (see :func:`step_response`)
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
# crossings and peaks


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


def _crossing(t: F64, y: F64, level: float) -> tuple[float | None, int]:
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


def _parabolic_peak(t: F64, y: F64, k: int) -> tuple[float, float]:
    """Vertex (time, value) of the parabola through samples k−1, k, k+1.

    Non-uniform spacing is allowed. Falls back to the sample itself at the
    ends of the array or for a degenerate parabola.
    """
    if k <= 0 or k >= y.size - 1:
        return float(t[k]), float(y[k])
    tt = t[k - 1 : k + 2] - t[k]
    c2, c1, c0 = np.polyfit(tt, y[k - 1 : k + 2], 2)
    if not c2 < 0:
        return float(t[k]), float(y[k])
    tv = -c1 / (2 * c2)
    if abs(tv) > max(abs(tt[0]), tt[2]):
        return float(t[k]), float(y[k])
    return float(t[k] + tv), float(c0 - c1 * c1 / (4 * c2))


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
    t10, _ = _crossing(t[seg], s, 0.1)
    t50, n50 = _crossing(t[seg], s, 0.5)
    t90, _ = _crossing(t[seg], s, 0.9)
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


def detect_step(
    time: ArrayLike,
    steer: ArrayLike,
    *,
    t0: float | None = None,
    initial_steer: float | None = None,
    min_step: float = StepOptions.min_step,
    hold_tol: float = StepOptions.hold_tol,
    max_rise_s: float = StepOptions.max_rise_s,
    min_hold_s: float = StepOptions.min_hold_s,
    final_fraction: float = StepOptions.steady_fraction,
    why: list[str] | None = None,
) -> StepInfo | None:
    """:func:`find_step` with the settings as keyword arguments.

    ``final_fraction`` is :attr:`StepOptions.steady_fraction`. ``why``
    (kept for existing callers; :func:`find_step` returns the reason): when
    given, the reason for a None result is appended to it.
    """
    opts = StepOptions(
        min_step=min_step,
        hold_tol=hold_tol,
        max_rise_s=max_rise_s,
        min_hold_s=min_hold_s,
        steady_fraction=final_fraction,
        initial_steer=initial_steer,
    )
    found = find_step(time, steer, opts, t0=t0)
    if found.reason is not None and why is not None:
        why.append(found.reason)
    return found.step


# ---------------------------------------------------------------------------
# ISO 7401 step metrics


def measure_step_response(
    time: ArrayLike,
    steer: ArrayLike,
    yaw_rate: ArrayLike,
    speed: ArrayLike,
    step: StepInfo,
    options: StepOptions | None = None,
) -> StepMetrics:
    """ISO 7401:2011 step-steer metrics of the yaw rate.

    Definitions (t0 = ``step.t0``, the 50 % steer instant):

    - r_0: median yaw rate of the initial hold (samples at or before
      ``step.hold_end``; for a declared step the samples before t0, or the
      value at t0 when the log starts there) [rad/s];
    - r_ss, δ_ss: mean yaw rate [rad/s] and steer [rad] over the *steady
      window*: the last ``steady_fraction`` (default 20 %) of the part of the
      log after t0, or the last ``steady_window_s`` seconds if given;
    - steady check: over the steady window the drift of a fitted line and the
      r.m.s. variation about it in excess of the noise must each be at most
      ``settle_tol`` (default 2 %) of |r_ss − r_0|; otherwise the log ends
      before settling and every metric is None;
    - response time T_r [s]: from t0 to the first time the yaw rate reaches
      r_0 + 0.9·(r_ss − r_0) (before the peak), interpolated linearly between
      samples;
    - peak response time T_p [s]: from t0 to the yaw-rate peak, the vertex of
      the parabola through the highest sample and its neighbours (sub-sample
      resolution); None without a peak;
    - overshoot [-]: (r_peak − r_0)/(r_ss − r_0) − 1; 0 when it is below
      ``min_overshoot`` (default 1e-4) or five noise σ, i.e. no peak;
    - steady-state yaw-rate gain [1/s]: (r_ss − r_0)/(δ_ss − δ_0).

    Noise and smoothing: see the module docstring.

    Parameters
    ----------
    time, steer, yaw_rate, speed : array_like
        Time [s], steer [rad], yaw rate [rad/s], forward speed [m/s];
        finite, same length, time strictly increasing.
    step : StepInfo
        From :func:`find_step`.
    options : StepOptions, optional
        ``steady_fraction``, ``steady_window_s``, ``settle_tol``,
        ``min_overshoot``, ``smooth_s`` (see above).
    """
    opts = options or StepOptions()
    t, d, r, u = as_f64(time), as_f64(steer), as_f64(yaw_rate), as_f64(speed)
    t0 = step.t0
    post = t >= t0
    n_post = int(post.sum())
    pre = (t < t0) if step.declared else (t <= step.hold_end)
    r0 = float(np.median(r[pre])) if pre.any() else float(np.interp(t0, t, r))
    speed_mean = float(np.mean(u[post])) if n_post else float("nan")
    if n_post < 10:
        reason = "fewer than 10 samples after t0: no step metrics"
        return _undetermined(r0, speed_mean, reason, (t0, t0))
    w0, how = _steady_start(float(t[-1]), t0, opts)
    win = t >= w0
    window = (float(w0), float(t[-1]))
    if win.sum() < 5 or w0 <= t0:
        reason = f"steady window {how} holds fewer than 5 samples after t0"
        return _undetermined(r0, speed_mean, reason, window)
    r_ss, d_ss = float(np.mean(r[win])), float(np.mean(d[win]))
    dr = r_ss - r0
    sigma = noise_sigma(r[pre], r[win])  # where r is smooth: initial hold, steady window
    if abs(dr) <= 5.0 * sigma or dr == 0.0:
        reason = "no yaw-rate response above the noise"
        return _undetermined(r0, speed_mean, reason, window, d_ss, sigma)
    unsettled = _unsettled(t[win], r[win], sigma, dr, opts.settle_tol)
    if unsettled is not None:
        reason = (
            f"yaw rate not steady over {how} ({window[0]:.4g}-{window[1]:.4g} s): "
            f"{unsettled}; the log may end before settling: no metrics"
        )
        return _undetermined(r0, speed_mean, reason, window, d_ss, sigma)
    notes = [f"steady state: mean over {how} ({window[0]:.4g}-{window[1]:.4g} s)"]
    y, smoothing, sigma_eff, note = _smoothed(t, r, sigma, dr, opts.smooth_s)
    notes += [note] if note else []
    peak = _peak_and_response(
        t, y, t0, w0, r0, dr, max(opts.min_overshoot, 5.0 * sigma_eff / abs(dr))
    )
    notes += peak.notes
    dd = d_ss - step.steer_initial
    gain: float | None = dr / dd if dd != 0 else None
    if gain is None:
        notes.append("no steady steer change: yaw-rate gain undefined")
    notes += _speed_notes(u[post], speed_mean)
    return StepMetrics(
        response_time=peak.response_time,
        peak_response_time=peak.peak_time,
        overshoot=peak.overshoot,
        yaw_rate_gain=gain,
        yaw_rate_initial=r0,
        yaw_rate_steady=r_ss,
        yaw_rate_peak=peak.r_peak,
        steer_steady=d_ss,
        speed=speed_mean,
        steady_window=window,
        settled=True,
        yaw_rate_noise=sigma,
        smoothing_s=smoothing,
        notes=notes,
    )


def _speed_notes(u_post: F64, speed_mean: float) -> list[str]:
    """A note if the speed after t0 varies by more than 5 % (ISO 7401 holds it)."""
    if u_post.size and speed_mean > 0:
        spread = float(np.ptp(u_post)) / speed_mean
        if spread > 0.05:
            return [f"speed varies by {spread:.1%} after t0: ISO 7401 assumes a constant speed"]
    return []


def _undetermined(
    r0: float,
    speed: float,
    reason: str,
    window: tuple[float, float],
    d_ss: float = math.nan,
    sigma: float = 0.0,
) -> StepMetrics:
    """Step metrics that could not be determined, and why."""
    return StepMetrics(
        response_time=None,
        peak_response_time=None,
        overshoot=None,
        yaw_rate_gain=None,
        yaw_rate_initial=r0,
        yaw_rate_steady=None,
        yaw_rate_peak=None,
        steer_steady=d_ss,
        speed=speed,
        steady_window=window,
        settled=False,
        yaw_rate_noise=sigma,
        smoothing_s=None,
        notes=[reason],
    )


def _steady_start(t_end: float, t0: float, opts: StepOptions) -> tuple[float, str]:
    """Start [s] of the steady window and how it was chosen (for the notes)."""
    if opts.steady_window_s is not None:
        return t_end - opts.steady_window_s, f"the last {opts.steady_window_s:g} s"
    w0 = t0 + (1.0 - opts.steady_fraction) * (t_end - t0)
    return w0, f"the last {opts.steady_fraction:.0%} of the log after t0"


def _unsettled(tw: F64, rw: F64, sigma: float, dr: float, settle_tol: float) -> str | None:
    """None if the yaw rate ``rw`` is steady over the window ``tw``, else how it is not.

    A line fitted over the window: its drift, and the r.m.s. variation about
    it in excess of the noise σ, must each be at most ``settle_tol``·|dr|.
    """
    slope, icpt = np.polyfit(tw - tw.mean(), rw, 1)
    drift = abs(slope) * (tw[-1] - tw[0])
    resid = rw - (icpt + slope * (tw - tw.mean()))
    # sigma * sigma, not sigma**2: a float power raises OverflowError for huge noise
    excess = math.sqrt(max(float(np.mean(resid**2)) - sigma * sigma, 0.0))
    if drift <= settle_tol * abs(dr) and excess <= settle_tol * abs(dr):
        return None
    return (
        f"drift {drift / abs(dr):.2%} and variation {excess / abs(dr):.2%} of the response "
        f"(limit {settle_tol:.0%})"
    )


def _smoothed(
    t: F64, r: F64, sigma: float, dr: float, smooth_s: float | None
) -> tuple[F64, float | None, float, str | None]:
    """The yaw rate to locate the crossing and the peak on: ``r``, or ``r``
    smoothed by a cubic Savitzky-Golay filter (see :func:`measure_step_response`).

    Returns the signal, the window applied [s] (None: none), the noise σ left
    in the signal [rad/s], and a note (None: nothing to say).
    """
    want = smooth_s if smooth_s is not None else (
        AUTO_SMOOTH_S if sigma > AUTO_SMOOTH_NOISE * abs(dr) else 0.0)  # fmt: skip
    if not want > 0:
        return r, None, sigma, None
    dt = uniform_step(t, STEP_RTOL)
    w = odd_window(want, dt, t.size, 5) if dt is not None else None
    if dt is None or w is None:
        return r, None, sigma, "yaw rate not smoothed: non-uniform sampling or too short a window"
    smoothing = w * dt
    note = (
        f"yaw rate noise σ = {sigma:.3g} rad/s: smoothed with a cubic "
        f"Savitzky-Golay filter of {smoothing:.3g} s ({w} samples)"
    )
    return sg_filter(r, w, 3), smoothing, sigma * sg_noise_gain(w, 3), note


@dataclass(frozen=True)
class _Peak:
    overshoot: float
    peak_time: float | None
    r_peak: float | None
    response_time: float | None
    notes: list[str]


def _peak_and_response(
    t: F64, y: F64, t0: float, w0: float, r0: float, dr: float, threshold: float
) -> _Peak:
    """Overshoot, peak and response time of the yaw rate ``y`` (see
    :func:`measure_step_response`); a peak counts if it exceeds the steady
    state by more than ``threshold`` (fraction of the response) before ``w0``."""
    notes: list[str] = []
    # normalised response g: 0 at r0, 1 at r_ss, on the samples from the one before t0
    i0 = max(int(np.searchsorted(t, t0, side="left")) - 1, 0)
    tp_, gp = t[i0:], (y[i0:] - r0) / dr
    iw = int(np.searchsorted(tp_, w0))  # the peak is sought before the steady window
    k = int(np.argmax(gp[:iw]))
    t_pk, g_pk = _parabolic_peak(tp_, gp, k)
    if g_pk - 1.0 > threshold and 0 < k < iw - 1:
        overshoot, peak_time, r_peak = g_pk - 1.0, t_pk - t0, r0 + g_pk * dr
        upto = k + 1
    else:
        overshoot, peak_time, r_peak = 0.0, None, None
        notes.append(
            f"no yaw-rate peak above the steady state (overshoot ≤ {threshold:.2g}): "
            "overshoot 0, peak response time undefined"
        )
        upto = iw
    t90, n90 = _crossing(tp_[:upto], gp[:upto], 0.9)
    resp = None if t90 is None else t90 - t0
    if t90 is None:
        notes.append("the yaw rate never reaches 90 % of its steady-state change: no response time")
    elif n90 > 1:
        notes.append(f"the yaw rate crosses 90 % {n90} times (noise): median crossing used")
    return _Peak(overshoot, peak_time, r_peak, resp, notes)


def step_response(
    time: ArrayLike,
    steer: ArrayLike,
    yaw_rate: ArrayLike,
    speed: ArrayLike,
    step: StepInfo,
    *,
    steady_fraction: float = StepOptions.steady_fraction,
    steady_window_s: float | None = None,
    settle_tol: float = StepOptions.settle_tol,
    min_overshoot: float = StepOptions.min_overshoot,
    smooth_s: float | None = None,
) -> StepMetrics:
    """:func:`measure_step_response` with the settings as keyword arguments
    (the fields of :class:`StepOptions` of the same names)."""
    opts = StepOptions(
        steady_fraction=steady_fraction,
        steady_window_s=steady_window_s,
        settle_tol=settle_tol,
        min_overshoot=min_overshoot,
        smooth_s=smooth_s,
    )
    return measure_step_response(time, steer, yaw_rate, speed, step, opts)
