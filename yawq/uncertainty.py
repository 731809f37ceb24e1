"""Per-sample uncertainty of the verdict, from the noise estimated in the log.

The state is decided by D = |ε_d − ε_n| − ε·|ε_n| (over or under when
D > 0, neutral when D ≤ 0; ``docs/method.md`` § 5). The white noise of
each input (:mod:`yawq.noise`), after the low-pass the analysis applied,
is propagated to first order through ε_d and ε_n to a standard deviation
σ_D; where |D| < k·σ_D the verdict is within the noise and
the sample is ``undefined`` with reason ``uncertain``
(``Options.uncertain_k``, default 1; ``docs/method.md`` § 12). ``confidence`` = Φ(|D|/σ_D), the probability
that the noise did not flip the call.

Beyond the white noise, σ_D counts the constant errors a log carries
(:class:`yawq.vehicle.Tolerances`: the steer's and the gyro's zero, the
lateral velocity's (as a side-slip angle), an a_y offset from road bank and IMU mounting) and the
yaw inertia's tolerance, each propagated through the same first-order
sensitivities as the noise of its channel (a constant error is added in
quadrature with the noise, as one more error of that input). Near straight
running ε_d and ε_n are ratios of small numbers, their sensitivities are
large, and these errors make the call ``uncertain`` by the same rule that
decides corners. A clean log with all tolerances 0 has σ_D = 0: every call
stands.

Filtered white noise (zero-phase Butterworth of order 2, applied forward
and backward, cut-off f_c, sampling rate f_s) keeps the share
2·c₀·f_c/f_s of its variance, c₀ = ∫|H|² = 3π/(8√2); its derivative has
variance σ²·2·(2π)²·c₂·f_c³/f_s, c₂ = π/(8√2). Unfiltered, a derivative
is the Savitzky–Golay one, whose noise gain is the norm of its weights.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .arrays import F64, Mask
from .blocks import BLOCK, SAMPLE_BLOCKS, blockwise, median
from .filters import sg_coeffs
from .forces import AxleForces
from .noise import NoiseEstimate
from .signals import Signals, lowpass_cutoff
from .vehicle import Vehicle

_C0 = 3.0 * math.pi / (8.0 * math.sqrt(2.0))
_C2 = math.pi / (8.0 * math.sqrt(2.0))


@dataclass(frozen=True)
class NoiseGain:
    """How much of a channel's white noise survives the conditioning."""

    value: float  # σ of the filtered value / σ of the raw one
    derivative: float  # σ of the derivative [1/s] / σ of the raw value


def noise_gain(rate_hz: float, cutoff_hz: float | None, derivative_window_s: float) -> NoiseGain:
    """The gains for a low-pass at ``cutoff_hz`` (None: none, then the derivative
    is the cubic Savitzky–Golay one over ``derivative_window_s``)."""
    if cutoff_hz:
        value = min(1.0, math.sqrt(2.0 * _C0 * cutoff_hz / rate_hz))
        deriv = math.sqrt(2.0 * (2.0 * math.pi) ** 2 * _C2 * cutoff_hz**3 / rate_hz)
        return NoiseGain(value, deriv)
    n = max(round(derivative_window_s * rate_hz) | 1, 5)
    w = sg_coeffs(n, 3, deriv=1, delta=1.0 / rate_hz)
    return NoiseGain(1.0, float(np.sqrt(np.sum(w**2))))


def _sigma_eps_n(
    steer: F64, u: F64, v: F64, r: F64, a: float, b: float, s_d: float, s_v: float, s_r: float,
    s_slip: float = 0.0,
) -> F64:  # fmt: skip
    af = steer - (v + a * r) / u
    ar = -(v - b * r) / u
    s, d = af + ar, af - ar
    s2 = s * s
    g_d = 2.0 * ar / s2
    g_v = 2.0 * d / (u * s2)
    g_r = (-(a + b) * s - (b - a) * d) / (u * s2)
    var = (g_d * s_d) ** 2 + (g_v * s_v) ** 2 + (g_r * s_r) ** 2
    if s_slip:  # σ_V = U·s_slip
        var += (g_v * u * s_slip) ** 2
    out: F64 = np.sqrt(var)
    return out


def sigma_eps_n(
    steer: F64, u: F64, v: F64, r: F64, a: float, b: float, s_d: float, s_v: float, s_r: float,
    s_slip: float = 0.0,
) -> F64:  # fmt: skip
    """σ of ε_n = (α_f − α_r)/(α_f + α_r) from σ of δ, V and r (first order), and
    ``s_slip``, an error of V that grows with U (σ_V = U·s_slip, a side-slip sensor's)."""
    with np.errstate(all="ignore"):
        out: F64 = blockwise(_sigma_eps_n, steer, u, v, r, a, b, s_d, s_v, s_r, s_slip)
    return out


def _sigma_eps_d_forces(
    ff: F64, fr: F64, a: float, b: float, s_f: float, s_r: float, s_a: float = 0.0
) -> F64:
    m2 = (a * ff + b * fr) ** 2
    var = (2 * a * b * fr / m2 * s_f) ** 2 + (2 * a * b * ff / m2 * s_r) ** 2
    if s_a:  # ∂ε_d/∂a = 2·l·F_f·F_r/M² with b = l − a
        var += (2 * (a + b) * ff * fr / m2 * s_a) ** 2
    out: F64 = np.sqrt(var)
    return out


def sigma_eps_d_forces(
    ff: F64, fr: F64, a: float, b: float, s_f: float, s_r: float, s_a: float = 0.0
) -> F64:
    """σ of ε_d = (a·F_f − b·F_r)/(a·F_f + b·F_r) from σ of the axle forces and
    ``s_a``, the error of the c.g. position (a, with b = l − a) [m]."""
    with np.errstate(all="ignore"):
        out: F64 = blockwise(_sigma_eps_d_forces, ff, fr, a, b, s_f, s_r, s_a)
    return out


def _sigma_eps_d_accel(
    ay: F64, racc: F64, k: float, izz: float, lever: float, wb: float, s_ay: float, s_racc: float,
    izz_share: float = 0.0, s_a: float = 0.0, k_a: float = 0.0,
) -> F64:  # fmt: skip
    mom = k * ay + lever * racc / wb
    m2 = mom * mom
    var = (izz * k * ay / m2 * s_racc) ** 2 + (izz * racc * k / m2 * s_ay) ** 2
    if izz_share:  # ∂ε_d/∂I_zz·I_zz = (I·k·a_y/M²)·ṙ: an error share·|ṙ| of ṙ
        var += (izz * k * ay / m2 * izz_share * racc) ** 2
    if s_a:  # ∂ε_d/∂a = −I·ṙ·∂M/∂a / M², ∂M/∂a = (k_a·a_y + 2·I·ṙ)/l with b = l − a
        var += (izz * racc * (k_a * ay + 2.0 * izz * racc) / wb / m2 * s_a) ** 2
    out: F64 = np.sqrt(var)
    return out


def _accel_constants(vehicle: Vehicle) -> tuple[float, float, float, float]:
    """k = 2ab·m/l, I_zz, (a − b)·I_zz and l: the constants of :func:`sigma_eps_d_accel`."""
    m, izz, a, b, wb = vehicle.mass, vehicle.yaw_inertia, vehicle.a, vehicle.b, vehicle.wheelbase
    return 2 * a * b * m / wb, izz, (a - b) * izz, wb


def sigma_eps_d_accel(
    ay: F64, racc: F64, vehicle: Vehicle, s_ay: float, s_racc: float, izz_share: float = 0.0,
    s_a: float = 0.0,
) -> F64:  # fmt: skip
    """σ of ε_d = I·ṙ / M, M = a·F_f + b·F_r = (2ab·m·a_y + (a − b)·I·ṙ)/l, from σ of
    a_y and ṙ, the relative tolerance ``izz_share`` of I_zz and ``s_a``, the error of
    the c.g. position (a, with b = l − a) [m]."""
    consts = _accel_constants(vehicle)
    k_a = 2.0 * (vehicle.b - vehicle.a) * vehicle.mass  # ∂(2ab·m)/∂a
    with np.errstate(all="ignore"):
        out: F64 = blockwise(
            _sigma_eps_d_accel, ay, racc, *consts, s_ay, s_racc, izz_share, s_a, k_a
        )
    return out


def _decision(eps_d: F64, eps_n: F64, epsilon: float) -> F64:
    out: F64 = np.abs(eps_d - eps_n) - epsilon * np.abs(eps_n)
    return out


def decision(eps_d: F64, eps_n: F64, epsilon: float) -> F64:
    """D = |ε_d − ε_n| − ε·|ε_n|: > 0 over / under, ≤ 0 neutral."""
    with np.errstate(all="ignore"):
        out: F64 = blockwise(_decision, eps_d, eps_n, epsilon)
    return out


def _sigma_decision(s_ed: F64, s_en: F64, epsilon: float) -> F64:
    out: F64 = np.sqrt(s_ed**2 + ((1.0 + epsilon) * s_en) ** 2)
    return out


def sigma_decision(s_ed: F64, s_en: F64, epsilon: float) -> F64:
    """σ_D, the errors of ε_d and ε_n taken as independent (a white-noise value
    and its derivative at one instant are uncorrelated)."""
    with np.errstate(all="ignore"):
        out: F64 = blockwise(_sigma_decision, s_ed, s_en, epsilon)
    return out


#: the erf table: nodes every 1/ERF_STEPS on [0, ERF_MAX]; math.erf(6.0) is 1.0 exactly
ERF_STEPS = 1024
ERF_MAX = 6.0


@functools.cache
def _erf_table() -> tuple[F64, F64, F64, F64]:
    """Per interval [z_k, z_k + h] (h = 1/ERF_STEPS, and one more from ERF_MAX, where
    erf is 1 to double precision) the coefficients c0..c3 of the cubic Hermite
    interpolant of erf in t = (z − z_k)/h: the values from math.erf, the slopes
    erf'(z) = 2/√π·exp(−z²) exactly."""
    n = round(ERF_MAX * ERF_STEPS)
    z = np.arange(n + 2) / ERF_STEPS  # exact: a power of two step
    y = np.array([math.erf(x) for x in z])
    dy = 2.0 / math.sqrt(math.pi) * np.exp(-z * z) / ERF_STEPS  # slopes per unit t
    y0, y1, d0, d1 = y[:-1], y[1:], dy[:-1], dy[1:]
    c2 = 3.0 * (y1 - y0) - 2.0 * d0 - d1
    c3 = 2.0 * (y0 - y1) + d0 + d1
    c1 = d0.copy()
    for c in (c1, c2, c3):  # beyond ERF_MAX erf is the constant 1.0
        c[n:] = 0.0
    y0 = y0.copy()
    y0[n:] = 1.0
    return y0, c1, c2, c3


def _erf_nonneg(z: F64) -> F64:
    """erf of z ≥ 0 (or NaN): the cubic Hermite interpolant of :func:`_erf_table`,
    exact at the nodes, within 1.1e-14 of erf in between (the interpolation
    error h⁴/384·max|erf⁗| with h = 1/1024; see ``tests/test_uncertainty.py``)."""
    c0, c1, c2, c3 = _erf_table()
    s = np.minimum(z, ERF_MAX)  # inf → ERF_MAX; NaN stays NaN
    s *= ERF_STEPS  # exact
    k = s.astype(np.intp)  # NaN gives some index: "clip" keeps it in the table ...
    t = s
    t -= k  # ... and t = NaN makes the result NaN
    p = c3.take(k, mode="clip")
    p *= t
    p += c2.take(k, mode="clip")
    p *= t
    p += c1.take(k, mode="clip")
    p *= t
    p += c0.take(k, mode="clip")
    return p


def erf(z: F64) -> F64:
    """The error function, elementwise, to ≤ 1.1e-14 absolute, in numpy (no scipy:
    importing scipy.special costs ~0.2 s per run); odd, NaN for NaN, ±1 for ±inf."""
    x = np.asarray(z, dtype=np.float64)
    if x.ndim != 1:
        return erf(x.ravel()).reshape(x.shape)
    with np.errstate(invalid="ignore"):
        out: F64 = blockwise(lambda b: np.copysign(_erf_nonneg(np.abs(b)), b), x)
    return out


def _confidence(d: F64, sigma: F64) -> F64:
    z = np.abs(d) / (sigma * math.sqrt(2.0))
    out: F64 = np.where(np.isnan(d), np.nan, np.where(sigma > 0, 0.5 * (1.0 + _erf_nonneg(z)), 1.0))
    return out


def confidence(d: F64, sigma: F64) -> F64:
    """Φ(|D|/σ_D): 1 where σ_D = 0 (no noise), 0.5 on the boundary, NaN where D is."""
    with np.errstate(all="ignore"):
        out: F64 = blockwise(_confidence, d, sigma)
    return out


def _calls_kernel(
    epsilon: float, firm_k: float, uncertain_k: float
) -> Callable[[F64, F64, F64, F64], tuple[F64, Mask, Mask]]:
    """The per-block function of :func:`verdict_calls`: (ε_d, ε_n, σ_D, Q_s) → the calls."""

    def kernel(ed: F64, en: F64, sg: F64, qs: F64) -> tuple[F64, Mask, Mask]:
        d = _decision(ed, en, epsilon)
        conf = _confidence(d, sg)
        ad = np.abs(d)
        firm = ad >= firm_k * sg
        if uncertain_k > 0:
            uncertain = ~np.isnan(qs) & ~(ad >= uncertain_k * sg)
        else:
            uncertain = np.zeros(ed.shape, dtype=bool)
        return conf, firm, uncertain

    return kernel


def verdict_calls(
    eps_d: F64,
    eps_n: F64,
    sigma: F64,
    q_s: F64,
    epsilon: float,
    firm_k: float,
    uncertain_k: float,
) -> tuple[F64, Mask, Mask]:
    """What the noise σ_D does to the calls, in one pass (D never full length):

    - the confidence Φ(|D|/σ_D) (:func:`confidence`);
    - ``firm``: |D| ≥ ``firm_k``·σ_D, a call beyond the noise;
    - ``uncertain``: a call (Q_s not NaN) with |D| < ``uncertain_k``·σ_D (or σ_D
      NaN), none when ``uncertain_k`` is 0.
    """
    kernel = _calls_kernel(epsilon, firm_k, uncertain_k)
    with np.errstate(all="ignore"):
        out: tuple[F64, Mask, Mask] = blockwise(
            kernel, eps_d, eps_n, sigma, q_s, dtypes=(np.float64, bool, bool)
        )
    return out


def verdict(
    signals: Signals,
    forces: AxleForces,
    vehicle: Vehicle,
    noise: NoiseEstimate,
    derivative_window_s: float,
    eps_d: F64,
    eps_n: F64,
    q_s: F64,
    epsilon: float,
    firm_k: float,
    uncertain_k: float,
) -> tuple[F64, Mask, Mask] | None:
    """:func:`verdict_calls` of :func:`verdict_sigma` in one pass, σ_D never full
    length either: the confidence, ``firm`` and ``uncertain`` per sample, or None
    on a clean log (as :func:`verdict_sigma`)."""
    found = _sigma_kernel(signals, forces, vehicle, noise, derivative_window_s, epsilon)
    if found is None:
        return None
    sigma_kernel, inputs = found
    calls = _calls_kernel(epsilon, firm_k, uncertain_k)
    m = len(inputs)

    def kernel(*cols: F64) -> tuple[F64, Mask, Mask]:
        return calls(cols[m], cols[m + 1], sigma_kernel(*cols[:m]), cols[m + 2])

    with np.errstate(all="ignore"):
        out: tuple[F64, Mask, Mask] = blockwise(
            kernel, *inputs, eps_d, eps_n, q_s, dtypes=(np.float64, bool, bool)
        )
    return out


def verdict_sigma(
    signals: Signals,
    forces: AxleForces,
    vehicle: Vehicle,
    noise: NoiseEstimate,
    derivative_window_s: float,
    epsilon: float,
) -> F64 | None:
    """σ_D per sample, or None when no input channel is noisy and every
    tolerance of ``vehicle`` is 0 (every verdict stands). ``signals`` are the conditioned inputs (their
    ``provenance.derive.lowpass`` says which low-pass they went through)."""
    found = _sigma_kernel(signals, forces, vehicle, noise, derivative_window_s, epsilon)
    if found is None:
        return None
    kernel, inputs = found
    # one pass: σ_εn, σ_εd and σ_D of a block at a time, no full-length temporary
    with np.errstate(all="ignore"):
        out: F64 = blockwise(kernel, *inputs)
    return out


def _sigma_kernel(
    signals: Signals,
    forces: AxleForces,
    vehicle: Vehicle,
    noise: NoiseEstimate,
    derivative_window_s: float,
    epsilon: float,
) -> tuple[Callable[..., F64], list[F64]] | None:
    """The per-block function of :func:`verdict_sigma` and the arrays it takes
    (None: a clean log with no tolerances)."""
    tol = vehicle.tolerances
    noisy = noise.noisy and noise.rate_hz > 0
    if not noisy and not tol.any:
        return None
    gain = NoiseGain(0.0, 0.0)
    if noisy:
        gain = noise_gain(noise.rate_hz, lowpass_cutoff(signals.provenance), derivative_window_s)

    def sd(name: str, deriv: bool = False) -> float:
        c = noise.channels.get(name)
        raw = 0.0 if c is None else c.sigma
        return raw * (gain.derivative if deriv else gain.value)

    a, b = vehicle.a, vehicle.b
    s_a = tol.cg_position * vehicle.wheelbase  # the c.g.'s error [m]
    u, r = signals.get("u"), signals.get("yaw_rate")
    s_r = math.hypot(sd("yaw_rate"), tol.yaw_rate_bias)
    s_n = (math.hypot(sd("steer"), tol.steer_offset), sd("v"), s_r, tol.sideslip)
    ed_kernel: Callable[[F64, F64], F64]
    if forces.accelerations is not None:  # forces from a_y and ṙ
        logged = forces.details
        s_racc = sd("yaw_acc") if logged.get("yaw_acc") == "logged" else sd("yaw_rate", True)
        if logged.get("ay") == "logged":
            s_ay = math.hypot(sd("ay"), tol.ay_bias)
        else:  # a_y = dV/dt + U·r: kinematic, no bank; the gyro's zero enters through r
            s_ay = math.hypot(sd("v", True), _median_speed(u) * s_r)
        ed_inputs = forces.accelerations
        consts = _accel_constants(vehicle)
        izz_share = tol.yaw_inertia
        k_a = 2.0 * (b - a) * vehicle.mass

        def ed_kernel(ay: F64, racc: F64) -> F64:
            return _sigma_eps_d_accel(ay, racc, *consts, s_ay, s_racc, izz_share, s_a, k_a)

    else:
        if forces.method == "logged":
            s_f, s_r = sd("fy_front"), sd("fy_rear")
        else:  # per wheel: the two wheels of an axle add
            s_f, s_r = math.hypot(sd("fy_fl"), sd("fy_fr")), math.hypot(sd("fy_rl"), sd("fy_rr"))
        ed_inputs = (forces.front, forces.rear)

        def ed_kernel(ff: F64, fr: F64) -> F64:
            return _sigma_eps_d_forces(ff, fr, a, b, s_f, s_r, s_a)

    def kernel(steer: F64, u: F64, v: F64, r: F64, x1: F64, x2: F64) -> F64:
        s_en = _sigma_eps_n(steer, u, v, r, a, b, *s_n)
        return _sigma_decision(ed_kernel(x1, x2), s_en, epsilon)

    return kernel, [signals.get("steer"), u, signals.get("v"), r, *ed_inputs]


def _median_speed(u: F64) -> float:
    """``float(np.nanmedian(np.abs(u)))``; on a long log counted block by block
    (:func:`yawq.blocks.median`), without the copy of |u|. NaN if u is all NaN."""
    size = 2 * BLOCK
    if u.size <= 2 * SAMPLE_BLOCKS * size:
        au = np.abs(u)
        au = au[~np.isnan(au)]
        return float(np.median(au, overwrite_input=True)) if au.size else math.nan

    def part(i: int) -> F64:
        b = np.abs(u[i * size : (i + 1) * size])
        out: F64 = b[~np.isnan(b)]
        return out

    return median(part, -(-u.size // size))
