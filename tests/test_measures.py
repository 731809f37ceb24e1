"""The oracles of ``docs/method.md`` § 10, on the exactly discretised bicycle model."""

from __future__ import annotations

import numpy as np
import pytest

from yawq import measures
from yawq.measures import NEUTRAL, OVER, UNDEFINED, UNDER
from yawq.pipeline import Options, analyse

from .conftest import KINDS, nan_equal, sim

MANOEUVRES = [("step", {}), ("sine", {"duration": 4.0}), ("ramp", {"ramp_time": 0.4})]


@pytest.mark.parametrize(("steer", "kw"), MANOEUVRES)
def test_neutral_vehicle_is_neutral_everywhere(steer: str, kw: dict) -> None:
    v, s = sim("neutral", steer, **kw)
    assert v.rho == pytest.approx(1.0, abs=1e-15)
    r = analyse(s, v)
    defined = r.state != UNDEFINED
    assert defined.mean() > 0.9  # the test below must look at most of the run
    assert np.all(r.q_s[defined] == 0)
    assert not np.any((r.state == UNDER) | (r.state == OVER))
    np.testing.assert_allclose(r.eps_d[defined], r.eps_n[defined], rtol=0, atol=1e-12)
    rel = r.q_reliable  # |ε_n| ≥ 0.05: the transient (ε_n → 0 in a neutral steady state)
    assert rel.sum() > 100
    np.testing.assert_allclose(r.q[rel], 1.0, rtol=0, atol=1e-9)


def test_neutral_vehicle_with_rear_steer_uses_rear_slip() -> None:
    # a·C_f = b·C_r keeps ε_d ≡ (α_f − α_r)/(α_f + α_r) with rear steer too,
    # so this checks the rear-steer form of ε_n (eq. 15 via slip angles)
    v, s = sim("neutral", "sine", duration=4.0, rear_ratio=-0.3)
    assert s.has("steer_rear")
    r = analyse(s, v)
    defined = r.state != UNDEFINED
    assert defined.mean() > 0.9
    assert np.all(r.q_s[defined] == 0)
    np.testing.assert_allclose(r.q[r.q_reliable], 1.0, atol=1e-9)
    ignoring_rear = measures.eps_n(
        s.get("steer"), s.get("u"), s.get("v"), s.get("yaw_rate"), v.a, v.b
    )
    assert np.nanmax(np.abs(ignoring_rear[defined] - r.eps_n[defined])) > 0.1


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("izz", [1280.0, 1600.0, 2000.0])
@pytest.mark.parametrize(("steer", "kw"), MANOEUVRES)
def test_eps_d_equals_eps_k_for_linear_vehicles(
    kind: str, izz: float, steer: str, kw: dict
) -> None:
    v, s = sim(kind, steer, izz, **kw)
    ed = measures.eps_d(s.get("fy_front"), s.get("fy_rear"), v.a, v.b)
    ek = measures.eps_k(s.get("steer"), s.get("u"), s.get("v"), s.get("yaw_rate"), v.a, v.b, v.rho)
    den = measures.eps_d_denominator(s.get("fy_front"), s.get("fy_rear"), v.a, v.b)
    ok = np.abs(den) > 1.0
    assert ok.mean() > 0.9
    np.testing.assert_allclose(ed[ok], ek[ok], rtol=1e-9, atol=1e-12)


def test_eps_n_closed_form_equals_slip_form() -> None:
    v, s = sim("over", "sine", duration=4.0)
    d, u, vv, r = (s.get(c) for c in ("steer", "u", "v", "yaw_rate"))
    with np.errstate(invalid="ignore", divide="ignore"):
        closed = (u * d - r * v.wheelbase) / (u * d - 2 * vv - r * (v.a - v.b))
    en = measures.eps_n(d, u, vv, r, v.a, v.b)
    ok = np.abs(u * d - 2 * vv - r * (v.a - v.b)) > 1e-3
    np.testing.assert_allclose(en[ok], closed[ok], rtol=1e-9)
    # and ε_n is ε_k with ρ = 1
    np.testing.assert_allclose(en[ok], measures.eps_k(d, u, vv, r, v.a, v.b, 1.0)[ok], rtol=1e-9)


@pytest.mark.parametrize(("kind", "code"), [("under", UNDER), ("over", OVER)])
def test_step_classifies_after_short_neutral_start(kind: str, code: int) -> None:
    v, s = sim(kind)
    r = analyse(s, v)
    assert r.state[0] == NEUTRAL  # onset: ε_d = ε_n = 1
    first = int(np.argmax(r.state != NEUTRAL))
    assert 0 < s.time[first] < 0.1  # short neutral start
    assert np.all(r.state[first:] == code)  # and that class thereafter
    early = (s.time > s.time[first]) & (s.time < 0.15)
    if code == UNDER:
        assert np.all(r.q[early] < 1)
    else:
        assert np.all(r.q[early] > 1)
    assert [seg.state for seg in r.segments] == ["neutral", kind]


@pytest.mark.parametrize("kind", KINDS)
def test_eps_n_settles_at_rho_ratio(kind: str) -> None:
    v, s = sim(kind, duration=12.0, rate=500.0)
    r = analyse(s, v)
    rho = v.rho
    assert rho is not None
    expected = (rho - 1) / (rho + 1)
    assert r.eps_n[-1] == pytest.approx(expected, abs=1e-6)
    # ε_d → 0 in the steady state (yaw acceleration → 0)
    assert abs(r.eps_d[-1]) < 1e-6


@pytest.mark.parametrize(("kind", "until"), [("under", 0.5), ("over", 0.15)])
def test_q_moves_towards_one_as_yaw_inertia_grows(kind: str, until: float) -> None:
    runs = [analyse(s, v) for v, s in (sim(kind, izz=i) for i in (1280.0, 1600.0, 2000.0))]
    t = runs[0].signals.time
    window = (t > 0) & (t <= until)
    dev = np.array([np.abs(r.q[window] - 1) for r in runs])
    assert np.all(dev[0] > dev[1]) and np.all(dev[1] > dev[2])
    # the neutral start lasts longer for the heavier yaw inertia
    starts = [r.signals.time[np.argmax(r.state != NEUTRAL)] for r in runs]
    assert starts[0] < starts[1] < starts[2]


@pytest.mark.parametrize("kind", ["under", "over"])
def test_sine_under_and_over_switch_class_each_half_cycle(kind: str) -> None:
    v, s = sim(kind, "sine", duration=4.0)
    r = analyse(s, v)
    other = "over" if kind == "under" else "under"
    t = s.time
    for k in range(1, 4):  # each half cycle (1 s) of the 0.5 Hz sine after the first
        half = (t >= k * 1.0) & (t < (k + 1) * 1.0)
        assert np.any(r.state[half] == (OVER if kind == "under" else UNDER)), f"half cycle {k}"
    tot = r.totals_s
    assert tot[kind] > 3 * tot[other] > 0  # "briefly"


def test_sign_convention_flip_changes_nothing() -> None:
    v, s = sim("over", "sine", duration=4.0)
    r = analyse(s, v)
    flipped = s.take(np.arange(len(s)))
    for c in ("steer", "v", "yaw_rate", "fy_front", "fy_rear"):
        flipped.channels[c] = -flipped.channels[c]
    rf = analyse(flipped, v)
    for name in ("eps_d", "eps_n", "q", "q_s"):
        assert nan_equal(getattr(r, name), getattr(rf, name)), name
    assert [x.to_dict() for x in r.segments] == [x.to_dict() for x in rf.segments]


def test_q_s_margin_and_definition() -> None:
    ed = np.array([0.5, 0.52, 0.6, 0.4, 0.0, 0.0, np.nan, 0.1])
    en = np.array([0.5, 0.5, 0.5, 0.5, 0.0, 1e-12, 0.5, -0.1])
    qs = measures.q_s(ed, en, epsilon=0.05)
    # 0.52: |Q-1| = 0.04 < 0.05 neutral; 0.6 over; 0.4 under; 0/0 neutral; NaN undefined
    assert nan_equal(qs, np.array([0, 0, 1, -1, 0, 0, np.nan, 1]))
    # eq. (17) literally, where Q is defined
    with np.errstate(invalid="ignore", divide="ignore"):
        q = ed / en
    b1 = (np.abs(q - 1) > 0.05).astype(float)
    literal = b1 * (ed - en) / (np.abs(ed - en) + (1 - b1))
    ok = np.isfinite(q) & (np.abs(ed - en) > 1e-9)
    np.testing.assert_array_equal(qs[ok], literal[ok])
    # below the comparison floor (rounding level) the difference counts as none
    assert measures.q_s(np.array([0.0]), np.array([1e-12]))[0] == 0
    assert measures.q_s(np.array([0.0]), np.array([1e-12]), floor=0.0)[0] == -1


def test_undefined_never_neutral() -> None:
    v, s = sim("under", duration=2.0, rate=100.0)
    s.channels["u"][:20] = 0.5  # below min_speed
    s.channels["v"][30:35] = np.nan
    straight = s.take(np.arange(len(s)))
    for c in ("steer", "v", "yaw_rate", "fy_front", "fy_rear"):
        straight.channels[c][60:80] = 0.0  # straight running: 0/0
    r = analyse(straight, v)
    assert np.all(r.state[:20] == UNDEFINED)
    assert np.all(r.state[30:35] == UNDEFINED)
    assert np.all(r.state[60:80] == UNDEFINED)
    assert np.isnan(r.q_s[r.state == UNDEFINED]).all()
    # one primary reason per sample: straight running is no_slip (also no_moment: counted
    # once, under the first of PRIMARY_REASONS), so the counts add up to the total
    assert r.undefined_counts["low_speed"] == 20
    assert r.undefined_counts["missing"] == 5
    assert r.undefined_counts["no_slip"] == 20 and r.undefined_counts["no_moment"] == 0
    assert sum(r.undefined_counts.values()) == r.n_undefined == 45
    assert r.totals_s["undefined"] == pytest.approx(0.20 + 0.05 + 0.20, abs=1e-9)


def test_thresholds_are_physical_and_configurable() -> None:
    v, s = sim("under", "sine", duration=4.0)
    loose = analyse(s, v, Options(min_slip=0.0, min_moment=0.0))
    strict = analyse(s, v, Options(min_slip=5e-3, min_moment=500.0))
    assert loose.n_undefined < analyse(s, v).n_undefined < strict.n_undefined


def test_exact_kinematics_close_to_small_angle_for_small_angles() -> None:
    v, s = sim("over")
    small = analyse(s, v)
    exact = analyse(s, v, Options(exact_kinematics=True))
    np.testing.assert_allclose(exact.eps_n, small.eps_n, atol=1e-3)
    assert not np.array_equal(exact.eps_n, small.eps_n)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("rear", [False, True])
@pytest.mark.parametrize("exact", [False, True])
def test_fused_kernel_equals_the_equation_functions(rear: bool, exact: bool, monkeypatch) -> None:
    monkeypatch.setattr(measures, "BLOCK", 1000)  # several blocks, one partial
    rng = np.random.default_rng(2)
    n = 4321
    x = {c: rng.normal(0, s, n) for c, s in
         (("steer", 0.02), ("v", 0.5), ("yaw_rate", 0.2), ("fy_front", 800), ("fy_rear", 800))}  # fmt: skip
    x["u"] = rng.uniform(-2, 30, n)
    x["steer_rear"] = rng.normal(0, 0.005, n) if rear else None
    for c, bad in (("v", np.nan), ("u", 0.0), ("yaw_rate", np.inf), ("fy_rear", -np.inf)):
        x[c][rng.integers(0, n, 40)] = bad
    x["steer"][100:160] = 0.0
    x["v"][100:160] = x["yaw_rate"][100:160] = x["fy_front"][100:160] = x["fy_rear"][100:160] = 0.0
    a, b = 1.2, 1.4
    out = measures.evaluate(x["steer"], x["u"], x["v"], x["yaw_rate"], x["fy_front"], x["fy_rear"],
                            a, b, steer_rear=x["steer_rear"], exact=exact)  # fmt: skip
    sr = 0.0 if x["steer_rear"] is None else x["steer_rear"]
    reasons = measures.undefined_reasons(
        x["steer"], x["u"], x["v"], x["yaw_rate"], x["fy_front"], x["fy_rear"], a, b,
        min_speed=1.0, min_slip=5e-4, min_moment=50.0, steer_rear=sr, exact=exact,
    )  # fmt: skip
    und = np.zeros(n, bool)
    for k, m in reasons.items():
        np.testing.assert_array_equal(out[k], m, err_msg=k)
        und |= m
    assert 100 < und.sum() < n / 2
    ed = np.where(und, np.nan, measures.eps_d(x["fy_front"], x["fy_rear"], a, b))
    en = np.where(
        und, np.nan, measures.eps_n(x["steer"], x["u"], x["v"], x["yaw_rate"], a, b, sr, exact)
    )
    assert nan_equal(out["eps_d"], ed) and nan_equal(out["eps_n"], en)
    assert nan_equal(out["q"], measures.q_ratio(ed, en))
    assert nan_equal(out["q_s"], measures.q_s(ed, en))
    np.testing.assert_array_equal(out["q_reliable"], measures.q_reliable(ed, en, 0.05) & ~und)
