"""The code as it was before the events, classic metrics and uncertainty were made
faster (block-wise), kept as the oracle of
``tests/test_speed_equivalence.py``: the fast versions must give the same
numbers, bit for bit (the summaries are compared byte for byte).

Only what changed is here; the helpers that did not change come from the
package.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from yawq.arrays import F64
from yawq.events import (
    MERGE_GAP_S,
    MIN_CORNER_S,
    OFF_SHARE,
    REVERSAL_GAP_S,
    SMOOTH_S,
    Event,
    Events,
    _direction,
    _longest_over,
    _mark_step,
)
from yawq.filters import noise_sigma
from yawq.forces import AxleForces
from yawq.measures import OVER, STATE_NAMES, STATES
from yawq.metrics.step import StepInfo, StepOptions, crossing
from yawq.metrics.understeer import GradientOptions, _held, _rate
from yawq.noise import NoiseEstimate
from yawq.signals import Signals
from yawq.vehicle import Vehicle

# -- yawq.events ---------------------------------------------------------------------------


def _runs(code: NDArray[np.int8]) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.int8]]:
    n = code.size
    if n == 0:
        e = np.zeros(0, dtype=np.intp)
        return e, e, code[:0]
    starts = np.flatnonzero(np.concatenate(([True], code[1:] != code[:-1])))
    ends = np.concatenate((starts[1:], [n])) - 1
    keep = code[starts] != 0
    return starts[keep], ends[keep], code[starts[keep]]


def _over_runs(state: NDArray[np.int8]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    is_over = (state == OVER).astype(np.int8)
    edges = np.diff(np.concatenate(([0], is_over, [0])))
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)


def moving_average(time: F64, x: F64, window_s: float) -> F64:
    n = x.size
    if n < 3 or window_s <= 0:
        return x.copy()
    dt = float(np.median(np.diff(time)))
    half = round(window_s / dt / 2) if dt > 0 else 0
    if half < 1:
        return x.copy()
    ok = np.isfinite(x)
    cs = np.concatenate(([0.0], np.cumsum(np.where(ok, x, 0.0))))
    cn = np.concatenate(([0], np.cumsum(ok)))
    lo = np.clip(np.arange(n) - half, 0, n)
    hi = np.clip(np.arange(n) + half + 1, 0, n)
    cnt = cn[hi] - cn[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        out: F64 = np.where(cnt > 0, (cs[hi] - cs[lo]) / cnt, np.nan)
    return out


def find_corners(
    time: F64, ay: F64, threshold: float
) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.int8], F64]:
    s = moving_average(time, ay, SMOOTH_S)
    mag = np.where(np.isfinite(s), np.abs(s), 0.0)
    sign = np.sign(np.where(np.isfinite(s), s, 0.0)).astype(np.int8)
    code = np.where(mag >= OFF_SHARE * threshold, sign, 0).astype(np.int8)
    i0, i1, sg = _runs(code)
    if i0.size == 0:
        return i0, i1, sg, np.zeros(0)
    gap = time[i0[1:]] - time[i1[:-1]]
    join = (sg[1:] == sg[:-1]) & (gap < MERGE_GAP_S)
    first = np.flatnonzero(np.concatenate(([True], ~join)))
    last = np.concatenate((first[1:], [i0.size])) - 1
    i0, i1, sg = i0[first], i1[last], sg[first]
    peak = np.maximum.reduceat(mag, i0)
    keep = (peak >= threshold) & (time[i1] - time[i0] >= MIN_CORNER_S)
    return i0[keep], i1[keep], sg[keep], peak[keep]


def find_events(
    time: F64,
    ay: F64,
    state: NDArray[np.int8],
    q: F64,
    q_reliable: NDArray[np.bool_],
    threshold: float,
    step_time: float | None = None,
) -> Events:
    n = time.size
    i0, i1, sg, peak = find_corners(time, ay, threshold)
    gap = time[i0[1:]] - time[i1[:-1]]
    reversal = np.concatenate(([False], (sg[1:] != sg[:-1]) & (gap <= REVERSAL_GAP_S)))[: i0.size]
    spans = [
        (int(a), int(b), "reversal" if rev else "corner", _direction(int(g)), float(p))
        for a, b, g, p, rev in zip(i0, i1, sg, peak, reversal, strict=True)
    ]
    if step_time is not None and n:
        spans = _mark_step(time, moving_average(time, ay, SMOOTH_S), spans, step_time)
    sample_event = np.full(n, -1, dtype=np.int32)
    dur = np.concatenate((np.diff(time), [0.0]))
    cum = {
        name: np.concatenate(([0.0], np.cumsum(np.where(state == code, dur, 0.0))))
        for code, name in STATE_NAMES.items()
    }
    over_first, over_last = _over_runs(state)
    dev = np.where(q_reliable, np.abs(q - 1.0), np.nan)
    events: list[Event] = []
    for idx, (a, b, kind, direction, pk) in enumerate(spans):
        sample_event[a : b + 1] = idx
        totals = {s: float(cum[s][b] - cum[s][a]) for s in STATES}
        window = dev[a : b + 1]
        peak_dev = float(np.nanmax(window)) if np.isfinite(window).any() else None
        ep = _longest_over(time, a, b, over_first, over_last)
        events.append(
            Event(idx, kind, direction, float(time[a]), float(time[b]), pk, totals, ep, peak_dev)
        )
    return Events(events, sample_event)


# -- yawq.metrics.step: detection ------------------------------------------------------------


def detected_step(t: F64, d: F64, opts: StepOptions, n_end: int) -> StepInfo | str:
    sigma = noise_sigma(d)
    first = t <= t[0] + opts.min_hold_s
    lo, hi = float(np.median(d[first])), float(np.median(d[-n_end:]))
    for _ in range(2):
        holds = _holds(d, lo, hi, sigma, opts)
        if isinstance(holds, str):
            return holds
        ia, ib, tol = holds
        lo, hi = float(np.median(d[: ia + 1])), float(np.median(d[ib:]))
    return _checked_step(t, d, (lo, hi), (ia, ib), tol, opts)


def _holds(
    d: F64, lo: float, hi: float, sigma: float, opts: StepOptions
) -> tuple[int, int, float] | str:
    step = hi - lo
    if abs(step) < opts.min_step:
        return (
            f"no step: steer change {step:.3g} rad is smaller than min_step {opts.min_step:g} rad"
        )
    s = (d - lo) / step
    tol = opts.hold_tol + 5.0 * sigma / abs(step)
    if tol >= 0.4:
        return f"no step: steer noise σ = {sigma:.3g} rad is too large for the step"
    above = np.flatnonzero(s >= 0.9)
    if above.size == 0:
        return "no step: the steer never reaches 90 % of its final value"
    i90 = int(above[0])
    in_lo = np.flatnonzero(np.abs(s[:i90]) <= tol)
    if in_lo.size == 0:
        return "no step: no initial hold before the rise"
    in_hi = np.flatnonzero(np.abs(s[i90:] - 1.0) <= tol)
    if in_hi.size == 0:
        return "no step: the steer does not settle at a final value"
    return int(in_lo[-1]), i90 + int(in_hi[0]), tol


def _checked_step(
    t: F64,
    d: F64,
    levels: tuple[float, float],
    holds: tuple[int, int],
    tol: float,
    opts: StepOptions,
) -> StepInfo | str:
    (lo, hi), (ia, ib) = levels, holds
    step = hi - lo
    s = (d - lo) / step
    if np.any(np.abs(s[: ia + 1]) > tol):
        return (
            f"no step: the steer is not constant before t = {t[ia]:.4g} s "
            f"(varies by more than {tol:.3g} of the step)"
        )
    if np.any(np.abs(s[ib:] - 1.0) > tol):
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
    t10, _ = crossing(t[seg], s[seg], 0.1)
    t50, n50 = crossing(t[seg], s[seg], 0.5)
    t90, _ = crossing(t[seg], s[seg], 0.9)
    if t10 is None or t50 is None or t90 is None:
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


# -- yawq.metrics.understeer: the quasi-steady selection --------------------------------------


def quasi_steady(
    t: F64 | None,
    dt: float | None,
    d: F64,
    r: F64,
    u: F64,
    a: F64,
    rdot: F64,
    opts: GradientOptions,
) -> NDArray[np.bool_]:
    with np.errstate(invalid="ignore"):
        sel: NDArray[np.bool_] = (
            (u >= opts.min_speed)
            & (np.abs(a) >= opts.min_ay)
            & (np.abs(a) <= opts.max_ay)
            & (np.abs(rdot) <= opts.max_yaw_acc)
            & np.isfinite(d)
            & np.isfinite(r)
        )
        if t is not None:
            sel &= np.abs(_rate(t, d, opts.deriv_window_s, dt)) <= opts.max_steer_rate
            sel &= np.abs(_rate(t, a, opts.deriv_window_s, dt)) <= opts.max_ay_rate
            if opts.min_steady_s > 0:
                sel = _held(t, sel, opts.min_steady_s)
    return sel


# -- yawq.thresholds ---------------------------------------------------------------------------


def moving_speed(u_signal: F64) -> float | None:
    """The median |u| over the finite samples faster than 1 m/s (None: none)."""
    u = np.abs(u_signal)
    moving = u[np.isfinite(u) & (u > 1.0)]
    return float(np.median(moving)) if moving.size else None


# -- yawq.segments -----------------------------------------------------------------------------


def segment_ids(codes: NDArray[np.integer]) -> NDArray[np.int64]:
    if codes.size == 0:
        return np.zeros(0, dtype=np.int64)
    change = np.concatenate(([0], (codes[1:] != codes[:-1]).astype(np.int64)))
    out: NDArray[np.int64] = np.cumsum(change)
    return out


def debounce(
    time: NDArray[np.float64],
    codes: NDArray[np.integer],
    min_s: float,
    bridgeable: NDArray[np.bool_] | None = None,
    firm: NDArray[np.bool_] | None = None,
) -> NDArray[np.int8]:
    from yawq.measures import UNDEFINED as UNDEFINED_CODE

    codes8: NDArray[np.int8] = np.asarray(codes, dtype=np.int8)
    codes = codes8
    n = codes.size
    if n == 0 or min_s <= 0:
        return codes8
    starts = np.flatnonzero(np.concatenate(([True], codes[1:] != codes[:-1])))
    ends = np.concatenate((starts[1:], [n - 1]))
    dur = time[ends] - time[starts]
    run_code = codes[starts]
    # the rule written as a loop over runs: each short movable run takes the code of the
    # last run that is not movable, if that one is defined; an undecided (within-the-noise)
    # undefined run is taken only by short calls
    bounds = list(zip(starts, [*starts[1:], n], strict=True))
    undecided = [
        run_code[i] == UNDEFINED_CODE and bridgeable is not None and bool(bridgeable[lo:hi].all())
        for i, (lo, hi) in enumerate(bounds)
    ]
    new = run_code.copy()
    last = -1  # the last run that is not movable
    for i, (lo, hi) in enumerate(bounds):
        undefined = run_code[i] == UNDEFINED_CODE
        is_firm = firm is not None and bool(firm[lo:hi].any())
        if not (dur[i] < min_s and ((not undefined and not is_firm) or undecided[i])):
            last = i
        elif last >= 0 and (
            run_code[last] != UNDEFINED_CODE or (undecided[last] and not undefined)
        ):
            new[i] = run_code[last]
    run_of_sample = np.cumsum(np.concatenate(([0], (codes[1:] != codes[:-1]).astype(np.int64))))
    merged: NDArray[np.int8] = new[run_of_sample].astype(np.int8)
    return merged


# -- yawq.uncertainty: full-length formulas, scipy's erf --------------------------------------


def sigma_eps_n(
    steer: F64, u: F64, v: F64, r: F64, a: float, b: float, s_d: float, s_v: float, s_r: float
) -> F64:
    with np.errstate(all="ignore"):
        af = steer - (v + a * r) / u
        ar = -(v - b * r) / u
        s, d = af + ar, af - ar
        s2 = s * s
        g_d = 2.0 * ar / s2
        g_v = 2.0 * d / (u * s2)
        g_r = (-(a + b) * s - (b - a) * d) / (u * s2)
        out: F64 = np.sqrt((g_d * s_d) ** 2 + (g_v * s_v) ** 2 + (g_r * s_r) ** 2)
    return out


def sigma_eps_d_forces(ff: F64, fr: F64, a: float, b: float, s_f: float, s_r: float) -> F64:
    with np.errstate(all="ignore"):
        m2 = (a * ff + b * fr) ** 2
        out: F64 = np.sqrt((2 * a * b * fr / m2 * s_f) ** 2 + (2 * a * b * ff / m2 * s_r) ** 2)
    return out


def sigma_eps_d_accel(ay: F64, racc: F64, vehicle: Vehicle, s_ay: float, s_racc: float) -> F64:
    m, izz, a, b, wb = vehicle.mass, vehicle.yaw_inertia, vehicle.a, vehicle.b, vehicle.wheelbase
    k = 2 * a * b * m / wb
    with np.errstate(all="ignore"):
        mom = k * ay + (a - b) * izz * racc / wb
        m2 = mom * mom
        out: F64 = np.sqrt((izz * k * ay / m2 * s_racc) ** 2 + (izz * racc * k / m2 * s_ay) ** 2)
    return out


def decision(eps_d: F64, eps_n: F64, epsilon: float) -> F64:
    out: F64 = np.abs(eps_d - eps_n) - epsilon * np.abs(eps_n)
    return out


def sigma_decision(s_ed: F64, s_en: F64, epsilon: float) -> F64:
    out: F64 = np.sqrt(s_ed**2 + ((1.0 + epsilon) * s_en) ** 2)
    return out


def confidence(d: F64, sigma: F64) -> F64:
    from scipy.special import erf

    with np.errstate(all="ignore"):
        z = np.abs(d) / (sigma * math.sqrt(2.0))
        out: F64 = np.where(np.isnan(d), np.nan, np.where(sigma > 0, 0.5 * (1.0 + erf(z)), 1.0))
    return out


def verdict_calls(
    eps_d: F64, eps_n: F64, sigma: F64, q_s: F64, epsilon: float, firm_k: float, uncertain_k: float
) -> tuple[F64, NDArray[np.bool_], NDArray[np.bool_]]:
    """What the pipeline computed from D and σ_D (confidence, firm, uncertain)."""
    with np.errstate(all="ignore"):
        d = decision(eps_d, eps_n, epsilon)
        conf = confidence(d, sigma)
        firm = np.abs(d) >= firm_k * sigma
        uncertain = np.zeros(eps_d.size, dtype=bool)
        if uncertain_k > 0:
            uncertain = ~np.isnan(q_s) & ~(np.abs(d) >= uncertain_k * sigma)
    return conf, firm, uncertain


def verdict_sigma(
    signals: Signals,
    forces: AxleForces,
    vehicle: Vehicle,
    noise: NoiseEstimate,
    derivative_window_s: float,
    epsilon: float,
) -> F64 | None:
    from yawq.uncertainty import noise_gain

    if not noise.noisy or noise.rate_hz <= 0:
        return None
    lp = (signals.provenance.get("derive") or {}).get("lowpass") or {}
    gain = noise_gain(noise.rate_hz, lp.get("cutoff_hz"), derivative_window_s)

    def sd(name: str, deriv: bool = False) -> float:
        c = noise.channels.get(name)
        raw = 0.0 if c is None else c.sigma
        return raw * (gain.derivative if deriv else gain.value)

    a, b = vehicle.a, vehicle.b
    u, r = signals.get("u"), signals.get("yaw_rate")
    s_en = sigma_eps_n(signals.get("steer"), u, signals.get("v"), r, a, b,
                       sd("steer"), sd("v"), sd("yaw_rate"))  # fmt: skip
    if forces.accelerations is not None:
        logged = forces.details
        s_racc = sd("yaw_acc") if logged.get("yaw_acc") == "logged" else sd("yaw_rate", True)
        if logged.get("ay") == "logged":
            s_ay = sd("ay")
        else:
            s_ay = math.hypot(sd("v", True), float(np.nanmedian(np.abs(u))) * sd("yaw_rate"))
        ay, racc = forces.accelerations
        s_ed = sigma_eps_d_accel(ay, racc, vehicle, s_ay, s_racc)
    elif forces.method == "logged":
        s_ed = sigma_eps_d_forces(forces.front, forces.rear, a, b, sd("fy_front"), sd("fy_rear"))
    else:
        s_f, s_r = math.hypot(sd("fy_fl"), sd("fy_fr")), math.hypot(sd("fy_rl"), sd("fy_rr"))
        s_ed = sigma_eps_d_forces(forces.front, forces.rear, a, b, s_f, s_r)
    return sigma_decision(s_ed, s_en, epsilon)


# -- yawq.forces -------------------------------------------------------------------------------


def wheel_to_axle(signals: Signals, axle: str) -> F64:
    from yawq.forces import CORNERS

    total = np.zeros(len(signals))
    for c in CORNERS[axle]:
        fy = signals.get(f"fy_{c}")
        fx = signals.get(f"fx_{c}", 0.0)
        default = signals.get("steer", 0.0) if axle == "front" else signals.get("steer_rear", 0.0)
        delta = signals.channels.get(f"steer_{c}", default)
        total = total + fy * np.cos(delta) + fx * np.sin(delta)
    return total


def accel_to_axle(ay: F64, yaw_acc: F64, vehicle: Vehicle) -> tuple[F64, F64]:
    m, izz, a, b = vehicle.mass, vehicle.yaw_inertia, vehicle.a, vehicle.b
    wb = vehicle.wheelbase
    return (b * m * ay + izz * yaw_acc) / wb, (a * m * ay - izz * yaw_acc) / wb
