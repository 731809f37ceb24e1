"""Classic handling metrics (ISO 7401 step, SAE J266 / ISO 4138 under-steer
gradient) against the linear bicycle model's analytic values.

The oracle is independent of ``yawq.sim``'s discrete recursion: the
continuous-time solution of ẋ = A·x + B·δ in closed form (matrix exponential
at arbitrary instants), with crossing and peak instants found by root
finding (brentq to 1e-13 s).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq
from scipy.signal import savgol_coeffs

from yawq.metrics import (
    AUTO_SMOOTH_S,
    GradientOptions,
    StepOptions,
    assess_classic,
    find_step,
    fit_understeer_gradient,
    measure_step_response,
)
from yawq.report import classic_json
from yawq.samples import table1_vehicle
from yawq.signals import Signals
from yawq.sim import Manoeuvre, simulate, state_matrices
from yawq.vehicle import G, Vehicle

from .conftest import sim

AMP = 0.02  # rad, the paper's step


# ---------------------------------------------------------------------------
# the analytic oracle


class Analytic:
    """Continuous response r(t), ṙ(t) to δ = amp·clip((t − t_on)/rise, 0, 1).

    rise = 0 is an ideal step at t_on. Unit step response
    X(τ) = (e^{Aτ} − I)·A⁻¹·b; unit ramp response (its integral)
    R(τ) = (A⁻¹(e^{Aτ} − I) − τ·I)·A⁻¹·b; a ramp of duration T is
    (amp/T)·(R(τ) − R(τ − T)).
    """

    def __init__(self, v: Vehicle, u: float, amp: float = AMP, t_on: float = 0.0,
                 rise: float = 0.0) -> None:  # fmt: skip
        A, B = state_matrices(v, u)
        self.A, self.b, self.Ai = A, B[:, 0], np.linalg.inv(A)
        self.amp, self.t_on, self.rise = amp, t_on, rise
        self.r_ss = float(-(self.Ai @ self.b)[1] * amp)
        self.t0 = t_on + rise / 2  # 50 % steer

    def _step(self, tau: float) -> np.ndarray:
        if tau <= 0:
            return np.zeros(2)
        return (expm(self.A * tau) - np.eye(2)) @ self.Ai @ self.b

    def _ramp(self, tau: float) -> np.ndarray:
        if tau <= 0:
            return np.zeros(2)
        return (self.Ai @ (expm(self.A * tau) - np.eye(2)) - tau * np.eye(2)) @ self.Ai @ self.b

    def x(self, t: float) -> np.ndarray:
        tau = t - self.t_on
        if self.rise == 0:
            return self.amp * self._step(tau)
        return self.amp / self.rise * (self._ramp(tau) - self._ramp(tau - self.rise))

    def r(self, t: float) -> float:
        return float(self.x(t)[1])

    def rdot(self, t: float) -> float:
        s = (t - self.t_on) / self.rise if self.rise else float(t >= self.t_on)
        return float((self.A @ self.x(t) + self.b * self.amp * min(max(s, 0.0), 1.0))[1])

    def _root(self, f, lo: float, hi: float) -> float:  # type: ignore[no-untyped-def]
        grid = np.linspace(lo, hi, 1501)
        vals = np.array([f(t) for t in grid])
        i = int(np.flatnonzero(vals >= 0)[0])
        return float(brentq(f, grid[i - 1], grid[i], xtol=1e-13))

    def response_time(self) -> float:
        """From t0 to r = 0.9·r_ss [s]."""
        start = self.t_on + 1e-9
        return self._root(lambda t: self.r(t) - 0.9 * self.r_ss, start, start + 3.0) - self.t0

    def peak(self) -> tuple[float, float]:
        """(peak response time [s] from t0, overshoot [-]) from ṙ = 0."""
        start = self.t_on + self.rise + 1e-6
        tp = self._root(lambda t: -self.rdot(t), start, start + 3.0)
        return tp - self.t0, self.r(tp) / self.r_ss - 1.0


def step_log(kind: str, speed: float = 10.0, rise: float = 0.05, t_on: float = 1.0,
             duration: float = 8.0, rate: float = 200.0, izz: float = 2000.0,
             amp: float = AMP) -> tuple[Vehicle, Signals]:  # fmt: skip
    """A straight run, then a steer ramp of ``rise`` s from t_on (0: a jump at the
    sample t_on), simulated exactly (first-order hold of the sampled trace)."""
    v = table1_vehicle(kind, izz)
    man = Manoeuvre(speed=speed, steer="trace", duration=duration, rate=rate)
    t = np.arange(round(duration * rate) + 1) / rate
    d = amp * np.clip((t - t_on) / rise, 0, 1) if rise > 0 else amp * (t >= t_on - 1e-12)
    return v, simulate(v, man, steer=d)


def metrics_of(s: Signals, t0: float | None = None):  # type: ignore[no-untyped-def]
    c = s.channels
    info = find_step(s.time, c["steer"], StepOptions(), t0=t0).step
    assert info is not None
    return info, measure_step_response(s.time, c["steer"], c["yaw_rate"], c["u"], info)


def classic_metrics(s: Signals, v: Vehicle, declared_step_t0: float | None = None):  # type: ignore[no-untyped-def]
    """The summary's ``classic`` entry of the log ``s``."""
    return classic_json(assess_classic(s, v, declared_step_t0))


def declared(s: Signals):  # type: ignore[no-untyped-def]
    """Metrics of a ``sim()`` step log: the step is at t = 0, from straight running."""
    return metrics_of(s, t0=0.0)[1]


def gain_oracle(v: Vehicle, u: float) -> float:
    """r/δ = u/(l + K_us·u²/g), K_us in rad per g (docs/method.md § 4)."""
    assert v.k_us is not None
    return u / (v.wheelbase + v.k_us * u * u / G)


# ---------------------------------------------------------------------------
# ISO 7401 step metrics


GAIN_CASES = [("under", 10.0), ("under", 20.0), ("under", 30.0), ("over", 10.0),
              ("neutral", 10.0), ("neutral", 30.0)]  # fmt: skip


@pytest.mark.parametrize(("kind", "speed"), GAIN_CASES)
def test_steady_state_yaw_rate_gain(kind: str, speed: float) -> None:
    # The exact discretisation is exact for a step: the only error left is the
    # transient remaining in the steady window (6.4-8 s), e^{-λ·6.4} < 3e-9 for
    # the slowest mode here (λ = 2.5 /s, neutral at 30 m/s), and rounding.
    v, s = sim(kind, speed=speed, duration=8.0)
    m = declared(s)
    assert m.settled
    assert m.yaw_rate_gain == pytest.approx(gain_oracle(v, speed), rel=1e-6)
    assert m.steady_window == pytest.approx((6.4, 8.0))


def test_gain_with_a_configured_window_and_the_over_vehicle_above_neutral() -> None:
    v, s = sim("over", duration=8.0)
    c = s.channels
    opts = StepOptions(steady_window_s=2.0)
    info = find_step(s.time, c["steer"], opts, t0=0.0).step
    assert info is not None
    m = measure_step_response(s.time, c["steer"], c["yaw_rate"], c["u"], info, opts)
    assert m.steady_window == (6.0, 8.0)
    assert m.yaw_rate_gain == pytest.approx(gain_oracle(v, 10.0), rel=1e-6)
    # over-steer: more yaw-rate gain than the neutral u/l
    assert (
        m.yaw_rate_gain > 10.0 / v.wheelbase > declared(sim("under", duration=8.0)[1]).yaw_rate_gain
    )


CASES = [("under", 10.0, 1280.0), ("under", 10.0, 1600.0), ("under", 10.0, 2000.0),
         ("under", 20.0, 1280.0), ("under", 30.0, 2000.0), ("over", 10.0, 2000.0),
         ("neutral", 10.0, 2000.0)]  # fmt: skip


@pytest.mark.parametrize("rate", [1000.0, 200.0, 100.0])
@pytest.mark.parametrize(("kind", "speed", "izz"), CASES)
def test_response_times_against_the_analytic_step_response(
    kind: str, speed: float, izz: float, rate: float
) -> None:
    # Linear interpolation of the 90 % crossing errs by about dt²·|r''|/(8·|r'|);
    # measured ≤ 0.012 dt at 100 Hz, ≤ 0.007 dt at 200 Hz, ≤ 0.001 dt at 1 kHz.
    # The parabolic peak vertex errs by O(dt²·r'''/r''): measured ≤ 0.035 dt.
    v, s = sim(kind, izz=izz, speed=speed, duration=8.0, rate=rate)
    dt = 1.0 / rate
    m = declared(s)
    oracle = Analytic(v, speed)
    assert m.response_time is not None
    assert abs(m.response_time - oracle.response_time()) <= 0.02 * dt
    if kind == "under":  # complex eigenvalues: a yaw-rate peak
        tp, overshoot = oracle.peak()
        assert m.peak_response_time is not None
        assert abs(m.peak_response_time - tp) <= 0.05 * dt
        assert m.overshoot == pytest.approx(overshoot, abs=1e-5)
        assert m.yaw_rate_peak == pytest.approx(oracle.r_ss * (1 + overshoot), rel=1e-5)
    else:  # real eigenvalues (over at 10 m/s, neutral): monotone, no peak
        assert m.overshoot == 0.0
        assert m.peak_response_time is None
        assert any("no yaw-rate peak" in n for n in m.notes)


def test_lower_yaw_inertia_responds_faster() -> None:
    ms = [declared(sim("under", izz=izz, duration=8.0)[1]) for izz in (1280.0, 1600.0, 2000.0)]
    times = [m.response_time for m in ms]
    peaks = [m.peak_response_time for m in ms]
    assert times[0] < times[1] < times[2]  # ≈ 0.149, 0.183, 0.224 s
    assert peaks[0] < peaks[1] < peaks[2]
    # the steady state does not depend on I_zz
    assert ms[0].yaw_rate_gain == pytest.approx(ms[2].yaw_rate_gain, rel=1e-9)


@pytest.mark.parametrize(
    ("kind", "speed", "izz", "lo", "hi"),
    [
        ("under", 10.0, 2000.0, 5e-4, 2e-3),  # barely: analytic 0.092 %
        ("under", 20.0, 2000.0, 0.04, 0.07),  # analytic 5.4 %
        ("under", 30.0, 2000.0, 0.15, 0.25),  # analytic 19.9 %
        ("under", 30.0, 4000.0, 0.05, 0.12),  # analytic 9.0 %
    ],
)
def test_overshoot_of_the_underdamped_cases(
    kind: str, speed: float, izz: float, lo: float, hi: float
) -> None:
    v, s = sim(kind, izz=izz, speed=speed, duration=8.0)
    m = declared(s)
    _, overshoot = Analytic(v, speed).peak()
    assert lo < overshoot < hi
    assert m.overshoot == pytest.approx(overshoot, abs=1e-6)


@pytest.mark.parametrize(
    ("kind", "izz"),
    [("over", 2000.0), ("over", 1280.0), ("neutral", 2000.0), ("under", 4000.0)],
)
def test_no_overshoot_of_the_heavily_damped_cases(kind: str, izz: float) -> None:
    # over and neutral at 10 m/s have real eigenvalues; the under vehicle with
    # I_zz = 4000 kg m² at 10 m/s overshoots by 6e-11, below min_overshoot 1e-4
    v, s = sim(kind, izz=izz, duration=8.0)
    m = declared(s)
    assert m.overshoot == 0.0
    assert m.peak_response_time is None and m.yaw_rate_peak is None
    assert m.response_time == pytest.approx(Analytic(v, 10.0).response_time(), abs=2e-5)


def test_log_ending_before_settling_gives_none_with_a_reason() -> None:
    v, s = step_log("under", duration=1.3)  # step at 1.0-1.05 s: 0.28 s of response
    info, m = metrics_of(s)
    assert info.t0 == pytest.approx(1.025)
    assert not m.settled
    assert m.response_time is None and m.overshoot is None and m.yaw_rate_gain is None
    assert m.yaw_rate_steady is None and m.peak_response_time is None
    assert any("not steady" in n for n in m.notes)
    out = classic_metrics(s, v)["step"]
    assert out["settled"] is False and out["response_time_s"] is None


def test_unstable_over_steer_above_the_critical_speed_is_not_settled() -> None:
    # over-steer critical speed sqrt(g·l/|K_us|) ≈ 19.7 m/s: at 30 m/s the yaw rate diverges
    v, s = sim("over", speed=30.0, duration=3.0)
    assert math.sqrt(G * v.wheelbase / -v.k_us) < 30.0  # type: ignore[operator]
    m = declared(s)
    assert not m.settled and m.yaw_rate_gain is None


# ---------------------------------------------------------------------------
# step detection


@pytest.mark.parametrize("rate", [1000.0, 200.0])
@pytest.mark.parametrize("rise", [0.05, 0.1])
def test_step_detected_at_the_50_percent_steer(rate: float, rise: float) -> None:
    # the sampled trace is piecewise linear with corners on samples, so the
    # interpolated 10/50/90 % crossings are exact
    _, s = step_log("under", rise=rise, rate=rate)
    info = find_step(s.time, s.channels["steer"], StepOptions()).step
    assert info is not None and not info.declared
    assert info.t0 == pytest.approx(1.0 + rise / 2, abs=1e-9)
    assert info.rise_time == pytest.approx(0.8 * rise, abs=1e-9)
    assert info.steer_initial == 0.0
    assert info.steer_final == pytest.approx(AMP, abs=1e-15)
    assert info.hold_end < 1.0 + 0.05 * rise + 1e-9


def test_one_sample_step_and_a_negative_step() -> None:
    # a jump at the sample t = 1 s is (first-order hold) a ramp over the interval before it
    _, s = step_log("under", rise=0.0, amp=-0.03)
    info = find_step(s.time, s.channels["steer"], StepOptions()).step
    assert info is not None
    assert info.t0 == pytest.approx(1.0 - 0.5 / 200.0, abs=1e-12)
    assert info.steer_step == pytest.approx(-0.03)
    c = s.channels
    m = measure_step_response(s.time, c["steer"], c["yaw_rate"], c["u"], info)
    assert m.yaw_rate_gain > 0  # a ratio: the sign of the step does not matter


@pytest.mark.parametrize(("kind", "speed"), [("under", 10.0), ("under", 30.0), ("over", 10.0)])
def test_detected_step_metrics_against_the_analytic_ramp_step(kind: str, speed: float) -> None:
    # ISO 7401 timing from the 50 % steer instant of a 0.1 s steer rise
    rate, rise = 200.0, 0.1
    v, s = step_log(kind, speed=speed, rise=rise, rate=rate)
    info, m = metrics_of(s)
    oracle = Analytic(v, speed, t_on=1.0, rise=rise)
    assert info.t0 == pytest.approx(oracle.t0, abs=1e-9)
    assert abs(m.response_time - oracle.response_time()) <= 0.02 / rate
    assert m.yaw_rate_gain == pytest.approx(oracle.r_ss / AMP, rel=1e-6)
    if kind == "under":
        tp, overshoot = oracle.peak()
        assert abs(m.peak_response_time - tp) <= 0.05 / rate
        assert m.overshoot == pytest.approx(overshoot, abs=1e-5)


def test_sine_is_not_a_step() -> None:
    v, s = sim("under", "sine", duration=4.0, rate=200.0)
    found = find_step(s.time, s.channels["steer"], StepOptions())
    assert found.step is None and found.reason is not None
    assert found.reason.startswith("no step")
    out = classic_metrics(s, v)
    assert out["step"] is None
    assert any(n.startswith("no step") for n in out["notes"])


@pytest.mark.parametrize(
    "steer",
    [
        lambda t: 0.02 * np.clip((t - 1.0) / 3.0, 0, 1),  # a slow ramp (rise 2.4 s)
        lambda t: 0.02 * ((t >= 1.0) & (t < 3.0)),  # a pulse: no final hold
        lambda t: 0.001 * (t >= 1.0),  # smaller than min_step
        lambda t: 0.02 * (t >= 0.05),  # initial hold shorter than min_hold_s
        lambda t: np.full_like(t, 0.02),  # constant (a sim() step log: declare it)
    ],
)
def test_not_a_step(steer) -> None:  # type: ignore[no-untyped-def]
    t = np.arange(0, 6.0, 0.005)
    found = find_step(t, steer(t), StepOptions())
    assert found.step is None and found.reason


def test_declared_step_at_the_log_start() -> None:
    _, s = sim("under")
    info = find_step(s.time, s.channels["steer"], StepOptions(), t0=0.0).step
    assert info is not None and info.declared
    assert (info.t0, info.steer_initial, info.rise_time) == (0.0, 0.0, None)
    assert info.steer_final == pytest.approx(AMP)
    assert any("starts at the declared step" in n for n in info.notes)
    # a declared step inside a log takes the steer before t0 as initial
    _, s2 = step_log("under", rise=0.0)
    info2 = find_step(s2.time, s2.channels["steer"], StepOptions(), t0=1.0).step
    assert info2 is not None and info2.steer_initial == 0.0


@pytest.mark.parametrize(("kind", "speed"), [("under", 10.0), ("under", 30.0), ("over", 10.0)])
def test_noisy_step(kind: str, speed: float) -> None:
    # 200 Hz, Gaussian noise (fixed seed): steer σ = 1e-4 rad (0.5 % of the step),
    # yaw rate σ = 1e-3 rad/s (0.9-1.5 % of the response; ≈ 0.06 °/s).
    # Tolerances from the noise: t0 within 1 ms (0.2 sample); the gain within
    # 0.5 % (r_0, δ_0 medians of 200 samples, r_ss, δ_ss means of 280); T_r
    # within 4·σ_s/ṙ(T_r) + 1 ms, σ_s the noise left after the automatic 0.1 s
    # Savitzky-Golay filter (a level crossing moves by noise/slope); overshoot
    # within 4·σ_s/Δr (a maximum of noisy samples is biased up); T_p within
    # 0.1 s (the peak is flat: ṙ = 0 there); no spurious peak where there is none.
    rate, sr = 200.0, 1e-3
    v, s = step_log(kind, speed=speed, rate=rate)
    rng = np.random.default_rng(20240607)
    c = dict(s.channels)
    c["steer"] = c["steer"] + rng.normal(0.0, 1e-4, len(s))
    c["yaw_rate"] = c["yaw_rate"] + rng.normal(0.0, sr, len(s))
    noisy = Signals(time=s.time, channels=c, source="noisy")
    oracle = Analytic(v, speed, t_on=1.0, rise=0.05)
    info, m = metrics_of(noisy)
    assert abs(info.t0 - oracle.t0) <= 1e-3
    assert m.settled
    # MAD estimate from ~480 second differences: standard error ≈ 7 %
    assert m.yaw_rate_noise == pytest.approx(sr, rel=0.2)
    assert m.smoothing_s == pytest.approx(AUTO_SMOOTH_S, abs=1.0 / rate)  # odd: 21 samples
    w = round(AUTO_SMOOTH_S * rate) | 1
    sigma_s = sr * math.sqrt(float(np.sum(savgol_coeffs(w, 3) ** 2)))
    tr = oracle.response_time()
    assert abs(m.response_time - tr) <= 4 * sigma_s / oracle.rdot(oracle.t0 + tr) + 1e-3
    assert m.yaw_rate_gain == pytest.approx(oracle.r_ss / AMP, rel=5e-3)
    if speed > 20:
        tp, overshoot = oracle.peak()
        assert m.overshoot == pytest.approx(overshoot, abs=4 * sigma_s / oracle.r_ss)
        assert abs(m.peak_response_time - tp) <= 0.1
    else:  # over: none; under at 10 m/s: 0.09 %, below the noise (5 σ_s/Δr ≈ 3 %)
        assert m.overshoot == 0.0 and m.peak_response_time is None


# ---------------------------------------------------------------------------
# SAE J266 / ISO 4138 under-steer gradient


def k_ref_deg(v: Vehicle) -> float:
    assert v.k_us is not None
    return math.degrees(v.k_us)  # rad per g → deg per g


@pytest.mark.parametrize("kind", ["under", "neutral", "over"])
def test_understeer_gradient_from_a_slow_ramp(kind: str) -> None:
    # 0 → 0.06 rad in 20 s at 10 m/s (a_y up to 2-3 m/s²). On a steady ramp
    # δ − l·r/u and a_y are both affine in time (each lags by a constant), so
    # the fit with an intercept recovers K_us exactly; what remains is the
    # start-up transient at the first selected samples: measured ≤ 2.1e-7 deg/g.
    v, s = sim(kind, "ramp", ramp_time=20.0, duration=20.0, amplitude=0.06, rate=200.0)
    c = s.channels
    args = (c["steer"], c["yaw_rate"], c["u"], c["ay"], v.wheelbase)
    ug = fit_understeer_gradient(*args, GradientOptions(), time=s.time).gradient
    assert ug is not None
    assert ug.k_deg_per_g == pytest.approx(k_ref_deg(v), abs=1e-6)
    assert ug.k_rad_per_g == pytest.approx(v.k_us, abs=1e-8)
    assert ug.samples > 2500 and abs(ug.ay_min) >= 0.5 and abs(ug.ay_max) <= 4.0
    assert ug.ay_source == "ay"
    if kind == "neutral":
        assert abs(ug.k_deg_per_g) < 1e-6
        assert ug.r_squared is None  # δ − l·r/u is constant: R² is 0/0
    else:
        assert ug.r_squared == pytest.approx(1.0, abs=1e-9)
    assert (ug.k > 0) == (kind == "under")


@pytest.mark.parametrize("kind", ["under", "neutral", "over"])
def test_understeer_gradient_ramp_and_hold_lag_bias(kind: str) -> None:
    # With a 5 s hold after the ramp (the suggested ramp_time=20, duration=25)
    # the hold samples are steady (lag 0) but the ramp samples lag: the classic
    # fit is biased low by 0.086 (under), 0.095 (neutral), 0.108 (over) deg/g
    # at δ̇ = 0.003 rad/s (≈ 3-5 % of |K_us|; 0.03-0.04 deg/g at 0.0015 rad/s).
    # The transient-corrected fit (δ − l·r/u = K_us·a_y/g + (I_zz/l)(1/C_f + 1/C_r)·ṙ
    # holds exactly) removes it: 2e-4 deg/g with ṙ from differentiating r, to
    # rounding with the logged yaw_acc.
    v, s = sim(kind, "ramp", ramp_time=20.0, duration=25.0, amplitude=0.06, rate=200.0)
    c = s.channels
    args = (c["steer"], c["yaw_rate"], c["u"], c["ay"], v.wheelbase)
    ref = k_ref_deg(v)
    classic = fit_understeer_gradient(*args, GradientOptions(), time=s.time).gradient
    assert classic is not None
    assert -0.12 <= classic.k_deg_per_g - ref <= -0.05
    with_term = GradientOptions(yaw_acc_term=True)
    corrected = fit_understeer_gradient(*args, with_term, time=s.time).gradient
    assert corrected is not None
    assert corrected.k_deg_per_g == pytest.approx(ref, abs=1e-3)
    exact = fit_understeer_gradient(*args, with_term, time=s.time, yaw_acc=c["yaw_acc"]).gradient
    assert exact is not None
    assert exact.k_deg_per_g == pytest.approx(ref, abs=1e-9)


def test_understeer_gradient_without_ay_uses_u_r() -> None:
    # on the steady ramp u·r = a_y − V̇ with V̇ constant: still affine, still exact
    v, s = sim("under", "ramp", ramp_time=20.0, duration=20.0, amplitude=0.06, rate=200.0)
    del s.channels["ay"]
    out = classic_metrics(s, v)
    ug = out["understeer_gradient"]
    assert ug["ay_source"] == "u*yaw_rate"
    assert ug["k_us_deg_per_g"] == pytest.approx(k_ref_deg(v), abs=1e-6)
    assert any("a_y = u·r" in n for n in out["notes"])
    assert out["step"] is None  # a 20 s ramp is not a step


def test_understeer_gradient_none_without_quasi_steady_samples() -> None:
    v, s = sim("under", "sine", duration=4.0, rate=200.0)  # a_y ≤ 0.7 m/s², never steady
    c = s.channels
    args = (c["steer"], c["yaw_rate"], c["u"], c["ay"], v.wheelbase)
    fit = fit_understeer_gradient(*args, GradientOptions(min_ay=1.0), time=s.time)
    assert fit.gradient is None and fit.reason is not None and "quasi-steady" in fit.reason
    with pytest.raises(ValueError, match="time or yaw_acc"):
        fit_understeer_gradient(*args, GradientOptions())


# ---------------------------------------------------------------------------
# the JSON dict


def test_classic_metrics_json_shape() -> None:
    v, s = sim("under", speed=30.0, duration=8.0)
    out = classic_metrics(s, v, declared_step_t0=0.0)
    text = json.dumps(out, allow_nan=False)  # JSON-able, no NaN
    assert json.loads(text) == out
    assert set(out) == {"standards", "step", "understeer_gradient", "vehicle_k_us_deg_per_g",
                        "notes"}  # fmt: skip
    st = out["step"]
    for key in ("t0_s", "response_time_s", "peak_response_time_s", "overshoot_fraction",
                "yaw_rate_gain_per_s", "steer_rise_time_s", "yaw_rate_steady_rad_per_s",
                "steady_window_s", "speed_m_per_s", "notes", "declared", "detected"):  # fmt: skip
        assert key in st
    assert st["declared"] is True and st["detected"] is False
    assert st["yaw_rate_gain_per_s"] == pytest.approx(gain_oracle(v, 30.0), rel=1e-6)
    assert st["overshoot_fraction"] == pytest.approx(Analytic(v, 30.0).peak()[1], abs=1e-6)
    assert out["vehicle_k_us_deg_per_g"] == pytest.approx(k_ref_deg(v))
    ug = out["understeer_gradient"]
    # a step log has one steady a_y: fitted through the origin, close to K_us
    assert ug["intercept_rad"] is None
    assert ug["k_us_deg_per_g"] == pytest.approx(k_ref_deg(v), rel=0.02)
    assert ug["k_us_rad_per_g"] == pytest.approx(ug["k_us_deg_per_g"] * math.pi / 180)
    assert set(ug["thresholds"]) >= {"min_ay_m_per_s2", "max_yaw_acc_rad_per_s2"}


def test_classic_metrics_detects_the_step_and_skips_missing_samples() -> None:
    v, s = step_log("under", rise=0.05, rate=200.0)
    s.channels["yaw_rate"] = s.channels["yaw_rate"].copy()
    s.channels["yaw_rate"][10] = np.nan  # in the straight run
    out = classic_metrics(s, v)
    assert out["step"]["detected"] is True
    assert out["step"]["t0_s"] == pytest.approx(1.025)
    assert out["step"]["steer_rise_time_s"] == pytest.approx(0.04)
    assert out["step"]["yaw_rate_gain_per_s"] == pytest.approx(gain_oracle(v, 10.0), rel=1e-6)
    assert any("missing value" in n for n in out["notes"])
    with pytest.raises(TypeError, match="unknown option"):
        assess_classic(s, v, bogus=1)


def test_sine_peaks_are_not_steady_cornering() -> None:
    # At the peaks of a 0.5 Hz sine the rates pass through zero for ~0.2 s, but
    # the car is not in steady state (yaw lags steer): a fit there is biased.
    v, s = sim("under", "sine", duration=20.0, rate=200.0)
    args = (s.get("steer"), s.get("yaw_rate"), s.get("u"), s.get("ay"), v.wheelbase)
    fit = fit_understeer_gradient(*args, GradientOptions(), time=s.time)
    assert fit.gradient is None and fit.reason is not None and "held ≥ 0.5 s" in fit.reason
    biased = fit_understeer_gradient(*args, GradientOptions(min_steady_s=0.0), time=s.time).gradient
    assert biased is not None
    k_true = v.k_us * 180 / np.pi  # deg per g
    assert abs(biased.k_deg_per_g - k_true) > 0.2  # what the hold protects against
