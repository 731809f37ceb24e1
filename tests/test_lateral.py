"""The lateral velocity estimate for logs without V (``yawq.lateral``,
``docs/method.md`` § 15): its smoother against exact properties, the
estimate against the known V of simulated drives (clean: exact but for the
integration rule; noisy: the error the sensor noise predicts), the tyre
curve identified from a log built to have one, and the wiring: the CLI on a
log without v marks the summary and the Parquet; a logged v is left alone.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from yawq.channels import G
from yawq.errors import InputError
from yawq.filters import alpha_for, first_order, rts_smooth
from yawq.lateral import CROSSOVER_HZ, estimate_lateral_velocity, with_lateral_velocity
from yawq.measures import OVER as OVER_S
from yawq.measures import UNDER as UNDER_S
from yawq.outputs.logs import write_log
from yawq.pipeline import Options, analyse
from yawq.samples import table1_vehicle
from yawq.signals import Signals
from yawq.testing import LOGGED, Drive, SensorNoise, random_drive
from yawq.vehicle import Vehicle

from .conftest import invoke, sim, vehicle_toml

UNDER, OVER = table1_vehicle("under"), table1_vehicle("over")


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x)))


def without_v(sig: Signals) -> Signals:
    return replace(sig, channels={k: x for k, x in sig.channels.items() if k != "v"})


def clean_log(truth: Signals) -> Signals:
    """What perfect sensors log (SensorNoise.none(): the truth's own channels)."""
    return Signals(time=truth.time, channels={c: truth.get(c) for c in LOGGED}, source="<clean>")


@pytest.fixture(scope="module")
def drives() -> dict[str, Drive]:
    """60 s random drives (100 Hz, 10-18 m/s) with the test car's sensor noise."""
    return {
        "under": random_drive(UNDER, duration=60.0, seed=11),
        "over": random_drive(OVER, duration=60.0, seed=12),
    }


# -- the smoother ---------------------------------------------------------------------


@pytest.mark.parametrize("a", [0.0, 0.3, 0.9, 0.999])
def test_first_order_is_the_recursion(a: float) -> None:
    """y[k] = a·y[k−1] + x[k], also across the blocks (a = 0.9: blocks of 949)."""
    x = np.random.default_rng(1).standard_normal(5000)
    want = np.empty_like(x)
    acc = 0.0
    for i, xi in enumerate(x):  # the oracle, a plain loop
        acc = a * acc + xi
        want[i] = acc
    np.testing.assert_allclose(first_order(x, a), want, rtol=0, atol=1e-12)


def test_smoother_gain_is_one_half_at_the_crossover_and_zero_phase() -> None:
    """In the interior the normalised kernel α^|k| has the gain
    (1 − α)²/(1 − 2α cos ω + α²), 1/2 at the crossover, and no phase shift."""
    dt = 0.01
    t = np.arange(100_000) * dt
    alpha = alpha_for(CROSSOVER_HZ, dt)
    for f, gain in ((CROSSOVER_HZ, 0.5), (0.05, None), (2.0, None)):
        w = 2 * math.pi * f * dt
        want = (1 - alpha) ** 2 / (1 - 2 * alpha * math.cos(w) + alpha**2) if gain is None else gain
        x = np.sin(2 * math.pi * f * t)
        y = rts_smooth(x, np.ones_like(x), alpha)
        mid = slice(20_000, 80_000)
        np.testing.assert_allclose(y[mid], want * x[mid], rtol=0, atol=1e-9)


def test_smoother_keeps_constants_and_ramps_and_skips_zero_weights() -> None:
    """A normalised convolution: constants everywhere (ends included), ramps in the
    interior (a symmetric kernel), and samples of weight 0 do not count at all."""
    n = 20_000
    alpha = alpha_for(0.3, 0.01)
    w = np.ones(n)
    np.testing.assert_allclose(rts_smooth(np.full(n, 3.5), w, alpha), 3.5, rtol=1e-12)
    ramp = np.arange(n) * 1e-3
    np.testing.assert_allclose(rts_smooth(ramp, w, alpha)[5000:15000], ramp[5000:15000], atol=1e-9)
    junk = np.full(n, 2.0)
    junk[7000:9000] = 1e6
    w[7000:9000] = 0.0
    np.testing.assert_allclose(rts_smooth(junk, w, alpha), 2.0, rtol=1e-12)


# -- the estimate on simulated drives (known V) -----------------------------------------


@pytest.mark.parametrize("kind", ["under", "over"])
def test_clean_drive_estimate_is_exact_up_to_the_integration_rule(drives, kind: str) -> None:
    """With perfect sensors and the vehicle's C_r the tyre model is the truth, so
    the only error left is the trapezoid rule's in ∫(a_y − U·r): dt³/12·|V⃛| per
    step (|V⃛| ≲ (2π·0.4 Hz)³·0.4 m/s ≈ 6 m/s⁴ on these drives), accumulated over
    the kinematic band's memory 1/(2π·f_c) ≈ 0.5 s = 53 steps: ≲ 3e-5 m/s."""
    d = drives[kind]
    car = UNDER if kind == "under" else OVER
    truth_v = d.truth.get("v")
    est = estimate_lateral_velocity(without_v(clean_log(d.truth)), car)
    assert est.tyre.source == "from the vehicle file" and est.tyre.k == 0.0
    assert np.max(np.abs(est.v - truth_v)) < 3e-5
    assert rms(est.v - truth_v) < 1e-5 < 1e-3 * rms(truth_v)
    # without cr, the log itself gives it (the model is linear: k = 0)
    free = estimate_lateral_velocity(without_v(clean_log(d.truth)), replace(car, cf=None, cr=None))
    assert free.tyre.source == "identified from the log"
    assert free.tyre.c_r == pytest.approx(car.cr, rel=1e-3) and free.tyre.k == 0.0
    assert rms(free.v - truth_v) < 1e-4


def test_a_small_scale_car_identifies_its_tyre_at_its_own_speeds() -> None:
    """A 1:10 car (l = 0.33 m, Table 1 scaled by Froude: C/(m·g) and I_zz/(m·a·b) kept)
    driven at 1.9-3.3 m/s: the identification speed scales as √(l / 2.6 m), so C_r is
    fitted (it was refused: 'too little transient cornering above 5 m/s')."""
    from yawq.lateral import ID_MIN_SPEED, id_min_speed

    car = Vehicle(mass=3.5, yaw_inertia=0.0866, a=0.15, b=0.18, cf=141.0, cr=161.0)
    assert id_min_speed(car.wheelbase) == pytest.approx(ID_MIN_SPEED * (0.33 / 2.6) ** 0.5)
    d = random_drive(car, speed_range=(1.5, 3.3), duration=60.0, seed=5)
    assert d.truth.get("u").max() < ID_MIN_SPEED
    est = estimate_lateral_velocity(without_v(clean_log(d.truth)), replace(car, cf=None, cr=None))
    assert est.tyre.source == "identified from the log"
    assert est.tyre.c_r == pytest.approx(car.cr, rel=1e-3)
    assert rms(est.v - d.truth.get("v")) < 1e-3 * rms(d.truth.get("v"))


def predicted_rms(car: Vehicle, u: np.ndarray, noise: SensorNoise, dt: float) -> float:
    """The estimate's RMS error that the sensor noise alone explains (fixed C_r).

    With H(f) = 1/(1 + (f/f_c)²) the smoother's gain:

    - white a_y noise through the tyre model, V_model = b·r − U·F_yr/C_r with
      F_yr = a·m·a_y/l + …, low-passed by H: σ²·dt·∫H² df = σ²·dt·π·f_c/2;
    - white noise on a_y − U·r integrated (a random walk, PSD σ_k²·dt/(2πf)²)
      and high-passed by 1 − H: σ_k²·dt/(8π·f_c);
    - the biases, seen only by the tyre model: b·r_bias − U·a·m·a_y,bias/(l·C_r).
    """
    m, a, b, wb, c_r = car.mass, car.a, car.b, car.wheelbase, car.cr
    assert c_r is not None
    fc = CROSSOVER_HZ
    model = np.mean((u * a * m * noise.ay / (wb * c_r)) ** 2) * dt * math.pi * fc / 2
    kin = np.mean(noise.ay**2 + (u * noise.yaw_rate) ** 2) * dt / (8 * math.pi * fc)
    bias = np.mean((b * noise.yaw_rate_bias - u * a * m * noise.ay_bias / (wb * c_r)) ** 2)
    return float(np.sqrt(model + kin + bias))


@pytest.mark.parametrize("kind", ["under", "over"])
def test_noisy_drive_estimate_error_is_what_the_noise_predicts(drives, kind: str) -> None:
    """The test car's sensor noise (σ(a_y) 0.5 m/s², σ(r) 0.006 rad/s, biases):
    the RMS error is the one propagated from the noise (~0.02 m/s, a quarter
    to a tenth of the RMS of V itself), within ±30 % (one 60 s drive)."""
    d = drives[kind]
    car = UNDER if kind == "under" else OVER
    truth_v = d.truth.get("v")
    est = estimate_lateral_velocity(without_v(d.logged), car)
    err = rms(est.v - truth_v)
    want = predicted_rms(car, d.truth.get("u"), SensorNoise(), 0.01)
    assert 0.7 * want < err < 1.3 * want, (err, want)
    assert err < 0.3 * rms(truth_v)
    free = estimate_lateral_velocity(without_v(d.logged), replace(car, cf=None, cr=None))
    assert free.tyre.c_r == pytest.approx(car.cr, rel=0.05)
    assert rms(free.v - truth_v) < 1.3 * want


def test_verdicts_with_the_estimate_match_those_with_the_logged_v(drives) -> None:
    """On a noisy drive, the analysis with V withheld calls (under / over) what the
    analysis with the logged V calls on ≥ 97 % of the samples both call decisive."""
    d = drives["under"]
    logged = analyse(d.logged, UNDER, Options(classic=False))
    blind = analyse(without_v(d.logged), UNDER, Options(classic=False))
    both = np.isin(logged.state, (UNDER_S, OVER_S)) & np.isin(blind.state, (UNDER_S, OVER_S))
    assert both.sum() > 0.5 * len(d.logged)
    assert np.mean(logged.state[both] == blind.state[both]) >= 0.97


def cubic_tyre_log(c_r: float, k: float, car: Vehicle) -> tuple[Signals, np.ndarray]:
    """A log built to follow a softening rear tyre α_r = F/C_r·(1 + k·(F/F_zr)²)
    exactly: smooth U(t), r(t), F_yr(t) (sums of sines, analytic derivatives),
    V = b·r − U·α_r(F_yr) and a_y = V̇ + U·r; forces logged."""
    t = np.arange(0, 120, 0.01)
    f_zr = car.mass * G * car.a / car.wheelbase

    def sines(parts):
        x = sum(amp * np.sin(w * t + p) for amp, w, p in parts)
        dx = sum(amp * w * np.cos(w * t + p) for amp, w, p in parts)
        return x, dx

    u, du = sines([(3.0, 0.11, 0.0)])
    u, du = u + 25.0, du
    r, dr = sines([(0.2, 1.3, 0.2), (0.1, 0.4, 1.0)])
    f, df = sines([(0.6 * f_zr, 1.1, 0.0), (0.3 * f_zr, 0.5, 2.0), (0.1 * f_zr, 3.0, 0.7)])
    slip = f / c_r * (1 + k * (f / f_zr) ** 2)
    dslip = df / c_r * (1 + 3 * k * (f / f_zr) ** 2)
    v = car.b * r - u * slip
    ay = car.b * dr - du * slip - u * dslip + u * r
    fyf = car.mass * ay - f
    sig = Signals(t, {"steer": 0.02 + 0 * t, "u": u, "yaw_rate": r, "ay": ay,
                      "fy_front": fyf, "fy_rear": f}, source="<cubic tyre>")  # fmt: skip
    return sig, v


def test_a_softening_tyre_is_identified_from_the_log() -> None:
    car = replace(UNDER, cf=None, cr=None)
    sig, v = cubic_tyre_log(80_000.0, 0.8, car)
    est = estimate_lateral_velocity(sig, car)
    assert est.tyre.c_r == pytest.approx(80_000.0, rel=0.01)
    assert est.tyre.k == pytest.approx(0.8, rel=0.02)
    assert rms(est.v - v) < 1e-3 * rms(v)
    linear, _ = cubic_tyre_log(80_000.0, 0.0, car)
    assert estimate_lateral_velocity(linear, car).tyre.k == 0.0  # no softening, none found


def test_missing_samples_and_gaps(drives) -> None:
    """NaN inputs give NaN there and change nothing else; a 2 s hole in the stamps
    (resampled internally, the hole weighted 0, the integral across it following
    the tyre model) changes nothing either when the yaw acceleration is logged.
    Differentiated from r instead (Savitzky-Golay, 0.05 s), ṙ is wrong where the
    window reaches into the hole, as for the forces of the analysis: there only."""
    d = drives["over"]
    truth_v = d.truth.get("v")
    log = without_v(clean_log(d.truth))
    ch = {k: x.copy() for k, x in log.channels.items()}
    ch["ay"][1000:1005] = np.nan
    est = estimate_lateral_velocity(replace(log, channels=ch), OVER)
    assert np.flatnonzero(np.isnan(est.v)).tolist() == [1000, 1001, 1002, 1003, 1004]
    assert np.nanmax(np.abs(est.v - truth_v)) < 3e-5
    keep = np.ones(len(log), dtype=bool)
    keep[3000:3200] = False  # 30.00-31.99 s
    with_acc = replace(log, channels={**log.channels, "yaw_acc": d.truth.get("yaw_acc")})
    holed = with_acc.take(np.flatnonzero(keep))
    est = estimate_lateral_velocity(holed, OVER)
    assert est.details["resampled_dt_s"] == pytest.approx(0.01)
    assert np.max(np.abs(est.v - truth_v[keep])) < 3e-5
    holed = log.take(np.flatnonzero(keep))
    err = np.abs(estimate_lateral_velocity(holed, OVER).v - truth_v[keep])
    edge = (np.abs(holed.time - 29.99) < 0.03) | (np.abs(holed.time - 32.0) < 0.03)
    assert err[~edge].max() < 2e-3 and err.max() < 0.02


def test_what_cannot_be_estimated_is_a_clear_error(drives) -> None:
    log = without_v(clean_log(drives["under"].truth))
    no_ay = replace(log, channels={k: x for k, x in log.channels.items() if k != "ay"})
    with pytest.raises(InputError, match=r"'v' missing .*estimates v when .*'ay'"):
        with_lateral_velocity(no_ay, UNDER)
    no_r = replace(log, channels={k: x for k, x in log.channels.items() if k != "yaw_rate"})
    with pytest.raises(InputError, match="'yaw_rate' missing"):
        with_lateral_velocity(no_r, UNDER)
    short = log.take(np.arange(300))  # 3 s: too short to identify C_r
    with pytest.raises(InputError, match=r"cannot be identified from this log.*give cr"):
        with_lateral_velocity(short, replace(UNDER, cr=None))
    assert with_lateral_velocity(short, UNDER).provenance["v_source"] == "estimated"
    slow = log.take(np.arange(0, len(log), 100))  # 1 Hz: the 0.3 Hz crossover needs 1.2 Hz
    with pytest.raises(InputError, match=r"sampled too slowly \(1 Hz\)"):
        with_lateral_velocity(slow, UNDER)


# -- the wiring ------------------------------------------------------------------------


def test_logged_v_is_left_alone() -> None:
    """v logged: the same arrays, v_source 'logged'; from β: 'beta'."""
    car, s = sim("under", rate=200.0)
    out = with_lateral_velocity(s, car)
    assert out.provenance["v_source"] == "logged" and out.channels["v"] is s.channels["v"]
    assert out.warnings == s.warnings
    res = analyse(s, car)
    assert res.signals.provenance["v_source"] == "logged"
    beta = replace(s, channels={**without_v(s).channels, "beta": np.arctan(s.get("v") / 10.0)})
    assert analyse(beta, car).signals.provenance["v_source"] == "beta"


def test_forced_estimate_keeps_the_logged_v(drives) -> None:
    d = drives["under"]
    res = analyse(clean_log(d.truth), UNDER, Options(estimate_v=True, classic=False))
    assert res.signals.provenance["v_source"] == "estimated"
    np.testing.assert_array_equal(res.signals.passthrough["v_logged"], d.truth.get("v"))
    warn = [w for w in res.warnings if w.startswith("v estimated (--estimate-v)")]
    assert len(warn) == 1 and "RMS difference to the logged v 0.000 m/s" in warn[0]
    no_ay = replace(d.logged, channels={k: x for k, x in d.logged.channels.items() if k != "ay"})
    with pytest.raises(InputError, match=r"^.*: --estimate-v: v cannot be estimated: no axle"):
        with_lateral_velocity(no_ay, UNDER, force=True)  # not from a_y = V̇ + U·r of the logged v
    with pytest.raises(InputError, match=r"analysis\.estimate_v must be true or false"):
        Options().updated({"estimate_v": "yes"}, "car.toml")


def test_cli_on_a_log_without_v_marks_the_summary_and_the_parquet(tmp_path: Path, drives) -> None:
    d = drives["over"]
    log = tmp_path / "drive.csv"
    write_log(without_v(d.logged), log)
    car = tmp_path / "car.toml"
    car.write_text(vehicle_toml(OVER))
    out = tmp_path / "out"
    res = invoke("analyse", str(log), "--vehicle", str(car), "--out", str(out))
    assert res.exit_code == 0, res.output
    warnings = [w for w in res.stderr.splitlines() if "v not logged: estimated" in w]
    assert len(warnings) == 1 and "C_r = 30000 N/rad" in warnings[0]
    md = (out / "drive.summary.md").read_text()
    assert "- lateral velocity v: estimated, not logged" in md
    assert "the verdict uses the estimate" in md
    summ = json.loads((out / "drive.summary.json").read_text())
    assert summ["provenance"]["v_source"] == "estimated"
    assert summ["provenance"]["lateral"]["tyre"]["c_r_source"] == "from the vehicle file"
    assert summ["options"]["estimate_v"] is False
    assert any("v not logged: estimated" in w for w in summ["warnings"])
    table = pq.read_table(out / "drive.yawq.parquet")
    meta = table.schema.metadata
    assert meta[b"yawq.v_source"] == b"estimated"
    assert json.loads(meta[b"yawq.settings"])["provenance"]["v_source"] == "estimated"
    assert "v" not in table.column_names  # not logged: only the estimate yawq used
    v = table.column("yawq_v").to_numpy()
    assert np.isfinite(v).all() and rms(v - d.truth.get("v")) < 0.05
    # with v logged, the same log is marked logged and says nothing about it
    write_log(d.logged, tmp_path / "with_v.csv")
    res = invoke("analyse", str(tmp_path / "with_v.csv"), "--vehicle", str(car),
                              "--out", str(out))  # fmt: skip
    assert res.exit_code == 0 and "v not logged" not in res.output
    assert "lateral velocity v" not in (out / "with_v.summary.md").read_text()
    table = pq.read_table(out / "with_v.yawq.parquet")
    assert table.schema.metadata[b"yawq.v_source"] == b"logged"


def test_cli_without_v_and_without_ay_is_one_line_exit_2(tmp_path: Path, drives) -> None:
    log = tmp_path / "bare.csv"
    sig = without_v(clean_log(drives["under"].truth))
    write_log(replace(sig, channels={k: x for k, x in sig.channels.items() if k != "ay"}), log)
    car = tmp_path / "car.toml"
    car.write_text(vehicle_toml(UNDER))
    res = invoke("analyse", str(log), "--vehicle", str(car), "--out", str(tmp_path))
    assert res.exit_code == 2
    err = res.stderr.strip()
    assert "\n" not in err and "Traceback" not in res.output
    assert err.startswith(f"yawq: error: {log}: column 'v' missing (have: time, steer, u,")
    assert "estimates v when the lateral acceleration 'ay'" in err
    assert not list(tmp_path.glob("bare.*.json"))


def test_an_estimate_that_fails_names_the_mapping_mistake_behind_it(monkeypatch) -> None:
    """When the estimate of V cannot be made and the plausibility checks see a mapping
    mistake (here a flipped a_y), the one-line error says both."""
    import yawq.pipeline as pipeline
    from yawq.errors import InputError
    from yawq.samples import table1_vehicle
    from yawq.signals import Signals
    from yawq.testing import SensorNoise, random_drive

    car = table1_vehicle("under")
    d = random_drive(car, seed=3, duration=60.0, noise=SensorNoise())
    ch = {k: x for k, x in d.logged.channels.items() if k != "v"}
    ch["ay"] = -ch["ay"]

    def fails(*args: object, **kw: object) -> Signals:
        raise InputError("cannot identify C_r from this log", "flip.csv")

    monkeypatch.setattr(pipeline, "with_lateral_velocity", fails)
    sig = Signals(time=d.logged.time, channels=ch, source="flip.csv")
    with pytest.raises(InputError) as err:
        pipeline.analyse(sig, car)
    text = str(err.value)
    # the likeliest cause first: the flip, which is why the estimator failed
    assert text.startswith("flip.csv: plausibility: ay flipped"), text
    assert text.endswith("; so cannot identify C_r from this log")
    assert "sign = -1" in text and "\n" not in text
    ch["ay"] = -ch["ay"]  # a correct map: the estimator's own error, unchanged
    with pytest.raises(InputError, match=r"^flip.csv: cannot identify C_r from this log$"):
        pipeline.analyse(Signals(time=d.logged.time, channels=ch, source="flip.csv"), car)
