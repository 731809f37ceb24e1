"""Real-log inputs: axle forces from accelerations and from wheels, SAE/ISO,
steering-wheel angles, plausibility warnings, noise options."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import savgol_coeffs

from yawq.channels import LATERAL
from yawq.errors import InputError
from yawq.forces import axle_forces
from yawq.measures import UNDEFINED
from yawq.pipeline import Options, analyse
from yawq.signals import Signals
from yawq.thresholds import MIN_AY_CLEAN
from yawq.vehicle import Vehicle

from .conftest import nan_equal, sim


def _without(s: Signals, *names: str) -> Signals:
    out = s.take(np.arange(len(s)))
    for n in names:
        out.channels.pop(n)
    return out


@pytest.mark.parametrize("kind", ["under", "over"])
def test_forces_from_logged_accelerations_are_exact(kind: str) -> None:
    v, s = sim(kind, "sine", duration=4.0)
    f = axle_forces(_without(s, "fy_front", "fy_rear"), v)
    assert f.method == "accel" and f.details == {"yaw_acc": "logged", "ay": "logged"}
    np.testing.assert_allclose(f.front, s.get("fy_front"), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(f.rear, s.get("fy_rear"), rtol=1e-9, atol=1e-9)


def test_forces_from_differentiated_yaw_rate_within_filter_bound() -> None:
    # ṙ by a cubic Savitzky-Golay derivative over 0.05 s (51 samples at 1 kHz).
    # Its frequency response H(ω) vs the ideal iω at the 0.5 Hz input is off by
    # |H − iω|/ω ≈ 8e-8; the transient content (poles near 7 rad/s) is higher,
    # still far below 1e-5 relative. Ends: within half a window of the log ends
    # the fit is one-sided, so they are excluded.
    v, s = sim("under", "sine", duration=4.0)
    c = savgol_coeffs(51, 3, deriv=1, delta=1e-3)
    k = np.arange(-25, 26)
    w = np.pi
    assert abs(np.sum(c[::-1] * np.exp(1j * w * k * 1e-3)) - 1j * w) / w < 1e-7
    bare = _without(s, "fy_front", "fy_rear", "yaw_acc")
    f = axle_forces(bare, v)
    assert (
        f.details["yaw_acc"]["from"] == "d(yaw_rate)/dt"
        and f.details["yaw_acc"]["window_s"] == 0.05
    )
    inner = (s.time > 0.1) & (s.time < s.time[-1] - 0.025)
    peak = np.max(np.abs(s.get("fy_front")))
    assert np.max(np.abs(f.front - s.get("fy_front"))[inner]) < 1e-5 * peak
    assert np.max(np.abs(f.rear - s.get("fy_rear"))[inner]) < 1e-5 * peak
    ra, rb = analyse(s, v), analyse(bare, v)
    assert rb.forces.method == "accel"
    np.testing.assert_allclose(rb.eps_d[inner], ra.eps_d[inner], atol=1e-4)
    assert (rb.state[inner] == ra.state[inner]).mean() > 0.995


def test_forces_from_v_and_yaw_rate_only() -> None:
    # no ay, no yaw_acc: a_y = dV/dt + U·r, ṙ = dr/dt, both differentiated
    v, s = sim("over", "sine", duration=4.0)
    bare = _without(s, "fy_front", "fy_rear", "yaw_acc", "ay")
    f = axle_forces(bare, v)
    assert f.details["ay"]["from"] == "dv/dt + u*yaw_rate"
    inner = (s.time > 0.1) & (s.time < 3.97)
    np.testing.assert_allclose(f.front[inner], s.get("fy_front")[inner], atol=1e-5 * 500)


def test_wheel_forces_with_steer_projection_reproduce_axle_forces_exactly() -> None:
    v, s = sim("under", "sine", duration=4.0)
    d = s.get("steer")
    s2 = _without(s, "fy_front", "fy_rear", "ay", "yaw_acc")
    # Ackermann-like wheel angles, braking forces, and wheel-frame lateral forces
    # chosen so that F_y,wheel·cos δ + F_x,wheel·sin δ is half the axle force
    for c, dw in (("fl", 1.1 * d), ("fr", 0.9 * d)):
        fx = -300.0 + 50 * np.sin(3 * s.time)
        s2.channels[f"steer_{c}"] = dw
        s2.channels[f"fx_{c}"] = fx
        s2.channels[f"fy_{c}"] = (0.5 * s.get("fy_front") - fx * np.sin(dw)) / np.cos(dw)
    s2.channels["fy_rl"] = 0.4 * s.get("fy_rear")
    s2.channels["fy_rr"] = 0.6 * s.get("fy_rear")
    f = axle_forces(s2, v)
    assert f.method == "wheels"
    np.testing.assert_allclose(f.front, s.get("fy_front"), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(f.rear, s.get("fy_rear"), rtol=1e-12, atol=1e-9)
    assert nan_equal(analyse(s2, v).q_s, analyse(s, v).q_s)


def test_sae_log_gives_identical_measures() -> None:
    v, s = sim("over", "sine", duration=4.0)
    sae = s.take(np.arange(len(s)))
    for name in LATERAL:
        if name in sae.channels:
            sae.channels[name] = -sae.channels[name]
    iso = analyse(s, v)
    as_sae = analyse(sae, v, Options(convention="sae"))
    for name in ("eps_d", "eps_n", "q", "q_s"):
        assert nan_equal(getattr(iso, name), getattr(as_sae, name)), name
    # derived (accel) forces come out in ISO too, so they agree as well
    bare_iso = analyse(_without(s, "fy_front", "fy_rear"), v)
    bare_sae = analyse(_without(sae, "fy_front", "fy_rear"), v, Options(convention="sae"))
    np.testing.assert_array_equal(bare_sae.forces.front, bare_iso.forces.front)
    assert as_sae.signals.provenance["derive"]["convention"] == "sae"


def test_flipped_channel_is_flagged() -> None:
    """One mistake, one warning naming the channel and the fix (yawq.plausibility; more
    cases in tests/test_plausibility.py)."""
    v, s = sim("under", "ramp", ramp_time=6.0, duration=8.0, rate=200.0, amplitude=0.05, speed=20.0)
    assert analyse(s, v).warnings == []  # the clean log passes
    flipped = s.take(np.arange(len(s)))
    flipped.channels["yaw_rate"] = -flipped.channels["yaw_rate"]
    flipped.channels["yaw_acc"] = -flipped.channels["yaw_acc"]
    (w,) = analyse(flipped, v).warnings
    assert w.startswith("plausibility: yaw_rate ") and "set sign = -1 in [channels.yaw_rate]" in w


def test_unit_mistakes_are_flagged() -> None:
    v, s = sim("under", "ramp", ramp_time=6.0, duration=8.0, rate=200.0, amplitude=0.05, speed=20.0)
    deg = s.take(np.arange(len(s)))
    deg.channels["steer"] = np.degrees(deg.channels["steer"])  # degrees logged as rad
    (w,) = analyse(deg, v).warnings
    assert w.startswith("plausibility: steer ")
    assert 'degrees read as radians? (set unit = "deg"' in w
    dps = s.take(np.arange(len(s)))
    dps.channels["yaw_rate"] = np.degrees(dps.channels["yaw_rate"])
    dps.channels["yaw_acc"] = np.degrees(dps.channels["yaw_acc"])
    (w,) = analyse(dps, v).warnings
    assert w.startswith("plausibility: yaw_rate and yaw_acc both logged in degrees but read as ")
    assert 'unit = "deg/s" in [channels.yaw_rate] and unit = "deg/s^2"' in w


def test_steering_wheel_angle_with_ratio_equals_road_wheel() -> None:
    v, s = sim("over", "sine", duration=4.0)
    ratio = 15.5
    car = Vehicle(**{**v.to_dict(), "steering_ratio": ratio})
    sw = _without(s, "steer")
    sw.channels["steering_wheel"] = s.get("steer") * ratio
    a, b = analyse(s, v), analyse(sw, car)
    np.testing.assert_allclose(b.eps_n, a.eps_n, rtol=1e-12, atol=1e-15)
    assert nan_equal(a.q_s, b.q_s)
    # a table that is a straight line is the same as the ratio
    table = ((0.0, 0.0), (360.0, 360.0 / ratio), (720.0, 720.0 / ratio))
    c = analyse(sw, Vehicle(**{**v.to_dict(), "steering_table_deg": table}))
    np.testing.assert_allclose(c.eps_n, a.eps_n, rtol=1e-9, atol=1e-12)
    with pytest.raises(InputError, match="steering_ratio"):
        analyse(sw, v)


def test_v_from_side_slip() -> None:
    v, s = sim("under", "sine", duration=4.0)
    beta = _without(s, "v")
    beta.channels["beta"] = np.arctan2(s.get("v"), s.get("u"))
    np.testing.assert_allclose(analyse(beta, v).eps_n, analyse(s, v).eps_n, rtol=1e-9, atol=1e-12)


def _change_points(r) -> np.ndarray:
    return np.array([seg.start_s for seg in r.segments[1:]])


def test_noise_options_reduce_chatter_without_moving_change_points() -> None:
    v, s = sim("under", "sine", duration=6.0, rate=500.0)
    clean = analyse(s, v)
    rng = np.random.default_rng(11)
    noisy = s.take(np.arange(len(s)))
    for name, sd in (
        ("steer", 2e-4),
        ("v", 2e-3),
        ("yaw_rate", 1e-3),
        ("fy_front", 5.0),
        ("fy_rear", 5.0),
    ):
        noisy.channels[name] = noisy.channels[name] + rng.normal(0, sd, len(s))
    raw = analyse(noisy, v, Options(lowpass_hz=0.0, uncertain_k=0.0))  # explicitly unfiltered
    # the clean run's floor on the yaw moment, so that only filter and minimum segment differ
    floors = {"min_lateral_acc": MIN_AY_CLEAN, "uncertain_k": 0.0}
    smooth = analyse(noisy, v, Options(lowpass_hz=5.0, min_segment_s=0.03, **floors))
    assert len(raw.segments) > 4 * len(smooth.segments)  # chatter reduced
    # Stated: every change point of the clean run is matched within 40 ms (the
    # 30 ms minimum segment plus the noise's jitter of the margin crossing;
    # the zero-phase filter itself adds no delay), most within 10 ms; and the
    # filtered run has no change point that the clean run lacks.
    cp_clean = _change_points(clean)
    cp_smooth = _change_points(smooth)
    dist = np.abs(cp_clean[:, None] - cp_smooth[None, :])
    assert np.max(dist.min(axis=1)) < 0.04
    assert np.median(dist.min(axis=1)) < 0.01
    assert np.max(dist.min(axis=0)) < 0.04
    assert smooth.signals.provenance["derive"]["lowpass"]["cutoff_hz"] == 5.0
    assert smooth.options.min_segment_s == 0.03


def test_hysteresis_holds_state_inside_band() -> None:
    v, s = sim("under", "sine", duration=6.0, rate=500.0)
    rng = np.random.default_rng(5)
    noisy = s.take(np.arange(len(s)))
    noisy.channels["fy_front"] = noisy.channels["fy_front"] + rng.normal(0, 8.0, len(s))
    # the hysteresis alone: no filter, all called, the clean log's floors
    alone = {"lowpass_hz": 0.0, "uncertain_k": 0.0, "min_lateral_acc": MIN_AY_CLEAN}
    raw = analyse(noisy, v, Options(**alone))
    hyst = analyse(noisy, v, Options(hysteresis=0.04, **alone))
    assert len(hyst.segments) < len(raw.segments) / 2
    # outside ε + h the plain and hysteresis classifications agree
    far = np.abs(raw.eps_d - raw.eps_n) > 0.09 * np.abs(raw.eps_n)
    far &= raw.state != UNDEFINED
    np.testing.assert_array_equal(hyst.q_s[far], raw.q_s[far])


def test_classic_metrics_in_summary_for_a_log_starting_at_the_step() -> None:
    from yawq.report import summary

    v, s = sim("under", duration=8.0, rate=500.0)
    summ = summary(analyse(s, v))
    step = summ["classic"]["step"]
    assert step["t0_s"] == 0.0 and any("log start" in n for n in summ["classic"]["notes"])
    k = v.k_us  # rad per g
    gain = 10.0 / (v.wheelbase + k * 10.0**2 / 9.80665)
    assert step["yaw_rate_gain_per_s"] == pytest.approx(gain, rel=1e-6)
    # a sine has no step; --no-classic turns the metrics off
    v, s = sim("under", "sine", duration=4.0)
    assert summary(analyse(s, v))["classic"]["step"] is None
    assert analyse(s, v, Options(classic=False)).classic is None


SG_WINDOWS = [5, 51, 149, 151, 251, 1001]


def test_savgol_windows_cover_both_convolutions() -> None:
    from yawq.filters import FFT_MIN_TAPS

    assert min(SG_WINDOWS) < FFT_MIN_TAPS <= max(SG_WINDOWS)


@pytest.mark.parametrize("window", SG_WINDOWS)
@pytest.mark.parametrize(("order", "deriv"), [(2, 1), (3, 1), (3, 0)])
def test_numpy_savgol_is_exact_on_polynomials_and_equals_scipy(
    window: int, order: int, deriv: int
) -> None:
    """sg_filter (numpy; FFT convolution from FFT_MIN_TAPS taps on) is exact for
    polynomials up to its order, edges included, and equals scipy's
    savgol_filter(mode="interp") to rounding of the terms it sums."""
    from scipy.signal import savgol_filter

    from yawq.filters import sg_coeffs, sg_filter

    dt = 1e-3
    t = np.arange(20_000) * dt
    tc = t - 10.0  # centred, so the cubic's terms stay O(1000)
    poly = 0.3 - 1.5 * tc + 0.2 * tc**2 + (0.01 * tc**3 if order == 3 else 0.0)
    exact = poly if deriv == 0 else -1.5 + 0.4 * tc + (0.03 * tc**2 if order == 3 else 0.0)
    got = sg_filter(poly, window, order, deriv=deriv, delta=dt)
    terms = float(np.sum(np.abs(sg_coeffs(window, order, deriv=deriv, delta=dt))))
    np.testing.assert_allclose(got, exact, rtol=0, atol=1e-11 * terms * np.max(np.abs(poly)))

    rng = np.random.default_rng(window + 10 * order + deriv)
    x = np.sin(3.0 * t) + 0.5 * t + 0.01 * rng.standard_normal(t.size)
    want = savgol_filter(x, window, order, deriv=deriv, delta=dt, mode="interp")
    # scipy's own weights carry ~1e-11 relative error at 1001 taps (an unscaled
    # Vandermonde matrix); ours are exact to ~1e-14 there
    np.testing.assert_allclose(
        sg_filter(x, window, order, deriv=deriv, delta=dt),
        want,
        rtol=0,
        atol=1e-10 * terms * float(np.max(np.abs(x))),
    )


def test_numpy_savgol_rejects_bad_windows() -> None:
    from yawq.filters import sg_filter

    x = np.zeros(10)
    for window, order in ((4, 2), (3, 3), (11, 2)):
        with pytest.raises(ValueError, match="window"):
            sg_filter(x, window, order)


def test_numpy_savgol_keeps_a_nan_local() -> None:
    from yawq.filters import FFT_MIN_TAPS, sg_filter

    w = FFT_MIN_TAPS + 100 | 1
    x = np.linspace(0.0, 1.0, 20 * w)
    x[10 * w] = np.nan
    y = sg_filter(x, w, 2, deriv=1, delta=1.0)
    bad = np.flatnonzero(~np.isfinite(y))
    assert bad.min() >= 10 * w - w // 2 and bad.max() <= 10 * w + w // 2
    np.testing.assert_allclose(y[np.isfinite(y)], 1.0 / (x.size - 1), rtol=1e-9)


# (cut-off, sampling rate): the analysis' usual 1.5 Hz on 1 kHz, slow and fast cut-offs
BUTTER_CASES = [(1.46, 1000.0), (0.1, 1000.0), (10.0, 100.0), (45.0, 100.0), (3.0, 20.0)]


@pytest.mark.parametrize(("cutoff", "rate"), BUTTER_CASES)
@pytest.mark.parametrize("n", [10, 11, 31, 32, 33, 65, 1000, 12_345, 200_000])
def test_numpy_butterworth_equals_scipy_sosfiltfilt(cutoff: float, rate: float, n: int) -> None:
    """filtfilt2 (numpy, block-parallel) is scipy's butter(2) + sosfiltfilt: the
    same coefficients, and the same output to rounding for every length (whole
    32-sample blocks and a tail, shorter than one block, just above the 9-sample
    padding), on a random walk with white noise and an offset."""
    from scipy.signal import butter, sosfiltfilt

    from yawq.filters import Butterworth2, filtfilt2

    sos = butter(2, cutoff / (0.5 * rate), output="sos")
    f = Butterworth2(cutoff / rate)
    a1, a2 = -2.0 * f.alpha, f.alpha**2 + f.omega**2
    np.testing.assert_allclose([f.b0, 2 * f.b0, f.b0, 1.0, a1, a2], sos[0], rtol=1e-12, atol=1e-15)
    rng = np.random.default_rng(n)
    x = np.cumsum(rng.standard_normal(n)) + 5.0 + 3.0 * rng.standard_normal(n)
    want = sosfiltfilt(sos, x)
    # scipy's direct form carries ~1e-10 relative at 0.1 Hz on 1 kHz (its a₁, a₂
    # are ~1e-16 off and the DC gain is their difference); the coupled form is exact
    tol = 5e-9 if cutoff / rate < 1e-3 else 1e-11
    np.testing.assert_allclose(filtfilt2(x, f), want, rtol=0, atol=tol * np.max(np.abs(want)))


def test_numpy_butterworth_passes_a_constant_and_stops_nyquist() -> None:
    """Gain 1 at 0 Hz (a constant comes out unchanged, ends included) and 0 at
    Nyquist (an alternating sequence is removed), independently of scipy."""
    from yawq.filters import Butterworth2, filtfilt2

    f = Butterworth2(1.46 / 1000.0)
    np.testing.assert_allclose(filtfilt2(np.full(5000, 7.25), f), 7.25, rtol=1e-12)
    alt = 1.0 + (-1.0) ** np.arange(20_000)
    # the odd extension turns the alternation into a step at each end: 5 s to settle
    np.testing.assert_allclose(filtfilt2(alt, f)[5000:-5000], 1.0, atol=1e-9)


def test_lowpass_does_not_import_scipy() -> None:
    """The low-pass of the analysis needs no scipy.signal (~1 s to import)."""
    code = (
        "import sys, numpy as np; from yawq.filters import lowpass; t = np.arange(2000) * 1e-3; "
        "lowpass(t, np.sin(t), 2.0); print('scipy' in sys.modules)"
    )
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
