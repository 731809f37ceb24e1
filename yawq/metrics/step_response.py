"""The ISO 7401:2011 yaw-rate step response of a step steer (:func:`measure_step_response`):
response time, peak response time, overshoot and steady-state gain, from the 50 %
steer instant of a :class:`~yawq.metrics.step.StepInfo` (``docs/method.md`` § 8).

Noise: the yaw-rate white-noise σ is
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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..arrays import F64
from ..filters import noise_sigma, odd_window, sg_filter, sg_noise_gain, uniform_step
from ._common import as_f64
from .step import (
    AUTO_SMOOTH_NOISE,
    AUTO_SMOOTH_S,
    STEP_RTOL,
    StepInfo,
    StepMetrics,
    StepOptions,
    crossing,
)


def measure_step_response(
    time: ArrayLike,
    steer: ArrayLike,
    yaw_rate: ArrayLike,
    speed: ArrayLike,
    step: StepInfo,
    options: StepOptions | None = None,
) -> StepMetrics:
    """ISO 7401:2011 step-steer metrics of the yaw rate.

    Definitions (t0 = ``step.t0``, the 50 % steer instant; noise and smoothing: see
    the module docstring):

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
      r_0 + 0.9·(r_ss − r_0) (before the peak), interpolated linearly between samples;
    - peak response time T_p [s]: from t0 to the yaw-rate peak, the vertex of
      the parabola through the highest sample and its neighbours (sub-sample
      resolution); None without a peak;
    - overshoot [-]: (r_peak − r_0)/(r_ss − r_0) − 1; 0 when it is below ``min_overshoot``
      (default 1e-4) or five noise σ, i.e. no peak;
    - steady-state yaw-rate gain [1/s]: (r_ss − r_0)/(δ_ss − δ_0).

    Parameters
    ----------
    time, steer, yaw_rate, speed : array_like
        Time [s], steer [rad], yaw rate [rad/s], forward speed [m/s];
        finite, same length, time strictly increasing.
    step : StepInfo
        From :func:`find_step`.
    options : StepOptions, optional
        ``steady_fraction``, ``steady_window_s``, ``settle_tol``, ``min_overshoot``, ``smooth_s``.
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
    t90, n90 = crossing(tp_[:upto], gp[:upto], 0.9)
    resp = None if t90 is None else t90 - t0
    if t90 is None:
        notes.append("the yaw rate never reaches 90 % of its steady-state change: no response time")
    elif n90 > 1:
        notes.append(f"the yaw rate crosses 90 % {n90} times (noise): median crossing used")
    return _Peak(overshoot, peak_time, r_peak, resp, notes)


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
