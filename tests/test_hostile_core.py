"""Hostile input to the analysis core: results that were silently wrong.

Each class has its exact reproduction and one variant:

* time gaps credited to the state before them;
* options out of range (ε = 5 made an over-steering car neutral);
* misspelt sections and keys in the TOML files yawq reads;
* topic clocks that disagree (the analysis silently cut to the overlap);
* a car at standstill classified (``--min-speed 0 --exact-kinematics``);
* samples undefined for a reason not in the list (overflowing forces).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from yawq import measures, thresholds
from yawq.outputs.logs import write_log
from yawq.pipeline import UNDEFINED_REASONS, Options, Result, analyse
from yawq.samples import MESSAGE_MAP, map_toml, message_topics, table1_vehicle
from yawq.samples.msgwrite import write_message_log
from yawq.signals import Signals
from yawq.testing import random_drive

from .conftest import invoke, sim, vehicle_toml

V_OVER, S_OVER = sim("over", rate=100.0, duration=3.0)
V_UNDER, S1K = sim("under", rate=1000.0, duration=3.0)


def cli(*args: str) -> tuple[int, str, dict | None]:
    """Run ``yawq analyse ... --json --no-write``: exit code, stderr, summary (or None)."""
    res = invoke("analyse", *args, "--json", "--no-write")
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    assert "Traceback" not in res.output and "internal error" not in res.stderr, res.stderr
    assert all(line.startswith("yawq: ") for line in res.stderr.splitlines()), res.stderr
    first = res.stdout.splitlines()[0] if res.stdout.strip() else ""
    summ = json.loads(first) if first.startswith("{") else None
    if summ is not None and "error" in summ:
        summ = None
    return res.exit_code, res.stderr, summ


def one_error(err: str, path: Path, *needles: str) -> None:
    """Exactly one ``yawq: error: <path>: ...`` line containing every needle."""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"yawq: error: {path}: "), err
    for n in needles:
        assert n in lines[0], (n, err)


def over_log(tmp_path: Path, time: np.ndarray | None = None, name: str = "run.csv") -> Path:
    """The Table 1 over-steer step at 100 Hz as CSV, its vehicle in ``car.toml``."""
    sig = S_OVER
    if time is not None:
        sig = Signals(time=time, channels=dict(S_OVER.channels), source=name)
    log = tmp_path / name
    write_log(sig, log)
    (tmp_path / "car.toml").write_text(vehicle_toml(V_OVER))
    return log


# ------------------------------------------------------------------ gaps


def test_gap_of_100_s_is_undefined_and_fails_the_gate(tmp_path: Path) -> None:
    """Exact reproduction: an over-steering log with a 100 s hole passed --max-over-fraction 0.5."""
    t = S_OVER.time.copy()
    t[150:] += 100.0
    log = over_log(tmp_path, t)
    code, err, s = cli(str(log), "-V", str(tmp_path / "car.toml"), "--max-over-fraction", "0.5")
    assert code == 1 and s is not None, err
    assert s["undefined_samples"]["gap"] == 1
    hole = t[150] - t[149]
    assert s["totals_s"]["undefined"] == pytest.approx(hole, abs=1e-9)
    assert s["defined_s"] == pytest.approx(t[-1] - t[0] - hole, abs=1e-9)
    assert s["fractions_of_defined"]["over"] > 0.9
    gaps = [seg for seg in s["segments"] if seg["state"] == "undefined"]
    assert len(gaps) == 1 and gaps[0]["start_s"] == pytest.approx(t[149] - t[0])
    assert gaps[0]["end_s"] == pytest.approx(t[150] - t[0])
    # the hole the verdict bridges (its resolution, at most 0.1 s) beats 3 median steps
    assert s["gap_threshold_s"] == pytest.approx(0.1, rel=1e-6)
    assert any("gap(s) in the time stamps" in w and "'gap'" in w for w in s["warnings"])
    assert "yawq: warning:" in err


def test_clock_jump_variant_and_max_gap_option(tmp_path: Path) -> None:
    """Variant: a 0.5 s clock jump at 100 Hz; --max-gap sets the threshold explicitly."""
    t = S_OVER.time.copy()
    t[200:] += 0.5
    log = over_log(tmp_path, t)
    car = str(tmp_path / "car.toml")
    _, _, s = cli(str(log), "-V", car)
    assert s is not None and s["undefined_samples"]["gap"] == 1
    assert s["totals_s"]["undefined"] == pytest.approx(0.51, abs=1e-9)
    _, _, s = cli(str(log), "-V", car, "--max-gap", "1.0")  # the jump is below this limit
    assert s is not None and s["undefined_samples"]["gap"] == 0 and s["gap_threshold_s"] == 1.0
    assert not any("gap" in w for w in s["warnings"])


def dropped(sig: Signals, share: float, seed: int, hole: tuple[float, float] | None = None):
    """``sig`` with ``share`` of its samples dropped at random (never the first or the
    last), and with ``hole`` the samples strictly inside (t0, t1) too."""
    keep = np.random.default_rng(seed).random(len(sig)) >= share
    keep[[0, -1]] = True
    if hole is not None:
        keep &= ~((sig.time > hole[0]) & (sig.time < hole[1]))
    return sig.take(np.flatnonzero(keep))


def gap_time(res: Result) -> float:
    """Seconds credited to no state because of gaps: the steps after the gap samples."""
    at = np.flatnonzero(res.reason_bits & (1 << UNDEFINED_REASONS.index("gap")))
    t = res.signals.time
    return float((t[at + 1] - t[at]).sum())


DRIVES = {  # 200 Hz: a clean sine (no minimum segment) and a noisy test-car drive (one)
    "clean sine": lambda: sim("under", steer="sine", rate=200.0, duration=20.0),
    "noisy drive": lambda: (
        table1_vehicle("under"),
        random_drive(table1_vehicle("under"), duration=60.0, rate=200.0, seed=3).logged,
    ),
}


@pytest.mark.parametrize("drive", DRIVES)
def test_samples_dropped_at_random_are_no_gaps_but_a_dropout_is(drive: str) -> None:
    """A 200 Hz log with 30 % of its samples dropped at random lost 5-9 % of its time to
    'gap' (holes of 15-30 ms > 3 median steps); a gap is now only a hole longer than the
    verdict resolves (0.1 s here), and a 0.5 s dropout still is one."""
    car, full = DRIVES[drive]()
    sig = dropped(full, 0.3, seed=7)
    t = sig.time
    steps = np.diff(t)
    median = float(np.median(steps))
    assert median == pytest.approx(0.005)
    # the old rule, 3 median steps, given explicitly: its gaps are exactly the long steps
    old = analyse(sig, car, Options(max_gap_s=3.0 * median))
    want = steps > 3.0 * median
    assert old.undefined_counts["gap"] == int(want.sum()) > 20
    assert gap_time(old) == pytest.approx(float(steps[want].sum()), abs=1e-12)
    assert gap_time(old) > 0.05 * old.duration_s
    # by default: none of the holes of up to 0.1 s is a gap (the longest here is shorter)
    res = analyse(sig, car)
    assert res.thresholds is not None
    assert res.gap_threshold_s == thresholds.MAX_GAP_BRIDGE_S == 0.1
    assert res.thresholds.min_segment_s == (0.0 if drive == "clean sine" else pytest.approx(
        0.25 / res.signals.provenance["derive"]["lowpass"]["cutoff_hz"]))  # fmt: skip
    assert steps.max() < 0.1 and res.undefined_counts["gap"] == 0 and gap_time(res) == 0.0
    assert gap_time(res) < 0.005 * res.duration_s
    assert not any("gap(s)" in w for w in res.warnings)
    # a genuine dropout of 0.5 s: exactly one gap, its hole undefined time
    holed = dropped(full, 0.3, seed=7, hole=(10.0, 10.5))
    th = holed.time
    res = analyse(holed, car)
    at = int(np.flatnonzero(np.diff(th) > 0.1)[0])
    assert res.undefined_counts["gap"] == 1 and res.state[at] == measures.UNDEFINED
    assert th[at] < 10.0 and th[at + 1] >= 10.5
    assert gap_time(res) == pytest.approx(th[at + 1] - th[at], abs=1e-12)
    seg = next(s for s in res.segments if s.first_sample <= at < s.first_sample + s.n_samples)
    assert seg.state == "undefined" and seg.start_s <= th[at] and seg.end_s >= th[at + 1]
    assert any("1 gap(s)" in w and "verdict's time resolution" in w for w in res.warnings)


def test_uniform_log_has_no_gap() -> None:
    res = analyse(S_OVER, V_OVER)
    assert res.undefined_counts["gap"] == 0 and res.totals_s["undefined"] == 0.0


# ------------------------------------------------------------------ option ranges


def test_epsilon_5_is_rejected_on_the_command_line(tmp_path: Path) -> None:
    """Exact reproduction: --epsilon 5 made an over-steering car neutral and the gate pass."""
    log = over_log(tmp_path)
    code, err, _ = cli(str(log), "-V", str(tmp_path / "car.toml"), "--epsilon", "5",
                       "--max-over-fraction", "0.5")  # fmt: skip
    assert code == 2
    assert err.splitlines() == [
        "yawq: error: command line: --epsilon must be in (0, 1) (-), got 5.0"
    ]


def test_epsilon_in_the_vehicle_file_is_rejected(tmp_path: Path) -> None:
    log = over_log(tmp_path)
    car = tmp_path / "car.toml"
    car.write_text(vehicle_toml(V_OVER) + "\n[analysis]\nepsilon = 5\n")
    code, err, _ = cli(str(log), "-V", str(car))
    assert code == 2
    one_error(err, car, "analysis.epsilon must be in (0, 1)", "got 5")


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--epsilon", "0"], "--epsilon must be in (0, 1)"),
        (["--min-moment", "0"], "--min-moment must be > 0"),
        (["--min-slip", "0"], "--min-slip must be in (0, 0.5]"),
        (["--min-speed", "-1"], "--min-speed must be >= 0"),
        (["--min-segment", "-0.1"], "--min-segment must be >= 0"),
        (["--derivative-window", "0"], "--derivative-window must be in (0, 10]"),
        (["--lowpass-hz", "-5"], "--lowpass-hz must be >= 0"),
        (["--hysteresis", "0.05"], "hysteresis must be smaller than epsilon"),
        (["--max-gap", "0"], "--max-gap must be > 0"),
        (["--step-time", "nan"], "--step-time must be a finite number"),
    ],
)
def test_every_option_is_range_checked(tmp_path: Path, args: list[str], needle: str) -> None:
    log = over_log(tmp_path)
    code, err, _ = cli(str(log), "-V", str(tmp_path / "car.toml"), *args)
    assert code == 2 and len(err.splitlines()) == 1 and needle in err, err


def test_options_in_range_are_accepted() -> None:
    opt = Options().updated({"epsilon": 0.5, "hysteresis": 0.2, "min_speed": 0}, "x")
    assert (opt.epsilon, opt.hysteresis, opt.min_speed) == (0.5, 0.2, 0.0)


# ------------------------------------------------------------------ TOML keys


def test_misspelt_criteria_section_is_an_error(tmp_path: Path) -> None:
    """Exact reproduction: [critera] beside [criteria] was ignored and the gate passed."""
    log = over_log(tmp_path)
    gate = tmp_path / "gate.toml"
    gate.write_text("[criteria]\nmax_under = 5.0\n\n[critera]\nmax_over = 0.1\n")
    code, err, _ = cli(str(log), "-V", str(tmp_path / "car.toml"), "--criteria", str(gate))
    assert code == 2
    one_error(err, gate, "unknown section 'critera'", "did you mean 'criteria'?")


@pytest.mark.parametrize(
    ("where", "text", "needles"),
    [
        ("vehicle", "\n[derive]\nsteering_ratio = 15\n", ("unknown section 'derive'",)),
        ("vehicle", "\n[analysis]\nepsilom = 0.1\n", ("unknown option 'epsilom'", "'epsilon'")),
        ("vehicle", "\n[criteria]\nmax_ovr = 0.1\n", ("unknown criterion 'max_ovr'", "'max_over'")),
        (
            "vehicle",
            '\n[channels.u]\nfeild = "u"\n',
            ("unknown key in [channels.u] 'feild'", "'field'"),
        ),
        ("vehicle", "\n[align]\nrate = 100\n", ("unknown key in [align] 'rate'", "'rate_hz'")),
        ("map", '[chanels]\nu = "u"\n', ("unknown section 'chanels'", "'channels'")),
        ("map", '[channels]\nyawrate = "r"\n', ("unknown channel 'yawrate'", "'yaw_rate'")),
    ],
)
def test_unknown_keys_name_the_nearest_valid_one(
    tmp_path: Path, where: str, text: str, needles: tuple[str, ...]
) -> None:
    log = over_log(tmp_path)
    car = tmp_path / "car.toml"
    args = [str(log), "-V", str(car)]
    if where == "vehicle":
        car.write_text(vehicle_toml(V_OVER) + text)
        bad = car
    else:
        bad = tmp_path / "map.toml"
        bad.write_text(text)
        args += ["--map", str(bad)]
    code, err, _ = cli(*args)
    assert code == 2
    one_error(err, bad, *needles)


# ------------------------------------------------------------------ clocks


def _mcap_with_offset(tmp_path: Path, topic: str, offset_ns: int) -> Path:
    topics = message_topics(S1K)
    for td in topics:
        if td.topic == topic:
            td.t_ns = td.t_ns + offset_ns
    meta = {"yawq": {"vehicle": json.dumps(V_UNDER.to_dict()), "channels": json.dumps(MESSAGE_MAP)}}
    return write_message_log(tmp_path / "run.mcap", "mcap-ros2", topics, metadata=meta)


def test_topic_clock_off_by_2_5_s_is_warned(tmp_path: Path) -> None:
    """Exact reproduction: one topic 2.5 s off silently cut a 3 s log to 0.5 s."""
    log = _mcap_with_offset(tmp_path, "/vehicle/steering_angle", 2_500_000_000)
    code, err, s = cli(str(log))
    assert code == 0 and s is not None, err
    assert s["duration_s"] == pytest.approx(0.5, abs=0.03)
    (w,) = [w for w in s["warnings"] if "share only" in w]
    assert "'steer' starts last" in w and "83 % not analysed" in w and "clocks disagree" in w


def test_topic_clock_behind_variant_and_aligned_clocks_stay_quiet(tmp_path: Path) -> None:
    """Variant: the wrench topic 1 s behind (it ends first); aligned topics give no warning."""
    log = _mcap_with_offset(tmp_path, "/axle/front/wrench", -1_000_000_000)
    _, err, s = cli(str(log))
    assert s is not None, err
    (w,) = [w for w in s["warnings"] if "share only" in w]
    assert "'fy_front' ends first" in w
    (tmp_path / "ok").mkdir()
    log = _mcap_with_offset(tmp_path / "ok", "/imu", 0)
    _, err, s = cli(str(log))
    assert s is not None and not any("share only" in w for w in s["warnings"]), err


def test_message_map_toml_still_parses() -> None:
    assert "[channels" in map_toml(MESSAGE_MAP)


# ------------------------------------------------------------------ standstill


def _constant(u: float, n: int = 200) -> Signals:
    t = np.arange(n) / 100.0
    ch = {"steer": 0.02, "u": u, "v": -0.1, "yaw_rate": 0.15, "fy_front": 1500.0,
          "fy_rear": 1300.0}  # fmt: skip
    return Signals(time=t, channels={k: np.full(n, x) for k, x in ch.items()}, source="c")


def test_standstill_is_undefined_with_min_speed_0_and_exact_kinematics() -> None:
    """Exact reproduction: U = 0 was classified with --min-speed 0 --exact-kinematics."""
    opt = Options(min_speed=0.0, exact_kinematics=True, classic=False)
    res = analyse(_constant(0.0), V_OVER, opt)
    assert (res.state == measures.UNDEFINED).all()
    assert res.undefined_counts["low_speed"] == 200


@pytest.mark.parametrize("exact", [True, False])
def test_reversing_is_undefined_at_min_speed_0(exact: bool) -> None:
    """Variant: reversing (U < 0), both kinematic forms, through the fused core and the reference."""
    opt = Options(min_speed=0.0, exact_kinematics=exact, classic=False)
    res = analyse(_constant(-3.0), V_OVER, opt)
    assert (res.state == measures.UNDEFINED).all() and res.undefined_counts["low_speed"] == 200
    ref = measures.undefined_reasons(0.02, np.array([0.0, -3.0, 3.0]), -0.1, 0.15, 1500.0,
                                     1300.0, 1.2, 1.4, min_speed=0.0, min_slip=5e-4,
                                     min_moment=50.0, exact=exact)  # fmt: skip
    assert ref["low_speed"].tolist() == [True, True, False]


# ------------------------------------------------------------------ overflow


def test_overflowing_forces_have_a_reason_and_a_warning(tmp_path: Path) -> None:
    """Exact reproduction: finite forces of 1e308 N overflow a·F_yf + b·F_yr: no reason, no warning."""
    t = np.arange(200) / 100.0
    cols = {"time": t, "steer": np.full(200, 0.02), "u": np.full(200, 10.0),
            "v": np.full(200, -0.1), "yaw_rate": np.full(200, 0.15),
            "fy_front": np.full(200, 1500.0), "fy_rear": np.full(200, 1300.0)}  # fmt: skip
    cols["fy_front"][50:60] = 1e308
    cols["fy_rear"][50:60] = 1e308
    log = tmp_path / "run.csv"
    log.write_text(
        ",".join(cols) + "\n"
        + "".join(",".join(repr(float(cols[c][i])) for c in cols) + "\n" for i in range(200))
    )  # fmt: skip
    (tmp_path / "car.toml").write_text(vehicle_toml(V_OVER))
    code, err, s = cli(str(log), "-V", str(tmp_path / "car.toml"), "--no-classic")
    assert code == 0 and s is not None, err
    assert s["undefined_samples"]["overflow"] == 10
    assert s["undefined_samples_total"] == 10
    assert any("overflowed" in w for w in s["warnings"])


def test_every_undefined_sample_has_a_reason() -> None:
    """Variant: a random mix of hostile values; the union of the reasons is the undefined set."""
    rng = np.random.default_rng(7)
    n = 2000
    big = rng.choice([1.0, 1e200, 1e308, -1e308], size=(6, n), p=[0.9, 0.04, 0.03, 0.03])
    x = rng.uniform(-1.0, 1.0, (6, n)) * big  # |x| <= 1e308: finite
    x[1] = np.abs(x[1]) + 0.5
    out = measures.evaluate(*x, 1.2, 1.4)
    union = np.zeros(n, bool)
    for k in measures.REASONS:
        union |= out[k]
    assert (union == out["undefined"]).all()
    assert out["overflow"].any()
