"""Per-sample uncertainty of the verdict, from the noise estimated in the log.

The state is decided by D = |ε_d − ε_n| − ε·|ε_n| (over or under when
D > 0, neutral when D ≤ 0; ``docs/method.md`` § 5). The white noise of
each input (:mod:`yawq.noise`), after the low-pass the analysis applied,
is propagated to first order through ε_d and ε_n to a standard deviation
σ_D; where |D| < k·σ_D the verdict is within the noise and
the sample is ``undefined`` with reason ``uncertain``
(``Options.uncertain_k``, default 1; ``docs/method.md`` § 12). ``confidence`` = Φ(|D|/σ_D), the probability
that the noise did not flip the call (1 on a clean log).

Filtered white noise (zero-phase Butterworth of order 2, applied forward
and backward, cut-off f_c, sampling rate f_s) keeps the share
2·c₀·f_c/f_s of its variance, c₀ = ∫|H|² = 3π/(8√2); its derivative has
variance σ²·2·(2π)²·c₂·f_c³/f_s, c₂ = π/(8√2). Unfiltered, a derivative
is the Savitzky–Golay one, whose noise gain is the norm of its weights.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .arrays import F64
from .filters import sg_coeffs
from .forces import AxleForces
from .noise import NoiseEstimate
from .signals import Signals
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


def sigma_eps_n(
    steer: F64, u: F64, v: F64, r: F64, a: float, b: float, s_d: float, s_v: float, s_r: float
) -> F64:
    """σ of ε_n = (α_f − α_r)/(α_f + α_r) from σ of δ, V and r (first order)."""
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
    """σ of ε_d = (a·F_f − b·F_r)/(a·F_f + b·F_r) from σ of the axle forces."""
    with np.errstate(all="ignore"):
        m2 = (a * ff + b * fr) ** 2
        out: F64 = np.sqrt((2 * a * b * fr / m2 * s_f) ** 2 + (2 * a * b * ff / m2 * s_r) ** 2)
    return out


def sigma_eps_d_accel(ay: F64, racc: F64, vehicle: Vehicle, s_ay: float, s_racc: float) -> F64:
    """σ of ε_d = I·ṙ / M, M = (2ab·m·a_y + (b − a)·I·ṙ)/l, from σ of a_y and ṙ."""
    m, izz, a, b, wb = vehicle.mass, vehicle.yaw_inertia, vehicle.a, vehicle.b, vehicle.wheelbase
    k = 2 * a * b * m / wb
    with np.errstate(all="ignore"):
        mom = k * ay + (b - a) * izz * racc / wb
        m2 = mom * mom
        out: F64 = np.sqrt((izz * k * ay / m2 * s_racc) ** 2 + (izz * racc * k / m2 * s_ay) ** 2)
    return out


def decision(eps_d: F64, eps_n: F64, epsilon: float) -> F64:
    """D = |ε_d − ε_n| − ε·|ε_n|: > 0 over / under, ≤ 0 neutral."""
    out: F64 = np.abs(eps_d - eps_n) - epsilon * np.abs(eps_n)
    return out


def sigma_decision(s_ed: F64, s_en: F64, epsilon: float) -> F64:
    """σ_D, the errors of ε_d and ε_n taken as independent (a white-noise value
    and its derivative at one instant are uncorrelated)."""
    out: F64 = np.sqrt(s_ed**2 + ((1.0 + epsilon) * s_en) ** 2)
    return out


def confidence(d: F64, sigma: F64) -> F64:
    """Φ(|D|/σ_D): 1 where σ_D = 0 (no noise), 0.5 on the boundary, NaN where D is."""
    from scipy.special import erf

    with np.errstate(all="ignore"):
        z = np.abs(d) / (sigma * math.sqrt(2.0))
        out: F64 = np.where(np.isnan(d), np.nan, np.where(sigma > 0, 0.5 * (1.0 + erf(z)), 1.0))
    return out


def verdict_sigma(
    signals: Signals,
    forces: AxleForces,
    vehicle: Vehicle,
    noise: NoiseEstimate,
    derivative_window_s: float,
    epsilon: float,
) -> F64 | None:
    """σ_D per sample, or None when no input channel is noisy (a clean log:
    every verdict stands). ``signals`` are the conditioned inputs (their
    ``provenance.derive.lowpass`` says which low-pass they went through)."""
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
    if forces.accelerations is not None:  # forces from a_y and ṙ
        logged = forces.details
        s_racc = sd("yaw_acc") if logged.get("yaw_acc") == "logged" else sd("yaw_rate", True)
        if logged.get("ay") == "logged":
            s_ay = sd("ay")
        else:  # a_y = dV/dt + U·r
            s_ay = math.hypot(sd("v", True), float(np.nanmedian(np.abs(u))) * sd("yaw_rate"))
        ay, racc = forces.accelerations
        s_ed = sigma_eps_d_accel(ay, racc, vehicle, s_ay, s_racc)
    elif forces.method == "logged":
        s_ed = sigma_eps_d_forces(forces.front, forces.rear, a, b, sd("fy_front"), sd("fy_rear"))
    else:  # per wheel: the two wheels of an axle add
        s_f, s_r = math.hypot(sd("fy_fl"), sd("fy_fr")), math.hypot(sd("fy_rl"), sd("fy_rr"))
        s_ed = sigma_eps_d_forces(forces.front, forces.rear, a, b, s_f, s_r)
    return sigma_decision(s_ed, s_en, epsilon)
