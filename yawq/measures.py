"""Mavros' measures, eqs. (1) and (14)-(19), vectorised over numpy arrays.

Reference: G. Mavros, "On the objective assessment and quantification of the
transient-handling response of a vehicle", Vehicle System Dynamics 45(2), 2007.
Equations are re-derived in ``docs/method.md`` §§ 2-5. Every measure is a ratio whose
numerator and denominator flip sign together with the lateral axis, so SAE
and ISO data give the same values as long as all lateral channels agree.

Units: angles rad, velocities m/s, yaw rate rad/s, forces N, lengths m.
All functions take arrays (or scalars) and return float64 arrays; they never
raise on zero denominators: the result is then ±inf or NaN, and
:func:`validity` says which samples are usable.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .arrays import F64, Mask


class State(IntEnum):
    """The four states of a sample; the value is Q_s (undefined has no Q_s: 2)."""

    UNDER = -1
    NEUTRAL = 0
    OVER = 1
    UNDEFINED = 2

    @property
    def label(self) -> str:
        """``under`` | ``neutral`` | ``over`` | ``undefined`` (outputs, JSON keys)."""
        return self.name.lower()


#: the state codes as plain ints, for numpy comparisons
UNDER, NEUTRAL, OVER, UNDEFINED = (int(s) for s in State)
#: code → label, and the labels in output order
STATE_NAMES = {int(s): s.label for s in State}
STATES = tuple(s.label for s in State)


def state_index(codes: ArrayLike) -> NDArray[np.int8]:
    """State codes (:class:`State` values) → their index in :data:`STATES`
    (0 under, 1 neutral, 2 over, 3 undefined; anything else is undefined):
    the dictionary indices of the annotated Parquet's ``state`` column."""
    c = np.asarray(codes)
    idx: NDArray[np.int8] = np.full(c.shape, STATES.index("undefined"), dtype=np.int8)
    for i, s in enumerate(State):
        idx[c == int(s)] = i
    return idx


#: why a sample is undefined, as computed from its inputs (:func:`undefined_reasons`)
REASONS = ("missing", "low_speed", "no_slip", "no_moment", "overflow")


def _f(x: ArrayLike) -> F64:
    return np.asarray(x, dtype=np.float64)


def _ratio(num: F64, den: F64) -> F64:
    with np.errstate(divide="ignore", invalid="ignore"):
        return num / den


def slip_angles(
    steer: ArrayLike,
    u: ArrayLike,
    v: ArrayLike,
    yaw_rate: ArrayLike,
    a: float,
    b: float,
    steer_rear: ArrayLike = 0.0,
    exact: bool = False,
) -> tuple[F64, F64]:
    """Axle slip angles α_f, α_r [rad], eqs. (4)-(5).

    Small-angle form (the paper's)::

        α_f = δ − (V + a·r)/U,    α_r = δ_r − (V − b·r)/U

    With ``exact=True`` the kinematic angle is ``atan((V ± a·r)/U)`` instead,
    for large steer angles and low speeds.
    """
    steer, u, v, r, steer_rear = _f(steer), _f(u), _f(v), _f(yaw_rate), _f(steer_rear)
    with np.errstate(divide="ignore", invalid="ignore"):
        if exact:
            alpha_f = steer - np.arctan2(v + a * r, u)
            alpha_r = steer_rear - np.arctan2(v - b * r, u)
        else:
            alpha_f = steer - (v + a * r) / u
            alpha_r = steer_rear - (v - b * r) / u
    return alpha_f, alpha_r


def eps_d(fy_front: ArrayLike, fy_rear: ArrayLike, a: float, b: float) -> F64:
    """Dynamic normalised yaw impulse ε_d [-], eq. (1), per sample::

        ε_d = (a·F_yf − b·F_yr) / (a·F_yf + b·F_yr)

    F_yf, F_yr: front / rear axle lateral force in the vehicle frame [N];
    a, b: c.g. to front / rear axle [m].
    """
    ff, fr = _f(fy_front), _f(fy_rear)
    return _ratio(a * ff - b * fr, a * ff + b * fr)


def eps_d_denominator(fy_front: ArrayLike, fy_rear: ArrayLike, a: float, b: float) -> F64:
    """Denominator of eq. (1), a·F_yf + b·F_yr [N·m]."""
    return a * _f(fy_front) + b * _f(fy_rear)


def rho(a: float, b: float, cf: float, cr: float) -> float:
    """Stiffness-distribution ratio ρ = b·C_r / (a·C_f) [-] (ρ > 1 under-steer)."""
    return b * cr / (a * cf)


def eps_k(
    steer: ArrayLike,
    u: ArrayLike,
    v: ArrayLike,
    yaw_rate: ArrayLike,
    a: float,
    b: float,
    rho_: float,
) -> F64:
    """Kinematic normalised yaw impulse ε_k [-], eq. (14), linear tyres::

        ε_k = (U·δ − (1 − ρ)·V − r·(a + ρ·b)) / (U·δ − (1 + ρ)·V − r·(a − ρ·b))

    Identical to ε_d for the linear bicycle model (front steer only).
    """
    d, u, v, r = _f(steer), _f(u), _f(v), _f(yaw_rate)
    num = u * d - (1.0 - rho_) * v - r * (a + rho_ * b)
    den = u * d - (1.0 + rho_) * v - r * (a - rho_ * b)
    return _ratio(num, den)


def eps_n(
    steer: ArrayLike,
    u: ArrayLike,
    v: ArrayLike,
    yaw_rate: ArrayLike,
    a: float,
    b: float,
    steer_rear: ArrayLike = 0.0,
    exact: bool = False,
) -> F64:
    """Neutral kinematic normalised yaw impulse ε_n [-], eq. (15)::

        ε_n = (α_f − α_r) / (α_f + α_r)
            = (U·δ − r·l) / (U·δ − 2·V − r·(a − b))      (front steer, small angles)

    i.e. ε_k with ρ = 1: the response an assumedly neutral vehicle would need
    for the actual δ, U, V, r. The slip-angle form extends to rear steer δ_r
    and to exact kinematics (``exact=True``).
    """
    alpha_f, alpha_r = slip_angles(steer, u, v, yaw_rate, a, b, steer_rear, exact)
    return _ratio(alpha_f - alpha_r, alpha_f + alpha_r)


def q_ratio(eps_d_: ArrayLike, eps_n_: ArrayLike) -> F64:
    """Q = ε_d / ε_n [-], eq. (16): 1 neutral, < 1 under-steer, > 1 over-steer.

    Meaningful only while ε_d and ε_n share a sign and ε_n is away from 0
    (see :func:`q_reliable`).
    """
    return _ratio(_f(eps_d_), _f(eps_n_))


def q_reliable(eps_d_: ArrayLike, eps_n_: ArrayLike, min_abs_eps_n: float) -> NDArray[np.bool_]:
    """Where Q can be read as a ratio: |ε_n| ≥ ``min_abs_eps_n`` and ε_d, ε_n same sign."""
    ed, en = _f(eps_d_), _f(eps_n_)
    ok: NDArray[np.bool_] = (np.abs(en) >= min_abs_eps_n) & (np.sign(ed) == np.sign(en))
    return ok


def q_s(
    eps_d_: ArrayLike,
    eps_n_: ArrayLike,
    epsilon: float = 0.05,
    floor: float = 1e-9,
) -> F64:
    """Q_s ∈ {−1 under, 0 neutral, +1 over} [-], eqs. (17)-(19)::

        Q_s = B1·(ε_d − ε_n) / (|ε_d − ε_n| + B2),  B1 = [|Q − 1| > ε],  B2 = 1 − B1

    i.e. sign(ε_d − ε_n) outside the neutral margin ε, 0 inside it. The margin
    test is evaluated as |ε_d − ε_n| > max(ε·|ε_n|, floor), which needs no
    division (ε_n = 0 is fine) and treats differences below ``floor`` — the
    resolution of the comparison, far below any physical effect — as neutral,
    so that a neutral vehicle in steady state (ε_d = ε_n = 0 up to rounding)
    stays neutral. NaN inputs give NaN.
    """
    ed, en = _f(eps_d_), _f(eps_n_)
    diff = ed - en
    outside = np.abs(diff) > np.maximum(epsilon * np.abs(en), floor)
    out = np.where(outside, np.sign(diff), 0.0)
    out[~(np.isfinite(ed) & np.isfinite(en))] = np.nan
    return out


def undefined_reasons(
    steer: ArrayLike,
    u: ArrayLike,
    v: ArrayLike,
    yaw_rate: ArrayLike,
    fy_front: ArrayLike,
    fy_rear: ArrayLike,
    a: float,
    b: float,
    *,
    min_speed: float,
    min_slip: float,
    min_moment: float,
    steer_rear: ArrayLike = 0.0,
    exact: bool = False,
) -> dict[str, NDArray[np.bool_]]:
    """Masks of samples where the measures are not defined, by reason.

    - ``missing``: a NaN or infinite input (also gaps from alignment);
    - ``low_speed``: U < ``min_speed`` [m/s] (slip angles undefined; also
      reversing);
    - ``no_slip``: |α_f + α_r| < ``min_slip`` [rad], the denominator of ε_n
      divided by U — straight running, ε_n is 0/0;
    - ``no_moment``: |a·F_yf + b·F_yr| < ``min_moment`` [N·m], the
      denominator of ε_d — no lateral load, ε_d is 0/0;
    - ``overflow``: every input finite and no other reason, but ε_d or ε_n is
      not, or one of their denominators is not (a product or sum overflowed:
      absurdly large inputs).

    U ≤ 0 is always ``low_speed``, whatever ``min_speed`` (a car at
    standstill has no slip angles, even with ``exact=True``).

    A sample may have several reasons; the union is the undefined set.
    """
    cols = [_f(x) for x in (steer, u, v, yaw_rate, fy_front, fy_rear, steer_rear)]
    n = np.broadcast_shapes(*(c.shape for c in cols))
    missing = np.zeros(n, dtype=bool)
    for c in cols:
        missing |= ~np.isfinite(c)
    d, uu, vv, r, ff, fr, dr = cols
    alpha_f, alpha_r = slip_angles(d, uu, vv, r, a, b, dr, exact)
    with np.errstate(all="ignore"):
        low_speed = ~missing & ~((uu > 0.0) & (uu >= min_speed))
        no_slip = ~missing & ~low_speed & ~(np.abs(alpha_f + alpha_r) >= min_slip)
        no_moment = ~missing & ~(np.abs(eps_d_denominator(ff, fr, a, b)) >= min_moment)
        den_d, den_n = eps_d_denominator(ff, fr, a, b), alpha_f + alpha_r
        terms = (eps_d(ff, fr, a, b), _ratio(alpha_f - alpha_r, den_n), den_d, den_n)
        finite = np.ones(n, dtype=bool)
        for x in terms:
            finite &= np.isfinite(x)
    overflow = ~(missing | low_speed | no_slip | no_moment | finite)
    return {"missing": missing, "low_speed": low_speed, "no_slip": no_slip,
            "no_moment": no_moment, "overflow": overflow}  # fmt: skip


def q_s_hysteresis(
    eps_d_: ArrayLike,
    eps_n_: ArrayLike,
    epsilon: float,
    hysteresis: float,
    floor: float = 1e-9,
) -> F64:
    """Q_s with a hysteresis band around the neutral margin (a Schmitt trigger).

    Over / under is entered when |Q − 1| > ε + h and neutral re-entered when
    |Q − 1| < ε − h; inside the band the previous state holds. The first
    sample after an undefined stretch takes the plain eq. (17) value.
    Vectorised: trigger samples are forward-filled.
    """
    ed, en = _f(eps_d_), _f(eps_n_)
    plain = q_s(ed, en, epsilon, floor)
    diff, mag = ed - en, np.abs(en)
    hi = np.maximum((epsilon + hysteresis) * mag, floor)
    lo = np.maximum((epsilon - hysteresis) * mag, floor)
    trig = np.full(ed.shape, np.nan)
    trig[diff > hi] = 1.0
    trig[diff < -hi] = -1.0
    trig[np.abs(diff) <= lo] = 0.0
    undefined = np.isnan(plain)
    run_start = ~undefined & np.concatenate(([True], undefined[:-1]))
    trig[run_start] = plain[run_start]
    has = ~np.isnan(trig) | undefined
    idx = np.maximum.accumulate(np.where(has, np.arange(ed.size), 0))
    out = trig[idx]
    out[undefined] = np.nan
    return out


#: samples per block of the fused kernel: its temporaries stay in the CPU cache
BLOCK = 1 << 15


@dataclass(frozen=True)
class Measures:
    """The per-sample result of :func:`evaluate` (NaN where undefined)."""

    eps_d: F64  # ε_d, eq. (1)
    eps_n: F64  # ε_n, eq. (15)
    q: F64  # Q = ε_d / ε_n, eq. (16)
    q_s: F64  # Q_s ∈ {-1, 0, +1}, eqs. (17)-(19)
    q_reliable: Mask  # Q readable as a ratio
    undefined: Mask  # the union of the reasons
    reasons: dict[str, Mask]  # one mask per name of REASONS

    def __getitem__(self, name: str) -> F64 | Mask:
        """``m["eps_d"]``, ``m["no_slip"]``: a field or a reason by name."""
        if name in self.reasons:
            return self.reasons[name]
        value: F64 | Mask = getattr(self, name)
        return value


#: one block of :func:`evaluate`'s outputs, by name (views into the full arrays)
Block = dict[str, NDArray[Any]]


def _eps_block(
    d: F64, uu: F64, vv: F64, r: F64, ff: F64, fr: F64, steer_rear: F64 | None,
    a: float, b: float, exact: bool, en: F64, ed: F64, tf: F64, tr: F64, t3: F64,
) -> None:  # fmt: skip
    """ε_n and ε_d of one block into ``en``, ``ed``; leaves α_f + α_r in ``t3`` and
    a·F_yf + b·F_yr in ``tf`` (scratch: ``tr``)."""
    # slip angles, eqs. (4)-(5): tf = α_f, tr = α_r
    np.multiply(r, a, out=tf)
    tf += vv
    np.multiply(r, b, out=tr)
    np.subtract(vv, tr, out=tr)
    if exact:
        np.arctan2(tf, uu, out=tf)
        np.arctan2(tr, uu, out=tr)
    else:
        tf /= uu
        tr /= uu
    np.subtract(d, tf, out=tf)
    if steer_rear is None:
        np.negative(tr, out=tr)
    else:
        np.subtract(steer_rear, tr, out=tr)
    np.subtract(tf, tr, out=en)
    np.add(tf, tr, out=t3)  # α_f + α_r
    en /= t3
    # ε_d, eq. (1): tf = a·F_yf, tr = b·F_yr
    np.multiply(ff, a, out=tf)
    np.multiply(fr, b, out=tr)
    np.subtract(tf, tr, out=ed)
    tf += tr  # a·F_yf + b·F_yr
    ed /= tf


def _validity_block(
    blk: Block, uu: F64, tf: F64, t3: F64, f1: Mask, f2: Mask,
    min_speed: float, min_slip: float, min_moment: float,
) -> None:  # fmt: skip
    """The undefined reasons of one block (``missing`` already set; ``t3`` = α_f + α_r,
    ``tf`` = a·F_yf + b·F_yr, both overwritten by their magnitudes); ε_d, ε_n NaN
    where undefined."""
    ed, en, missing = blk["eps_d"], blk["eps_n"], blk["missing"]
    np.logical_not(missing, out=f2)  # f2: inputs finite
    low = blk["low_speed"]
    np.greater_equal(uu, min_speed, out=low)
    np.greater(uu, 0.0, out=f1)  # U ≤ 0 (or NaN) is never assessed
    low &= f1
    np.logical_not(low, out=low)
    low &= f2
    no_slip = blk["no_slip"]
    np.abs(t3, out=t3)
    np.greater_equal(t3, min_slip, out=no_slip)
    np.logical_not(no_slip, out=no_slip)  # NaN counts as no slip, like 0/0
    no_slip &= f2
    no_slip &= ~low
    no_mom = blk["no_moment"]
    np.abs(tf, out=tf)
    np.greater_equal(tf, min_moment, out=no_mom)
    np.logical_not(no_mom, out=no_mom)
    no_mom &= f2
    und = blk["undefined"]
    np.logical_or(missing, low, out=und)
    und |= no_slip
    und |= no_mom
    over = blk["overflow"]  # finite inputs, non-finite terms (t3, tf: |denominators|)
    np.isfinite(ed, out=over)
    for term in (en, t3, tf):
        np.isfinite(term, out=f1)
        over &= f1
    over |= und
    np.logical_not(over, out=over)
    und |= over
    np.copyto(ed, np.nan, where=und)
    np.copyto(en, np.nan, where=und)


def _q_block(
    blk: Block, t3: F64, t4: F64, f1: Mask, epsilon: float, floor: float,
    q_min_eps_n: float,
) -> None:  # fmt: skip
    """Q, Q_s and Q's reliability of one block, eqs. (16)-(19)."""
    ed, en, und = blk["eps_d"], blk["eps_n"], blk["undefined"]
    q = blk["q"]
    np.divide(ed, en, out=q)
    np.subtract(ed, en, out=t3)  # ε_d − ε_n
    qs = blk["q_s"]
    np.sign(t3, out=qs)
    np.abs(t3, out=t3)
    np.abs(en, out=t4)
    rel = blk["q_reliable"]
    np.greater_equal(t4, q_min_eps_n, out=rel)
    t4 *= epsilon
    np.maximum(t4, floor, out=t4)
    np.greater(t3, t4, out=f1)  # outside the neutral margin
    qs *= f1
    np.copyto(qs, np.nan, where=und)
    np.greater(q, 0.0, out=f1)  # ε_d, ε_n of one sign (ε_n ≠ 0 here)
    rel &= f1


def evaluate(
    steer: F64,
    u: F64,
    v: F64,
    yaw_rate: F64,
    fy_front: F64,
    fy_rear: F64,
    a: float,
    b: float,
    *,
    steer_rear: F64 | None = None,
    epsilon: float = 0.05,
    floor: float = 1e-9,
    min_speed: float = 1.0,
    min_slip: float = 5e-4,
    min_moment: float = 50.0,
    q_min_eps_n: float = 0.05,
    exact: bool = False,
) -> Measures:
    """All per-sample measures in one fused, cache-blocked pass.

    Exactly :func:`eps_d`, :func:`eps_n`, :func:`q_ratio`, :func:`q_s`,
    :func:`q_reliable` and :func:`undefined_reasons` combined (the tests
    check equality), but evaluated block by block with in-place operations,
    so that the temporaries stay in cache: the core runs at a few times the
    cost of copying its inputs instead of tens. Returns arrays ``eps_d``,
    ``eps_n`` (NaN where undefined), ``q``, ``q_s`` (NaN where undefined),
    ``q_reliable``, ``undefined`` and one boolean mask per reason.
    """
    n = steer.shape[0]
    val: dict[str, F64] = {k: np.empty(n) for k in ("eps_d", "eps_n", "q", "q_s")}
    out: dict[str, Mask] = {
        k: np.empty(n, dtype=bool) for k in ("q_reliable", "undefined", *REASONS)
    }
    scratch = [np.empty(min(BLOCK, n)) for _ in range(4)]
    flags = [np.empty(min(BLOCK, n), dtype=bool) for _ in range(2)]
    inputs = [steer, u, v, yaw_rate, fy_front, fy_rear] + (
        [] if steer_rear is None else [steer_rear]
    )
    with np.errstate(all="ignore"):
        for s0 in range(0, n, BLOCK):
            sl = slice(s0, min(s0 + BLOCK, n))
            k = sl.stop - sl.start
            tf, tr, t3, t4 = (x[:k] for x in scratch)
            f1, f2 = (x[:k] for x in flags)
            blk: Block = {name: x[sl] for name, x in {**val, **out}.items()}
            missing = blk["missing"]
            np.isfinite(steer[sl], out=missing)
            for x in inputs[1:]:
                np.isfinite(x[sl], out=f1)
                missing &= f1
            np.logical_not(missing, out=missing)
            sr = None if steer_rear is None else steer_rear[sl]
            _eps_block(steer[sl], u[sl], v[sl], yaw_rate[sl], fy_front[sl], fy_rear[sl], sr,
                       a, b, exact, val["eps_n"][sl], val["eps_d"][sl], tf, tr, t3)  # fmt: skip
            _validity_block(blk, u[sl], tf, t3, f1, f2, min_speed, min_slip, min_moment)
            _q_block(blk, t3, t4, f1, epsilon, floor, q_min_eps_n)
    return Measures(
        **val, q_reliable=out.pop("q_reliable"), undefined=out.pop("undefined"), reasons=out
    )
