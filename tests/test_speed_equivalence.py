"""The faster (block-wise) events, classic metrics and uncertainty give the numbers
the code before them gave (``tests/speed_reference.py`` is that code), bit for bit
— the confidence to 1e-13, its erf being numpy's instead of scipy's —, on random
logs with noise, NaN and inf, jittered time stamps, short logs and every branch of
the step detection and the quasi-steady selection."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from tests import speed_reference as ref
from yawq import blocks, events, filters, uncertainty
from yawq.metrics import step, understeer
from yawq.metrics.step import StepOptions
from yawq.metrics.understeer import GradientOptions
from yawq.samples import table1_vehicle
from yawq.sim import Manoeuvre, simulate


def _time(rng: np.random.Generator, n: int, dt: float, jitter: bool) -> np.ndarray:
    if jitter:
        return np.cumsum(rng.uniform(0.5, 1.5, n) * dt)
    return np.arange(n) * dt


def _lateral(rng: np.random.Generator, t: np.ndarray, trial: int) -> np.ndarray:
    n = t.size
    ay = 3 * rng.uniform(0, 2) * np.sin(2 * np.pi * rng.uniform(0.05, 2) * t)
    ay = ay + rng.normal(0, rng.uniform(0, 1), n)
    if trial % 5 == 0:
        ay[rng.integers(0, n, rng.integers(1, 50))] = np.nan
    if trial % 17 == 0:
        ay[:] = np.nan
    if trial % 19 == 0:
        ay[rng.integers(0, n, 3)] = np.inf
    return ay


#: the equivalence checks with blocks of one or a few samples: seconds each
TINY = pytest.mark.slow


@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=TINY), 2, 3])
def test_moving_average_and_events_equal_the_former_code(
    seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(events, "_BLOCK", [1 << 16, 1, 7, 256][seed])  # blocks of every size
    monkeypatch.setattr(events, "_BLOCKED_FROM", [1 << 21, 0, 0, 0][seed])  # short logs too
    rng = np.random.default_rng(seed)
    found = 0
    longest = [4000, 500, 1500, 4000][seed]  # blocks of 1 and 7 samples: shorter logs
    for trial in range(60):
        n = int(rng.integers(2, longest))
        t = _time(rng, n, [0.001, 0.01, 0.05, 0.3][trial % 4], trial % 3 == 0)
        ay = _lateral(rng, t, trial)
        for window in (events.SMOOTH_S, 0.0, 1.0, 1e4):
            fast, slow = events.moving_average(t, ay, window), ref.moving_average(t, ay, window)
            assert np.array_equal(fast, slow, equal_nan=True)
            mine = ay.copy()
            over = events.moving_average(t, mine, window, overwrite_input=True)
            assert np.array_equal(over, slow, equal_nan=True)
        state = np.repeat(rng.integers(0, 4, n // 7 + 1).astype(np.int8), 7)[:n]
        q = rng.normal(1, 1, n)
        q[rng.random(n) < 0.1] = np.nan
        reliable = rng.random(n) < 0.8
        threshold = [1.0, 0.5, 2.0, 0.0][trial % 4]
        step_time = None if trial % 2 else float(t[rng.integers(0, n)])
        for x, y in zip(events._over_runs(state), ref._over_runs(state), strict=True):
            assert np.array_equal(x, y)
        code = np.sign(np.nan_to_num(np.round(ay / 2))).astype(np.int8) if trial % 2 else state
        for x, y in zip(events._runs(code), ref._runs(code), strict=True):
            assert np.array_equal(x, y) and x.dtype == y.dtype
        a = events.find_events(t, ay, state, q, reliable, threshold, step_time)
        again = events.find_events(t, ay.copy(), state, q, reliable, threshold, step_time,
                                   overwrite_ay=True)  # fmt: skip
        assert repr(again) == repr(a)
        b = ref.find_events(t, ay, state, q, reliable, threshold, step_time)
        assert np.array_equal(a.sample_event, b.sample_event)
        assert repr(a.events) == repr(b.events)  # repr: every float to the last bit
        found += len(a.events)
        corners = zip(
            events.find_corners(t, ay, threshold), ref.find_corners(t, ay, threshold), strict=True
        )
        for x, y in corners:
            assert np.array_equal(x, y)
    assert found > 50  # the logs have events to compare


def test_long_moving_average_equals_the_former_code(monkeypatch: pytest.MonkeyPatch) -> None:
    """Blocks of the default size, windows longer than a block, a last block of one sample."""
    monkeypatch.setattr(events, "_BLOCKED_FROM", 0)
    rng = np.random.default_rng(11)
    for n, dt, window in ((300_001, 0.001, events.SMOOTH_S), (200_000, 1e-4, 20.0),
                          (events._BLOCK * 3 + 1, 0.01, 0.2), (70_000, 0.001, 1e3)):  # fmt: skip
        t = _time(rng, n, dt, False)
        ay = _lateral(rng, t, 1)
        got, want = events.moving_average(t, ay, window), ref.moving_average(t, ay, window)
        assert np.array_equal(got, want, equal_nan=True)
        assert np.array_equal(np.signbit(got), np.signbit(want))
        over = events.moving_average(t, ay.copy(), window, overwrite_input=True)
        assert _same(over, want)


def _steer_logs(rng: np.random.Generator, trials: int = 120):
    """(time, steer) of steps, ramps, sines and holds, clean and noisy."""
    v = table1_vehicle("under")
    for trial in range(trials):
        kind = ["step", "ramp", "sine"][trial % 3]
        rate = [1000.0, 100.0, 50.0][trial % 3]
        man = Manoeuvre(
            speed=10.0, steer=kind, amplitude=float(rng.uniform(0.001, 0.08)),
            duration=float(rng.uniform(0.5, 20.0)), rate=rate,
            frequency=float(rng.uniform(0.05, 1)), ramp_time=float(rng.uniform(0.05, 3)),
        )  # fmt: skip
        s = simulate(v, man)
        d = s.get("steer").copy()
        if trial % 4 == 1:  # straight running before the step
            k = int(rng.integers(1, max(2, d.size // 2)))
            d = np.concatenate((np.zeros(k), d[:-k]))
        if trial % 2:
            d = d + rng.normal(0, 1e-3 * rng.uniform(0, 3), d.size)
        yield _time(rng, d.size, 1.0 / rate, trial % 7 == 3), d


@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=TINY), 2])
def test_step_detection_equals_the_former_code(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(step, "_SCAN", [1 << 16, 1, 61][seed])  # scans in blocks of every size
    # the medians and the noise σ by counting (yawq.blocks.median), on these short logs too
    monkeypatch.setattr(filters, "_D2_BLOCK", [1 << 14, 7, 61][seed])
    monkeypatch.setattr(blocks, "BLOCK", [1 << 15, 5, 64][seed])
    rng = np.random.default_rng(seed)
    detected = 0
    trials = 120 if seed != 1 else 48  # scans of one sample: fewer logs
    for t, d in _steer_logs(rng, trials):
        for opts in (StepOptions(), StepOptions(hold_tol=0.2, min_hold_s=0.01, max_rise_s=5.0)):
            n_end = max(3, math.ceil(opts.steady_fraction * t.size))
            fast = step._detected_step(t, d, opts, n_end)
            assert repr(fast) == repr(ref.detected_step(t, d, opts, n_end))
            detected += not isinstance(fast, str)
    assert detected > trials // 12  # steps found to compare (a third of the logs are steps)


@pytest.mark.parametrize("seed", range(2))
def test_quasi_steady_selection_equals_the_former_code(seed: int) -> None:
    rng = np.random.default_rng(seed)
    v = table1_vehicle("under")
    selected = 0
    for trial in range(40):
        kind = ["ramp", "step", "sine"][trial % 3]
        rate = [200.0, 100.0, 1000.0][trial % 3]
        man = Manoeuvre(
            speed=float(rng.uniform(3, 30)), steer=kind, amplitude=float(rng.uniform(0.005, 0.06)),
            duration=float(rng.uniform(2.0, 30.0)), rate=rate,
            frequency=float(rng.uniform(0.05, 1)), ramp_time=float(rng.uniform(0.5, 20)),
        )  # fmt: skip
        s = simulate(v, man)
        t = _time(rng, s.time.size, 1.0 / rate, trial % 5 == 4)
        d, r, u, a = (s.get(c).copy() for c in ("steer", "yaw_rate", "u", "ay"))
        if trial % 2:
            d += rng.normal(0, 2e-4, d.size)
            a += rng.normal(0, 0.05, d.size)
        if trial % 6 == 3:
            r[rng.integers(0, r.size, 4)] = np.nan
        for opts in (
            GradientOptions(),
            GradientOptions(min_steady_s=0.0),
            GradientOptions(max_yaw_acc=1.0, max_steer_rate=1.0, max_ay_rate=5.0),
            GradientOptions(min_steady_s=0.1, min_ay=0.05),
        ):
            dt = understeer.uniform_step(t, understeer.STEP_RTOL)
            rdot = understeer._rate(t, r, opts.deriv_window_s, dt)
            slow = ref.quasi_steady(t, dt, d, r, u, a, rdot, opts)
            fast, fast_rdot = understeer._quasi_steady(t, dt, d, r, u, a, None, opts)
            assert np.array_equal(fast, slow)
            if fast.any():
                assert fast_rdot is not None and np.array_equal(fast_rdot, rdot, equal_nan=True)
            given, _ = understeer._quasi_steady(t, dt, d, r, u, a, rdot, opts)
            assert np.array_equal(given, slow)
            no_time, _ = understeer._quasi_steady(None, None, d, r, u, a, rdot, opts)
            assert np.array_equal(no_time, ref.quasi_steady(None, None, d, r, u, a, rdot, opts))
            selected += int(slow.sum())
    assert selected > 1000


@pytest.mark.parametrize("block", [1 << 15, 13, 50])
def test_slip_floor_speed_equals_the_former_code(
    block: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The median moving speed behind the noisy slip floor, with and without samples
    that are stopped, NaN or inf (counted block by block: small blocks take the
    bracketing path of yawq.blocks.median on these short logs)."""
    from yawq import thresholds

    monkeypatch.setattr(thresholds, "BLOCK", block)
    from yawq.noise import ChannelNoise, NoiseEstimate
    from yawq.signals import Signals

    rng = np.random.default_rng(5)
    sigma = {"steer": 1e-3, "v": 0.02, "yaw_rate": 0.006}
    noise = NoiseEstimate(
        {k: ChannelNoise(x, 2.0, True) for k, x in sigma.items()}, None, 1.0, 100.0
    )
    v = table1_vehicle("under")
    gain = thresholds.noise_gain(100.0, 1.0, 0.05).value
    for trial in range(40):
        n = int(rng.integers(1, 3000))
        u = rng.normal(10, 5, n) * (1 if trial % 2 else -1)
        if trial % 3 == 1:
            u[rng.integers(0, n, 5)] = [np.nan, np.inf, -np.inf, 0.5, 1.0]
        if trial % 7 == 6:
            u[:] = 0.3
        sig = Signals(np.arange(n) * 0.01, {"u": u.copy()}, "x")
        got = thresholds._sigma_slip(sig, v, noise, 1.0, 0.05)
        speed = ref.moving_speed(u)
        if speed is None:
            assert got == 0.0
        else:
            s_d, s_v, s_r = (sigma[k] * gain for k in ("steer", "v", "yaw_rate"))
            assert got == math.hypot(s_d, 2.0 * s_v / speed, abs(v.a - v.b) * s_r / speed)
        assert np.array_equal(sig.get("u"), u, equal_nan=True)  # the input is left alone


@pytest.mark.parametrize("block", [1 << 15, pytest.param(1, marks=TINY), 7])
def test_segment_ids_and_debounce_equal_the_former_code(
    block: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    from yawq import segments

    monkeypatch.setattr(segments, "BLOCK", block)  # segment ids counted in blocks

    rng = np.random.default_rng(9)
    for trial in range(60):
        n = int(rng.integers(0, 5000))
        run = int(rng.integers(1, 40))
        codes = np.repeat(rng.integers(0, 4, n // run + 1), run)[:n].astype(np.int8)
        flips = rng.random(n) < 0.05
        codes[flips] = rng.integers(0, 4, int(flips.sum()))
        assert np.array_equal(segments.segment_ids(codes), ref.segment_ids(codes))
        assert segments.segment_ids(codes).dtype == np.int64
        t = _time(rng, n, 0.01, trial % 2 == 0)
        bridge = rng.random(n) < 0.5 if trial % 3 else None
        firm = rng.random(n) < 0.02 if trial % 4 else None
        for min_s in (0.0, 0.05, 0.3):
            got = segments.debounce(t, codes, min_s, bridge, firm)
            assert got.dtype == np.int8
            assert np.array_equal(got, ref.debounce(t, codes, min_s, bridge, firm))


def _hostile(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    """Normal samples with NaN, ±inf, zeros and huge values sprinkled in."""
    x = rng.normal(0.0, scale, n)
    for value, share in ((np.nan, 0.01), (np.inf, 0.003), (-np.inf, 0.003), (0.0, 0.01),
                         (1e300, 0.002), (-0.0, 0.002)):  # fmt: skip
        x[rng.random(n) < share] = value
    return x


def _same(x: np.ndarray, y: np.ndarray) -> bool:
    """Equal to the last bit, NaN where NaN, and the sign of zeros too."""
    return (
        x.dtype == y.dtype
        and np.array_equal(x, y, equal_nan=True)
        and np.array_equal(np.signbit(x), np.signbit(y))
    )


@pytest.mark.parametrize("n", [1, 5, blocks.BLOCK, 3 * blocks.BLOCK + 17])
def test_blocked_uncertainty_formulas_equal_the_former_code(n: int) -> None:
    """Block by block, the σ formulas give the full-length formulas' numbers bit for bit,
    and the confidence (numpy's erf instead of scipy's) is within 1e-13."""
    rng = np.random.default_rng(n)
    v = table1_vehicle("under")
    d, u, vv, r = (_hostile(rng, n, s) for s in (0.03, 15.0, 0.2, 0.2))
    ff, fr, ay, racc = (_hostile(rng, n, s) for s in (3000.0, 3000.0, 3.0, 0.5))
    a, b = v.a, v.b
    pairs = [
        (uncertainty.sigma_eps_n(d, u, vv, r, a, b, 2e-4, 4e-3, 1e-3),
         ref.sigma_eps_n(d, u, vv, r, a, b, 2e-4, 4e-3, 1e-3)),
        (uncertainty.sigma_eps_d_forces(ff, fr, a, b, 40.0, 30.0),
         ref.sigma_eps_d_forces(ff, fr, a, b, 40.0, 30.0)),
        (uncertainty.sigma_eps_d_accel(ay, racc, v, 0.05, 0.02),
         ref.sigma_eps_d_accel(ay, racc, v, 0.05, 0.02)),
    ]  # fmt: skip
    with np.errstate(all="ignore"):
        pairs += [
            (uncertainty.decision(d, vv, 0.05), ref.decision(d, vv, 0.05)),
            (uncertainty.sigma_decision(ff, fr, 0.05), ref.sigma_decision(ff, fr, 0.05)),
        ]
    for fast, slow in pairs:
        assert _same(fast, slow)
    sigma = np.abs(_hostile(rng, n, 0.1))
    ed, en, qs = _hostile(rng, n, 1.0), _hostile(rng, n, 1.0), _hostile(rng, n, 1.0)
    for k in (0.0, 1.0, 2.5):
        conf, firm, unc = uncertainty.verdict_calls(ed, en, sigma, qs, 0.05, 2.0, k)
        c0, f0, u0 = ref.verdict_calls(ed, en, sigma, qs, 0.05, 2.0, k)
        assert np.array_equal(firm, f0) and np.array_equal(unc, u0)
        assert np.array_equal(np.isnan(conf), np.isnan(c0))
        assert np.nanmax(np.abs(conf - c0), initial=0.0) <= 1e-13
    d = _hostile(rng, n, 1.0)
    c1, c0 = uncertainty.confidence(d, sigma), ref.confidence(d, sigma)
    assert np.array_equal(np.isnan(c1), np.isnan(c0))
    assert np.nanmax(np.abs(c1 - c0), initial=0.0) <= 1e-13


@pytest.mark.parametrize("forces", ["accel", "logged", "wheels"])
def test_fused_verdict_sigma_equals_the_former_code(forces: str) -> None:
    """σ_D in one blocked pass equals σ_εn, σ_εd and σ_D computed one after the other,
    for every force source (and a_y derived as well as logged)."""
    from yawq.derive import condition
    from yawq.forces import axle_forces
    from yawq.signals import Signals

    rng = np.random.default_rng(3)
    v = table1_vehicle("under")
    s = simulate(v, Manoeuvre(speed=15.0, steer="sine", amplitude=0.05, frequency=0.5,
                              duration=3 * blocks.BLOCK / 1000.0, rate=1000.0))  # fmt: skip
    n = len(s)
    ch = {k: x + rng.normal(0, 0.01 * (np.std(x) + 1e-3), n) for k, x in s.channels.items()}
    for c in ("fl", "fr", "rl", "rr"):
        ch[f"fy_{c}"] = ch["fy_front" if c[0] == "f" else "fy_rear"] / 2 + rng.normal(0, 20, n)
    ch["u"][rng.integers(0, n, 30)] = np.nan
    for logged_ay in (True, False):
        chans = dict(ch) if logged_ay else {k: x for k, x in ch.items() if k != "ay"}
        sig, noise = condition(Signals(s.time, chans, "noisy"), None)
        f = axle_forces(sig, v, forces, 0.05)
        with np.errstate(all="ignore"):
            fast = uncertainty.verdict_sigma(sig, f, v, noise, 0.05, 0.05)
            slow = ref.verdict_sigma(sig, f, v, noise, 0.05, 0.05)
        assert fast is not None and slow is not None
        assert _same(fast, slow)
        ed, en, qs = (_hostile(rng, n, 1.0) for _ in range(3))
        calls = uncertainty.verdict(sig, f, v, noise, 0.05, ed, en, qs, 0.05, 2.0, 1.0)
        assert calls is not None
        c0, f0, u0 = ref.verdict_calls(ed, en, slow, qs, 0.05, 2.0, 1.0)
        assert np.array_equal(calls[1], f0) and np.array_equal(calls[2], u0)
        assert np.array_equal(np.isnan(calls[0]), np.isnan(c0))
        assert np.nanmax(np.abs(calls[0] - c0)) <= 1e-13


@pytest.mark.parametrize("block", [1 << 15, 3, 40])
def test_median_speed_equals_nanmedian(block: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(uncertainty, "BLOCK", block)
    rng = np.random.default_rng(13)
    for n in (1, 2, 500, 5_000, 20_001):
        u = _hostile(rng, n, 10.0) + 3.0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            want = float(np.nanmedian(np.abs(u)))
        got = uncertainty._median_speed(u)
        assert got == want or (math.isnan(got) and math.isnan(want))
    assert math.isnan(uncertainty._median_speed(np.full(9000, np.nan)))


def test_blockwise_cuts_any_length_and_passes_scalars() -> None:
    x = np.arange(10.0)
    got = blocks.blockwise(lambda a, k, b: a * k + b, x, 3.0, x[::-1].copy(), block=3)
    assert np.array_equal(got, x * 3.0 + x[::-1])
    lo, hi = blocks.blockwise(lambda a: (a < 5, a.astype(np.int8)), x, dtypes=(bool, np.int8),
                              block=4)  # fmt: skip
    assert lo.dtype == bool and hi.dtype == np.int8 and lo.sum() == 5
    assert blocks.blockwise(np.sqrt, np.zeros(0)).shape == (0,)
    with pytest.raises(ValueError):
        blocks.blockwise(np.add, x, x[:3])


def test_blocked_median_equals_numpy() -> None:
    """yawq.blocks.median (a bracket from a sample, one counting pass) gives np.median's
    number: noise, ties, a step, a sorted (drifting) series, NaN, ±inf, heavy tails."""
    rng = np.random.default_rng(5)
    for trial in range(300):
        n = int(rng.integers(0, 60_000))
        kind = trial % 6
        if kind == 0:
            x = rng.normal(size=n)
        elif kind == 1:  # ties
            x = np.round(rng.normal(size=n) * 3) / 3
        elif kind == 2:
            x = (rng.random(n) < 0.3).astype(float)
        elif kind == 3:  # a drift: the sample blocks are unlike each other
            x = np.sort(rng.normal(size=n))
        elif kind == 4:  # a step: the median between two levels
            x = np.concatenate((np.zeros(n // 2), np.ones(n - n // 2)))
        else:
            x = rng.standard_cauchy(n)
        if trial % 7 == 0 and n:
            x[rng.integers(0, n, 3)] = np.nan
        if trial % 11 == 0 and n:
            x[rng.random(n) < 0.05] = np.inf
            x[rng.random(n) < 0.05] = -np.inf
        size = int(rng.integers(1, 700))
        got = blocks.median(lambda i, x=x, size=size: x[i * size : (i + 1) * size], -(-n // size))
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            want = float(np.median(x))
        assert got == want or (math.isnan(got) and math.isnan(want)), (trial, got, want)


def test_long_noise_sigma_equals_the_full_length_formula(monkeypatch: pytest.MonkeyPatch) -> None:
    """filters.noise_sigma of one long series (second differences block by block,
    counting medians) is the full-length formula's number, exactly."""
    from yawq.filters import noise_sigma

    def plain(y: np.ndarray) -> float:
        d = np.diff(y, 2)
        return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(6.0))

    monkeypatch.setattr(filters, "_D2_BLOCK", 1 << 10)  # the blocked way from 32 k samples
    rng = np.random.default_rng(6)
    for trial in range(24):
        n = int(rng.integers(40_000, 200_000))
        t = np.arange(n) * 1e-3
        x = 0.05 * np.sin(2 * np.pi * 0.2 * t) + rng.normal(0, 1e-3, n)
        if trial % 3 == 1:  # an encoder's steps: most second differences are 0
            x = np.round(x / 5e-4) * 5e-4
        if trial % 3 == 2:
            x = np.where(t > t[-1] / 2, 0.03, 0.0) + rng.normal(0, 1e-4, n)
        assert noise_sigma(x) == plain(x)


def test_all_finite_is_isfinite_all() -> None:
    rng = np.random.default_rng(7)
    for x in (np.zeros(0), rng.normal(size=100_001), np.full(70_000, 1e308)):
        assert blocks.all_finite(x)
    for bad in (np.nan, np.inf, -np.inf):
        x = rng.normal(size=100_001)
        x[77_777] = bad
        assert not blocks.all_finite(x)
    x = np.full(70_000, 1e308)
    x[-1] = np.inf
    assert not blocks.all_finite(x)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # inf − inf, overflows: as before
def test_blocked_axle_forces_equal_the_former_code() -> None:
    from yawq import forces
    from yawq.signals import Signals

    rng = np.random.default_rng(12)
    v = table1_vehicle("under")
    for n in (1, 7, blocks.BLOCK + 3):
        ay, racc = _hostile(rng, n, 3.0), _hostile(rng, n, 0.5)
        for x, y in zip(forces.accel_to_axle(ay, racc, v), ref.accel_to_axle(ay, racc, v),
                        strict=True):  # fmt: skip
            assert _same(x, y)
        ch = {f"fy_{c}": _hostile(rng, n, 2000.0) for c in ("fl", "fr", "rl", "rr")}
        ch["steer"] = _hostile(rng, n, 0.05)
        variants = [dict(ch), {**ch, "fx_fl": _hostile(rng, n, 500.0), "steer_rl": ch["steer"]},
                    {k: x for k, x in ch.items() if k != "steer"},
                    {**ch, "steer_rear": _hostile(rng, n, 0.01), "fx_rr": _hostile(rng, n, 9.0)}]  # fmt: skip
        for chans in variants:
            sig = Signals(np.arange(n) * 0.01, chans, "x")
            for axle in ("front", "rear"):
                assert _same(forces.wheel_to_axle(sig, axle), ref.wheel_to_axle(sig, axle))
