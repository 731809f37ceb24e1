"""The kinematic relations fitted over the whole log (a_y ≈ u·r and V̇, the Ackermann
steer δ ≈ l·r/u + K·u·r, yaw_acc ≈ ṙ, the axle forces against a_y), each a :class:`Fit`:
least squares with an excitation floor and a partial correlation, and at low
excitation the fit judged by its t-value over the independent samples."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..arrays import F64, Mask
from ..filters import smooth
from ..signals import Signals
from ..vehicle import Vehicle
from .grid import Grid, on_grid
from .limits import (
    ACCEL_AXIS_CORR,
    COLLINEAR,
    CORNERING_AY,
    DEFAULT_WHEELBASE,
    HIGHPASS_HZ,
    MIN_SECONDS,
    MIN_SPEED,
    MODERATE_AY,
    UDOT_SLOPE,
    UDOT_T,
    UNCORRELATED,
    VALUE_CORR,
    WEAK_MIN_CORR,
    WEAK_MIN_N,
    WEAK_T,
    WEAK_WIDEN,
    G,
)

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


def _v_fit(g: Grid, ay: F64, ur: F64, c1: float, moving: Mask, min_n: int) -> Fit:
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


def _steer_fit(g: Grid, ur: F64, moving: Mask, min_n: int, vehicle: Vehicle | None) -> Fit:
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
    g = on_grid(sig, have) if "u" in have and "yaw_rate" in have else None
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
