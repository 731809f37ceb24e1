"""Lateral velocity V when the log has none (``docs/method.md`` § 15).

Most test cars log U, r, a_y and δ but not V. The measures need V only
through the rear slip angle α_r = δ_r − (V − b·r)/U: ε_n's numerator
α_f − α_r = δ − l·r/U holds no V. Two estimates of V are at hand, good in
complementary frequency bands:

- **kinematic**, V̇ = a_y − U·r, integrated: exact rigid-body kinematics,
  but a_y carries bias, road bank and body roll (gravity), so the integral
  drifts: trustworthy above ~0.1 Hz, useless below;
- **rear-axle tyre model**, V = b·r + U·(δ_r − α_r(F_yr)), with the rear
  axle force F_yr = (a·m·a_y − I_zz·ṙ)/l (or logged) and the tyre curve
  α_r = (F_yr/C_r)·(1 + k·(F_yr/F_zr)²), F_zr = m·g·a/l the static rear
  axle load: no drift, but only as good as the tyre curve, and right only
  at low frequency, where the tyre is in its quasi-steady state.

They are blended by the fixed-gain (steady-state) Rauch–Tung–Striebel
smoother of the model "V = V_kin + d, d a random walk (the drift); the
tyre model measures V with white error": V = V_kin + S(V_model − V_kin),
where S is the zero-phase smoother whose impulse response is α^|k| (a
first-order filter run forward and backward; :func:`~yawq.filters.rts_smooth`). Its gain is
1/2 at the crossover :data:`CROSSOVER_HZ`: below it V follows the tyre
model, above it the kinematics. S is a normalised convolution, so
missing samples (weight 0) and the log's ends need no special case, and
each first-order pass is a closed form with cumulative sums in blocks
(:func:`~yawq.filters.first_order`), no per-sample loop. S, and the identification
below, run on block means at about :data:`WORK_RATE_HZ` (everything they
pass is below 2 Hz); the kinematic integral is kept at the log's rate.

C_r and k come from the vehicle file (``cr``; k from the log) or, when it
has none, from the log itself (:func:`identify_tyre`): in the band
:data:`ID_BAND_HZ`, where the kinematics hold, the two estimates of V must
agree, which is linear in 1/C_r and k/C_r. A fitted C_r is used only when
the fit is good (R² ≥ :data:`MIN_FIT_R2`) and the value is a tyre's
(:data:`CR_PER_LOAD` per static rear axle load); otherwise the log is
refused, saying why and to give ``cr``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .arrays import F64, Mask
from .channels import G
from .errors import InputError
from .filters import alpha_for, rts_smooth, two_sided, uniform_step
from .forces import AxleForces, axle_forces
from .signals import Provenance, Signals
from .vehicle import Vehicle

#: Hz, the crossover of the blend: the tyre model below it, the kinematics above
CROSSOVER_HZ = 0.3
#: Hz, the band in which C_r and k are identified (the kinematics hold there)
ID_BAND_HZ = (0.1, 2.0)
#: m/s, only samples at least this fast identify the tyre curve, for a car of
#: :data:`REFERENCE_WHEELBASE`; other sizes scale it by √(l / l_ref) (equal Froude
#: number U²/(g·l): a 1:10 car with l = 0.33 m from 1.8 m/s)
ID_MIN_SPEED = 5.0
REFERENCE_WHEELBASE = 2.6  # m


def id_min_speed(wheelbase: float) -> float:
    """:data:`ID_MIN_SPEED` scaled to a car of ``wheelbase`` [m]."""
    return ID_MIN_SPEED * math.sqrt(max(wheelbase, 0.0) / REFERENCE_WHEELBASE)


#: the non-linear term is kept only when its coefficient is this many standard errors from 0
K_MIN_T = 3.0
#: -, the largest k accepted (k = 5: six times the linear slip at F_yr = F_zr, a tyre
#: far past its peak; beyond it the fit is explaining something else)
K_MAX = 5.0
#: Hz, the smoother and the identification run on block means at about this rate
WORK_RATE_HZ = 25.0
#: a vehicle-file C_r further than this (relative) from the log's is worth a warning
CR_MISMATCH = 0.3
#: -, an identified C_r is used only when its fit explains at least this share of the
#: band-passed signal: correct simulated drives (10-18 m/s, the test car's noise) give
#: 0.90-0.99 and the real track log 0.90; at 4-6 m/s with little cornering the fit
#: falls to 0.08-0.65 and its C_r is off by 7-86 %
MIN_FIT_R2 = 0.7
#: 1/rad, the range of C_r per static rear axle load m·g·a/l (the axle's cornering
#: coefficient, scale-free) an identified C_r must lie in: tyres give about 10-30
#: (passenger to race), axle compliance lowers it; Table 1's over-steering car has 5.1
CR_PER_LOAD = (3.0, 50.0)
#: where V comes from (``provenance.v_source``)
V_SOURCES = ("logged", "beta", "estimated")


@dataclass(frozen=True)
class TyreCurve:
    """The rear axle's slip angle as a function of its lateral force."""

    c_r: float  # N/rad, cornering stiffness (the linear slope)
    k: float  # -, α_r = (F/C_r)·(1 + k·(F/F_zr)²)
    f_zr: float  # N, static rear axle load m·g·a/l
    source: str  # "from the vehicle file" | "identified from the log"

    def slip(self, f_yr: F64) -> F64:
        """α_r [rad] for the rear axle force ``f_yr`` [N]."""
        if not self.k:
            linear: F64 = f_yr / self.c_r
            return linear
        x = f_yr / self.f_zr
        out: F64 = f_yr / self.c_r * (1.0 + self.k * x * x)
        return out


@dataclass(frozen=True)
class Identification:
    """The tyre curve fitted from the log (:func:`identify_tyre`)."""

    c_r: float  # N/rad (the given one when C_r was fixed)
    k: float  # -, 0 when the non-linear term was not significant
    r2: float  # -, share of the band-passed signal the fit explains
    samples: int  # samples used (U >= id_min_speed(l), finite), at the work rate
    band_hz: tuple[float, float]
    c_r_free: float | None = None  # N/rad, the log's own C_r when C_r was fixed
    r2_free: float | None = None  # -, the R² of that free fit

    def problem(self, f_zr: float) -> str | None:
        """Why the log's own C_r (free fit) is not to be trusted, or None: a fit
        below :data:`MIN_FIT_R2` or a C_r outside :data:`CR_PER_LOAD` × ``f_zr``."""
        c_r = self.c_r if self.c_r_free is None else self.c_r_free
        r2 = self.r2 if self.r2_free is None else self.r2_free
        lo, hi = CR_PER_LOAD
        if not r2 >= MIN_FIT_R2:
            return (
                f"the fit explains R² = {r2:.3f} of the rear-axle response, below {MIN_FIT_R2:g} "
                f"(C_r = {c_r:.0f} N/rad would be a guess)"
            )
        if not lo <= c_r / f_zr <= hi:
            return (
                f"C_r = {c_r:.0f} N/rad is {c_r / f_zr:.3g} per rad of the rear axle load "
                f"m·g·a/l = {f_zr:.0f} N, outside the {lo:g}-{hi:g} of tyres"
            )
        return None

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        out: dict[str, Any] = {
            "c_r_n_per_rad": round(self.c_r, 1),
            "k": round(self.k, 4),
            "r2": round(self.r2, 4),
            "samples": self.samples,
            "band_hz": [round(f, 4) for f in self.band_hz],
        }
        if self.c_r_free is not None:
            out["c_r_of_the_log_n_per_rad"] = round(self.c_r_free, 1)
        if self.r2_free is not None:
            out["r2_of_the_log"] = round(self.r2_free, 4)
        return out


@dataclass
class LateralEstimate:
    """V estimated from the log, and how."""

    v: F64  # m/s, NaN where an input is missing
    tyre: TyreCurve
    details: dict[str, Any]  # JSON: recorded under provenance.lateral
    identified: Identification | None = None
    warnings: list[str] = field(default_factory=list)


class _Band:
    """A band-pass on one set of weights: smooth at the upper edge minus smooth at
    the lower edge (gain 0 at DC and on ramps, about 1 inside the band), applied
    twice, so that it falls as f⁴ below the band and the drift of an integral
    does not leak in."""

    def __init__(self, weight: F64, band_hz: tuple[float, float], dt: float) -> None:
        self.weight = weight
        self.alphas = [alpha_for(f, dt) for f in band_hz]
        self.norms = [two_sided(weight, a) for a in self.alphas]

    def once(self, x: F64) -> F64:
        (a_lo, a_hi), (n_lo, n_hi) = self.alphas, self.norms
        out: F64 = rts_smooth(x, self.weight, a_hi, n_hi) - rts_smooth(x, self.weight, a_lo, n_lo)
        return out

    def __call__(self, x: F64) -> F64:
        return self.once(self.once(x))


# ---------------------------------------------------------------------------
# the tyre curve from the log


def identify_tyre(
    u: F64,
    v_zero: F64,
    v_kin: F64,
    f_yr: F64,
    weight: F64,
    dt: float,
    f_zr: float,
    c_r: float | None = None,
    min_speed: float = ID_MIN_SPEED,
) -> Identification | None:
    """The rear tyre curve from the log (``docs/method.md`` § 15).

    In the band :data:`ID_BAND_HZ` (at most a fifth of the sampling rate),
    where the kinematic integral ``v_kin`` = ∫(a_y − U·r)dt is right up to
    its drift, it must equal the tyre model V = V_0 − U·α_r(F_yr), with
    ``v_zero`` V_0 = b·r + U·δ_r the V at which the rear tyres would not
    slip::

        B(V_0 − V_kin) = B(U·F_yr)/C_r + (k/C_r)·B(U·F_yr³/F_zr²)

    (B the band-pass of :class:`_Band`). Least squares over the samples with
    U ≥ ``min_speed`` (:func:`id_min_speed`) and weight > 0; with ``c_r`` given, only k (and
    the free fit's C_r is reported beside it). The cubic term is kept when k
    is positive (tyres soften), at most :data:`K_MAX` and at least
    :data:`K_MIN_T` standard errors from 0; the residuals of a band-limited
    fit are correlated, so the error counts the band's 2·Δf·T independent
    values. None when the log cannot tell: too few samples, no excitation,
    a non-positive stiffness.
    """
    lo, hi = ID_BAND_HZ[0], min(ID_BAND_HZ[1], 0.2 / dt)
    if not hi > 2.0 * lo:
        return None
    bp = _Band(weight, (lo, hi), dt)
    y, x1, x2 = bp(v_zero - v_kin), bp(u * f_yr), bp(u * f_yr**3 / f_zr**2)
    rows = (u >= min_speed) & (weight > 0) & np.isfinite(y) & np.isfinite(x1) & np.isfinite(x2)
    n = int(np.count_nonzero(rows))
    n_eff = 2.0 * (hi - lo) * n * dt  # independent values in the band
    if n_eff < 20:
        return None
    y, x1, x2 = y[rows], x1[rows], x2[rows]
    syy = float(y @ y)
    if not (syy > 0 and float(x1 @ x1) > 0):
        return None

    if not all(math.isfinite(float(z @ z)) for z in (y, x1, x2)):
        return None  # absurd magnitudes: nothing to fit

    def fit(cols: list[F64], target: F64) -> tuple[F64, F64, float]:
        mat = np.stack(cols, axis=1)
        coef, *_ = np.linalg.lstsq(mat, target, rcond=None)
        res = target - mat @ coef
        ss = float(res @ res)
        cov = np.linalg.pinv(mat.T @ mat) * ss / max(n_eff - len(cols), 1.0) * (n / n_eff)
        se: F64 = np.sqrt(np.abs(np.diag(cov)))
        return np.asarray(coef, dtype=np.float64), se, ss

    def cubic_ok(k: float, t: float) -> bool:
        return 0.0 < k <= K_MAX and t >= K_MIN_T

    (g1, gk), (_, se_k), ss = fit([x1, x2], y)
    k = float(gk / g1) if g1 > 0 else math.nan
    if not (g1 > 0 and se_k > 0 and cubic_ok(k, float(gk / se_k))):
        (g1,), _, ss = fit([x1], y)
        k = 0.0
    free = Identification(1.0 / float(g1), k, 1.0 - ss / syy, n, (lo, hi)) if g1 > 0 else None
    if c_r is None:
        return free
    target = y - x1 / c_r
    (gk,), (se_k,), ss = fit([x2], target)
    k = float(gk * c_r)
    if not (se_k > 0 and cubic_ok(k, float(gk / se_k))):
        k, ss = 0.0, float(target @ target)
    return Identification(
        c_r, k, 1.0 - ss / syy, n, (lo, hi), free.c_r if free else None,
        free.r2 if free else None,
    )  # fmt: skip


# ---------------------------------------------------------------------------
# the estimate


def _grid(time: F64) -> tuple[F64, float, bool]:
    """The time base to estimate on: the samples if uniform, else a uniform grid
    of the median step (``True``: resampled)."""
    step = uniform_step(time)
    if step is not None:
        return time, step, False
    dt = float(np.median(np.diff(time)))
    span = float(time[-1] - time[0])
    if not (dt > 0 and span / dt < max(100.0 * time.size, 1e6)):
        raise InputError(
            f"time stamps too irregular to estimate the lateral velocity on ({time.size} "
            f"samples over {span:.6g} s)"
        )
    return np.arange(time[0], time[-1] + 0.5 * dt, dt), dt, True


def _in_gaps(time: F64, grid: F64, max_gap_s: float) -> Mask:
    """Grid instants strictly inside a step of ``time`` longer than ``max_gap_s``."""
    hi = np.searchsorted(time, grid, side="right").clip(1, time.size - 1)
    long = np.diff(time)[hi - 1] > max_gap_s
    inside: Mask = long & (grid > time[hi - 1]) & (grid < time[hi])
    return inside


def _block_means(x: F64, weight: F64 | None, q: int) -> tuple[F64, F64]:
    """Weighted means of ``x`` over blocks of ``q`` samples (the last block may
    be shorter; 0 where a block has no weight) and the blocks' mean weights.
    ``weight`` None: all 1."""
    n = x.size
    full = n // q * q

    def sums(y: F64) -> F64:
        head = y[:full].reshape(-1, q).sum(axis=1)
        out: F64 = np.concatenate((head, [y[full:].sum()])) if full < n else head
        return out

    counts = np.full(-(-n // q), float(q))
    counts[-1] = n - (counts.size - 1) * q
    if weight is None:
        return sums(x) / counts, np.ones(counts.size)
    w_sum, x_sum = sums(weight), sums(weight * x)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean: F64 = np.where(w_sum > 0, x_sum / w_sum, 0.0)
    return mean, w_sum / counts


def _inputs(
    signals: Signals, vehicle: Vehicle, forces: str, derivative_window_s: float, why: str
) -> tuple[AxleForces, dict[str, F64], Mask]:
    """The axle forces, the inputs of the estimate (u, r, a_y, F_yr, the rear steer) and
    where any of them is not finite; an error when fewer than 2 samples have them all."""
    src = signals.source
    if not all(signals.has(c) for c in ("u", "yaw_rate")):
        signals.require(("u", "yaw_rate"))
    try:
        fo = axle_forces(signals, vehicle, forces, derivative_window_s)
    except InputError as exc:
        raise InputError(f"{why}: {exc.problem}", src) from None
    if fo.accelerations is not None:
        ay_raw = fo.accelerations[0]
    else:
        ay_raw = signals.get("ay") if signals.has("ay") else (fo.front + fo.rear) / vehicle.mass
    raw = {"u": signals.get("u"), "r": signals.get("yaw_rate"), "ay": ay_raw, "f_yr": fo.rear,
           "steer_rear": signals.get("steer_rear", 0.0)}  # fmt: skip
    n = len(signals)
    bad = np.zeros(n, dtype=bool)
    for x in raw.values():
        bad |= ~np.isfinite(x)
    if bad.sum() > n - 2:
        raise InputError(
            f"{why}: fewer than 2 samples have u, yaw_rate, ay and the rear axle force all finite",
            src,
        )
    return fo, raw, bad


def _tyre_curve(
    vehicle: Vehicle, fit: Identification | None, f_zr: float, why: str, src: str
) -> tuple[TyreCurve, list[str]]:
    """The rear axle's tyre curve: the vehicle file's C_r (with a warning when a good fit
    of the log disagrees), else the one identified from the log when it is usable, else
    an error saying what to give."""
    warnings: list[str] = []
    if vehicle.cr is not None:
        tyre = TyreCurve(vehicle.cr, fit.k if fit else 0.0, f_zr, "from the vehicle file")
        # the log's own C_r is worth a word only when its fit is good: a poor one suggests nothing
        free = fit.c_r_free if fit and fit.problem(f_zr) is None else None
        if free is not None and abs(free / vehicle.cr - 1.0) > CR_MISMATCH:
            warnings.append(
                f"the log's rear-axle response suggests C_r ≈ {free:.0f} N/rad, the vehicle "
                f"file has cr = {vehicle.cr:.0f} N/rad: the estimated v uses the file's"
            )
    elif fit is None:
        raise InputError(
            f"{why}: the rear cornering stiffness cannot be identified from this log (too "
            f"little transient cornering above {id_min_speed(vehicle.wheelbase):.2g} m/s); "
            "give cr in [vehicle] or map v",
            src,
        )
    elif (problem := fit.problem(f_zr)) is not None:
        raise InputError(
            f"{why}: the rear cornering stiffness identified from this log is not usable: "
            f"{problem}; give cr in [vehicle] (N/rad: from a tyre test, or 10-20 per rad of "
            f"the rear axle load m·g·a/l = {f_zr:.0f} N, i.e. {10 * f_zr:.0f}-{20 * f_zr:.0f}) "
            "or map v",
            src,
        )
    else:
        tyre = TyreCurve(fit.c_r, fit.k, f_zr, "identified from the log")

    return tyre, warnings


def _details(
    tyre: TyreCurve, fit: Identification | None, rear_force: str, crossover_hz: float,
    dt_work: float, resampled_dt: float | None,
) -> dict[str, Any]:  # fmt: skip
    """How V was estimated, for ``provenance.lateral`` (JSON)."""
    details: dict[str, Any] = {
        "method": "kinematics (dV/dt = ay - u*r) above the crossover, rear-axle tyre model "
        "V = b*r + u*(steer_rear - alpha_r(F_yr)) below it (fixed-gain RTS smoother)",
        "crossover_hz": crossover_hz,
        "tyre": {
            "c_r_n_per_rad": round(tyre.c_r, 1),
            "c_r_source": tyre.source,
            "k": round(tyre.k, 4),
            "f_zr_n": round(tyre.f_zr, 1),
            "curve": "alpha_r = F_yr/c_r * (1 + k*(F_yr/f_zr)^2)",
        },
        "rear_force": rear_force,
        "work_rate_hz": round(1.0 / dt_work, 6),
    }
    if fit is not None:
        details["identified"] = fit.to_dict()
    if resampled_dt is not None:
        details["resampled_dt_s"] = resampled_dt
    return details


def estimate_lateral_velocity(
    signals: Signals,
    vehicle: Vehicle,
    *,
    forces: str = "auto",
    derivative_window_s: float = 0.05,
    max_gap_s: float | None = None,
    crossover_hz: float = CROSSOVER_HZ,
    forced: bool = False,
) -> LateralEstimate:
    """V [m/s] from U, r, a_y and the rear axle force (module docstring).

    ``signals`` in ISO 8855 (after :func:`yawq.derive.derive`); the rear axle
    force comes from ``forces`` as in the analysis
    (:func:`yawq.forces.axle_forces`), a_y from the log or from the axle
    forces. NaN where an input is. Raises :class:`InputError` when the log
    lacks U, r or both a_y and axle forces, or when neither the vehicle file
    nor the log gives C_r (an identified C_r whose fit is poor or whose value
    is not a tyre's, :meth:`Identification.problem`, gives none); ``forced``: the messages say --estimate-v, not
    that v is not logged (``signals`` must not hold v either way: it would
    enter through a_y = V̇ + U·r).
    """
    src = signals.source
    why = (
        "--estimate-v: v cannot be estimated" if forced else "v not logged and cannot be estimated"
    )
    fo, raw, bad = _inputs(signals, vehicle, forces, derivative_window_s, why)
    time = signals.time
    m, a, b = vehicle.mass, vehicle.a, vehicle.b
    grid, dt, resampled = _grid(time)
    if resampled or bad.any():
        ch = {k: np.interp(grid, time[~bad], x[~bad]) for k, x in raw.items()}
    else:
        ch = raw
    if resampled:
        gap = max_gap_s if max_gap_s is not None else 3.0 * float(np.median(np.diff(time)))
        off = _in_gaps(time, grid, gap)
    else:
        off = bad
    weight = None if not off.any() else (~off).astype(np.float64)
    u, r, ay, f_yr = ch["u"], ch["r"], ch["ay"], ch["f_yr"]
    v_zero = b * r + u * ch["steer_rear"]  # the V at which the rear tyres would not slip
    f_zr = m * G * a / vehicle.wheelbase

    kin = ay - u * r
    step = 0.5 * (kin[1:] + kin[:-1]) * (np.diff(grid) if resampled else dt)
    hole = off[1:] | off[:-1]  # across a hole the kinematics say nothing: there the
    # integral follows V_0 for the fit, and the tyre model for the estimate

    def integral(across_holes: F64) -> F64:
        steps = np.where(hole, np.diff(across_holes), step) if weight is not None else step
        out: F64 = np.concatenate(([0.0], np.cumsum(steps)))
        return out

    q = max(1, int(1.0 / (dt * WORK_RATE_HZ)))  # block means at ~WORK_RATE_HZ

    def work(x: F64) -> F64:
        return _block_means(x, weight, q)[0]

    w_work = np.ones(-(-grid.size // q)) if weight is None else _block_means(weight, weight, q)[1]
    dt_work = q * dt
    if not crossover_hz < 0.25 / dt_work:
        raise InputError(
            f"{why}: the log is sampled too slowly ({1.0 / dt:.3g} Hz); the "
            f"{crossover_hz:g} Hz crossover needs at least {4.0 * crossover_hz:g} Hz",
            src,
        )
    try:
        fit = identify_tyre(
            work(u), work(v_zero), work(integral(v_zero)), work(f_yr), w_work, dt_work, f_zr,
            vehicle.cr, id_min_speed(vehicle.wheelbase),
        )  # fmt: skip
    except np.linalg.LinAlgError:  # finite inputs whose products overflow inside the fit
        fit = None
    tyre, warnings = _tyre_curve(vehicle, fit, f_zr, why, src)
    v_model = v_zero - u * tyre.slip(f_yr)
    v_kin = integral(v_model)
    t_work = _block_means(grid, None, q)[0]  # the blocks' mid times (all samples count)
    drift = rts_smooth(work(v_model - v_kin), w_work, alpha_for(crossover_hz, dt_work))
    v_grid = v_kin + np.interp(grid, t_work, drift)
    v = np.interp(time, grid, v_grid) if resampled else v_grid
    v = np.where(bad, np.nan, v)

    details = _details(tyre, fit, fo.method, crossover_hz, dt_work, dt if resampled else None)
    return LateralEstimate(v, tyre, details, fit, warnings)


def with_lateral_velocity(
    signals: Signals,
    vehicle: Vehicle,
    *,
    force: bool = False,
    forces: str = "auto",
    derivative_window_s: float = 0.05,
    max_gap_s: float | None = None,
) -> Signals:
    """``signals`` with a channel ``v``: as logged (or derived from β), or
    estimated (:func:`estimate_lateral_velocity`) when the log has none or
    ``force`` is set.

    Recorded as ``provenance.v_source`` (one of :data:`V_SOURCES`) and, when
    estimated, ``provenance.lateral``; an estimate adds one warning, and a
    logged v it replaces is kept as the pass-through column ``v_logged``. A
    log without v is checked for the other core channels first, so that a
    missing yaw rate is reported as before.
    """
    logged = signals.has("v")
    prov = Provenance(**signals.provenance)
    if logged and not force:
        prov["v_source"] = "beta" if "v" in (prov.get("derive") or {}) else "logged"
        return replace(signals, provenance=prov)
    if not logged:
        signals.require(("steer", "u", "yaw_rate"))
        has_forces = signals.has("fy_front") and signals.has("fy_rear")
        has_wheels = all(signals.has(f"fy_{c}") for c in ("fl", "fr", "rl", "rr"))
        if not (signals.has("ay") or has_forces or has_wheels):
            try:
                signals.require(("v",))
            except InputError as exc:
                raise InputError(
                    f"{exc.problem}; yawq estimates v when the lateral acceleration 'ay' "
                    "(or the axle forces) is logged",
                    signals.source,
                ) from None
    blind = replace(signals, channels={k: x for k, x in signals.channels.items() if k != "v"})
    est = estimate_lateral_velocity(
        blind, vehicle, forces=forces, derivative_window_s=derivative_window_s,
        max_gap_s=max_gap_s, forced=logged,
    )  # fmt: skip
    tyre = est.tyre
    nonlin = f", k = {tyre.k:.2f}" if tyre.k else ""
    how = (
        f"from a_y, u, r and the rear-axle tyre model (C_r = {tyre.c_r:.0f} N/rad{nonlin}, "
        f"{tyre.source}), crossover {est.details['crossover_hz']:g} Hz"
    )
    channels = dict(signals.channels)
    passthrough = dict(signals.passthrough)
    units = dict(signals.units)
    if logged:
        old = channels["v"]
        both = np.isfinite(old) & np.isfinite(est.v)
        diff = float(np.sqrt(np.mean((est.v[both] - old[both]) ** 2))) if both.any() else math.nan
        head = f"v estimated (--estimate-v) {how}; RMS difference to the logged v {diff:.3f} m/s"
        if "v_logged" not in passthrough:
            passthrough["v_logged"] = old
            units["v_logged"] = "m/s"
            head += " (kept as column v_logged)"
        est.details["rms_difference_to_logged_m_per_s"] = round(diff, 4)
    else:
        head = f"v not logged: estimated {how}; the verdict uses it"
    channels["v"] = est.v
    prov["v_source"] = "estimated"
    prov["lateral"] = est.details
    return replace(
        signals,
        channels=channels,
        passthrough=passthrough,
        units=units,
        warnings=[*signals.warnings, head, *est.warnings],
        provenance=prov,
    )
