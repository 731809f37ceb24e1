"""The calibration of a map that is consistent: a yaw-rate bias, the steer's scale and
offset against the Ackermann angle, and a lag between the steer and the yaw rate (the
bicycle model's own delay allowed for)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..arrays import F64, Mask
from ..signals import Signals
from ..vehicle import Vehicle
from .grid import Grid, on_grid
from .limits import DEFAULT_WHEELBASE, DEG, MIN_SECONDS, MIN_SPEED, G
from .messages import channel_label

# A map can pass every sign, unit and axis check and still move the verdict: a
# steering ratio of 20 in the vehicle file for a car of 16 (the steer reads 0.8×),
# a steer offset of 0.3°, an uncalibrated gyro's 0.01 rad/s, one sensor's clock
# 0.3 s late. The same kinematics tell them, fitted with an intercept:
#
# - yaw-rate bias b: r − (a_y − V̇)/u = b − a₀/u (a₀ the a_y offset): one number;
#   the speed's variation could tell b from a₀ on a flat road, but a real road's
#   bank changes with the place, and the place with the speed, so it is not used;
# - steer scale and offset: δ = s·(l·r/u + K·u·r) + δ₀ with r corrected by b when
#   b was found; s ≈ 1 (l is the wheelbase, K the under-steer gradient of the
#   vehicle file, else fitted), δ₀ ≈ 0 on a calibrated steer;
# - lag: the cross-correlation of δ with l·r/u + K·u·r peaks where the yaw rate
#   follows the steer; the bicycle model (with cf and cr) says by how much (the
#   same correlation on the model's yaw rate for the logged steer), and without
#   them the yaw rate may not lead the steer.
#
# A finding is warned when it is beyond its band (below) *and* beyond
# CAL_SIGNIFICANT standard errors, counted with the independent samples the
# 1.5 Hz low-pass leaves (2·f_c per second): the residuals are mostly model error
# (transients, tyres), correlated over the cornering's own time scale. With K
# fitted, the steer's scale is judged only where the speed varies enough to tell
# l·r/u from u·r (their correlation ≤ STEER_SEPARABLE): on a track at 24-58 m/s
# they correlate 0.91 and a correct steer read 1.26× ± 0.05.

#: the steer reads s × the Ackermann angle: a correct map gives 0.9-1.1 on the test
#: car's drives (transients and noise); 20/16 = 1.25 (0.8) is a wrong steering ratio
STEER_SCALE_BAND = (0.88, 1.14)
STEER_SEPARABLE = 0.8  # |corr(l·r/u, u·r)| up to which s and a fitted K are told apart
STEER_OFFSET_MAX = 0.15 * DEG  # rad, a steer offset beyond it moves the verdict
YAW_BIAS_MAX = (
    0.006  # rad/s (0.34 °/s): the test car's correct map reads ≤ 0.0021, its 0.01 fault 0.0083
)
LAG_MAX_S = 0.2  # s, beyond the lag of a steer actuator (servo, power steering: 0.05-0.15 s)
#: m/s², and u·b beyond this: below it an a_y offset (road bank, IMU mounting: the
#: test car's 0.05) explains the mismatch as well (accelerations need no vehicle scaling)
AY_OFFSET_MAX = 0.08
CAL_AY = 4.0  # m/s², the fits use |a_y| up to this (the tyres' linear range)
CAL_SIGNIFICANT = 4.0  # standard errors a finding must stand beyond
MAX_LAG_S = 1.0  # s, the cross-correlation looks this far either way
#: the model's delay is itself this uncertain (relative): U varies, and near an
#: over-steering car's critical speed its response changes quickly with U
LAG_MODEL_SHARE = 0.5


def _lsq(y: F64, cols: list[F64], n_eff: float) -> tuple[F64, F64] | None:
    """Least squares y ≈ Σ c_j·cols_j: (coefficients, standard errors with n_eff
    independent samples); None when the columns are (nearly) dependent."""
    X = np.stack(cols, axis=1)
    gram = X.T @ X
    if not np.all(np.isfinite(gram)) or np.linalg.cond(gram) > 1e10:
        return None
    ginv = np.linalg.inv(gram)
    coef: F64 = ginv @ (X.T @ y)
    res = y - X @ coef
    n = y.size
    sigma2 = float(res @ res) / max(n - len(cols), 1)
    se: F64 = np.sqrt(sigma2 * np.diag(ginv) * n / max(n_eff, 1.0))
    return coef, se


def model_yaw_rate(vehicle: Vehicle, speed: float, steer: F64, dt: float) -> F64 | None:
    """The bicycle model's yaw rate [rad/s] for ``steer`` at the constant ``speed``, in
    the frequency domain (R = H(jω)·Δ, H = C·(jωI − A)⁻¹·B, C = [0, 1]; the log
    followed by its mirror image is taken as periodic, which only its ends feel).
    None without cf, cr."""
    if vehicle.cf is None or vehicle.cr is None or not speed > 0 or steer.size < 4:
        return None
    from ..sim import state_matrices

    A, B = state_matrices(vehicle, speed)
    x = np.where(np.isfinite(steer), steer, 0.0)
    # the log and its mirror image: periodic without a jump where the ends meet
    # (a ramp's end would otherwise be a step the model responds to)
    x = np.concatenate((x, x[::-1]))
    w = 2.0 * np.pi * np.fft.rfftfreq(x.size, dt)
    s = 1j * w
    det = (s - A[0, 0]) * (s - A[1, 1]) - A[0, 1] * A[1, 0]
    h = (A[1, 0] * B[0, 0] + (s - A[0, 0]) * B[1, 0]) / det  # row 2 of the adjugate · B
    out: F64 = np.fft.irfft(h * np.fft.rfft(x), x.size)[: steer.size]
    return out


def _lag(x: F64, y: F64, dt: float) -> float | None:
    """The lag [s] of ``y`` behind ``x`` where their cross-correlation peaks
    (parabolic refinement), within ±:data:`MAX_LAG_S`; NaN samples count as 0."""
    a = np.where(np.isfinite(x), x, 0.0)
    b = np.where(np.isfinite(y), y, 0.0)
    a, b = a - a.mean(), b - b.mean()
    m = min(int(MAX_LAG_S / dt), a.size // 4)
    if m < 2:
        return None
    size = 1 << math.ceil(math.log2(2 * a.size))
    cc = np.fft.irfft(np.conj(np.fft.rfft(a, size)) * np.fft.rfft(b, size), size)
    window = np.concatenate((cc[-m:], cc[: m + 1]))  # lags −m..m
    k = int(np.argmax(window))
    if k in (0, window.size - 1) or window[k] <= 0:
        return None
    y0, y1, y2 = window[k - 1], window[k], window[k + 1]
    den = y0 - 2.0 * y1 + y2
    frac = 0.5 * (y0 - y2) / den if den < 0 else 0.0
    return (k - m + frac) * dt


def _deg(x: float) -> str:
    return f"{x / DEG:+.2f}°"


@dataclass(frozen=True)
class Offsets:
    """The constant errors the log itself shows, each only where it is warned about
    (beyond its band and :data:`CAL_SIGNIFICANT` standard errors; None: not found)."""

    yaw_rate_bias: float | None = None  # rad/s, r − a_y/u
    steer_offset: float | None = None  # rad, road wheel, against the Ackermann angle


@dataclass(frozen=True)
class Calibration:
    """What :func:`calibration` found: its warnings and the offsets measured."""

    warnings: list[str] = field(default_factory=list)
    offsets: Offsets = field(default_factory=Offsets)


def calibration(
    sig: Signals, vehicle: Vehicle | None = None, notes: list[str] | None = None
) -> Calibration:
    """Warnings about a yaw-rate bias, a steer scale or offset and a time lag
    between the steer and the yaw rate on a map whose signs and units are
    consistent (see the comment at the head of this module), and the offsets
    measured. ``notes`` gets a line per calibration check that could not run."""
    notes = [] if notes is None else notes
    have = [c for c in ("steer", "u", "v", "yaw_rate", "ay") if sig.has(c)]
    if sig.provenance.get("v_source") == "estimated" and "v" in have:
        have.remove("v")
    if not {"u", "yaw_rate"} <= set(have) or not ({"steer", "ay"} & set(have)):
        return Calibration()
    with np.errstate(all="ignore"):
        g = on_grid(sig, have)
        if g is None:
            return Calibration()
        return _calibration(sig, g, vehicle, set(have), notes)


def _calibration(
    sig: Signals, g: Grid, vehicle: Vehicle | None, have: set[str], notes: list[str]
) -> Calibration:
    u, r = g.ch["u"], g.ch["yaw_rate"]
    moving = np.isfinite(u) & (u > MIN_SPEED) & np.isfinite(r)
    per = 2.0 * g.cutoff_hz * g.dt  # independent samples per grid sample
    min_n = int(MIN_SECONDS / g.dt) + 1
    bias: tuple[float, float, str] | None = None  # (b, its standard error, the evidence)
    if "ay" in have:
        ay = g.ch["ay"] - (g.d("v") if "v" in have else 0.0)
        sel = moving & np.isfinite(ay) & (np.abs(ay) <= CAL_AY)
        n = int(sel.sum())
        if n >= min_n:
            # b and an a_y offset a₀ are one number b − a₀/u: telling them apart by the
            # speed's variation fails on real roads, whose bank changes with the place
            # and so with the speed (a track's fast and slow corners)
            e = r[sel] - ay[sel] / u[sel]
            one = _lsq(e, [np.ones(n)], n * per)
            if one is None:
                return Calibration()
            b, se_b = float(one[0][0]), float(one[1][0])
            mean_u = float(np.mean(u[sel]))
            if abs(b) * mean_u <= AY_OFFSET_MAX:
                b = 0.0  # as likely an a_y offset: nothing to say about the gyro
            text = (
                f"r − a_y/u ≈ {b:+.4f} rad/s; or an a_y offset ≈ {-b * mean_u:+.2f} m/s² at "
                f"{mean_u:.0f} m/s (road bank, IMU mounting): a standstill tells which"
            )
            bias = (b, se_b, text)
    steer: list[str] = []
    steer_offset = None
    if "steer" in have:
        steer, steer_offset = _steer_calibration(sig, g, vehicle, moving, bias, min_n, notes)
    out: list[str] = []
    warned = (
        bias is not None
        and abs(bias[0]) > YAW_BIAS_MAX
        and abs(bias[0]) > CAL_SIGNIFICANT * bias[1]
    )
    offsets = Offsets(bias[0] if bias is not None and warned else None, steer_offset)
    if bias is not None and warned:
        b, se_b, text = bias
        label, where = channel_label(sig, "yaw_rate")
        out.append(
            f"plausibility: {label}: bias ≈ {b:+.4f} rad/s ({b / DEG:+.2f} °/s) ({text}; at "
            f"|a_y| ≤ {CAL_AY:g} m/s², ± {se_b:.4f}; more than {YAW_BIAS_MAX:g} rad/s moves "
            f"the verdict): calibrate the gyro's zero, or set offset = {-b:.4g} in {where}"
        )
    return Calibration(out + steer, offsets)


def _steer_calibration(
    sig: Signals, g: Grid, vehicle: Vehicle | None, moving: Mask,
    bias: tuple[float, float, str] | None, min_n: int, notes: list[str],
) -> tuple[list[str], float | None]:  # fmt: skip
    """The steer's scale, offset and lag (warnings): δ = s·(l·r/u + K·u·r) + δ₀ with
    r corrected by the yaw-rate bias the accelerometer tells; and δ₀ where it is
    warned (else None)."""
    u, steer = g.ch["u"], g.ch["steer"]
    r = g.ch["yaw_rate"] - (bias[0] if bias is not None else 0.0)
    # the steer's residual is mostly the model's error (transients, the tyres),
    # correlated over the cornering's own time scale: the standard errors count
    # the independent samples the low-pass leaves, as for a_y
    per = 2.0 * g.cutoff_hz * g.dt
    wheelbase = vehicle.wheelbase if vehicle is not None else DEFAULT_WHEELBASE
    k_us = vehicle.k_us if vehicle is not None else None
    ack, ur = wheelbase * r / u, u * r
    sel = moving & np.isfinite(steer) & np.isfinite(ack) & (np.abs(ur) <= CAL_AY)
    n = int(sel.sum())
    if n < min_n or float(np.std(ack[sel])) < 0.004:  # too little cornering to tell
        notes.append(
            f"plausibility: too little cornering to calibrate the steer's scale, offset and "
            f"lag (l·r/u varies by {float(np.std(ack[sel])) if n else 0.0:.4f} rad rms at "
            f"|a_y| ≤ {CAL_AY:g} m/s²; needs 0.004)"
        )
        return [], None
    fitted = _ackermann_fit(steer, ack, ur, sel, k_us, n * per)
    if fitted is None:
        return [], None
    coef, se, pred, what = fitted
    scale, offset = float(coef[0]), float(coef[-1])
    col = abs(float(np.corrcoef(ack[sel], ur[sel])[0, 1])) if k_us is None else 0.0
    if col > STEER_SEPARABLE:
        scale = 1.0  # the speed hardly varies: s trades off against the fitted K
        notes.append(
            f"plausibility: the steer's scale is not calibrated: the speed varies too little "
            f"to tell l·r/u from the under-steer term K·u·r (correlation {col:.2f}, above "
            f"{STEER_SEPARABLE:g}); give cf and cr in [vehicle] to check it"
        )
    out = _scale_offset_warnings(sig, vehicle, scale, offset, se, what)
    lag = _lag_warning(sig, g, vehicle, pred, sel, wheelbase, k_us)
    measured = offset if _offset_warned(offset, se) else None
    return (out if lag is None else [*out, lag]), measured


def _ackermann_fit(
    steer: F64, ack: F64, ur: F64, sel: Mask, k_us: float | None, n_eff: float
) -> tuple[F64, F64, F64, str] | None:
    """δ = s·(l·r/u + K·u·r) + δ₀ over ``sel``, with the vehicle's K, else K fitted too
    (l·r/u alone when the two are dependent): (coefficients, standard errors, the
    Ackermann angle predicted, what it is); None when no fit can be made."""
    one = np.ones(int(sel.sum()))
    if k_us is not None:
        pred = ack + (k_us / G) * ur
        what = "l·r/u + K·u·r"
        fit = _lsq(steer[sel], [pred[sel], one], n_eff)
    else:
        fit = _lsq(steer[sel], [ack[sel], ur[sel], one], n_eff)
        if fit is None:
            fit = _lsq(steer[sel], [ack[sel], one], n_eff)
        pred = ack if fit is None or fit[0].size == 2 else ack + float(fit[0][1]) * ur
        what = "l·r/u + K·u·r (K fitted)" if fit is not None and fit[0].size == 3 else "l·r/u"
    if fit is None:
        return None
    return fit[0], fit[1], pred, what


def _scale_offset_warnings(
    sig: Signals, vehicle: Vehicle | None, scale: float, offset: float, se: F64, what: str
) -> list[str]:
    """The warnings of a steer scale out of :data:`STEER_SCALE_BAND` and of a steer
    offset beyond :data:`STEER_OFFSET_MAX` (each also beyond its standard errors)."""
    label, where = channel_label(sig, "steer")
    out: list[str] = []
    lo, hi = STEER_SCALE_BAND
    if scale > 0 and not lo <= scale <= hi and abs(scale - 1.0) > CAL_SIGNIFICANT * float(se[0]):
        if "steering-wheel" in label and vehicle is not None and vehicle.steering_ratio:
            ratio = vehicle.steering_ratio * scale
            fix = (
                f"the steering ratio is ≈ {ratio:.3g}, not {vehicle.steering_ratio:g}? (set "
                f"steering_ratio = {ratio:.3g} in [vehicle])"
            )
        else:
            fix = (
                f"a wrong steering ratio or scale? (multiply scale in {where} by {1.0 / scale:.3g})"
            )
        out.append(
            f"plausibility: {label} reads {scale:.2f}× the Ackermann angle {what} at "
            f"|a_y| ≤ {CAL_AY:g} m/s² (a calibrated steer: {lo:g}-{hi:g}): {fix}"
        )
    if _offset_warned(offset, se):
        sw_ratio = vehicle.steering_ratio if vehicle is not None else None
        zero = -offset * (sw_ratio if "steering-wheel" in label and sw_ratio else 1.0)
        out.append(
            f"plausibility: {label}: offset ≈ {_deg(offset)} ({offset:+.4f} rad) against the "
            f"Ackermann angle {what} at |a_y| ≤ {CAL_AY:g} m/s², ± {float(se[-1]) / DEG:.2f}° "
            f"(more than {STEER_OFFSET_MAX / DEG:g}° moves the verdict): calibrate the steer's "
            f"zero, or set offset = {zero:.4g} in {where}"
        )
    return out


def _offset_warned(offset: float, se: F64) -> bool:
    """Whether a steer offset is warned: beyond :data:`STEER_OFFSET_MAX` and beyond its
    standard errors."""
    return abs(offset) > STEER_OFFSET_MAX and abs(offset) > CAL_SIGNIFICANT * float(se[-1])


def _lag_warning(
    sig: Signals, g: Grid, vehicle: Vehicle | None, pred: F64, sel: Mask,
    wheelbase: float, k_us: float | None,
) -> str | None:  # fmt: skip
    """The warning of a lag between the steer and the Ackermann angle ``pred`` beyond
    :data:`LAG_MAX_S` and beyond the bicycle model's own (with cf and cr), or of a yaw
    rate that leads the steer; None if there is none."""
    u, steer = g.ch["u"], g.ch["steer"]
    lag = _lag(steer, pred, g.dt)
    if lag is None:
        return None
    speed = float(np.median(u[sel]))
    expect = None
    if vehicle is not None and k_us is not None:  # the same correlation on the model's r
        r_model = model_yaw_rate(vehicle, speed, steer, g.dt)
        if r_model is not None:
            expect = _lag(steer, wheelbase * r_model / speed + (k_us / G) * speed * r_model, g.dt)
    steps = np.diff(sig.time[: min(sig.time.size, 100_000)])
    limit = max(LAG_MAX_S, 3.0 * float(np.median(steps)) if steps.size else 0.0)
    late = min(lag, 0.0)  # the yaw rate cannot lead the steer
    if expect is not None and abs(lag - expect) > max(limit, LAG_MODEL_SHARE * abs(expect)):
        late = lag - expect
    if not abs(late) > limit:
        return None
    model = (
        f"the bicycle model at {speed:.0f} m/s: {expect:+.2f} s" if expect is not None
        else "it cannot lead the steer"
    )  # fmt: skip
    who = "steer" if late < 0 else "yaw_rate"
    return (
        f"plausibility: the yaw rate follows the steer by {lag:+.2f} s ({model}): the "
        f"{who} stamps are ≈ {abs(late):.2f} s late against the other's (sensors on "
        f"different clocks or files?): set time_offset = {-abs(late):.2f} in "
        f"[channels.{who}] and in every channel of the same file or topic"
    )


def widened(vehicle: Vehicle, offsets: Offsets) -> tuple[Vehicle, list[str]]:
    """``vehicle`` with each tolerance the log shows to be too small raised to the
    offset measured (a log is not better calibrated than it shows), and a note per
    tolerance raised; ``vehicle`` itself when none is. A tolerance stated as 0 (an
    exact, simulated input) is taken at its word."""
    tol = vehicle.tolerances
    raised: dict[str, float] = {}
    notes = []
    for name, found, unit, channel in (
        ("yaw_rate_bias", offsets.yaw_rate_bias, "rad/s", "yaw_rate"),
        ("steer_offset", offsets.steer_offset, "rad", "steer"),
    ):
        stated = float(getattr(tol, name))
        if found is None or stated == 0 or abs(found) <= stated:
            continue
        raised[name] = abs(found)
        notes.append(
            f"uncertainty: the log's own {channel} offset ({found:+.4g} {unit}) is beyond the "
            f"tolerance {name} = {stated:g} {unit}: the verdict's uncertainty counts "
            f"{abs(found):.4g} {unit} (correcting the zero as the warning says removes it)"
        )
    if not raised:
        return vehicle, []
    return replace(vehicle, tolerances=replace(tol, **raised)), notes
