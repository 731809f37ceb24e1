"""Property-based tests (hypothesis) of the core: measures, ``analyse`` and segments.

* Nothing raises for any input arrays, finite or not (NaN, ±inf, values that
  overflow when multiplied), and ``analyse`` emits no floating-point warning
  (it would end up on the CLI's stderr): unusable samples are ``undefined``.
* The results do not change when every lateral channel flips sign (ISO ↔
  SAE), or when both axle forces are scaled by one factor, positive or
  negative (ε_d is a ratio of forces; the ``min_moment`` threshold scales
  with them).
* Q_s ∈ {−1, 0, +1} where the state is defined and NaN exactly where it is
  undefined; segments tile the time axis and their totals add up to the
  log's duration.

Runs derandomized (fixed examples, reproducible in CI) with moderate example
counts: the file takes a few seconds.
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from yawq import measures
from yawq.channels import LATERAL
from yawq.errors import YawqError
from yawq.measures import STATES, UNDEFINED
from yawq.pipeline import PRIMARY_REASONS, UNDEFINED_REASONS, Options, Result, analyse
from yawq.samples import table1_vehicle
from yawq.segments import debounce, find_segments, segment_ids, totals
from yawq.signals import Signals

pytestmark = pytest.mark.slow  # 300 examples a property: 25 s of CPU in all

VEHICLE = table1_vehicle("under")
A, B = VEHICLE.a, VEHICLE.b
SETTINGS = settings(
    max_examples=300,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

#: anything a float64 can hold
ANY = st.floats(allow_nan=True, allow_infinity=True, width=64)
#: physically plausible magnitudes per channel, so that most samples are defined
RANGES = {
    "steer": 0.1, "steer_rear": 0.02, "u": 40.0, "v": 2.0, "yaw_rate": 1.0,
    "fy_front": 8000.0, "fy_rear": 8000.0, "ay": 10.0, "yaw_acc": 5.0,
    "fy_fl": 4000.0, "fy_fr": 4000.0, "fy_rl": 4000.0, "fy_rr": 4000.0,
}  # fmt: skip
FORCE_SETS = (("fy_front", "fy_rear"), ("fy_fl", "fy_fr", "fy_rl", "fy_rr"), ("ay",),
              ("ay", "yaw_acc"), ())  # fmt: skip


#: the non-finite values a logger writes for a missing sample
SPECIAL = st.sampled_from([np.nan, np.inf, -np.inf])


@st.composite
def channel(draw: st.DrawFn, name: str, n: int, wild: bool) -> np.ndarray:
    """Plausible values on a 10⁻⁶·range grid (no subnormals, so scaling by 2**±20 is
    exact): random, constant, zero or a step, plus up to 4 special samples, NaN / ±inf,
    or with ``wild`` any float64 (huge, tiny, subnormal). The bulk comes from a seeded
    numpy generator (drawing every element through hypothesis is 50× slower)."""
    lim = RANGES[name]
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    kind = draw(st.sampled_from(["random", "random", "constant", "zero", "step"]))
    level = draw(st.integers(-(10**6), 10**6)) * lim / 10**6
    if kind == "random":
        x = np.round(rng.uniform(-lim, lim, n), 6)
    elif kind == "step":
        x = np.where(np.arange(n) >= draw(st.integers(0, n - 1)), level, 0.0)
    else:
        x = np.full(n, 0.0 if kind == "zero" else level)
    for _ in range(draw(st.integers(0, 4))):
        x[draw(st.integers(0, n - 1))] = draw(ANY if wild else SPECIAL)
    return x


@st.composite
def times(draw: st.DrawFn, n: int) -> np.ndarray:
    if draw(st.booleans()):  # uniform, as most loggers
        return np.arange(n) * draw(st.sampled_from([1e-3, 5e-3, 0.01, 0.05]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    dt = rng.uniform(1e-4, draw(st.sampled_from([1e-3, 0.2])), n)  # jitter or gaps
    return np.cumsum(dt) - dt[0]


@st.composite
def signals(draw: st.DrawFn, wild: bool = True, forces: tuple[str, ...] | None = None) -> Signals:
    """Canonical channels of 2-120 samples; ``wild`` adds NaN, inf and huge values."""
    n = draw(st.integers(2, 120))
    names = ["steer", "u", "v", "yaw_rate"]
    names += list(draw(st.sampled_from(FORCE_SETS)) if forces is None else forces)
    if draw(st.booleans()):
        names.append("steer_rear")
    chans = {c: draw(channel(c, n, wild)) for c in dict.fromkeys(names)}
    return Signals(time=draw(times(n)), channels=chans, source="hypothesis")


OPTIONS = st.builds(
    Options,
    epsilon=st.sampled_from([0.0, 0.05, 0.3]),
    exact_kinematics=st.booleans(),
    hysteresis=st.sampled_from([0.0, 0.02]),
    min_segment_s=st.sampled_from([0.0, 0.02]),
    lowpass_hz=st.sampled_from([0.0, 0.0, 5.0]),
    convention=st.sampled_from(["iso", "sae"]),
    classic=st.booleans(),
)


def run(sig: Signals, opt: Options) -> Result | None:
    """``analyse`` with warnings as errors; None for a (legitimate) YawqError."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            return analyse(sig, VEHICLE, opt)
        except YawqError:
            return None


def same(x: np.ndarray, y: np.ndarray) -> bool:
    return bool(np.array_equal(x, y, equal_nan=True))


def assert_same_result(r1: Result, r2: Result) -> None:
    """Identical measures, states and segments. Q alone is compared by magnitude where it
    is infinite: at ε_n = ±0 it is ±inf with the sign of that zero, which flips with the
    lateral axis (IEEE signed zeros); such samples are flagged q_reliable = False."""
    for name in ("eps_d", "eps_n", "q_s", "q_reliable", "state", "segment"):
        assert same(getattr(r1, name), getattr(r2, name)), name
    q1, q2 = r1.q, r2.q
    inf = np.isinf(q1)
    assert same(np.where(inf, np.abs(q1), q1), np.where(inf, np.abs(q2), q2))
    assert not (r1.q_reliable[inf]).any()
    assert r1.segments == r2.segments
    assert r1.undefined_counts == r2.undefined_counts


# ---------------------------------------------------------------- no exception


@SETTINGS
@given(
    arrays=st.lists(hnp.arrays(np.float64, 7, elements=ANY), min_size=7, max_size=7),
    epsilon=st.floats(0.0, 1.0),
    exact=st.booleans(),
)
def test_measures_never_raise(arrays: list[np.ndarray], epsilon: float, exact: bool) -> None:
    steer, u, v, r, ff, fr, dr = arrays
    with np.errstate(all="ignore"):  # documented: ±inf / NaN results, never an exception
        ed = measures.eps_d(ff, fr, A, B)
        en = measures.eps_n(steer, u, v, r, A, B, dr, exact)
        measures.slip_angles(steer, u, v, r, A, B, dr, exact)
        measures.q_ratio(ed, en)
        measures.q_reliable(ed, en, 0.05)
        qs = measures.q_s(ed, en, epsilon)
        qh = measures.q_s_hysteresis(ed, en, epsilon, epsilon / 2)
        reasons = measures.undefined_reasons(
            steer, u, v, r, ff, fr, A, B, min_speed=1.0, min_slip=5e-4, min_moment=50.0,
            steer_rear=dr, exact=exact,
        )  # fmt: skip
    for q in (qs, qh):
        assert set(np.unique(q[~np.isnan(q)])) <= {-1.0, 0.0, 1.0}
        assert np.isnan(q[~(np.isfinite(ed) & np.isfinite(en))]).all()
    bad = ~np.all([np.isfinite(x) for x in arrays], axis=0)
    assert (reasons["missing"] == bad).all()


@SETTINGS
@given(sig=signals(), opt=OPTIONS)
def test_analyse_never_raises_and_q_s_is_undefined_exactly_where_state_is(
    sig: Signals, opt: Options
) -> None:
    res = run(sig, opt)
    assume(res is not None)  # a legitimate input error; if all are, hypothesis fails
    qs, state = res.q_s, res.state
    th = res.thresholds
    assert th is not None
    undefined = state == UNDEFINED
    assert (np.isnan(qs) == undefined).all()
    assert set(np.unique(qs[~undefined])) <= {-1.0, 0.0, 1.0}
    assert (qs[~undefined] == state[~undefined]).all()  # the state codes are Q_s
    sg = res.signals  # as analysed: convention, filter and forces applied
    with np.errstate(all="ignore"):
        reasons = measures.undefined_reasons(
            sg.get("steer"), sg.get("u"), sg.get("v"), sg.get("yaw_rate"),
            res.forces.front, res.forces.rear, A, B, min_speed=opt.min_speed,
            min_slip=th.min_slip, min_moment=th.min_moment,
            steer_rear=sg.get("steer_rear", 0.0), exact=opt.exact_kinematics,
        )  # fmt: skip
    bridged = res.bridged
    for name, mask in reasons.items():  # every reason makes a sample undefined, never neutral
        if name in ("no_slip", "no_moment") and th.min_segment_s > 0:
            # ... except a zero crossing shorter than the minimum segment, which the
            # state around it bridges (flagged, and then not counted as undefined)
            assert (undefined | bridged)[mask].all(), name
            continue
        assert undefined[mask].all(), name
    # each undefined sample counted once, under its first reason in PRIMARY_REASONS
    bit = {k: 1 << i for i, k in enumerate(UNDEFINED_REASONS)}
    masks = {k: (res.reason_bits & bit[k]) != 0 for k in PRIMARY_REASONS}
    taken = np.zeros(undefined.size, dtype=bool)
    for name in PRIMARY_REASONS:
        first = masks[name] & ~taken
        assert res.undefined_counts[name] == int(first.sum()), name
        taken |= first
    assert (taken == undefined).all()  # every undefined sample has a reason, no other does
    assert sum(res.undefined_counts.values()) == res.n_undefined == int(undefined.sum())
    assert not (bridged & undefined).any()
    assert res.n_bridged + res.n_undefined <= len(res.state)


# ------------------------------------------------------------------ invariance


def flipped(sig: Signals) -> Signals:
    ch = {k: (-v if k in LATERAL else v) for k, v in sig.channels.items()}
    return Signals(time=sig.time, channels=ch, source=sig.source)


@SETTINGS
@given(sig=signals(), opt=OPTIONS)
def test_sign_convention_flip_changes_nothing(sig: Signals, opt: Options) -> None:
    r1 = run(sig, opt)
    r2 = run(flipped(sig), opt)
    assert (r1 is None) == (r2 is None)
    assume(r1 is not None and r2 is not None)
    assert_same_result(r1, r2)
    other = "sae" if opt.convention == "iso" else "iso"
    from dataclasses import replace

    r3 = run(flipped(sig), replace(opt, convention=other))  # --convention undoes the flip
    assert r3 is not None
    assert_same_result(r1, r3)


@SETTINGS
@given(
    sig=signals(wild=False, forces=("fy_front", "fy_rear")),
    opt=OPTIONS,
    power=st.integers(-20, 20),
    negative=st.booleans(),
)
def test_scaling_both_axle_forces_changes_nothing(
    sig: Signals, opt: Options, power: int, negative: bool
) -> None:
    """A factor 2**power is exact in floating point, so the results must be identical
    (with the ``min_moment`` the first run used scaled alike, it is in N·m); a negative
    factor flips both forces, which ε_d, a ratio of forces, does not see."""
    from dataclasses import replace

    k = (-1.0 if negative else 1.0) * 2.0**power
    ch = dict(sig.channels)
    ch["fy_front"], ch["fy_rear"] = ch["fy_front"] * k, ch["fy_rear"] * k
    scaled = Signals(time=sig.time, channels=ch, source=sig.source)
    r1 = run(sig, opt)
    if r1 is None:
        assert run(scaled, opt) is None
    assume(r1 is not None)
    assert r1.thresholds is not None
    r2 = run(scaled, replace(opt, min_moment=r1.thresholds.min_moment * abs(k)))
    assert r2 is not None
    assert_same_result(r1, r2)


@SETTINGS
@given(
    ff=hnp.arrays(np.float64, 50, elements=st.integers(-(10**9), 10**9).map(lambda i: i / 1e4)),
    fr=hnp.arrays(np.float64, 50, elements=st.integers(-(10**9), 10**9).map(lambda i: i / 1e4)),
    k=st.floats(1e-6, 1e6),
    negative=st.booleans(),
)
def test_eps_d_is_invariant_to_any_force_scale(
    ff: np.ndarray, fr: np.ndarray, k: float, negative: bool
) -> None:
    """Any factor: equal to rounding. Each of a·F, b·F, k·F and the sum / difference
    rounds once (≤ 2⁻⁵³ relative), so |Δε_d| ≤ c·u·(|a·F_f| + |b·F_r|)/|a·F_f + b·F_r|·(1 + |ε_d|)
    with u = 2⁻⁵³ and c = 16 a generous count of roundings."""
    kk = -k if negative else k
    with np.errstate(all="ignore"):
        e1 = measures.eps_d(ff, fr, A, B)
        e2 = measures.eps_d(ff * kk, fr * kk, A, B)
        den = np.abs(A * ff + B * fr)
        cond = (np.abs(A * ff) + np.abs(B * fr)) / den
    ok = den > 0
    bound = 16 * 2.0**-53 * cond[ok] * (1 + np.abs(e1[ok]))
    assert (np.abs(e2[ok] - e1[ok]) <= bound).all()


# -------------------------------------------------------------------- segments


@SETTINGS
@given(sig=signals(), opt=OPTIONS)
def test_segments_tile_the_log_and_add_up_to_its_duration(sig: Signals, opt: Options) -> None:
    """Totals: each duration is t[end] − t[start] (one rounding, ≤ ½ ulp(max|t|)) and
    they are summed per state (one rounding per addition), so the error is at most
    about 2·(segments + 1) ulps of the largest time stamp: 4·n·ε·max|t| bounds it."""
    res = run(sig, opt)
    assume(res is not None)
    check_tiling(res.signals.time, res.state, res.segments)
    t = res.signals.time
    tol = 4 * (len(res.segments) + 1) * np.finfo(float).eps * float(np.max(np.abs(t)))
    assert abs(sum(res.totals_s.values()) - res.duration_s) <= tol
    assert set(res.totals_s) == set(STATES)


def check_tiling(t: np.ndarray, codes: np.ndarray, segs: list) -> None:
    assert segs, "a log of >= 2 samples has at least one segment"
    assert segs[0].start_s == t[0] and segs[-1].end_s == t[-1]
    assert segs[0].first_sample == 0
    assert sum(s.n_samples for s in segs) == t.size
    for i, (s, nxt) in enumerate(itertools.pairwise(segs)):
        assert s.index == i
        assert s.end_s == nxt.start_s  # no gap, no overlap
        assert s.first_sample + s.n_samples == nxt.first_sample
        assert s.state != nxt.state  # maximal runs
    for s in segs:
        run_codes = codes[s.first_sample : s.first_sample + s.n_samples]
        assert (run_codes == run_codes[0]).all()
        assert s.duration_s >= 0


@SETTINGS
@given(
    data=st.data(),
    n=st.integers(1, 200),
    min_s=st.sampled_from([0.0, 0.01, 0.1, 1.0]),
)
def test_segment_functions_on_any_codes(data: st.DataObject, n: int, min_s: float) -> None:
    t = data.draw(times(n))
    codes = data.draw(hnp.arrays(np.int8, n, elements=st.sampled_from([-1, 0, 1, UNDEFINED])))
    deb = debounce(t, codes, min_s)
    assert ((deb == UNDEFINED) == (codes == UNDEFINED)).all()  # undefined never spreads
    for c in (codes, deb):
        segs = find_segments(t, c)
        ids = segment_ids(c)
        assert ids[-1] == len(segs) - 1 and (np.diff(ids) >= 0).all()
        check_tiling(t, c, segs)
        tol = 4 * (len(segs) + 1) * np.finfo(float).eps * float(np.max(np.abs(t)))
        assert abs(sum(totals(segs).values()) - (t[-1] - t[0])) <= tol


def test_segments_of_nothing() -> None:
    empty = np.zeros(0)
    assert find_segments(empty, empty.astype(np.int8)) == []
    assert segment_ids(empty.astype(np.int8)).size == 0
    assert totals([]) == dict.fromkeys(STATES, 0.0)


@pytest.mark.parametrize("n", [0, 1])
def test_analyse_needs_two_samples(n: int) -> None:
    sig = Signals(time=np.arange(n, dtype=float), channels={
        c: np.ones(n) for c in ("steer", "u", "v", "yaw_rate", "fy_front", "fy_rear")
    }, source="tiny.csv")  # fmt: skip
    with pytest.raises(YawqError, match="at least 2 samples") as err:
        analyse(sig, VEHICLE)
    assert str(err.value).startswith("tiny.csv: ")
