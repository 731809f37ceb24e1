"""The typed forms of the classic metrics (options dataclasses, reasons as
return values) and the shared filters module: the same answers as the
keyword forms, and each derivative rule as documented."""

from __future__ import annotations

import numpy as np
import pytest

from yawq import filters
from yawq.errors import InputError
from yawq.metrics import (
    ClassicOptions,
    GradientOptions,
    StepOptions,
    assess_classic,
    find_step,
    fit_understeer_gradient,
)

from .conftest import sim


def test_find_step_returns_the_reason() -> None:
    _, s = sim("under", "sine", duration=4.0, rate=200.0)
    found = find_step(s.time, s.channels["steer"], StepOptions())
    assert found.step is None and found.reason is not None and found.reason.startswith("no step")
    declared = find_step(s.time, s.channels["steer"], StepOptions(initial_steer=0.0), t0=1.0)
    assert declared.reason is None and declared.step is not None
    assert declared.step.steer_initial == 0.0


def test_fit_understeer_gradient_returns_the_reason() -> None:
    v, s = sim("under", "sine", duration=4.0, rate=200.0)
    c = s.channels
    args = (c["steer"], c["yaw_rate"], c["u"], c["ay"], v.wheelbase)
    fit = fit_understeer_gradient(*args, GradientOptions(min_ay=1.0), time=s.time)
    assert fit.gradient is None and fit.reason is not None and "quasi-steady" in fit.reason


def test_classic_options_equal_the_named_options() -> None:
    v, s = sim("under", "ramp", ramp_time=20.0, duration=20.0, amplitude=0.06, rate=200.0)
    typed = ClassicOptions(StepOptions(min_step=0.001), GradientOptions(min_ay=1.0))
    assert assess_classic(s, v, options=typed) == assess_classic(s, v, min_step=0.001, min_ay=1.0)
    out = assess_classic(s, v, options=typed, min_ay=0.7)  # names go on top
    assert out.understeer_gradient is not None
    assert out.understeer_gradient.options.min_ay == 0.7
    with pytest.raises(TypeError, match="unknown option"):
        ClassicOptions().with_names(bogus=1)


def test_odd_window_rules() -> None:
    assert filters.odd_window(0.1, 0.01) == 11  # 10 samples, rounded up to odd
    assert filters.odd_window(0.11, 0.01) == 11
    assert filters.odd_window(0.0, 0.01) == 1
    assert filters.odd_window(1.0, 0.01, n=40) == 39  # the largest odd number ≤ n
    assert filters.odd_window(1.0, 0.01, n=41) == 41
    assert filters.odd_window(0.03, 0.01, n=40, minimum=5) is None


def test_derivative_fallback_rules() -> None:
    t = np.arange(200) * 0.01
    x = 0.5 * t**3 - t
    exact = 1.5 * t**2 - 1.0
    # resample (cubic): exact on a cubic, NaN samples bridged and kept NaN
    xn = x.copy()
    xn[50] = np.nan
    got = filters.derivative(t, xn, 0.1)
    assert np.isnan(got).sum() == 1 and np.isnan(got[50])
    away = np.abs(np.arange(t.size) - 50) > 5  # the 11-tap windows without the bridge
    np.testing.assert_allclose(got[away], exact[away], atol=1e-9)
    with pytest.raises(InputError, match="too short"):
        filters.derivative(t[:4], x[:4], 0.1)
    # gradient: central differences where the fit is not possible as given
    tj = t.copy()
    tj[100] += 0.003  # non-uniform
    g = filters.derivative(tj, x, 0.1, 2, fallback="gradient", rtol=1e-6)
    np.testing.assert_array_equal(g, np.gradient(x, tj))
    g = filters.derivative(t[:4], x[:4], 0.1, 2, fallback="gradient")  # 3 taps < 5
    np.testing.assert_array_equal(g, np.gradient(x[:4], t[:4]))
    g = filters.derivative(t, xn, 0.1, 2, fallback="gradient")
    np.testing.assert_array_equal(g, np.gradient(xn, t))
    q = 0.3 * t**2 - t
    g = filters.derivative(t, q, 0.1, 2, fallback="gradient", dt=0.01)
    np.testing.assert_allclose(g, 0.6 * t - 1.0, atol=1e-9)
    with pytest.raises(ValueError, match="fallback"):
        filters.derivative(t, x, 0.1, fallback="bogus")  # type: ignore[arg-type]


def test_noise_sigma_of_white_noise() -> None:
    rng = np.random.default_rng(7)
    y = np.linspace(0.0, 1.0, 20_000) + rng.normal(0.0, 0.01, 20_000)
    assert filters.noise_sigma(y) == pytest.approx(0.01, rel=0.05)
    assert filters.noise_sigma(y[:2]) == 0.0


def test_uniform_step_equals_its_definition_on_long_logs() -> None:
    """uniform_step (block by block) is the median step if every step is within rtol
    of it, else None, exactly as on the full array of steps: uniform, offset and
    jittered stamps, jitter beyond rtol, a NaN stamp, a gap, reversed and constant
    time, short logs."""

    def plain(t: np.ndarray, rtol: float = filters.UNIFORM_RTOL) -> float | None:
        if t.size < 3:
            return None
        dt = np.diff(t)
        med = float(np.median(dt))
        return med if med > 0 and np.max(np.abs(dt - med)) <= rtol * med else None

    rng = np.random.default_rng(3)
    base = np.arange(2_000_001) * 1e-3
    cases = [
        base, base + 1e5, np.cumsum(rng.uniform(0.999e-3, 1.001e-3, 1_500_000)),
        np.cumsum(rng.uniform(0.9e-3, 1.1e-3, 1_500_000)), np.r_[base, np.nan],
        np.r_[base, 3e3 + base[:10]], base[::-1].copy(), np.zeros(100_000),
        np.arange(5) * 0.1, np.arange(2) * 0.1,
    ]  # fmt: skip
    for t in cases:
        assert filters.uniform_step(t) == plain(t)
