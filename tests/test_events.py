"""Events (corners, reversals, steps), the floors that scale with the vehicle and the
noise, the noise-aware minimum segment, and the per-event criteria."""

from __future__ import annotations

import itertools
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from yawq.criteria import Criteria, evaluate
from yawq.events import MIN_CORNER_S, find_corners, find_events
from yawq.measures import NEUTRAL, OVER, UNDEFINED, UNDER
from yawq.pipeline import UNDEFINED_REASONS, Options, analyse
from yawq.report import markdown, summary_from_json, summary_json
from yawq.samples import table1_vehicle
from yawq.segments import debounce
from yawq.summary import summarise
from yawq.testing import random_drive
from yawq.thresholds import MIN_AY_CLEAN, MIN_AY_NOISY, moment_per_lateral_acc
from yawq.vehicle import Vehicle

from .conftest import invoke, sim

RATE = 100.0


def _ay(spans: list[tuple[float, float, float]], duration: float) -> tuple[np.ndarray, np.ndarray]:
    """A lateral acceleration of plateaus (start s, end s, level m/s²), 0 elsewhere."""
    t = np.arange(round(duration * RATE) + 1) / RATE
    ay = np.zeros_like(t)
    for a, b, level in spans:
        ay[(t >= a) & (t < b)] = level
    return t, ay


def test_corners_merge_short_dips_and_drop_short_or_weak_excursions() -> None:
    t, ay = _ay(
        [
            (1.0, 3.0, 3.0),  # left corner ...
            (3.3, 5.0, 2.0),  # ... continued after a 0.3 s dip: one corner
            (7.0, 7.3, 5.0),  # too short
            (9.0, 11.0, 0.8),  # too weak (threshold 1 m/s²)
            (13.0, 15.0, -2.5),  # right corner
        ],
        20.0,
    )
    i0, i1, sign, peak = find_corners(t, ay, 1.0)
    assert sign.tolist() == [1, -1]
    # the 0.2 s moving average moves the crossings of the 0.5 m/s² level by < 0.1 s
    np.testing.assert_allclose(t[i0], [1.0, 13.0], atol=0.11)
    np.testing.assert_allclose(t[i1], [5.0, 15.0], atol=0.11)
    np.testing.assert_allclose(peak, [3.0, 2.5])


def test_a_corner_entered_from_the_other_side_is_a_reversal() -> None:
    t, ay = _ay([(1.0, 3.0, 2.0), (3.5, 5.5, -2.0), (9.0, 11.0, 2.0)], 12.0)
    n = t.size
    ev = find_events(t, ay, np.full(n, UNDER, np.int8), np.zeros(n), np.ones(n, bool), 1.0)
    kinds = [(e.kind, e.direction) for e in ev.events]
    assert kinds == [("corner", "left"), ("reversal", "right"), ("corner", "left")]
    # every sample of an event carries its number, the others −1
    for e in ev.events:
        inside = (t >= e.start_s) & (t <= e.end_s)
        assert (ev.sample_event[inside] == e.index).all()
    assert (ev.sample_event[t < 0.8] == -1).all()


def test_event_totals_longest_over_and_its_phase() -> None:
    t, ay = _ay([(1.0, 7.0, 3.0)], 8.0)
    n = t.size
    state = np.full(n, UNDER, np.int8)
    state[(t >= 1.5) & (t < 2.0)] = OVER  # 0.5 s near the entry
    state[(t >= 5.5) & (t < 5.7)] = OVER  # 0.2 s near the exit
    state[(t >= 3.0) & (t < 3.5)] = UNDEFINED
    q = np.where(state == OVER, 1.8, 0.4)
    rel = np.ones(n, bool)
    rel[np.argmin(np.abs(t - 4.0))] = False
    q[np.argmin(np.abs(t - 4.0))] = 50.0  # unreliable: ignored by the peak
    (e,) = find_events(t, ay, state, q, rel, 1.0).events
    assert sum(e.totals_s.values()) == pytest.approx(e.duration_s, abs=1e-9)
    assert e.totals_s["over"] == pytest.approx(0.7, abs=1e-9)
    assert e.totals_s["undefined"] == pytest.approx(0.5, abs=1e-9)
    assert e.fraction("over") == pytest.approx(0.7 / (e.duration_s - 0.5))
    ep = e.longest_over
    assert ep is not None and ep.phase == "entry"
    assert (ep.start_s, ep.end_s) == pytest.approx((1.5, 2.0))
    assert e.peak_q_deviation == pytest.approx(0.8)  # |1.8 − 1|; the unreliable 50 ignored


def test_an_episode_is_clipped_to_its_event_and_can_last_throughout() -> None:
    t, ay = _ay([(1.0, 3.0, 3.0)], 5.0)
    n = t.size
    state = np.full(n, OVER, np.int8)  # over before, during and after the corner
    (e,) = find_events(t, ay, state, np.ones(n), np.ones(n, bool), 1.0).events
    ep = e.longest_over
    assert ep is not None and ep.phase == "throughout"
    assert (ep.start_s, ep.end_s) == (e.start_s, e.end_s)


def test_no_corner_no_event_and_the_empty_log() -> None:
    t = np.arange(300) / RATE
    n = t.size
    ev = find_events(t, np.full(n, 0.3), np.full(n, UNDER, np.int8), np.zeros(n),
                     np.ones(n, bool), 1.0)  # fmt: skip
    assert ev.events == [] and (ev.sample_event == -1).all()
    empty = find_events(np.zeros(0), np.zeros(0), np.zeros(0, np.int8), np.zeros(0),
                        np.zeros(0, bool), 1.0)  # fmt: skip
    assert empty.events == []


def test_a_step_steer_is_a_step_event_from_the_step_time() -> None:
    v, s = sim("under", "step", duration=3.0, rate=500.0)
    res = analyse(s, v)
    assert res.events is not None
    (e,) = res.events.events
    assert e.kind == "step" and e.start_s == 0.0 and e.direction == "left"
    assert e.totals_s["under"] > 0.9 * e.duration_s


def test_random_corners_give_events_whose_states_add_up() -> None:
    v = table1_vehicle("under")
    d = random_drive(v, steer="corners", seed=3, duration=60.0)
    res = analyse(d.truth, v)
    assert res.events is not None
    events = res.events.events
    assert len(events) >= 3
    starts = [e.start_s for e in events]
    assert starts == sorted(starts)
    for a, b in itertools.pairwise(events):
        assert a.end_s < b.start_s  # never overlapping
    for e in events:
        assert e.duration_s >= MIN_CORNER_S - 0.011
        assert sum(e.totals_s.values()) == pytest.approx(e.duration_s, abs=1e-9)
        assert e.peak_ay >= 1.0


def test_events_in_summary_json_markdown_and_parquet(tmp_path: Path) -> None:
    from yawq.outputs.annotated import annotated_table

    v = table1_vehicle("under")
    res = analyse(random_drive(v, steer="corners", seed=1, duration=40.0).truth, v)
    summ = summarise(res)
    js = summary_json(summ)
    assert len(js["events"]) == len(summ.events) > 0
    back = summary_from_json(json.loads(json.dumps(js)))
    assert back.events == summ.events  # a lossless round trip
    md = markdown(summ)
    assert f"{len(summ.events)} event(s)" in md and "| event | kind |" in md
    table = annotated_table(res)
    ev = table.column("yawq_event")  # the event number, null outside events
    outside = res.events.sample_event < 0
    assert outside.any() and ev.null_count == int(outside.sum())
    ints = ev.fill_null(-1).to_numpy()
    np.testing.assert_array_equal(ints, res.events.sample_event)
    path = tmp_path / "a.parquet"
    pq.write_table(table, path)
    assert pq.read_table(path).column("yawq_event").type == "int32"


def test_per_event_criteria() -> None:
    v = table1_vehicle("under")
    res = analyse(random_drive(v, steer="corners", seed=1, duration=40.0).truth, v)
    summ = summarise(res)
    worst = max(
        (e for e in summ.events if e.longest_over is not None),
        key=lambda e: e.longest_over.duration_s,  # type: ignore[union-attr]
        default=None,
    )
    longest = 0.0 if worst is None else worst.longest_over.duration_s  # type: ignore[union-attr]
    (ok,) = evaluate(Criteria(max_event_over=longest + 0.01), summ)
    assert ok.passed and ok.measured == pytest.approx(longest)
    if worst is not None:
        (bad,) = evaluate(Criteria(max_event_over=longest / 2), summ)
        assert not bad.passed and f"event {worst.index}" in bad.message
        assert bad.span == (worst.longest_over.start_s, worst.longest_over.end_s)  # type: ignore[union-attr]
    share = max(e.fraction("over") or 0.0 for e in summ.events)
    (f_ok,) = evaluate(Criteria(max_event_over_fraction=min(share + 0.01, 1.0)), summ)
    assert f_ok.passed and f_ok.measured == pytest.approx(share)
    # without events the criterion cannot be assessed: it fails
    none = replace(summ, events=[])
    (c,) = evaluate(Criteria(max_event_over=10.0), none)
    assert not c.passed and c.measured is None and "no event" in c.message


def test_per_event_criteria_on_the_command_line(tmp_path: Path) -> None:
    from yawq.samples import vehicle_toml

    v = table1_vehicle("over")
    d = random_drive(v, steer="corners", seed=2, duration=40.0)
    log = tmp_path / "over.parquet"
    import pyarrow as pa

    pq.write_table(pa.table({"time": d.truth.time, **d.truth.channels}), log)
    car = tmp_path / "car.toml"
    car.write_text(vehicle_toml(v))
    out = invoke("analyse", str(log), "-V", str(car), "--no-write", "-q",
                              "--max-event-over", "0.05")  # fmt: skip
    assert out.exit_code == 1, out.output
    out = invoke("analyse", str(log), "-V", str(car), "--no-write", "-q",
                              "--max-event-over", "1000")  # fmt: skip
    assert out.exit_code == 0, out.output


# --- floors ------------------------------------------------------------------------


def test_the_moment_floor_is_a_lateral_acceleration() -> None:
    v = table1_vehicle("under")
    assert moment_per_lateral_acc(v) == pytest.approx(2 * 1300 * 1.2 * 1.4 / 2.6)
    _, s = sim("under", "sine", duration=2.0)
    th = analyse(s, v).thresholds
    assert th is not None
    assert th.min_lateral_acc == MIN_AY_CLEAN  # a clean simulation
    assert th.min_moment == pytest.approx(moment_per_lateral_acc(v) * MIN_AY_CLEAN)
    assert th.min_segment_s == 0.0 and th.min_slip == 5e-4
    given = analyse(s, v, Options(min_moment=80.0)).thresholds
    assert given is not None and given.min_moment == 80.0
    assert given.min_lateral_acc == pytest.approx(80.0 / moment_per_lateral_acc(v))


def test_a_model_car_is_assessed_like_a_full_size_one() -> None:
    """A 3 kg model car was 100 % 'no_moment' with the absolute 50 N·m."""
    big = table1_vehicle("under")
    k = 0.1  # a 1:10 model: lengths × 0.1, mass × 0.001
    small = Vehicle(mass=big.mass * k**3, yaw_inertia=big.yaw_inertia * k**5, a=big.a * k,
                    b=big.b * k, cf=big.cf * k**2, cr=big.cr * k**2, name="1:10")  # fmt: skip
    from yawq.sim import Manoeuvre, simulate

    log = simulate(small, Manoeuvre(steer="sine", duration=4.0, rate=500.0, speed=3.0))
    res = analyse(log, small)
    assert res.undefined_counts["no_moment"] < 0.1 * len(log)
    old = analyse(log, small, Options(min_moment=50.0))
    no_moment = 1 << UNDEFINED_REASONS.index("no_moment")  # on every sample (some no_slip too)
    assert old.n_undefined == len(log) and (old.reason_bits & no_moment).all()


def test_noisy_logs_get_the_measured_log_floor() -> None:
    v = table1_vehicle("under")
    from yawq.testing import SensorNoise

    d = random_drive(v, seed=4, duration=30.0, noise=SensorNoise())
    th = analyse(d.logged, v).thresholds
    assert th is not None and th.min_lateral_acc == MIN_AY_NOISY
    assert th.min_segment_s > 0  # filtered: a quarter period of the cut-off
    cutoff = analyse(d.logged, v).signals.provenance["derive"]["lowpass"]["cutoff_hz"]
    assert th.min_segment_s == pytest.approx(0.25 / cutoff)


# --- debounce with firm calls and bridged holes --------------------------------------


def test_debounce_keeps_firm_runs_and_bridges_transient_holes() -> None:
    t = np.arange(20) * 0.01
    u, o, x = UNDER, OVER, UNDEFINED
    codes = np.array([u] * 6 + [o] * 2 + [u] * 4 + [x] * 2 + [u] * 6, np.int8)
    plain = debounce(t, codes, 0.05)
    assert (plain[6:8] == u).all() and (plain[12:14] == x).all()  # old rules
    firm = np.zeros(20, bool)
    firm[7] = True
    kept = debounce(t, codes, 0.05, firm=firm)
    assert (kept[6:8] == o).all()  # a firm call survives however short
    bridge = np.ones(20, bool)
    bridged = debounce(t, codes, 0.05, bridgeable=bridge)
    assert (bridged[12:14] == u).all()
    blocked = bridge.copy()
    blocked[13] = False  # e.g. a missing input: never bridged
    assert (debounce(t, codes, 0.05, bridgeable=blocked)[12:14] == x).all()
    neutral = np.array([NEUTRAL] * 8 + [x] + [NEUTRAL] * 11, np.int8)
    assert (debounce(t, neutral, 0.05, bridgeable=bridge) == NEUTRAL).all()


def test_debounce_leaves_a_brief_call_inside_an_undecided_stretch_uncalled() -> None:
    t = np.arange(30) * 0.01
    u, o, x = UNDER, OVER, UNDEFINED
    # 0.1 s undecided, a 0.03 s over-steer call, 0.1 s undecided, then under-steer
    codes = np.array([x] * 10 + [o] * 3 + [x] * 10 + [u] * 7, np.int8)
    bridge = np.ones(30, bool)  # every undefined sample within the noise
    got = debounce(t, codes, 0.05, bridgeable=bridge)
    assert (got[:23] == x).all() and (got[23:] == u).all()
    firm = np.zeros(30, bool)
    firm[11] = True  # called beyond 2 σ_D: kept however short
    assert (debounce(t, codes, 0.05, bridgeable=bridge, firm=firm)[10:13] == o).all()
    gap = bridge.copy()
    gap[5] = False  # the stretch before is undefined for another reason (a gap)
    assert (debounce(t, codes, 0.05, bridgeable=gap)[10:13] == o).all()
    assert (debounce(t, codes, 0.05)[10:13] == o).all()  # no bridgeable mask: old rule


def test_uncalled_samples_count_as_uncertain_everywhere() -> None:
    """A brief call inside an undecided stretch is undefined with reason `uncertain` in
    the counts, the reasons and the reliable mask alike."""
    car = table1_vehicle("under")
    drive = random_drive(car, duration=60.0, seed=0)
    res = analyse(drive.logged, car)
    assert res.thresholds is not None and res.thresholds.min_segment_s > 0
    plain = analyse(drive.logged, car, Options(min_segment_s=0.0))
    # the other rules never take a call's state away: these are the brief calls left out
    uncalled = (plain.state != UNDEFINED) & (res.state == UNDEFINED)
    assert uncalled.sum() >= 5
    assert (res.reason_bits[uncalled] & (1 << UNDEFINED_REASONS.index("uncertain"))).all()
    undefined = res.state == UNDEFINED
    # every undefined sample has a reason, and the counts add up to them
    assert (res.reason_bits[undefined] != 0).all()
    assert sum(res.undefined_counts.values()) == int(undefined.sum())
    assert not res.q_reliable[undefined].any()
    assert not res.bridged[uncalled].any()


def test_a_clean_log_is_not_debounced_or_bridged_by_default() -> None:
    v, s = sim("under", "sine", duration=4.0, rate=500.0)
    res = analyse(s, v)
    per_sample = analyse(s, v, Options(min_segment_s=0.0))
    np.testing.assert_array_equal(res.state, per_sample.state)
