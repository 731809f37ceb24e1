"""Whole-log plausibility: catch a channel mapped with the wrong sign, unit or axis.

A mapping mistake on one channel (a flipped sign, deg/s read as rad/s, g read
as m/s², degrees read as radians, a steering-wheel angle taken for the
road-wheel angle, the longitudinal accelerometer axis taken for the lateral
one) gives confident, wrong verdicts. Rigid-body kinematics tie the channels
together, so over a whole log (``docs/method.md`` § 9):

- lateral acceleration: a_y = U·r + V̇ (``ay_ur``; ``ay_vdot``: V against
  ∫(a_y − U·r) dt, high-passed at 0.05 Hz, since integrated the fit weights
  the low frequencies where V lives and the accelerometer noise is weakest);
- Ackermann steer: δ ≈ l·r/U + K·U·r at moderate a_y (``steer_r``; K from
  the vehicle's cornering stiffnesses, else fitted when the speed varies);
- yaw acceleration: yaw_acc = ṙ (``yaw_acc_rdot``);
- axle forces: F_yf ≈ m·b/l·a_y, F_yr ≈ m·a/l·a_y (``fy_front_ay``,
  ``fy_rear_ay``; without a vehicle only their signs).

Each relation is fitted over the whole log, not only in steady cornering:
the channels are thinned to about 100 Hz (every k-th sample; at most 100 000),
low-passed at 1.5 Hz (:func:`yawq.filters.smooth`, zero phase, numpy: every channel alike), and the samples above
walking pace (U > 2 m/s) enter a least-squares fit (with an intercept, which
absorbs sensor biases, when the regressor varies; one pass drops residuals
beyond 4 robust σ). A fit counts when the regressor is excited above a floor
(a log that never corners says nothing) and its partial correlation is at
least 0.6; a strongly excited regressor with a partial correlation below 0.45
is *uncorrelated* (a channel from the wrong axis). The steer magnitude (99th
percentile beyond 0.8 rad is no road-wheel angle) counts when no Ackermann
fit can be made.

Each fitted slope scales as a product of the channels' scales (a_y/(U·r) as
ay·u⁻¹·r⁻¹), so each single mistake predicts what every fit shows. If the
slopes are all in their correct bands nothing is said; else the single
mistakes that explain every fit are named (one warning: the channel, the
evidence and the fix, e.g. ``set sign = -1 in [channels.v]``); one channel
wrong is preferred to channels flipped together (an IMU upside down), and a
wrong axis is the explanation of last resort. Findings that no single mistake
explains are reported relation by relation. The checks warn; they never
change the data.

Little cornering (a highway, a straight) leaves the regressors below their
floors; the steer and a_y fits are then judged when their slope stands out of
the noise, counted with the independent samples the low-pass leaves
(:data:`WEAK_T`, bands widened by exp(:data:`WEAK_WIDEN`/t)); a_y is fitted
against U·r and U̇ together, so that the longitudinal axis shows whatever the
braking into a corner does. Mistakes that are no scale or sign are told by what
the channel looks like (:func:`channel_faults`): constant while the car moves, a
V that stays near zero while it corners hard, a U that holds its value in steps
as a set point does. :func:`review` also returns a note per check that could not
run, and why; :func:`check` only the warnings.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from .arrays import F64, Mask
from .filters import smooth, uniform_step
from .io.mapping import ChannelSpec, spec_in_force
from .signals import Signals
from .vehicle import Vehicle

GRID_HZ = 100.0  # Hz, the channels are thinned to about this rate
MAX_GRID = 100_000  # samples at most: a longer log is thinned further (10 Hz for 10 000 s)
LOWPASS_HZ = 1.5  # Hz, zero-phase low-pass before the fits (at most a quarter of the rate)
MIN_SPEED = 2.0  # m/s, above walking pace: samples below take no part
MODERATE_AY = 6.0  # m/s², the Ackermann fit uses |U·r| up to this
DEFAULT_WHEELBASE = 2.7  # m, when no vehicle is known (inspect)
MIN_SECONDS = 1.5  # s, the fewest seconds of samples a fit needs
VALUE_CORR = 0.6  # |partial correlation| from which a fit counts
UNCORRELATED = 0.45  # |partial correlation| below which a strongly excited fit is "uncorrelated"
MAX_ROAD_WHEEL = 0.8  # rad, no road-wheel angle goes beyond (99th percentile of |δ|)
HIGHPASS_HZ = 0.05  # Hz, the integrated lateral-velocity fit is high-passed here
COLLINEAR = 0.97  # |correlation| of l·r/U and U·r beyond which K·a_y is not fitted
ACCEL_AXIS_CORR = 0.6  # |correlation| with U̇ from which a_y is called the longitudinal axis

# Little excitation (a highway, a straight): the fits above need |U·r| or l·r/U beyond a
# floor; below it a relation is still judged when it stands out of the noise, counted
# with the independent samples the low-pass leaves (2·f_c per second): its slope's
# t-value beyond WEAK_T, its band widened by exp(WEAK_WIDEN / |t|) either way
WEAK_T = 3.0
WEAK_WIDEN = 2.5
WEAK_MIN_CORR = 0.3  # |partial correlation| a low-excitation fit needs besides its t-value
WEAK_MIN_N = 10.0  # independent samples a low-excitation fit needs (3.3 s at 1.5 Hz)
#: a_y that follows U̇ beyond the u·r it should follow: a_y ≈ c·U̇ with |c| in this range,
#: a partial correlation from ACCEL_AXIS_CORR and a t-value from this
UDOT_SLOPE = (0.05, 2.0)
UDOT_T = 6.0
CORNERING_AY = 1.0  # m/s², the notes count the seconds with |a_y| beyond this

DEG = math.pi / 180.0
G = 9.80665
#: a_y ≈ c·U̇ with 1/|c| in this range [m/s²]: the axis mapped as a_y reads in g
G_READ = (0.85 * G, 1.15 * G)
#: an accelerometer field named for its y axis (``linear_acceleration.y``, ``acc_y``,
#: ``ay``, ``AccY``): the head, then the axis letter
_Y_AXIS = re.compile(r"^(.*(?:[._ -]|\ba|acc|accel))(y)$", re.IGNORECASE)

State = Literal["value", "uncorrelated", "skip"]


@dataclass(frozen=True)
class Fit:
    """One relation fitted over the log: ``y ≈ value·x`` for the regressor named."""

    key: str  # e.g. "ay_ur"
    state: State
    value: float  # the slope (NaN when skipped)
    corr: float  # partial correlation
    #: the slope scales as the product of the channels' scales to these powers
    powers: dict[str, int]
    band: tuple[float, float]  # slopes of a correct map
    text: str  # how the evidence reads, e.g. "a_y ≈ 1.00·u·r"
    regressor: str = ""  # what y should follow, e.g. "u·r"
    #: channels whose scale the slope does not follow as a power (U in l·r/U + K·U·r)
    blind: tuple[str, ...] = ()
    #: judged at low excitation (its t-value, the independent samples it rests on)
    weak: tuple[float, float] | None = None


@dataclass
class Review:
    """What the checks found: ``warnings`` of a suspected mistake (each naming the
    channel and the fix), and ``notes``, one line per check that could not run and why
    (little cornering, a short log): not a mistake, but nothing was checked there."""

    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Mistake:
    """One mapping mistake on one channel and what it does to the channel's values."""

    channel: str
    kind: Literal["sign", "unit", "ratio", "axis"]
    lo: float  # the channel reads lo..hi times its true value (axis: unrelated)
    hi: float
    what: str  # e.g. "logged in deg/s but read as rad/s"
    fix: str  # e.g. 'set unit = "deg/s" in {where}'
    also: tuple[str, ...] = ()  # channels flipped together with it (an IMU upside down)

    @property
    def channels(self) -> tuple[str, ...]:
        """Every channel the mistake changes."""
        return (self.channel, *self.also)

    def power(self, fit: Fit) -> int:
        """How the fit's slope scales with the mistake's factor."""
        return sum(fit.powers.get(c, 0) for c in self.channels)


_SIGN = "set sign = -1 in {where}"
_TOGETHER = "flipped together, as by a yaw axis pointing down"
_UPSIDE_DOWN = "flipped together, as by an IMU mounted upside down (z down)"

#: the single mistakes looked for (the steer ratio is any factor 6-5000)
MISTAKES: tuple[Mistake, ...] = (
    Mistake("steer", "sign", -1.0, -1.0, "flipped (opposite sign to the yaw rate)", _SIGN),
    Mistake("steer", "ratio", 6.0, 5000.0, "", 'set unit = "deg" or a steering ratio in {where}'),
    Mistake("steer", "ratio", 1 / 100, 1 / 4, "", ""),  # too small: a ratio applied twice, rad as deg
    Mistake("u", "unit", 3.6, 3.6, "logged in km/h but read as m/s", 'set unit = "km/h" in {where}'),
    Mistake("v", "sign", -1.0, -1.0, "flipped (V̇ opposite to a_y − u·r)", _SIGN),
    Mistake("yaw_rate", "sign", -1.0, -1.0, "flipped", _SIGN),
    Mistake("yaw_rate", "unit", 1 / DEG, 1 / DEG, "logged in deg/s but read as rad/s",
            'set unit = "deg/s" in {where}'),
    Mistake("yaw_rate", "unit", DEG, DEG, "logged in rad/s but converted from deg/s",
            'remove unit = "deg/s" from {where}'),
    Mistake("yaw_rate", "axis", 0.0, 0.0, "not the yaw axis (another gyro axis?)",
            "map the gyro's z axis in {where}"),
    Mistake("ay", "sign", -1.0, -1.0, "flipped (opposite sign to u·r)", _SIGN),
    Mistake("ay", "unit", 1 / G, 1 / G, "logged in g but read as m/s²", 'set unit = "g" in {where}'),
    Mistake("ay", "axis", 0.0, 0.0, "", ""),  # message made from the evidence
    Mistake("yaw_acc", "sign", -1.0, -1.0, "flipped (opposite sign to ṙ)", _SIGN),
    Mistake("yaw_acc", "unit", 1 / DEG, 1 / DEG, "logged in deg/s² but read as rad/s²",
            'set unit = "deg/s^2" in {where}'),
    Mistake("fy_front", "sign", -1.0, -1.0, "flipped (opposite sign to a_y)", _SIGN),
    Mistake("fy_front", "unit", 1e-3, 1e-3, "logged in kN but read as N", 'set unit = "kN" in {where}'),
    Mistake("fy_rear", "sign", -1.0, -1.0, "flipped (opposite sign to a_y)", _SIGN),
    Mistake("fy_rear", "unit", 1e-3, 1e-3, "logged in kN but read as N", 'set unit = "kN" in {where}'),
    Mistake("yaw_rate", "sign", -1.0, -1.0, _TOGETHER, _SIGN, ("yaw_acc",)),
    Mistake("yaw_rate", "unit", 1 / DEG, 1 / DEG, "both logged in degrees but read as radians",
            'set unit = "deg/s" in [channels.yaw_rate] and unit = "deg/s^2" in '
            "[channels.yaw_acc]", ("yaw_acc",)),
    Mistake("ay", "sign", -1.0, -1.0, _UPSIDE_DOWN, _SIGN, ("yaw_rate",)),
    Mistake("ay", "sign", -1.0, -1.0, _UPSIDE_DOWN, _SIGN, ("yaw_rate", "yaw_acc")),
)  # fmt: skip


# ---------------------------------------------------------------------------
# the channels on a ~100 Hz grid, low-passed


@dataclass
class _Grid:
    """The log's channels thinned to ~100 Hz on a uniform grid and low-passed."""

    dt: float
    cutoff_hz: float
    ch: dict[str, F64] = field(default_factory=dict)  # low-passed
    raw: dict[str, F64] = field(default_factory=dict)  # thinned, not low-passed

    def d(self, name: str) -> F64:
        """d/dt of a low-passed channel (central differences: it is smooth)."""
        out: F64 = np.gradient(self.ch[name], self.dt)
        return out


def _grid(sig: Signals, names: list[str]) -> _Grid | None:
    t = sig.time
    n = t.size
    if n < 8 or not np.isfinite(t[[0, -1]]).all() or not t[-1] > t[0]:
        return None
    k = max(1, int(1.0 / (GRID_HZ * (float(t[-1] - t[0]) / (n - 1)))), -(-n // MAX_GRID))
    tt = t[::k]  # every k-th sample: a view, nothing copied of a long log
    dt = uniform_step(tt)
    raw = {c: sig.get(c)[::k] for c in names}
    if dt is None:  # irregular stamps or gaps: onto a uniform grid, holes left NaN
        steps = np.diff(tt)
        dt = float(np.median(steps)) if steps.size else 0.0
        if not dt > 0 or (tt[-1] - tt[0]) / dt > 20 * tt.size + 1000:
            return None
        tg = np.arange(tt[0], tt[-1] + 0.5 * dt, dt)
        i = np.clip(np.searchsorted(tt, tg), 1, tt.size - 1)
        hole = (tt[i] - tt[i - 1]) > 3.0 * dt
        raw = {c: np.where(hole, np.nan, np.interp(tg, tt, x)) for c, x in raw.items()}
        tt = tg
    cutoff = min(LOWPASS_HZ, 0.25 / dt)
    ch = {c: smooth(x, dt, cutoff) for c, x in raw.items()}
    if any(x is None for x in ch.values()):  # shorter than the filter: no fit is made
        return None
    return _Grid(dt, cutoff, {c: x for c, x in ch.items() if x is not None}, raw)


# ---------------------------------------------------------------------------
# fits


def _fit(
    y: F64,
    xs: list[F64],
    sel: Mask,
    floors: list[tuple[float, float]],
    min_n: int,
) -> list[tuple[State, float, float]]:
    """Least squares y ≈ Σ c_j·x_j (+ an intercept when x_0 varies) over ``sel``:
    (state, c_j, partial correlation) per regressor. ``floors`` = (weak, strong)
    excitation of each regressor, the rms of its part the others do not explain:
    below weak the slope is not judged, from strong a low correlation is."""
    skip: tuple[State, float, float] = ("skip", math.nan, math.nan)
    keep = sel & np.isfinite(y)
    for x in xs:
        keep &= np.isfinite(x)
    if int(keep.sum()) < max(min_n, len(xs) + 3):
        return [skip] * len(xs)
    yy = y[keep]
    cols = [x[keep] for x in xs]
    rms0 = math.sqrt(float(np.mean(cols[0] ** 2)))
    centred = bool(rms0 > 0 and float(np.std(cols[0])) > 0.3 * rms0)
    spread = [float(np.std(c)) if centred else math.sqrt(float(np.mean(c**2))) for c in cols]
    use = [j for j, c in enumerate(cols) if spread[j] > 0 and spread[j] >= floors[j][0]]
    if not use or use[0] != 0:  # the first regressor is the relation itself
        return [skip] * len(xs)
    X = np.stack([cols[j] for j in use], axis=1)
    k = len(use)
    for _ in range(2):  # the fit, then once more without the outliers
        if centred:
            X = X - X.mean(axis=0)
            yy = yy - yy.mean()
        n = yy.size
        gram = X.T @ X
        if not np.all(np.isfinite(gram)) or np.linalg.cond(gram) > 1e12:
            if len(xs) > 1:  # the others are (nearly) the first: the first alone
                return _fit(y, xs[:1], sel, floors[:1], min_n) + [skip] * (len(xs) - 1)
            return [skip] * len(xs)
        ginv = np.linalg.inv(gram)
        coef = ginv @ (X.T @ yy)
        res = yy - X @ coef
        mad = float(np.median(np.abs(res - np.median(res))))
        out = np.abs(res) > 4.0 * 1.4826 * mad
        if mad == 0.0 or not out.any() or n - int(out.sum()) < max(min_n, k + 3):
            break
        X, yy = X[~out], yy[~out]
    df = max(n - k - int(centred), 1)
    sigma2 = float(res @ res) / df
    found = [skip] * len(xs)
    for i, j in enumerate(use):
        perp = math.sqrt(1.0 / (float(ginv[i, i]) * n))  # rms of x_j beyond the others
        c = float(coef[i])
        se = math.sqrt(sigma2 * float(ginv[i, i]))
        corr = math.copysign(1.0, c) if se == 0 else (c / se) / math.hypot(c / se, math.sqrt(df))
        weak, strong = floors[j]
        if perp < weak:
            continue
        if abs(corr) >= VALUE_CORR:
            found[j] = ("value", c, corr)
        elif abs(corr) < UNCORRELATED and perp >= strong:
            found[j] = ("uncorrelated", c, corr)
        else:
            found[j] = ("skip", c, corr)
    return found


@dataclass(frozen=True)
class _Weak:
    """A least-squares fit with an intercept whose standard errors count the independent
    samples (``n_eff``), not every sample: per regressor the slope, t-value and partial
    correlation."""

    coef: F64
    t: F64
    corr: F64
    n_eff: float


def _weak(y: F64, xs: list[F64], sel: Mask, per: float) -> _Weak | None:
    """y ≈ Σ c_j·x_j + c₀ over ``sel`` (one pass drops residuals beyond 4 robust σ);
    ``per`` independent samples per sample. None when there is too little to fit."""
    keep = sel & np.isfinite(y)
    for x in xs:
        keep &= np.isfinite(x)
    k = len(xs)
    if int(keep.sum()) < k + 8:
        return None
    X = np.stack([x[keep] for x in xs], axis=1)
    yy = y[keep]
    for _ in range(2):
        Xc, yc = X - X.mean(axis=0), yy - yy.mean()
        gram = Xc.T @ Xc
        if not np.all(np.isfinite(gram)) or np.linalg.cond(gram) > 1e10:
            return None
        ginv = np.linalg.inv(gram)
        coef = ginv @ (Xc.T @ yc)
        res = yc - Xc @ coef
        mad = float(np.median(np.abs(res - np.median(res))))
        out = np.abs(res) > 4.0 * 1.4826 * mad
        if mad == 0.0 or not out.any() or int((~out).sum()) < k + 8:
            break
        X, yy = X[~out], yy[~out]
    n = yy.size
    n_eff = max(n * per, k + 2.0)
    sigma2 = float(res @ res) / max(n - k - 1, 1)
    se = np.sqrt(sigma2 * np.diag(ginv) * n / n_eff)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(se > 0, coef / se, np.copysign(np.inf, coef))
        corr = np.where(np.isfinite(t), t / np.sqrt(t**2 + max(n_eff - k - 1, 1.0)), np.sign(t))
    return _Weak(coef, t, corr, n_eff)


def _weak_state(
    w: _Weak | None, j: int, band: tuple[float, float]
) -> tuple[State, float, float, tuple[float, float], tuple[float, float] | None]:
    """(state, slope, correlation, widened band, (t, n_eff)) of regressor ``j`` of a
    low-excitation fit: a value when it stands out of the noise, else skipped."""
    if w is None or w.n_eff < WEAK_MIN_N:
        return "skip", math.nan, math.nan, band, None
    c, t, r = float(w.coef[j]), float(w.t[j]), float(w.corr[j])
    if not (abs(t) >= WEAK_T and abs(r) >= WEAK_MIN_CORR and math.isfinite(c) and c != 0):
        return "skip", c, r, band, (t, w.n_eff)
    f = math.exp(WEAK_WIDEN / abs(t))
    return "value", c, r, (band[0] / f, band[1] * f), (t, w.n_eff)


def _times(value: float, what: str) -> str:
    """``1.02·u·r``, ``u·r/57``, ``−u·r/57``, ``15·l·r/u``: a slope as the evidence reads."""
    if not math.isfinite(value):
        return f"?·{what}"
    sign = "−" if value < 0 else ""
    a = abs(value)
    if a < 0.2:
        return f"{sign}{what}/{1 / a:.3g}" if a > 0 else f"0·{what}"
    return f"{sign}{a:.2f}·{what}" if a < 10 else f"{sign}{a:.0f}·{what}"


def _v_fit(g: _Grid, ay: F64, ur: F64, c1: float, moving: Mask, min_n: int) -> Fit:
    """V̇ = a_y − U·r, integrated: V against ∫(a_y − c₁·U·r) dt, both high-passed at
    :data:`HIGHPASS_HZ` (biases integrate to drift). Integrated, the fit weights the
    low frequencies where the lateral velocity lives and the accelerometer's white
    noise is weakest; the slope is that of a_y ≈ c₁·U·r + c₂·V̇."""
    rest = np.where(np.isfinite(ay) & np.isfinite(ur), ay - c1 * ur, 0.0)
    integral: F64 = np.cumsum(rest) * g.dt
    v = g.ch["v"]
    ok = np.isfinite(v)
    vv: F64 = np.where(ok, v, 0.0)
    hp = max(HIGHPASS_HZ, 2.0 / max(v.size * g.dt, g.dt))  # a short log: a higher corner
    low_i, low_v = smooth(integral, g.dt, hp), smooth(vv, g.dt, hp)
    if low_i is None or low_v is None:
        return Fit("ay_vdot", "skip", math.nan, math.nan, {"ay": 1, "v": -1}, (0.4, 2.5), "", "V")
    hp_i, hp_v = integral - low_i, vv - low_v
    edge = int(0.16 / (hp * g.dt))  # half the kernel at both ends: the constant extension
    sel = moving & ok
    sel[:edge] = False
    sel[v.size - edge :] = False
    ((s2, c2, k2),) = _fit(hp_i, [hp_v], sel, [(0.02, math.inf)], min_n)
    term = f"− {_times(c1, 'u·r')}" if c1 >= 0 else f"+ {_times(-c1, 'u·r')}"
    text = f"∫(a_y {term}) ≈ {_times(c2, 'V')}"
    return Fit("ay_vdot", s2, c2, k2, {"ay": 1, "v": -1}, (0.4, 2.5), text, "V")


def _steer_fit(g: _Grid, ur: F64, moving: Mask, min_n: int, vehicle: Vehicle | None) -> Fit:
    """δ ≈ l·r/U + K·a_y (a_y = U·r) at moderate a_y: with the vehicle's K_us one
    regressor, else K fitted too when the speed varies enough to tell them apart."""
    u, r = g.ch["u"], g.ch["yaw_rate"]
    wheelbase = vehicle.wheelbase if vehicle is not None else DEFAULT_WHEELBASE
    ack = wheelbase * r / u
    lateral = np.abs(ur[moving])
    lateral = lateral[np.isfinite(lateral)]  # nanmedian would warn on none (all-NaN a_y)
    moderate = max(MODERATE_AY, float(np.median(lateral))) if lateral.size else 0.0
    sel = moving & (np.abs(ur) <= moderate) & np.isfinite(ack) & np.isfinite(ur)
    floor = (0.004, 0.015)
    k_us = vehicle.k_us if vehicle is not None else None
    if k_us is not None:
        found = _fit(g.ch["steer"], [ack + (k_us / G) * ur], sel, [floor], min_n)[0]
        what = "(l·r/u + K·u·r)"
    else:
        col = 1.0
        if int(sel.sum()) > 2 and ack[sel].std() > 0 and ur[sel].std() > 0:
            col = abs(float(np.corrcoef(ack[sel], ur[sel])[0, 1]))
        found = ("skip", math.nan, math.nan)
        if col < COLLINEAR:
            found = _fit(g.ch["steer"], [ack, ur], sel, [floor, (0.05, math.inf)], min_n)[0]
        if found[0] != "value":  # K·u·r takes what l·r/u explains (a wrong wheelbase)
            alone = _fit(g.ch["steer"], [ack], sel, [floor], min_n)[0]
            found = alone if found[0] == "skip" or alone[0] == "value" else found
        what = "l·r/u"
    s1, c1, k1 = found
    blind = ("u",) if k_us is not None else ()
    powers = {"steer": 1, "u": 1, "yaw_rate": -1}
    band, weak = (0.1, 4.5), None
    if s1 == "skip":  # little cornering: judged if it stands out of the noise
        pred = ack + (k_us / G) * ur if k_us is not None else ack
        w = _weak(g.ch["steer"], [pred], sel, 2.0 * g.cutoff_hz * g.dt)
        s1, c1, k1, band, weak = _weak_state(w, 0, band)
    text = f"steer ≈ {_times(c1, what)}"
    return Fit("steer_r", s1, c1, k1, powers, band, text, what, blind, weak)


def fits(sig: Signals, vehicle: Vehicle | None = None) -> tuple[list[Fit], dict[str, float]]:
    """Every relation the log's channels allow, fitted; and side facts
    (``steer_p99``: 99th percentile of |δ| [rad]; ``ay_udot_corr``: correlation
    of a_y with U̇)."""
    names = ("steer", "u", "v", "yaw_rate", "ay", "yaw_acc", "fy_front", "fy_rear")
    have = [c for c in names if sig.has(c)]
    if sig.provenance.get("v_source") == "estimated" and "v" in have:  # made from a_y, U, r
        have.remove("v")  # (yawq.lateral): checking it against them would prove nothing
    facts: dict[str, float] = {}
    g = _grid(sig, have) if "u" in have and "yaw_rate" in have else None
    if g is None:
        return [], facts
    u, r = g.ch["u"], g.ch["yaw_rate"]
    moving = np.isfinite(u) & (u > MIN_SPEED)
    min_n = int(MIN_SECONDS / g.dt) + 1
    ur = u * r
    out: list[Fit] = []
    ur_powers = {"u": -1, "yaw_rate": -1}

    per = 2.0 * g.cutoff_hz * g.dt  # independent samples per grid sample
    facts["moving_s"] = float(moving.sum()) * g.dt
    if "ay" in have:
        ay = g.ch["ay"]
        facts["cornering_s"] = float((moving & (np.abs(ay) > CORNERING_AY)).sum()) * g.dt
        xs, floors = [ur], [(0.3, 0.5)]
        if "v" in have:  # a_y = U·r + V̇: V̇ in the fit sharpens the U·r slope
            xs, floors = [ur, g.d("v")], [(0.3, 0.5), (0.01, math.inf)]
        s1, c1, k1 = _fit(ay, xs, moving, floors, min_n)[0]
        band: tuple[float, float] = (0.75, 1.35)
        weak: tuple[float, float] | None = None
        ud = g.d("u")
        # a_y against U·r and U̇ together: the longitudinal axis follows U̇ (braking into
        # a corner correlates the two in time; the partial slopes tell them apart)
        joint = _weak(ay, [ur, ud], moving, per)
        sx, cx, kx, _, wx = _weak_state(joint, 1, UDOT_SLOPE)
        follows_udot = (
            sx == "value"
            and UDOT_SLOPE[0] <= abs(cx) <= UDOT_SLOPE[1]
            and abs(kx) >= ACCEL_AXIS_CORR
            and wx is not None
            and abs(wx[0]) >= UDOT_T
        )
        if follows_udot and joint is not None and abs(float(joint.corr[0])) < UNCORRELATED:
            s1, c1, k1 = "uncorrelated", float(joint.coef[0]), float(joint.corr[0])
        elif s1 == "skip":  # little cornering: judged if it stands out of the noise
            s1, c1, k1, band, weak = _weak_state(_weak(ay, [ur], moving, per), 0, band)
        text = f"a_y ≈ {_times(c1, 'u·r')}"
        out.append(Fit("ay_ur", s1, c1, k1, {"ay": 1, **ur_powers}, band, text, "u·r", (), weak))
        if "v" in have:
            out.append(_v_fit(g, ay, ur, c1 if s1 == "value" else 1.0, moving, min_n))
        if follows_udot:
            text = f"a_y ≈ {_times(cx, 'u̇')} beside u·r (partial correlation {kx:.2f})"
            out.append(Fit("ay_udot", "value", cx, kx, {"ay": 1, "u": -1}, UDOT_SLOPE, text,
                           "u̇"))  # fmt: skip
        both = moving & np.isfinite(ay) & np.isfinite(ud)
        if int(both.sum()) > min_n:
            a0, b0 = ay[both] - ay[both].mean(), ud[both] - ud[both].mean()
            den = math.sqrt(float(a0 @ a0) * float(b0 @ b0))
            facts["ay_udot_corr"] = float(a0 @ b0) / den if den > 0 else 0.0
            if follows_udot:
                facts["ay_udot_corr"] = kx
    if "steer" in have:
        raw = np.abs(g.raw["steer"])
        raw = raw[np.isfinite(raw)]
        if raw.size:
            facts["steer_p99"] = float(np.percentile(raw, 99))
        out.append(_steer_fit(g, ur, moving, min_n, vehicle))
    if "yaw_acc" in have:
        ((s1, c1, k1),) = _fit(g.ch["yaw_acc"], [g.d("yaw_rate")], moving, [(0.05, 0.2)], min_n)
        text = f"yaw_acc ≈ {_times(c1, 'ṙ')}"
        out.append(Fit("yaw_acc_rdot", s1, c1, k1, {"yaw_acc": 1, "yaw_rate": -1}, (0.6, 1.6),
                       text, "ṙ"))  # fmt: skip
    if "ay" in have:
        ref, ref_powers, ref_text = g.ch["ay"], {"ay": -1}, "a_y"
    else:
        ref, ref_powers, ref_text = ur, ur_powers, "u·r"
    for axle, arm in (("fy_front", "b"), ("fy_rear", "a")):
        if axle not in have:
            continue
        ((s1, c1, k1),) = _fit(g.ch[axle], [ref], moving, [(0.3, 1.0)], min_n)
        band = (1e-12, math.inf)  # without a vehicle: the sign only
        text = f"{axle} ≈ {c1:.3g}·{ref_text}"
        if vehicle is not None:
            expect = vehicle.mass * (vehicle.b if arm == "b" else vehicle.a) / vehicle.wheelbase
            c1, band = c1 / expect, (0.3, 3.0)
            text = f"{axle} ≈ {_times(c1, f'm·{arm}/l·{ref_text}')}"
        out.append(Fit(f"{axle}_ay", s1, c1, k1, {axle: 1, **ref_powers}, band, text, ref_text))
    return out, facts


# ---------------------------------------------------------------------------
# which single mistake explains the fits


def _scaled(band: tuple[float, float], lo: float, hi: float, power: int) -> tuple[float, float]:
    """The slopes a correct ``band`` becomes when a channel reads lo..hi times true."""
    if power == 0:
        return band
    if lo < 0:  # a flip: -1 to an odd power
        return (-band[1], -band[0]) if power % 2 else band
    if power > 0:
        return (band[0] * lo, band[1] * hi)
    return (band[0] / hi, band[1] / lo)


def _consistent(fit: Fit, m: Mistake | None) -> bool:
    if fit.state == "skip" or (m is not None and set(m.channels) & set(fit.blind)):
        return True
    if fit.key == "ay_udot":  # a_y follows U̇: only the longitudinal axis taken for it
        return m is not None and m.channel == "ay" and m.kind == "axis"
    p = 0 if m is None else m.power(fit)
    if m is not None and m.kind == "axis" and p:
        return fit.state == "uncorrelated"  # a channel of the wrong axis fits nothing
    if fit.state == "uncorrelated":
        return False
    if m is not None and m.kind == "ratio" and p:
        lo, hi = m.lo, m.hi  # a factor, whatever the correct slope
    else:
        lo, hi = fit.band if m is None else _scaled(fit.band, m.lo, m.hi, p)
    return lo <= fit.value <= hi


def _steer_big(facts: dict[str, float], fitted: list[Fit]) -> bool:
    """|δ| beyond any road-wheel angle, when no Ackermann fit says otherwise."""
    ack = [f for f in fitted if f.key == "steer_r" and f.state != "skip"]
    return not ack and facts.get("steer_p99", 0.0) > MAX_ROAD_WHEEL


def explain(fitted: list[Fit], facts: dict[str, float], have: set[str]) -> list[Mistake] | None:
    """The single mistakes that explain every fit: [] if the map is consistent,
    None if no single mistake does (then there are several)."""
    big = _steer_big(facts, fitted)
    if not big and all(_consistent(f, None) for f in fitted):
        return []
    found = []
    for m in MISTAKES:
        if not set(m.channels) <= have or (
            big and not (m.channel == "steer" and m.kind == "ratio")
        ):
            continue
        if not all(_consistent(f, m) for f in fitted):
            continue
        if m.kind == "axis" and not any(
            (f.state == "uncorrelated" or f.key == "ay_udot") and f.powers.get(m.channel)
            for f in fitted
        ):
            continue
        found.append(m)
    if any(not m.also for m in found):  # one channel wrong is likelier than several,
        # unless only the channels flipped together keep a_y ≈ u·r (a steer flipped or an
        # IMU upside down: without v nothing tells them apart, and both are named)
        found = [m for m in found if not m.also or m.channel == "ay"]
    imu = [m for m in found if m.also and m.channel == "ay"]
    if len(imu) > 1:  # an IMU upside down flips every channel of it that is logged
        found = [m for m in found if m not in imu or len(m.also) == max(len(x.also) for x in imu)]
    if any(m.kind != "axis" for m in found):  # a wrong axis is the explanation of last resort
        found = [m for m in found if m.kind != "axis"]
    return found or None


# ---------------------------------------------------------------------------
# warnings


def _label(sig: Signals, channel: str) -> tuple[str, str]:
    """How a channel is named in a warning, and the map section(s) to fix."""
    notes = sig.provenance.get("derive", {})
    how = str(notes.get(channel, "")) if isinstance(notes, dict) else ""
    if channel == "steer" and "steering-wheel" in how:
        return f"steer ({how})", "[channels.steering_wheel]"
    if channel == "steer" and "steer_fl" in how:
        return f"steer ({how})", "[channels.steer_fl] and [channels.steer_fr]"
    if channel == "v" and how:
        return f"v ({how})", "[channels.beta]"
    return channel, f"[channels.{channel}]"


def _evidence(fitted: list[Fit], channels: tuple[str, ...] | None = None) -> str:
    """The fits (of ``channels``; all failing ones without) as the warning quotes them."""
    texts: list[str] = []
    for f in fitted:
        if f.state == "skip" or (channels is None and _consistent(f, None)):
            continue
        if channels is not None and not any(f.powers.get(c) for c in channels):
            continue
        t = f.text
        if f.state == "uncorrelated":
            t = f"{f.text.split(' ≈')[0]} does not follow {f.regressor} (partial correlation {f.corr:.2f})"
        if t not in texts:
            texts.append(t)
    return "; ".join(texts)


def _spec(sig: Signals, channel: str) -> ChannelSpec | None:
    return spec_in_force(sig.provenance, channel)


def _steer_message(
    sig: Signals, fitted: list[Fit], facts: dict[str, float], vehicle: Vehicle | None = None
) -> str:
    """The steer is k× the Ackermann angle: what that says, with a fix that fits the
    map in force (a unit already set is not suggested again)."""
    head, diag = _steer_parts(sig, fitted, facts, vehicle)
    return f"{head}: {diag}"


def _steer_parts(
    sig: Signals, fitted: list[Fit], facts: dict[str, float], vehicle: Vehicle | None
) -> tuple[str, str]:
    """The steer warning's finding and its diagnosis with the fix."""
    label, where = _label(sig, "steer")
    fit = next((f for f in fitted if f.key == "steer_r" and f.state == "value"), None)
    p99 = facts.get("steer_p99", math.nan)
    wheel = "steering_wheel" in where
    spec = _spec(sig, "steering_wheel" if wheel else "steer")
    unit = spec.unit if spec is not None else None
    ratio = vehicle.steering_ratio if vehicle is not None else None
    if fit is None:  # the magnitude alone
        if unit == "deg" or wheel:
            diag = (
                "a steering-wheel angle? (map it as steering_wheel with steering_ratio in "
                "[vehicle])"
                if not wheel
                else f"a wrong steering ratio? (check steering_ratio in [vehicle], now {ratio})"
            )
        else:
            diag = (
                "degrees read as radians, or a steering-wheel angle? "
                f'(set unit = "deg", or scale = 1/steering ratio, in {where})'
            )
        return (
            f"plausibility: {label} reaches {p99:.2f} rad (99th percentile), beyond any "
            "road-wheel angle",
            diag,
        )
    k = fit.value
    ev = f"{fit.text}, expected ≈ 1-2; 99th percentile {p99:.2f} rad"
    if abs(k) < 1:
        return _small_steer(label, where, k, ev, wheel, unit, ratio)
    as_wheel = (
        f"map it as steering_wheel in [channels] (the field as it is; steering_ratio = "
        f"{ratio:g} in [vehicle] then applies)"
        if ratio
        else f"map it as steering_wheel with steering_ratio = {k:.0f} in [vehicle]"
    )
    deg_set = unit == "deg"
    if wheel:  # the road-wheel angle came through the ratio
        if 24 <= k <= 300 and not deg_set:
            now = f', now "{unit}"' if unit else ""
            diag = (
                f'the steering-wheel angle is in degrees but read as radians? (set unit = "deg" '
                f"in {where}{now})"
            )
        else:
            diag = (
                f"the steering ratio is ≈ {k * (ratio or 1):.3g}, not {ratio:g}? (set "
                f"steering_ratio = {k * (ratio or 1):.3g} in [vehicle], or check the unit in "
                f"{where})"
                if ratio
                else f"the steering ratio or the unit in {where} is wrong?"
            )
    elif k < 24 or deg_set:
        scale = "" if ratio else f", or set scale = {1 / k:.3g} in {where}"
        diag = (
            f"a steering-wheel angle, not the road-wheel angle? (steering ratio ≈ {k:.0f}: "
            f"{as_wheel}{scale})"
        )
    elif k <= 40:
        diag = (
            f'degrees read as radians (set unit = "deg" in {where}) or a steering-wheel angle '
            f"(steering ratio ≈ {k:.0f}: {as_wheel})?"
        )
    elif k <= 300:
        diag = f'degrees read as radians? (set unit = "deg" in {where})'
    else:
        diag = (
            "a steering-wheel angle in degrees read as radians? (steering ratio ≈ "
            f'{k / 57.3:.0f}: map it as steering_wheel with unit = "deg" and steering_ratio = '
            f"{k / 57.3:.0f} in [vehicle])"
        )
    return f"plausibility: {label} is {k:.0f}× the Ackermann angle ({ev})", diag


def _small_steer(
    label: str, where: str, k: float, ev: str, wheel: bool, unit: str | None, ratio: float | None
) -> tuple[str, str]:
    """The steer is 1/n of the Ackermann angle: a road-wheel angle divided by a steering
    ratio (mapped as steering_wheel), radians read as degrees, or a wrong scale."""
    head = f"plausibility: {label} is 1/{1 / k:.0f} of the Ackermann angle ({ev})"
    if wheel and ratio and 0.5 <= k * ratio <= 2.0:
        return head, (
            f"a road-wheel angle mapped as steering_wheel? (without the ratio {ratio:g} it is "
            f"≈ {k * ratio:.2g}× the Ackermann angle: map it as steer in [channels], not "
            "steering_wheel)"
        )
    if unit == "deg" and 30.0 <= 1 / k <= 100.0:
        return head, f'radians read as degrees? (remove unit = "deg" from {where})'
    return head, f"check the unit, scale and steering ratio of {where}"


def _what(sig: Signals, m: Mistake, facts: dict[str, float]) -> str:
    """The mistake as the warning names it: ``yaw_rate flipped``."""
    label = " and ".join(_label(sig, c)[0] for c in m.channels)
    if m.channel == "steer" and m.kind == "ratio":
        return f"{label} not the road-wheel angle in radians"
    if m.channel == "ay" and m.kind == "axis":
        corr = facts.get("ay_udot_corr", 0.0)
        return (
            f"{label} is the longitudinal acceleration, not the lateral one (it follows u̇, "
            f"correlation {corr:.2f})"
            if abs(corr) >= ACCEL_AXIS_CORR
            else f"{label} is not the lateral acceleration (the wrong axis or channel)"
        )
    return f"{label} {m.what}"


def _fix(
    sig: Signals, m: Mistake, fitted: list[Fit], facts: dict[str, float], vehicle: Vehicle | None
) -> str:
    """The fix of a mistake, for the sections of the map in force."""
    where = " and ".join(_label(sig, c)[1] for c in m.channels)
    if m.channel == "steer" and m.kind == "ratio":
        return _steer_parts(sig, fitted, facts, vehicle)[1]
    if m.channel == "ay" and m.kind == "axis":
        return _axis_fix(sig, fitted, where)
    return m.fix.format(where=where)


def _axis_fix(sig: Signals, fitted: list[Fit], where: str) -> str:
    """The fix of a longitudinal axis mapped as a_y. When the field mapped is named for
    the y axis (an IMU mounted turned by 90°, as the F1/10 corpus car's VESC is), the other
    horizontal axis is named, with unit = "g" when a_y ≈ U̇/g says the axis reads in g."""
    spec = _spec(sig, "ay")
    hit = None if spec is None or not spec.field else _Y_AXIS.match(spec.field)
    if spec is None or hit is None:
        return f"map the accelerometer's lateral (y) axis as ay in {where}"
    other = hit.group(1) + ("x" if hit.group(2) == "y" else "X")
    udot = next((f for f in fitted if f.key == "ay_udot"), None)
    in_g = (
        udot is not None
        and spec.unit in (None, "m/s^2")
        and udot.value != 0
        and G_READ[0] <= 1.0 / abs(udot.value) <= G_READ[1]
    )
    unit = ' with unit = "g" (it reads in g: a_y ≈ u̇/g)' if in_g else ""
    return (
        f"'{spec.field}' is the IMU's longitudinal axis here: map its other horizontal axis "
        f"'{other}' as ay in {where}{unit}, and check its sign"
    )


def _message(
    sig: Signals, m: Mistake, fitted: list[Fit], facts: dict[str, float],
    vehicle: Vehicle | None = None,
) -> str:  # fmt: skip
    if m.channel == "steer" and m.kind == "ratio":
        return _steer_message(sig, fitted, facts, vehicle)
    what = _what(sig, m, facts)
    fix = _fix(sig, m, fitted, facts, vehicle)
    return f"plausibility: {what}? ({_evidence(fitted, m.channels)}): {fix}"


def check(sig: Signals, vehicle: Vehicle | None = None, calibrate: bool = True) -> list[str]:
    """Warnings about suspected sign flips, unit and axis mistakes, dead or set-point
    channels (empty if none); on a consistent map (and ``calibrate``), about a steer
    scale or offset, a yaw-rate bias or a lag between steer and yaw rate
    (:func:`calibration`). The warnings of :func:`review`, without its notes.

    ``vehicle`` gives the wheelbase and the expected axle-force scale (without
    it: 2.7 m, and only the signs of the forces are checked).
    """
    return review(sig, vehicle, calibrate).warnings


def review(sig: Signals, vehicle: Vehicle | None = None, calibrate: bool = True) -> Review:
    """:func:`check`'s warnings, and a note for each check that could not run (too
    little cornering, too short a log, a channel not logged) saying which and why."""
    out = Review()
    with np.errstate(all="ignore"):
        faults = channel_faults(sig)
        out.warnings += [w for _, w in faults]
        dead = {c for c, _ in faults if c != "u"}  # a set-point u still tells the signs
        if dead:  # a dead channel is checked no further
            sig = replace(sig, channels={k: x for k, x in sig.channels.items() if k not in dead})
        fitted, facts = fits(sig, vehicle)
        out.notes += _skip_notes(sig, fitted, facts)
        found = explain(fitted, facts, set(sig.channels))
        if found == []:
            if calibrate:
                notes: list[str] = []
                out.warnings += calibration(sig, vehicle, notes)
                if not any(n.startswith("plausibility: not checked") for n in out.notes):
                    out.notes += notes
            return out
        out.warnings += _mistake_messages(sig, vehicle, found, fitted, facts)
    return out


def _mistake_messages(
    sig: Signals, vehicle: Vehicle | None, found: list[Mistake] | None, fitted: list[Fit],
    facts: dict[str, float],
) -> list[str]:  # fmt: skip
    """The warnings of the mistakes that explain the fits (None: relation by relation)."""
    if found is not None:
        groups = list(dict.fromkeys(m.channels for m in found))
        if len(groups) == 1:
            return [_message(sig, found[0], fitted, facts, vehicle)]
        # several explain the fits alike: all of them, one channel wrong first (likelier
        # than several flipped together), each with its fix
        found = sorted(found, key=lambda m: len(m.also))
        alts = " or ".join(dict.fromkeys(_what(sig, m, facts) for m in found))
        fixes = "; or ".join(dict.fromkeys(_fix(sig, m, fitted, facts, vehicle) for m in found))
        steer_only = {"u", "yaw_rate", "ay"} >= set(sig.channels) - {"time"}
        why = (
            "nothing else logged tells which (a steer or a lateral velocity would)"
            if steer_only
            else "the channels logged fit either alike"
        )
        if {m.channel for m in found} == {"steer", "ay"}:  # mirror images of each other
            why += "; either fix gives the same verdict, the measures being symmetric"
        return [f"plausibility: {alts}? ({_evidence(fitted)}; {why}): {fixes}"]
    out = []  # no single mistake explains it: relation by relation
    if _steer_big(facts, fitted):
        out.append(_steer_message(sig, fitted, facts, vehicle))
    for f in fitted:
        if not _consistent(f, None):
            out.append(
                f"plausibility: {_evidence([f])} (expected {f.band[0]:.3g}-{f.band[1]:.3g}): "
                f"check the sign, unit and axis of {', '.join(f.powers)}"
            )
    return out


# ---------------------------------------------------------------------------
# notes: the checks that could not run


#: fit → what it checks, as a note names it
_CHECKS = {
    "steer_r": "the steer's sign and scale against the Ackermann angle l·r/u",
    "ay_ur": "the signs and units of ay, yaw_rate and u against a_y ≈ u·r",
    "ay_vdot": "v against a_y − u·r",
    "yaw_acc_rdot": "yaw_acc against ṙ",
    "fy_front_ay": "fy_front against a_y",
    "fy_rear_ay": "fy_rear against a_y",
}


def _skip_notes(sig: Signals, fitted: list[Fit], facts: dict[str, float]) -> list[str]:
    """One line per check that could not run, and why."""
    span = float(sig.time[-1] - sig.time[0]) if len(sig) > 1 else 0.0
    if not (sig.has("u") and sig.has("yaw_rate")):
        return ["plausibility: not checked: the checks need u and yaw_rate"]
    if "moving_s" not in facts:
        return [
            f"plausibility: not checked: the log is too short or its time stamps too irregular "
            f"({len(sig)} samples over {span:.3g} s)"
        ]
    moving = facts["moving_s"]
    if moving < MIN_SECONDS:
        return [
            f"plausibility: not checked: above {MIN_SPEED:g} m/s for {moving:.1f} s of "
            f"{span:.1f} s (the checks need {MIN_SECONDS:g} s)"
        ]
    corner = facts.get("cornering_s")
    how = (
        f"|a_y| > {CORNERING_AY:g} m/s² for {corner:.1f} s of {moving:.1f} s above "
        f"{MIN_SPEED:g} m/s"
        if corner is not None
        else f"{moving:.1f} s above {MIN_SPEED:g} m/s"
    )
    out = []
    for f in fitted:
        if f.state != "skip" or f.key not in _CHECKS:
            continue
        why = how if f.key in ("steer_r", "ay_ur") else f"{moving:.1f} s above {MIN_SPEED:g} m/s"
        if not math.isfinite(f.value):  # the regressor hardly varies
            little = {
                "ay_vdot": "V varies too little (beyond a slow drift)",
                "yaw_acc_rdot": "the yaw rate changes too little",
            }.get(f.key, "too little cornering")
            out.append(f"plausibility: {little} to check {_CHECKS[f.key]} ({why})")
            continue
        if f.weak is not None and math.isfinite(f.weak[0]):
            n_eff = f.weak[1]
            need = max(WEAK_T / math.sqrt(WEAK_T**2 + max(n_eff - 2.0, 1.0)), WEAK_MIN_CORR)
            loose = f"correlation {f.corr:+.2f} over about {n_eff:.0f} independent samples"
        else:
            need, loose = VALUE_CORR, f"partial correlation {f.corr:+.2f}"
        lhs = f.text.split(" ≈")[0]
        out.append(
            f"plausibility: could not check {_CHECKS[f.key]}: {lhs} follows {f.regressor} too "
            f"loosely to tell ({loose}; needs ±{need:.2f}; {why})"
        )
    return out


# ---------------------------------------------------------------------------
# dead and set-point channels
#
# A channel that never changes (all zero: a filter's state that is never set, an
# unplugged sensor) or that holds its value in steps (a commanded speed) passes the
# fits above or makes them skip; it is told by what it looks like, against what the
# other channels say the car does.

HOLD_SHARE = 0.1  # share of samples equal to the one before from which u holds in steps
STILL_V = 0.1  # a v whose variation is below this share of what a_y − u·r says is still
STILL_V_MIN = 0.05  # m/s rms of ∫(a_y − u·r), high-passed, from which V must vary
STILL_V_ABS = 0.02  # m/s rms (high-passed): a v that varies less is "near zero",
STILL_V_P99 = 0.05  # m/s, ... and whose 99th percentile of |v| is within this
MODE_SHARE = 0.05  # share of the samples on one exact value from which u sits on a set point
HARD_AY = 2.0  # m/s², "cornering hard"
HARD_S = 3.0  # s of |a_y| beyond HARD_AY (above walking pace) from which a still v is warned


def channel_faults(sig: Signals) -> list[tuple[str, str]]:
    """(channel, warning) per channel that is constant or all zero while the others say
    the car moves, per lateral velocity that stays (near) zero while the car corners
    hard, and per forward speed that holds its value in steps as a set point does."""
    if not (sig.has("u") and len(sig) >= 8):
        return []
    u = sig.get("u")
    moving = np.isfinite(u) & (u > MIN_SPEED)
    span = float(sig.time[-1] - sig.time[0])
    dt = span / max(len(sig) - 1, 1)
    if not (span > 0 and float(moving.sum()) * dt >= MIN_SECONDS):
        return []
    r = sig.get("yaw_rate") if sig.has("yaw_rate") else None
    ay = sig.get("ay") if sig.has("ay") else None
    hard = 0.0 if ay is None else float((moving & (np.abs(ay) > HARD_AY)).sum()) * dt
    turning = r is not None and bool(
        np.any(r[moving] > 0.05) and np.any(r[moving] < -0.05)  # both ways: not a step
    )
    out: list[tuple[str, str]] = []
    for name in ("steer", "v", "yaw_rate", "ay", "yaw_acc", "fy_front", "fy_rear"):
        if not sig.has(name) or name in _derived_from(sig):
            continue
        whole = sig.get(name)
        if float(np.fmin.reduce(whole)) != float(np.fmax.reduce(whole)):  # varies, or NaN
            continue
        x = whole[moving]
        x = x[np.isfinite(x)]
        if x.size < 8:
            continue
        if name == "steer" and not turning:
            continue  # a step steer holds it
        if name == "v" and hard < HARD_S:
            continue  # a steady turn holds it
        if name in ("yaw_rate", "ay", "yaw_acc", "fy_front", "fy_rear") and not (
            (ay is not None and name != "ay" and float(np.nanstd(ay[moving])) > 0.5)
            or (name == "ay" and turning)
        ):
            continue
        label, where = _label(sig, name)
        value = "0" if x[0] == 0 else f"{x[0]:.4g}"
        evidence = (
            f"|a_y| > {HARD_AY:g} m/s² for {hard:.1f} s" if name == "v" or hard >= HARD_S
            else "the yaw rate turns both ways" if turning else "a_y varies"
        )  # fmt: skip
        fix = (
            "remove v from [channels] (yawq then estimates it from a_y, u and r), or map the "
            "measured lateral velocity"
            if name == "v"
            else f"map the field that holds the measured {name} in {where}"
        )
        out.append((
            name,
            f"plausibility: {label} is {value} throughout ({x.size} samples above "
            f"{MIN_SPEED:g} m/s) while {evidence}: a dead or unused channel (a sensor not "
            f"connected, a filter state never set), not a measurement: {fix}",
        ))  # fmt: skip
    if sig.has("v") and "v" not in {c for c, _ in out} and hard >= HARD_S:
        still = _still_v(sig, moving, hard)
        if still:
            out.append(("v", still))
    step = _set_point(sig, u, moving, dt)
    if step:
        out.append(("u", step))
    return out


def _derived_from(sig: Signals) -> set[str]:
    notes = sig.provenance.get("derive", {})
    return {k for k in ("steer", "v") if isinstance(notes, dict) and k in notes}


def _still_v(sig: Signals, moving: Mask, hard: float) -> str | None:
    """A warning when v stays (near) zero while a_y − u·r says V varies."""
    if sig.provenance.get("v_source") == "estimated" or not (sig.has("ay") and sig.has("yaw_rate")):
        return None
    g = _grid(sig, ["u", "v", "yaw_rate", "ay"])
    if g is None:
        return None
    u, r, ay, v = (g.ch[c] for c in ("u", "yaw_rate", "ay", "v"))
    kin = np.where(np.isfinite(ay) & np.isfinite(u * r), ay - u * r, 0.0)
    integral: F64 = np.cumsum(kin) * g.dt
    vv: F64 = np.where(np.isfinite(v), v, 0.0)
    hp = max(HIGHPASS_HZ, 2.0 / max(v.size * g.dt, g.dt))
    low_i, low_v = smooth(integral, g.dt, hp), smooth(vv, g.dt, hp)
    if low_i is None or low_v is None:
        return None
    sel = np.isfinite(g.ch["u"]) & (g.ch["u"] > MIN_SPEED) & np.isfinite(v)
    edge = int(0.16 / (hp * g.dt))
    sel[:edge] = False
    sel[v.size - edge :] = False
    if int(sel.sum()) < int(MIN_SECONDS / g.dt):
        return None
    rms_kin = math.sqrt(float(np.mean((integral - low_i)[sel] ** 2)))
    rms_v = math.sqrt(float(np.mean((vv - low_v)[sel] ** 2)))
    if not (rms_kin >= STILL_V_MIN and rms_v < min(STILL_V * rms_kin, STILL_V_ABS)):
        return None
    p99 = float(np.percentile(np.abs(g.raw["v"][np.isfinite(g.raw["v"])]), 99))
    if p99 > STILL_V_P99:  # a V that changes slowly (a ramp steer): not still
        return None
    label, _ = _label(sig, "v")
    return (
        f"plausibility: {label} stays within ±{p99:.2g} m/s (99th percentile) while the car "
        f"corners hard (|a_y| > {HARD_AY:g} m/s² for {hard:.1f} s) and a_y − u·r says V varies "
        f"by {rms_kin:.2f} m/s rms (v: {rms_v:.3f}): not a measured lateral velocity (a "
        "filter that assumes none?): remove v from [channels] (yawq then estimates it from "
        "a_y, u and r), or map the measured lateral velocity"
    )


def _set_point(sig: Signals, u: F64, moving: Mask, dt: float) -> str | None:
    """A warning when u holds its value in steps, also while it changes fast: a
    commanded speed, not a measured one (a quantised sensor holds only while the speed
    changes by less than a step in a sample)."""
    from .noise import hold_knots

    x = u[moving]
    x = x[np.isfinite(x)]
    if x.size < 16:
        return None
    dx = np.diff(x)
    held = dx == 0
    share = float(held.mean())
    if share < HOLD_SHARE or held.all() or hold_knots(u) is not None:
        return None  # a measured speed, or a slower sensor held regularly
    step = float(np.percentile(np.abs(dx[~held]), 5))  # the smallest step it makes
    lp = smooth(x, dt, min(LOWPASS_HZ, 0.25 / dt)) if dt > 0 else None
    if lp is None:
        return None
    rate = np.abs(np.gradient(lp, dt))[:-1]
    fast = rate * dt > 2.0 * step  # changing by two steps a sample: a sensor would not hold
    held_fast = float(held[fast].mean()) if float(fast.sum()) * dt >= MIN_SECONDS else 0.0
    values, counts = np.unique(x, return_counts=True)
    mode = float(counts.max()) / x.size  # a measured speed does not sit on one exact value
    if held_fast < HOLD_SHARE and mode < MODE_SHARE:
        return None
    how = (
        f"{100 * held_fast:.0f} % even while it changes by {np.percentile(rate[fast], 50):.2g} m/s²"
        if held_fast >= HOLD_SHARE
        else f"{100 * mode:.0f} % of them exactly {values[np.argmax(counts)]:.4g} m/s"
    )
    label, where = _label(sig, "u")
    return (
        f"plausibility: {label} holds its value in steps ({100 * share:.0f} % of its samples "
        f"above {MIN_SPEED:g} m/s repeat the one before, {how}; {values.size} distinct values "
        f"in {x.size}), without a measurement's noise: a commanded or set-point speed, not the "
        f"measured one? map the measured speed (wheel speeds, GNSS, odometry) in {where}"
    )


# ---------------------------------------------------------------------------
# calibration of a map that is consistent: steer scale and offset, yaw-rate bias, lag
#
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
    from .sim import state_matrices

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


def calibration(
    sig: Signals, vehicle: Vehicle | None = None, notes: list[str] | None = None
) -> list[str]:
    """Warnings about a yaw-rate bias, a steer scale or offset and a time lag
    between the steer and the yaw rate on a map whose signs and units are
    consistent (see the section comment above); empty if none. ``notes`` gets a line
    per calibration check that could not run."""
    notes = [] if notes is None else notes
    have = [c for c in ("steer", "u", "v", "yaw_rate", "ay") if sig.has(c)]
    if sig.provenance.get("v_source") == "estimated" and "v" in have:
        have.remove("v")
    if not {"u", "yaw_rate"} <= set(have) or not ({"steer", "ay"} & set(have)):
        return []
    with np.errstate(all="ignore"):
        g = _grid(sig, have)
        if g is None:
            return []
        return _calibration(sig, g, vehicle, set(have), notes)


def _calibration(
    sig: Signals, g: _Grid, vehicle: Vehicle | None, have: set[str], notes: list[str]
) -> list[str]:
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
                return []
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
    if "steer" in have:
        steer = _steer_calibration(sig, g, vehicle, moving, bias, min_n, notes)
    out: list[str] = []
    if (
        bias is not None
        and abs(bias[0]) > YAW_BIAS_MAX
        and abs(bias[0]) > CAL_SIGNIFICANT * bias[1]
    ):
        b, se_b, text = bias
        label, where = _label(sig, "yaw_rate")
        out.append(
            f"plausibility: {label}: bias ≈ {b:+.4f} rad/s ({b / DEG:+.2f} °/s) ({text}; at "
            f"|a_y| ≤ {CAL_AY:g} m/s², ± {se_b:.4f}; more than {YAW_BIAS_MAX:g} rad/s moves "
            f"the verdict): calibrate the gyro's zero, or set offset = {-b:.4g} in {where}"
        )
    return out + steer


def _steer_calibration(
    sig: Signals, g: _Grid, vehicle: Vehicle | None, moving: Mask,
    bias: tuple[float, float, str] | None, min_n: int, notes: list[str],
) -> list[str]:  # fmt: skip
    """The steer's scale, offset and lag (warnings): δ = s·(l·r/u + K·u·r) + δ₀ with
    r corrected by the yaw-rate bias the accelerometer tells."""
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
        return []
    one = np.ones(n)
    if k_us is not None:
        pred = ack + (k_us / G) * ur
        what = "l·r/u + K·u·r"
        fit = _lsq(steer[sel], [pred[sel], one], n * per)
    else:
        fit = _lsq(steer[sel], [ack[sel], ur[sel], one], n * per)
        if fit is None:
            fit = _lsq(steer[sel], [ack[sel], one], n * per)
        pred = ack if fit is None or fit[0].size == 2 else ack + float(fit[0][1]) * ur
        what = "l·r/u + K·u·r (K fitted)" if fit is not None and fit[0].size == 3 else "l·r/u"
    if fit is None:
        return []
    coef, se = fit
    scale, offset = float(coef[0]), float(coef[-1])
    col = abs(float(np.corrcoef(ack[sel], ur[sel])[0, 1])) if k_us is None else 0.0
    if col > STEER_SEPARABLE:
        scale = 1.0  # the speed hardly varies: s trades off against the fitted K
        notes.append(
            f"plausibility: the steer's scale is not calibrated: the speed varies too little "
            f"to tell l·r/u from the under-steer term K·u·r (correlation {col:.2f}, above "
            f"{STEER_SEPARABLE:g}); give cf and cr in [vehicle] to check it"
        )
    label, where = _label(sig, "steer")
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
    if abs(offset) > STEER_OFFSET_MAX and abs(offset) > CAL_SIGNIFICANT * float(se[-1]):
        sw_ratio = vehicle.steering_ratio if vehicle is not None else None
        zero = -offset * (sw_ratio if "steering-wheel" in label and sw_ratio else 1.0)
        out.append(
            f"plausibility: {label}: offset ≈ {_deg(offset)} ({offset:+.4f} rad) against the "
            f"Ackermann angle {what} at |a_y| ≤ {CAL_AY:g} m/s², ± {float(se[-1]) / DEG:.2f}° "
            f"(more than {STEER_OFFSET_MAX / DEG:g}° moves the verdict): calibrate the steer's "
            f"zero, or set offset = {zero:.4g} in {where}"
        )
    lag = _lag(steer, pred, g.dt)
    if lag is None:
        return out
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
    if abs(late) > limit:
        model = (
            f"the bicycle model at {speed:.0f} m/s: {expect:+.2f} s" if expect is not None
            else "it cannot lead the steer"
        )  # fmt: skip
        who = "steer" if late < 0 else "yaw_rate"
        out.append(
            f"plausibility: the yaw rate follows the steer by {lag:+.2f} s ({model}): the "
            f"{who} stamps are ≈ {abs(late):.2f} s late against the other's (sensors on "
            f"different clocks or files?): set time_offset = {-abs(late):.2f} in "
            f"[channels.{who}] and in every channel of the same file or topic"
        )
    return out
