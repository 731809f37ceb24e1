"""Classic handling metrics, computed beside Mavros' measures for comparison.

Two families of open-loop handling metrics that vehicle-dynamics engineers
already know, so that a yawq result can be put next to them:

- **ISO 7401:2011** (*Road vehicles — Lateral transient response test
  methods — Open-loop test methods*), step steer input: the yaw-rate
  *response time* (from the 50 % steer instant to 90 % of the steady-state
  yaw-rate change), the *peak response time* (from the 50 % steer instant to
  the yaw-rate peak), the *overshoot* of the yaw rate and the steady-state
  yaw-rate gain. ISO 7401 takes the instant at which the steer has made 50 %
  of its change as the time reference t0; so does this module.
- **SAE J266** / **ISO 4138** (steady-state circular driving behaviour): the
  under-steer gradient, the slope of ``δ − l·r/u`` (steer angle in excess of
  the kinematic, Ackermann, steer) against lateral acceleration, over
  quasi-steady samples.

For the linear bicycle model (``yawq.sim``) the steady state obeys exactly

    δ − l·r/u = K_us·a_y/g,    r/δ = u/(l + K_us·u²/g),

with ``K_us = (m·g/l)·(b/C_f − a/C_r)`` in rad per g (``docs/method.md`` § 4, the paper's eq. 13,
:attr:`yawq.vehicle.Vehicle.k_us`), which the tests use as the oracle.

Units: time s, angles rad (reported also in deg where the key says so), yaw
rate rad/s, speed m/s, lateral acceleration m/s². Sign conventions do not
matter as long as steer, yaw rate and lateral acceleration share one: every
metric is a ratio of changes, or a slope, that flips with the lateral axis.

All functions are pure and vectorised over numpy arrays (no per-sample
Python loops). Where a metric cannot be determined it is ``None`` and a
sentence in ``notes`` says why; nothing is silently guessed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .filters import derivative, noise_sigma, odd_window, sg_filter, sg_noise_gain, uniform_step
from .signals import Signals
from .vehicle import G, Vehicle

F64 = NDArray[np.float64]

DEG_PER_RAD = 180.0 / math.pi

# ---------------------------------------------------------------------------
# defaults (all configurable through the keyword arguments below)

#: step detection: smallest steer change that counts as a step [rad]
#: (0.002 rad road wheel ≈ 0.11°, ≈ 2° at the hand wheel for a 16:1 ratio)
MIN_STEP_RAD = 0.002
#: step detection: the initial and final holds stay within this fraction of
#: the step of their level (plus 5 σ of the steer noise)
HOLD_TOL = 0.05
#: step detection: longest accepted 10-90 % steer rise [s]; ISO 7401 asks for
#: a rise of about 0.1 s (0.08-0.15 s); 0.5 s still separates a step from a
#: slow ramp or a sine of the usual 0.2-2 Hz
MAX_RISE_S = 0.5
#: step detection: shortest initial hold before the rise (straight running) [s]
MIN_HOLD_S = 0.1
#: steady state: the mean over the last 20 % of the part of the log after t0
STEADY_FRACTION = 0.2
#: steady state: in the final window the yaw-rate drift (line fit) and its
#: variation beyond noise must each stay below 2 % of the yaw-rate change
SETTLE_TOL = 0.02
#: overshoot below this fraction is reported as 0 (no meaningful peak)
MIN_OVERSHOOT = 1e-4
#: automatic smoothing: yaw-rate noise above 0.1 % of the response switches on
#: a cubic Savitzky-Golay filter of this window [s] (see :func:`step_response`)
AUTO_SMOOTH_S = 0.1
AUTO_SMOOTH_NOISE = 1e-3
#: the smoothing and the derivatives need a time base uniform to 1e-6 relative
STEP_RTOL = 1e-6

#: under-steer gradient selection (see :func:`understeer_gradient`)
MIN_SPEED = 5.0  # m/s
MIN_AY = 0.5  # m/s²
MAX_AY = 4.0  # m/s²
MAX_YAW_ACC = 0.05  # rad/s²
MAX_AY_RATE = 0.5  # m/s³
MAX_STEER_RATE = 0.02  # rad/s
DERIV_WINDOW_S = 0.25  # s
MIN_SAMPLES = 20
MIN_AY_SPAN = 0.5  # m/s², below it the intercept is not identifiable


# ---------------------------------------------------------------------------
# results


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


@dataclass(frozen=True)
class UndersteerGradient:
    """Least-squares under-steer gradient over quasi-steady samples.

    Fit: ``δ − l·r/u = k·a_y + c``.

    Attributes
    ----------
    k : float
        Under-steer gradient [rad per (m/s²)]; > 0 under-steer.
    intercept : float or None
        c [rad] (steer / yaw-rate offsets and ramp lag); None when the fit was
        made through the origin.
    k_std_err : float or None
        Standard error of k [rad per (m/s²)]; None with fewer than 3 samples
        or a degenerate fit.
    r_squared : float or None
        Coefficient of determination; None when δ − l·r/u does not vary
        (e.g. a neutral vehicle: the fit is then a constant, R² is 0/0).
    samples : int
        Number of samples used.
    ay_min, ay_max : float
        Range of a_y used [m/s²] (signed).
    ay_source : str
        ``"ay"`` (logged lateral acceleration) or ``"u*yaw_rate"``.
    notes : list of str
        Assumptions made.
    """

    k: float
    intercept: float | None
    k_std_err: float | None
    r_squared: float | None
    samples: int
    ay_min: float
    ay_max: float
    ay_source: str
    notes: list[str] = field(default_factory=list)

    @property
    def k_rad_per_g(self) -> float:
        """K_us [rad per g]."""
        return self.k * G

    @property
    def k_deg_per_g(self) -> float:
        """K_us [deg per g]."""
        return self.k * G * DEG_PER_RAD


# ---------------------------------------------------------------------------
# helpers


def _f(x: ArrayLike) -> F64:
    return np.asarray(x, dtype=np.float64)


def _crossings(t: F64, y: F64, level: float) -> F64:
    """Times [s] at which ``y`` crosses ``level`` upwards, linearly interpolated.

    A crossing is a pair of neighbours with ``y[i] < level <= y[i+1]``; its
    time is the linear interpolation between them.
    """
    d = y - level
    i = np.flatnonzero((d[:-1] < 0) & (d[1:] >= 0))
    frac = -d[i] / (d[i + 1] - d[i])
    return t[i] + frac * (t[i + 1] - t[i])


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


def _derivative(t: F64, y: F64, window_s: float, dt: float | None) -> F64:
    """dy/dt for the quasi-steady selection: a quadratic Savitzky-Golay
    derivative over ``window_s`` where the step ``dt`` is uniform (None: not),
    else central differences (:func:`yawq.filters.derivative`, ``fallback="gradient"``)."""
    return derivative(t, y, window_s, 2, fallback="gradient", rtol=STEP_RTOL, dt=dt or False)


# ---------------------------------------------------------------------------
# step detection


def detect_step(
    time: ArrayLike,
    steer: ArrayLike,
    *,
    t0: float | None = None,
    initial_steer: float | None = None,
    min_step: float = MIN_STEP_RAD,
    hold_tol: float = HOLD_TOL,
    max_rise_s: float = MAX_RISE_S,
    min_hold_s: float = MIN_HOLD_S,
    final_fraction: float = STEADY_FRACTION,
    why: list[str] | None = None,
) -> StepInfo | None:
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
    ``final_fraction`` of the log; the rise is bracketed by the last sample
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
    t0 : float, optional
        A declared step time [s]: no detection; the initial steer is
        ``initial_steer``, else the median steer before ``t0``, else 0 (a log
        that starts at the step, e.g. a simulated one, from straight running);
        the final steer is the median over the last ``final_fraction`` of the
        log; the rise time is not measured.
    initial_steer : float, optional
        Initial steer [rad] of a declared step.
    min_step : float
        Smallest |steer change| [rad] that is a step (default 0.002 rad).
    hold_tol : float
        Flatness of the holds as a fraction of the step (default 0.05).
    max_rise_s : float
        Longest 10-90 % steer rise [s] (default 0.5 s).
    min_hold_s : float
        Shortest initial hold [s] (default 0.1 s).
    final_fraction : float
        Fraction of the log at its end that gives the first estimate of the
        final level (default 0.2).
    why : list of str, optional
        When given, the reason for a None result is appended to it.

    Returns
    -------
    StepInfo or None
        None when the log is not a step (too small a change, no flat initial
        or final hold, too slow a rise, e.g. a sine or a ramp).
    """
    t, d = _f(time), _f(steer)
    reasons = why if why is not None else []
    if t.shape != d.shape or t.ndim != 1:
        raise ValueError("time and steer must be 1-D arrays of the same length")
    if t.size < 5 or not (np.isfinite(t).all() and np.isfinite(d).all()):
        reasons.append("no step: fewer than 5 samples or non-finite time/steer values")
        return None
    n_end = max(3, math.ceil(final_fraction * t.size))

    if t0 is not None:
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

    sigma = noise_sigma(d)
    first = t <= t[0] + min_hold_s
    lo, hi = float(np.median(d[first])), float(np.median(d[-n_end:]))
    for _ in range(2):  # first pass from the robust levels, second from the hold means
        step = hi - lo
        if abs(step) < min_step:
            reasons.append(
                f"no step: steer change {step:.3g} rad is smaller than min_step {min_step:g} rad"
            )
            return None
        s = (d - lo) / step
        tol = hold_tol + 5.0 * sigma / abs(step)
        if tol >= 0.4:
            reasons.append(f"no step: steer noise σ = {sigma:.3g} rad is too large for the step")
            return None
        above = np.flatnonzero(s >= 0.9)
        if above.size == 0:
            reasons.append("no step: the steer never reaches 90 % of its final value")
            return None
        i90 = int(above[0])
        in_lo = np.flatnonzero(np.abs(s[:i90]) <= tol)
        if in_lo.size == 0:
            reasons.append("no step: no initial hold before the rise")
            return None
        ia = int(in_lo[-1])
        in_hi = np.flatnonzero(np.abs(s[i90:] - 1.0) <= tol)
        if in_hi.size == 0:
            reasons.append("no step: the steer does not settle at a final value")
            return None
        ib = i90 + int(in_hi[0])
        # medians: robust to the few rise samples that fall inside the bands
        lo, hi = float(np.median(d[: ia + 1])), float(np.median(d[ib:]))

    step = hi - lo
    s = (d - lo) / step
    if np.any(np.abs(s[: ia + 1]) > tol):
        reasons.append(
            f"no step: the steer is not constant before t = {t[ia]:.4g} s "
            f"(varies by more than {tol:.3g} of the step)"
        )
        return None
    if np.any(np.abs(s[ib:] - 1.0) > tol):
        reasons.append(
            f"no step: the steer does not hold its final value after t = {t[ib]:.4g} s "
            f"(varies by more than {tol:.3g} of the step)"
        )
        return None
    if t[ia] - t[0] < min_hold_s:
        reasons.append(
            f"no step: initial hold {t[ia] - t[0]:.3g} s is shorter than min_hold_s {min_hold_s:g} s"
        )
        return None
    seg = slice(ia, ib + 1)
    t10, _ = _crossing(t[seg], s[seg], 0.1)
    t50, n50 = _crossing(t[seg], s[seg], 0.5)
    t90, _ = _crossing(t[seg], s[seg], 0.9)
    if t10 is None or t50 is None or t90 is None:  # pragma: no cover - bracketed above
        reasons.append("no step: the steer rise has no 10/50/90 % crossings")
        return None
    rise = t90 - t10
    if rise > max_rise_s:
        reasons.append(f"no step: steer rise time {rise:.3g} s exceeds max_rise_s {max_rise_s:g} s")
        return None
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


# ---------------------------------------------------------------------------
# ISO 7401 step metrics


def step_response(
    time: ArrayLike,
    steer: ArrayLike,
    yaw_rate: ArrayLike,
    speed: ArrayLike,
    step: StepInfo,
    *,
    steady_fraction: float = STEADY_FRACTION,
    steady_window_s: float | None = None,
    settle_tol: float = SETTLE_TOL,
    min_overshoot: float = MIN_OVERSHOOT,
    smooth_s: float | None = None,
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

    Noise: the yaw-rate white-noise σ is estimated from the second
    differences over the initial hold and the steady window.
    With ``smooth_s=None`` (automatic) a yaw rate noisier than 0.1 % of the
    response is smoothed with a zero-phase cubic Savitzky-Golay filter of
    0.1 s before the crossing and the peak are located (a cubic filter
    passes the response's shape: on the Table 1 step responses, time
    constants ≥ 0.1 s, it moves T_r and T_p by < 0.1 ms); ``smooth_s=0``
    disables smoothing, a positive value sets the window. Several 90 %
    crossings (noise) give their median. A peak counts only if it exceeds
    the steady state by more than ``min_overshoot`` and 5 σ of the
    (smoothed) noise, and lies before the steady window.

    Parameters
    ----------
    time, steer, yaw_rate, speed : array_like
        Time [s], steer [rad], yaw rate [rad/s], forward speed [m/s];
        finite, same length, time strictly increasing.
    step : StepInfo
        From :func:`detect_step`.
    steady_fraction, steady_window_s, settle_tol, min_overshoot, smooth_s
        See above.

    Returns
    -------
    StepMetrics
    """
    t, d, r, u = _f(time), _f(steer), _f(yaw_rate), _f(speed)
    notes: list[str] = []
    t0 = step.t0
    post = t >= t0
    n_post = int(post.sum())
    pre = (t < t0) if step.declared else (t <= step.hold_end)
    r0 = float(np.median(r[pre])) if pre.any() else float(np.interp(t0, t, r))
    speed_mean = float(np.mean(u[post])) if n_post else float("nan")

    def empty(
        reason: str, window: tuple[float, float], d_ss: float = math.nan, sigma: float = 0.0
    ) -> StepMetrics:
        return StepMetrics(
            response_time=None,
            peak_response_time=None,
            overshoot=None,
            yaw_rate_gain=None,
            yaw_rate_initial=r0,
            yaw_rate_steady=None,
            yaw_rate_peak=None,
            steer_steady=d_ss,
            speed=speed_mean,
            steady_window=window,
            settled=False,
            yaw_rate_noise=sigma,
            smoothing_s=None,
            notes=[*notes, reason],
        )

    if n_post < 10:
        return empty("fewer than 10 samples after t0: no step metrics", (t0, t0))
    t_end = float(t[-1])
    if steady_window_s is not None:
        w0 = t_end - steady_window_s
        how = f"the last {steady_window_s:g} s"
    else:
        w0 = t0 + (1.0 - steady_fraction) * (t_end - t0)
        how = f"the last {steady_fraction:.0%} of the log after t0"
    win = t >= w0
    window = (float(w0), t_end)
    if win.sum() < 5 or w0 <= t0:
        return empty(f"steady window {how} holds fewer than 5 samples after t0", window)
    r_ss = float(np.mean(r[win]))
    d_ss = float(np.mean(d[win]))
    dr = r_ss - r0
    dd = d_ss - step.steer_initial
    sigma = noise_sigma(r[pre], r[win])  # where r is smooth: initial hold, steady window
    if abs(dr) <= 5.0 * sigma or dr == 0.0:
        return empty("no yaw-rate response above the noise", window, d_ss, sigma)

    # steady check: line fit over the window
    tw, rw = t[win], r[win]
    slope, icpt = np.polyfit(tw - tw.mean(), rw, 1)
    drift = abs(slope) * (tw[-1] - tw[0])
    resid = rw - (icpt + slope * (tw - tw.mean()))
    # sigma * sigma, not sigma**2: a float power raises OverflowError for huge noise
    excess = math.sqrt(max(float(np.mean(resid**2)) - sigma * sigma, 0.0))
    settled = drift <= settle_tol * abs(dr) and excess <= settle_tol * abs(dr)
    if not settled:
        why = (
            f"yaw rate not steady over {how} ({window[0]:.4g}-{window[1]:.4g} s): drift "
            f"{drift / abs(dr):.2%} and variation {excess / abs(dr):.2%} of the response "
            f"(limit {settle_tol:.0%}); the log may end before settling: no metrics"
        )
        return empty(why, window, d_ss, sigma)
    notes.append(f"steady state: mean over {how} ({window[0]:.4g}-{window[1]:.4g} s)")

    # smoothing
    smoothing: float | None = None
    y = r
    dt = uniform_step(t, STEP_RTOL)
    want = smooth_s if smooth_s is not None else (
        AUTO_SMOOTH_S if sigma > AUTO_SMOOTH_NOISE * abs(dr) else 0.0)  # fmt: skip
    sigma_eff = sigma
    if want > 0:
        w = odd_window(want, dt, t.size, 5) if dt is not None else None
        if w is None:
            notes.append("yaw rate not smoothed: non-uniform sampling or too short a window")
        else:
            y = sg_filter(r, w, 3)
            smoothing = w * dt  # type: ignore[operator]
            sigma_eff = sigma * sg_noise_gain(w, 3)
            notes.append(
                f"yaw rate noise σ = {sigma:.3g} rad/s: smoothed with a cubic "
                f"Savitzky-Golay filter of {smoothing:.3g} s ({w} samples)"
            )

    # normalised response g: 0 at r0, 1 at r_ss, on the samples from the one before t0
    i0 = max(int(np.searchsorted(t, t0, side="left")) - 1, 0)
    tp_, gp = t[i0:], (y[i0:] - r0) / dr
    iw = int(np.searchsorted(tp_, w0))  # the peak is sought before the steady window
    k = int(np.argmax(gp[:iw]))
    t_pk, g_pk = _parabolic_peak(tp_, gp, k)
    thr = max(min_overshoot, 5.0 * sigma_eff / abs(dr))
    has_peak = g_pk - 1.0 > thr and 0 < k < iw - 1
    if has_peak:
        overshoot: float = g_pk - 1.0
        peak_time: float | None = t_pk - t0
        r_peak: float | None = r0 + g_pk * dr
        upto = k + 1
    else:
        overshoot, peak_time, r_peak = 0.0, None, None
        notes.append(
            f"no yaw-rate peak above the steady state (overshoot ≤ {thr:.2g}): "
            "overshoot 0, peak response time undefined"
        )
        upto = iw
    t90, n90 = _crossing(tp_[:upto], gp[:upto], 0.9)
    if t90 is None:
        notes.append("the yaw rate never reaches 90 % of its steady-state change: no response time")
        resp = None
    else:
        resp = t90 - t0
        if n90 > 1:
            notes.append(f"the yaw rate crosses 90 % {n90} times (noise): median crossing used")
    gain: float | None = dr / dd if dd != 0 else None
    if gain is None:
        notes.append("no steady steer change: yaw-rate gain undefined")
    if n_post and speed_mean > 0:
        spread = float(np.ptp(u[post])) / speed_mean
        if spread > 0.05:
            notes.append(
                f"speed varies by {spread:.1%} after t0: ISO 7401 assumes a constant speed"
            )
    return StepMetrics(
        response_time=resp,
        peak_response_time=peak_time,
        overshoot=overshoot,
        yaw_rate_gain=gain,
        yaw_rate_initial=r0,
        yaw_rate_steady=r_ss,
        yaw_rate_peak=r_peak,
        steer_steady=d_ss,
        speed=speed_mean,
        steady_window=window,
        settled=True,
        yaw_rate_noise=sigma,
        smoothing_s=smoothing,
        notes=notes,
    )


# ---------------------------------------------------------------------------
# SAE J266 / ISO 4138 under-steer gradient


#: quasi-steady runs shorter than this are transients passing through a
#: stationary point (e.g. the peaks of a sine), not steady cornering
STEADY_HOLD_S = 0.5


def _held(t: F64, sel: NDArray[np.bool_], min_s: float) -> NDArray[np.bool_]:
    """``sel`` without its runs of True shorter than ``min_s`` seconds (vectorised)."""
    if not sel.any():
        return sel
    edges = np.diff(np.concatenate(([0], sel.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    keep = t[ends] - t[starts] >= min_s
    marks = np.zeros(sel.size + 1, dtype=np.int64)
    np.add.at(marks, starts[keep], 1)
    np.add.at(marks, ends[keep] + 1, -1)
    return np.cumsum(marks[:-1]) > 0


def understeer_gradient(
    steer: ArrayLike,
    yaw_rate: ArrayLike,
    speed: ArrayLike,
    ay: ArrayLike | None,
    wheelbase: float,
    *,
    time: ArrayLike | None = None,
    yaw_acc: ArrayLike | None = None,
    min_speed: float = MIN_SPEED,
    min_ay: float = MIN_AY,
    max_ay: float = MAX_AY,
    max_yaw_acc: float = MAX_YAW_ACC,
    max_ay_rate: float = MAX_AY_RATE,
    max_steer_rate: float = MAX_STEER_RATE,
    deriv_window_s: float = DERIV_WINDOW_S,
    min_samples: int = MIN_SAMPLES,
    min_steady_s: float = STEADY_HOLD_S,
    intercept: bool | None = None,
    yaw_acc_term: bool = False,
    why: list[str] | None = None,
) -> UndersteerGradient | None:
    """Under-steer gradient K_us from quasi-steady cornering samples.

    In steady cornering (small angles) δ = l·r/u + K_us·a_y/g: the steer in
    excess of the kinematic (Ackermann) steer l·r/u grows with lateral
    acceleration at the under-steer gradient (SAE J266, ISO 4138). For the
    linear bicycle model the relation is exact in steady state. This
    function fits ``δ − l·r/u = k·a_y + c`` by least squares over the samples
    that are quasi-steady:

    - u ≥ ``min_speed`` = 5 m/s (below it l·r/u is dominated by speed and
      yaw-rate sensor errors);
    - ``min_ay`` = 0.5 m/s² ≤ |a_y| ≤ ``max_ay`` = 4 m/s² (below, sensor
      offsets dominate δ − l·r/u; above, passenger-car tyres leave their
      linear range, where the gradient is a constant);
    - |ṙ| ≤ ``max_yaw_acc`` = 0.05 rad/s² (≈ 2.9 °/s²),
      |ȧ_y| ≤ ``max_ay_rate`` = 0.5 m/s³ and |δ̇| ≤ ``max_steer_rate`` =
      0.02 rad/s: the derivatives (quadratic Savitzky-Golay over
      ``deriv_window_s`` = 0.25 s on a uniform grid, central differences
      otherwise) are small, so transient terms are small. A slow ramp steer
      (ISO 4138's quasi-steady method) passes.

    With ``intercept=None`` (automatic) the fit has an intercept c, which
    absorbs steer and yaw-rate sensor offsets and, on a slow ramp, the lag of
    the response (δ − l·r/u and a_y both lag the ramp; with an intercept the
    slope is still exact for a linear vehicle); when the selected a_y span
    is narrower than 0.5 m/s² (e.g. one steady state of a step log) the
    intercept is not identifiable and the fit goes through the origin.

    Transient correction (``yaw_acc_term=True``, not part of SAE J266): with
    the axle forces from a_y and ṙ (``docs/method.md`` § 3) and linear tyres,
    δ − l·r/u = α_f − α_r = K_us·a_y/g + (I_zz/l)·(1/C_f + 1/C_r)·ṙ exactly,
    at every instant. Adding ṙ as a regressor therefore removes the lag bias
    of quasi-steady samples (e.g. a slow ramp followed by a hold); its
    coefficient is not reported. It needs a_y (not u·r) and ṙ that varies
    over the selection (otherwise it is collinear with the intercept).

    Parameters
    ----------
    steer : array_like
        Road-wheel steer angle δ [rad].
    yaw_rate : array_like
        r [rad/s].
    speed : array_like
        Forward speed u [m/s].
    ay : array_like or None
        Lateral acceleration a_y [m/s²]; None: u·r is used (equal to a_y in
        steady state, and the quasi-steady selection keeps v̇ small).
    wheelbase : float
        l [m].
    time : array_like, optional
        Time [s]; needed unless ``yaw_acc`` is given (then the steer-rate and
        a_y-rate checks are skipped without ``time``).
    yaw_acc : array_like, optional
        Logged yaw acceleration [rad/s²] to use instead of differentiating r.
    intercept : bool or None
        Fit with (True) or without (False) an intercept; None automatic.
    yaw_acc_term : bool
        Add ṙ as a regressor (transient correction, see above).
    why : list of str, optional
        When given, the reason for a None result is appended to it.

    Returns
    -------
    UndersteerGradient or None
        None when fewer than ``min_samples`` samples qualify. ``k`` is in
        rad per (m/s²); ``k_rad_per_g`` and ``k_deg_per_g`` convert.
    """
    d, r, u = _f(steer), _f(yaw_rate), _f(speed)
    reasons = why if why is not None else []
    notes: list[str] = []
    if ay is None:
        a = u * r
        source = "u*yaw_rate"
        notes.append("no lateral acceleration channel: a_y = u·r (exact in steady state only)")
    else:
        a, source = _f(ay), "ay"
    if time is None and yaw_acc is None:
        raise ValueError("understeer_gradient needs time or yaw_acc to select quasi-steady samples")
    t = None if time is None else _f(time)
    grid = None if t is None else uniform_step(t, STEP_RTOL)  # once for the three derivatives
    rdot = _f(yaw_acc) if yaw_acc is not None else _derivative(t, r, deriv_window_s, grid)  # type: ignore[arg-type]
    with np.errstate(invalid="ignore"):
        sel = (
            (u >= min_speed)
            & (np.abs(a) >= min_ay)
            & (np.abs(a) <= max_ay)
            & (np.abs(rdot) <= max_yaw_acc)
            & np.isfinite(d)
            & np.isfinite(r)
        )
        if t is not None:
            sel &= np.abs(_derivative(t, d, deriv_window_s, grid)) <= max_steer_rate
            sel &= np.abs(_derivative(t, a, deriv_window_s, grid)) <= max_ay_rate
            if min_steady_s > 0:
                sel = _held(t, sel, min_steady_s)
    n = int(sel.sum())
    if n < min_samples:
        reasons.append(
            f"under-steer gradient: {n} quasi-steady sample(s) (|a_y| {min_ay:g}-{max_ay:g} m/s², "
            f"|ṙ| ≤ {max_yaw_acc:g} rad/s², u ≥ {min_speed:g} m/s, held ≥ {min_steady_s:g} s), "
            f"fewer than {min_samples}"
        )
        return None
    x = a[sel]
    yv = d[sel] - wheelbase * r[sel] / u[sel]
    span = float(x.max() - x.min())
    use_icpt = intercept if intercept is not None else span >= MIN_AY_SPAN
    if intercept is None and not use_icpt:
        notes.append(
            f"a_y range {span:.3g} m/s² is narrower than {MIN_AY_SPAN:g} m/s²: fitted through "
            "the origin (assumes no steer or yaw-rate offsets)"
        )
    cols = [x, np.ones_like(x)] if use_icpt else [x]
    if yaw_acc_term:
        cols.append(rdot[sel])
        notes.append("fit includes a yaw-acceleration term (transient correction)")
    X = np.stack(cols, axis=1)
    coef, *_ = np.linalg.lstsq(X, yv, rcond=None)
    fit = X @ coef
    ss_res = float(np.sum((yv - fit) ** 2))
    centre = yv.mean() if use_icpt else 0.0
    ss_tot = float(np.sum((yv - centre) ** 2))
    # R² is 0/0 when δ − l·r/u does not vary (neutral vehicle); 1e-7 rad (6e-6°) is
    # far below any steer sensor's resolution
    r2 = 1.0 - ss_res / ss_tot if ss_tot > n * 1e-14 else None
    if r2 is None:
        notes.append("δ − l·r/u is constant (a neutral vehicle): R² undefined")
    dof = n - X.shape[1]
    try:
        cov = np.linalg.inv(X.T @ X) * (ss_res / dof) if dof > 0 else None
    except np.linalg.LinAlgError:
        cov = None
    std_err = math.sqrt(cov[0, 0]) if cov is not None and cov[0, 0] >= 0 else None
    return UndersteerGradient(
        k=float(coef[0]),
        intercept=float(coef[1]) if use_icpt else None,
        k_std_err=std_err,
        r_squared=r2,
        samples=n,
        ay_min=float(x.min()),
        ay_max=float(x.max()),
        ay_source=source,
        notes=notes,
    )


# ---------------------------------------------------------------------------
# the JSON summary


def _num(x: float | None) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def classic_metrics(
    signals: Signals,
    vehicle: Vehicle,
    declared_step_t0: float | None = None,
    **options: Any,
) -> dict[str, Any]:
    """ISO 7401 step metrics and the SAE J266 / ISO 4138 under-steer gradient.

    Needs channels ``steer``, ``yaw_rate`` and ``u``; ``ay`` is optional
    (without it the under-steer gradient uses u·r, noted); a logged
    ``yaw_acc`` is used for the quasi-steady selection. Samples with a
    missing (non-finite) value are left out, noted. ``options`` are passed
    on by name to :func:`detect_step` (``min_step``, ``hold_tol``,
    ``max_rise_s``, ``min_hold_s``, ``initial_steer``), :func:`step_response`
    (``steady_fraction``, ``steady_window_s``, ``settle_tol``,
    ``min_overshoot``, ``smooth_s``) and :func:`understeer_gradient` (the
    ``min_*`` / ``max_*`` selection thresholds, ``deriv_window_s``,
    ``intercept``).

    Returns
    -------
    dict
        JSON-able; every number carries its unit in its key::

            {"standards": {...},
             "step": None | {"detected", "declared", "t0_s", "steer_initial_rad",
                      "steer_final_rad", "steer_step_rad", "steer_rise_time_s",
                      "response_time_s", "peak_response_time_s",
                      "overshoot_fraction", "yaw_rate_gain_per_s",
                      "yaw_rate_initial_rad_per_s", "yaw_rate_steady_rad_per_s",
                      "yaw_rate_peak_rad_per_s", "steer_steady_rad",
                      "speed_m_per_s", "steady_window_s": [start, end],
                      "settled", "yaw_rate_noise_rad_per_s", "smoothing_s",
                      "notes": [...]},
             "understeer_gradient": None | {"k_us_deg_per_g", "k_us_rad_per_g",
                      "k_us_rad_per_m_s2", "k_us_std_err_deg_per_g",
                      "intercept_rad", "r_squared", "samples",
                      "ay_min_m_per_s2", "ay_max_m_per_s2", "ay_source",
                      "thresholds": {...}, "notes": [...]},
             "vehicle_k_us_deg_per_g": float | None,   # (m·g/l)(b/C_f − a/C_r)
             "notes": [...]}
    """
    signals.require(["steer", "yaw_rate", "u"])
    det_keys = {"min_step", "hold_tol", "max_rise_s", "min_hold_s", "initial_steer"}
    resp_keys = {"steady_fraction", "steady_window_s", "settle_tol", "min_overshoot", "smooth_s"}
    us_keys = {"min_speed", "min_ay", "max_ay", "max_yaw_acc", "max_ay_rate",
               "max_steer_rate", "deriv_window_s", "min_samples", "min_steady_s", "intercept",
               "yaw_acc_term"}  # fmt: skip
    unknown = sorted(set(options) - det_keys - resp_keys - us_keys)
    if unknown:
        raise TypeError(f"unknown option(s): {', '.join(unknown)}")
    notes: list[str] = []
    t = signals.time
    d, r, u = signals.get("steer"), signals.get("yaw_rate"), signals.get("u")
    ay = signals.get("ay") if signals.has("ay") else None
    racc = signals.get("yaw_acc") if signals.has("yaw_acc") else None
    ok = np.isfinite(t) & np.isfinite(d) & np.isfinite(r) & np.isfinite(u)
    for extra in (ay, racc):
        if extra is not None:
            ok &= np.isfinite(extra)
    if not ok.all():
        notes.append(f"{int((~ok).sum())} sample(s) with a missing value left out")
        t, d, r, u = t[ok], d[ok], r[ok], u[ok]
        ay = None if ay is None else ay[ok]
        racc = None if racc is None else racc[ok]
    if ay is None:
        notes.append("no 'ay' channel: the under-steer gradient uses a_y = u·r (quasi-steady)")

    why: list[str] = []
    det_opts = {k: v for k, v in options.items() if k in det_keys}
    if "steady_fraction" in options:
        det_opts["final_fraction"] = options["steady_fraction"]
    info = detect_step(t, d, t0=declared_step_t0, why=why, **det_opts)
    step: dict[str, Any] | None = None
    if info is None:
        notes.extend(why)
    else:
        m = step_response(t, d, r, u, info, **{k: v for k, v in options.items() if k in resp_keys})
        step = {
            "detected": not info.declared,
            "declared": info.declared,
            "t0_s": _num(info.t0),
            "steer_initial_rad": _num(info.steer_initial),
            "steer_final_rad": _num(info.steer_final),
            "steer_step_rad": _num(info.steer_step),
            "steer_rise_time_s": _num(info.rise_time),
            "response_time_s": _num(m.response_time),
            "peak_response_time_s": _num(m.peak_response_time),
            "overshoot_fraction": _num(m.overshoot),
            "yaw_rate_gain_per_s": _num(m.yaw_rate_gain),
            "yaw_rate_initial_rad_per_s": _num(m.yaw_rate_initial),
            "yaw_rate_steady_rad_per_s": _num(m.yaw_rate_steady),
            "yaw_rate_peak_rad_per_s": _num(m.yaw_rate_peak),
            "steer_steady_rad": _num(m.steer_steady),
            "speed_m_per_s": _num(m.speed),
            "steady_window_s": [_num(m.steady_window[0]), _num(m.steady_window[1])],
            "settled": m.settled,
            "yaw_rate_noise_rad_per_s": _num(m.yaw_rate_noise),
            "smoothing_s": _num(m.smoothing_s),
            "notes": [*info.notes, *m.notes],
        }

    why = []
    us_opts = {k: v for k, v in options.items() if k in us_keys}
    # quasi-steady cornering needs no more than ~200 Hz: thin long, fast logs
    # by a stride (the selection and fit are then ~stride times cheaper)
    stride = 1
    if t.size > 200_000:
        rate = (t.size - 1) / max(float(t[-1] - t[0]), 1e-12)
        stride = max(1, int(rate // 200.0))
    if stride > 1:
        notes.append(f"under-steer gradient from every {stride}th sample (~200 Hz)")
    ug = understeer_gradient(
        d[::stride], r[::stride], u[::stride], None if ay is None else ay[::stride],
        vehicle.wheelbase, time=t[::stride], yaw_acc=None if racc is None else racc[::stride],
        why=why, **us_opts,
    )  # fmt: skip
    grad: dict[str, Any] | None = None
    if ug is None:
        notes.extend(why)
    else:
        thresholds = {
            "min_speed_m_per_s": us_opts.get("min_speed", MIN_SPEED),
            "min_ay_m_per_s2": us_opts.get("min_ay", MIN_AY),
            "max_ay_m_per_s2": us_opts.get("max_ay", MAX_AY),
            "max_yaw_acc_rad_per_s2": us_opts.get("max_yaw_acc", MAX_YAW_ACC),
            "max_ay_rate_m_per_s3": us_opts.get("max_ay_rate", MAX_AY_RATE),
            "max_steer_rate_rad_per_s": us_opts.get("max_steer_rate", MAX_STEER_RATE),
            "deriv_window_s": us_opts.get("deriv_window_s", DERIV_WINDOW_S),
            "min_steady_s": us_opts.get("min_steady_s", STEADY_HOLD_S),
        }
        se = ug.k_std_err
        grad = {
            "k_us_deg_per_g": _num(ug.k_deg_per_g),
            "k_us_rad_per_g": _num(ug.k_rad_per_g),
            "k_us_rad_per_m_s2": _num(ug.k),
            "k_us_std_err_deg_per_g": _num(None if se is None else se * G * DEG_PER_RAD),
            "intercept_rad": _num(ug.intercept),
            "r_squared": _num(ug.r_squared),
            "samples": ug.samples,
            "ay_min_m_per_s2": _num(ug.ay_min),
            "ay_max_m_per_s2": _num(ug.ay_max),
            "ay_source": ug.ay_source,
            "thresholds": {k: float(v) for k, v in thresholds.items()},
            "notes": [
                *ug.notes,
                "quasi-steady selection uses the logged yaw_acc"
                if racc is not None
                else "quasi-steady selection differentiates yaw_rate",
            ],
        }
    k_ref = vehicle.k_us
    return {
        "standards": {
            "step": "ISO 7401:2011 step steer (t0 at 50 % steer; response time to 90 % "
            "of the steady-state yaw-rate change)",
            "understeer_gradient": "SAE J266 / ISO 4138: slope of δ − l·r/u against a_y",
        },
        "step": step,
        "understeer_gradient": grad,
        "vehicle_k_us_deg_per_g": None if k_ref is None else _num(k_ref * DEG_PER_RAD),
        "notes": notes,
    }
