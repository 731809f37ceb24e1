"""Per-sample uncertainty (yawq.uncertainty): the propagation against Monte
Carlo, the filtered-noise gains against filtered white noise, and what the
pipeline does with it (``uncertain`` reason, ``confidence``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from yawq import measures, uncertainty
from yawq.filters import derivative, lowpass
from yawq.forces import accel_to_axle as forces_from_accelerations
from yawq.measures import OVER, UNDEFINED
from yawq.pipeline import UNDEFINED_REASONS, Options, analyse
from yawq.signals import Signals
from yawq.vehicle import Vehicle

from .conftest import KINDS, sim

RNG = np.random.default_rng(21)
N_MC = 200_000


def test_sigma_eps_n_matches_monte_carlo() -> None:
    a, b, d, u, v, r = 1.2, 1.4, 0.03, 12.0, -0.15, 0.2
    s_d, s_v, s_r = 2e-4, 4e-3, 1e-3
    one = np.ones(1)
    want = uncertainty.sigma_eps_n(d * one, u * one, v * one, r * one, a, b, s_d, s_v, s_r)[0]
    en = measures.eps_n(d + RNG.normal(0, s_d, N_MC), u, v + RNG.normal(0, s_v, N_MC),
                        r + RNG.normal(0, s_r, N_MC), a, b)  # fmt: skip
    assert float(np.std(en)) == pytest.approx(want, rel=0.03)


def test_sigma_eps_d_matches_monte_carlo_for_forces_and_accelerations() -> None:
    a, b, ff, fr, s_f, s_r = 1.2, 1.4, 3000.0, 2500.0, 40.0, 30.0
    one = np.ones(1)
    want = uncertainty.sigma_eps_d_forces(ff * one, fr * one, a, b, s_f, s_r)[0]
    ed = measures.eps_d(ff + RNG.normal(0, s_f, N_MC), fr + RNG.normal(0, s_r, N_MC), a, b)
    assert float(np.std(ed)) == pytest.approx(want, rel=0.03)
    # a c.g. well off the middle and a large yaw acceleration: the (a − b)·I·ṙ part of
    # the yaw moment is a fifth of it, so a sign slip there shows
    v = dataclasses.replace(sim("under")[0], a=1.0, b=1.6)
    ay, racc, s_ay, s_racc = 1.5, 1.0, 0.05, 0.02
    want = uncertainty.sigma_eps_d_accel(ay * one, racc * one, v, s_ay, s_racc)[0]
    ays, raccs = ay + RNG.normal(0, s_ay, N_MC), racc + RNG.normal(0, s_racc, N_MC)
    # the library's own chain: axle forces from a_y and ṙ, then eq. (1)
    front, rear = forces_from_accelerations(ays, raccs, v)
    ed = measures.eps_d(front, rear, v.a, v.b)
    assert float(np.std(ed)) == pytest.approx(want, rel=0.03)


@pytest.mark.parametrize("cutoff", [1.0, 2.5, 5.0])
def test_noise_gains_match_filtered_white_noise(cutoff: float) -> None:
    rate = 100.0
    t = np.arange(200_000) / rate
    x = RNG.normal(0.0, 1.0, t.size)
    g = uncertainty.noise_gain(rate, cutoff, 0.05)
    xf = lowpass(t, x, cutoff)
    assert float(np.std(xf)) == pytest.approx(g.value, rel=0.03)
    assert float(np.std(derivative(t, xf, 0.05))) == pytest.approx(g.derivative, rel=0.05)
    unfiltered = uncertainty.noise_gain(rate, None, 0.05)
    assert float(np.std(derivative(t, x, 0.05))) == pytest.approx(unfiltered.derivative, rel=0.03)


@pytest.mark.parametrize("kind", KINDS)
def test_a_clean_log_has_no_uncertain_sample(kind: str) -> None:
    v, s = sim(kind, "sine", frequency=0.5, duration=4.0, rate=500.0)
    res = analyse(s, v)
    assert res.undefined_counts["uncertain"] == 0
    defined = res.state != UNDEFINED
    assert (res.confidence[defined] == 1.0).all()


def _noisy(kind: str, seconds: float = 40.0) -> tuple[object, Signals]:
    v, s = sim(kind, "sine", frequency=0.5, duration=seconds, rate=100.0)
    rng = np.random.default_rng(8)
    ch = dict(s.channels)
    for name, sd in (("steer", 1e-3), ("v", 0.02), ("yaw_rate", 0.006)):
        ch[name] = ch[name] + rng.normal(0.0, sd, len(s))
    del ch["fy_front"], ch["fy_rear"]  # a test car: forces from a_y and a differentiated r
    ch["ay"] = s.get("ay") + rng.normal(0.0, 0.5, len(s))
    return v, Signals(time=s.time, channels=ch, source="noisy")


def test_uncertain_samples_are_undefined_counted_and_less_confident() -> None:
    v, s = _noisy("under")
    per_sample = Options(min_segment_s=0.0)  # the per-sample rule, no run merged
    res = analyse(s, v, per_sample)
    unc = res.undefined_counts["uncertain"]
    assert 0 < unc < len(s) / 2
    assert res.n_undefined >= unc
    called = res.state != UNDEFINED
    phi1 = 0.5 * (1 + math.erf(1 / math.sqrt(2)))  # Φ(k) at the default k = 1
    assert (res.confidence[called] >= phi1 - 1e-12).all()
    loose = analyse(s, v, Options(uncertain_k=0.0, min_segment_s=0.0))
    assert loose.undefined_counts["uncertain"] == 0
    assert loose.n_undefined < res.n_undefined
    # by default a run of uncertain samples shorter than the minimum segment takes the
    # state around it: those, and only those, are called below Φ(1), and not counted
    auto = analyse(s, v)
    assert auto.thresholds is not None and auto.thresholds.min_segment_s > 0
    weak = (auto.state != UNDEFINED) & (auto.confidence < phi1 - 1e-12)
    assert weak.any()
    assert (res.state[weak] == UNDEFINED).all()
    assert auto.undefined_counts["uncertain"] < unc


def test_noisy_straight_running_is_not_over_steer() -> None:
    """Driving straight: δ, V, r are noise around 0; ε_n → l/(a − b) would read 'over'.
    On a noisy log the yaw-moment floor is that of a steady 0.2 m/s² turn, so straight
    running is not assessed; without the noise handling a quarter of the log was 'over'."""
    v, _ = sim("under")
    n = 6000
    rng = np.random.default_rng(9)
    t = np.arange(n) / 100.0
    ch = {"steer": rng.normal(0, 1e-3, n), "u": 15.0 + rng.normal(0, 0.02, n),
          "v": rng.normal(0, 0.02, n), "yaw_rate": rng.normal(0, 0.006, n),
          "ay": rng.normal(0, 0.5, n)}  # fmt: skip
    res = analyse(Signals(time=t, channels=ch, source="straight"), v)
    assert np.count_nonzero(res.state == OVER) < 0.01 * n
    assert np.count_nonzero(res.state == UNDEFINED) > 0.9 * n
    off = analyse(Signals(time=t, channels=ch, source="straight"), v,
                  Options(lowpass_hz=0.0, uncertain_k=0.0, min_lateral_acc=0.03,
                          min_slip=5e-4))  # fmt: skip
    assert np.count_nonzero(off.state == OVER) > 0.2 * n  # what the noise alone made of it


def test_erf_matches_scipy_and_math() -> None:
    """numpy's erf (a cubic Hermite table, yawq.uncertainty.erf) against scipy.special.erf
    over [0, 10] and beyond, and against math.erf, to 1e-13 absolute; the special values."""
    from scipy.special import erf as scipy_erf

    z = np.concatenate((np.linspace(0.0, 10.0, 2_000_001), RNG.uniform(0.0, 7.0, 500_000),
                        np.arange(0, 6 * 1024 + 3) / 1024.0, [5.999999, 6.0, 6.000001, 1e300]))  # fmt: skip
    got = uncertainty.erf(z)
    assert np.max(np.abs(got - scipy_erf(z))) <= 1e-13
    assert (
        max(abs(float(g) - math.erf(float(x))) for g, x in zip(got[::97], z[::97], strict=True))
        <= 1e-13
    )
    assert np.array_equal(uncertainty.erf(-z), -got)  # odd
    special = np.array([0.0, -0.0, np.inf, -np.inf, np.nan])
    out = uncertainty.erf(special)
    assert out[0] == 0.0 and not np.signbit(out[0]) and out[1] == 0.0 and np.signbit(out[1])
    assert out[2] == 1.0 and out[3] == -1.0 and np.isnan(out[4])
    assert (np.diff(got[:2_000_001]) >= 0).all()  # monotonic, as erf is
    assert uncertainty.erf(np.float64(0.5)) == pytest.approx(math.erf(0.5), abs=1e-15)


def test_confidence_special_values() -> None:
    d = np.array([1.0, 0.0, np.nan, np.inf, 1.0, 1.0, np.inf, -3.0])
    s = np.array([0.0, 1.0, 1.0, 1.0, np.nan, np.inf, np.inf, 1.0])
    got = uncertainty.confidence(d, s)
    want = [1.0, 0.5, np.nan, 1.0, 1.0, 0.5, np.nan, 0.5 * (1 + math.erf(3 / math.sqrt(2)))]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)


def test_the_verdict_on_a_noisy_log_imports_no_scipy() -> None:
    """confidence used scipy.special.erf, ~0.2 s to import per run: an analysis that
    needs no low-pass (the one user of scipy.signal) imports no scipy at all."""
    import subprocess
    import sys

    code = """
import sys, numpy as np
from yawq.pipeline import UNDEFINED_REASONS, Options, analyse
from yawq.samples import table1_vehicle
from yawq.signals import Signals
rng = np.random.default_rng(1)
n = 20000
t = np.arange(n) / 100.0
ay = 3.0 * np.sin(0.5 * t)
ch = {"steer": 0.02 * np.sin(0.5 * t) + rng.normal(0, 1e-3, n), "u": 15.0 + rng.normal(0, 0.02, n),
      "v": -0.1 * np.sin(0.5 * t) + rng.normal(0, 0.02, n),
      "yaw_rate": ay / 15.0 + rng.normal(0, 0.006, n), "ay": ay + rng.normal(0, 0.5, n)}
res = analyse(Signals(t, ch, "noisy"), table1_vehicle("under"), Options(lowpass_hz=0.0))
assert res.undefined_counts["uncertain"] > 0, res.undefined_counts
assert np.nanmin(res.confidence) < 1.0
print(sorted(m for m in sys.modules if m.split(".")[0] == "scipy"))
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "[]", proc.stdout + proc.stderr


# ---------------------------------------------------------------------------
# constant errors: the vehicle file's tolerances


def test_side_slip_tolerance_matches_monte_carlo() -> None:
    """σ_V = U·sideslip: the same propagation as V's noise, at U times the angle."""
    a, b, d, u, v, r = 1.2, 1.4, 0.03, 25.0, -0.15, 0.2
    slip = 0.0005  # σ_V = 0.0125 m/s: first order holds
    one = np.ones(1)
    want = uncertainty.sigma_eps_n(d * one, u * one, v * one, r * one, a, b, 0, 0, 0, slip)[0]
    en = measures.eps_n(d, u, v + RNG.normal(0, u * slip, N_MC), r, a, b)
    assert float(np.std(en)) == pytest.approx(want, rel=0.03)


def test_yaw_inertia_tolerance_matches_monte_carlo() -> None:
    """A relative error of I_zz through the library's chain: the axle forces from a_y
    and I·ṙ (linear in I: a vehicle of I = 1 takes I·ṙ as its ṙ), then eq. (1)."""
    v = dataclasses.replace(sim("under")[0], a=1.0, b=1.6)
    ay, racc, share = 1.5, 1.0, 0.05
    one = np.ones(1)
    want = uncertainty.sigma_eps_d_accel(ay * one, racc * one, v, 0.0, 0.0, share)[0]
    izz = v.yaw_inertia * (1.0 + RNG.normal(0, share, N_MC))
    unit = dataclasses.replace(v, yaw_inertia=1.0)
    front, rear = forces_from_accelerations(np.full(N_MC, ay), izz * racc, unit)
    ed = measures.eps_d(front, rear, v.a, v.b)
    assert float(np.std(ed)) == pytest.approx(want, rel=0.05)


def _cg_sample(v: Vehicle, s_a: float, n: int) -> list[Vehicle]:
    """``n`` vehicles whose c.g. is off by a normal error of σ ``s_a`` [m] (b = l − a)."""
    return [dataclasses.replace(v, a=v.a + e, b=v.b - e) for e in RNG.normal(0, s_a, n)]


def test_cg_position_tolerance_matches_monte_carlo_with_forces_from_accelerations() -> None:
    """An error of the c.g. position (a, with b = l − a fixed wheelbase) through the
    axle forces from a_y and ṙ and eq. (1), each with the perturbed vehicle."""
    v = dataclasses.replace(sim("under")[0], a=1.0, b=1.6)
    ay, racc, s_a = 1.5, 1.0, 0.01
    one = np.ones(1)
    want = uncertainty.sigma_eps_d_accel(ay * one, racc * one, v, 0.0, 0.0, 0.0, s_a)[0]
    eds = []
    for w in _cg_sample(v, s_a, 4000):
        front, rear = forces_from_accelerations(ay * one, racc * one, w)
        eds.append(measures.eps_d(front, rear, w.a, w.b)[0])
    assert float(np.std(eds)) == pytest.approx(want, rel=0.05)


def test_cg_position_tolerance_matches_monte_carlo_with_logged_forces() -> None:
    """Logged axle forces: only eq. (1)'s lever arms move with the c.g."""
    a, b, ff, fr, s_a = 1.0, 1.6, 3000.0, 1200.0, 0.01
    one = np.ones(1)
    want = uncertainty.sigma_eps_d_forces(ff * one, fr * one, a, b, 0.0, 0.0, s_a)[0]
    e = RNG.normal(0, s_a, N_MC)
    ed = measures.eps_d(np.full(N_MC, ff), np.full(N_MC, fr), a + e, b - e)
    assert float(np.std(ed)) == pytest.approx(want, rel=0.03)


def test_tolerances_make_a_clean_log_uncertain_near_straight_running_only() -> None:
    """On a noise-free sine steer the tolerances alone decide: around the zero
    crossings (|a_y| < 10 % of its peak) ε_d and ε_n are ratios of small numbers and
    many calls are uncertain; at more than half the peak every call stands."""
    from dataclasses import replace

    from yawq.vehicle import Tolerances

    v, s = sim("over", steer="sine", rate=200.0, duration=4.0, amplitude=0.06, speed=15.0)
    exact = analyse(s, v)
    assert exact.undefined_counts["uncertain"] == 0  # the samples' vehicle is exact
    res = analyse(s, replace(v, tolerances=Tolerances()))
    unc = (res.reason_bits & (1 << UNDEFINED_REASONS.index("uncertain"))) > 0
    ay = np.abs(s.get("ay"))
    peak = float(ay.max())
    assert peak > 4.0
    assert unc[ay < 0.1 * peak].mean() > 0.4
    corner = ay > 0.5 * peak
    assert not unc[corner].any()
    assert np.array_equal(res.state[corner], exact.state[corner])


def test_tolerances_are_read_and_checked_from_the_vehicle_file(tmp_path) -> None:
    from yawq.errors import InputError
    from yawq.vehicle import Tolerances, load_vehicle

    base = "[vehicle]\nmass = 1300.0\nyaw_inertia = 2000.0\na = 1.2\nb = 1.4\n"
    p = tmp_path / "car.toml"
    p.write_text(base)
    assert load_vehicle(p).tolerances == Tolerances()
    p.write_text(base + "[vehicle.tolerances]\nsteer_offset = 0.001\nyaw_inertia = 0\n")
    tol = load_vehicle(p).tolerances
    assert (tol.steer_offset, tol.yaw_inertia, tol.ay_bias) == (0.001, 0.0, Tolerances().ay_bias)
    for body, message in [("steer_ofset = 0.1", "unknown key in [vehicle.tolerances] 'steer_ofset'"),
                          ("ay_bias = -0.1", "vehicle.tolerances.ay_bias must be a number >= 0"),
                          ('ay_bias = "0.1"', "vehicle.tolerances.ay_bias must be a number >= 0")]:  # fmt: skip
        p.write_text(base + "[vehicle.tolerances]\n" + body + "\n")
        with pytest.raises(InputError, match=message.replace("[", r"\[").replace("]", r"\]")):
            load_vehicle(p)
