"""How trustworthy are yawq's verdicts on noisy real logs? Simulated test-car drives.

    python benchmarks/noisy_verdicts.py                    # 3 drives per car, table
    python benchmarks/noisy_verdicts.py --seeds 10 --json figures.json
    python benchmarks/noisy_verdicts.py --real LOG.parquet --vehicle CAR.toml

Each drive is :func:`yawq.testing.random_drive`: 120 s of random cornering
(|a_y| ≤ 4 m/s²) at a speed varying between 10 and 18 m/s, logged at 100 Hz
as a test car logs it (IMU a_y and yaw rate, INS u and v, a steer encoder,
no force transducers) with :class:`yawq.testing.SensorNoise` (σ(a_y) 0.5 m/s²,
σ(r) 0.006 rad/s, σ(u), σ(v) 0.02 m/s, σ(δ) 0.001 rad + 0.0005 rad
quantisation, biases a_y 0.05 m/s², r 0.002 rad/s).

The truth is ``analyse`` of the noise-free drive with its true axle forces
logged, with default options. The logged drive is analysed with default
options (forces from a_y and a differentiated r) and with hand-tuned noise
options. :mod:`yawq.testing` compares them sample by sample; the table
shows the mean over the drives (seeds 0 … N−1) of each figure:

- ``wrong``: of the samples both call under or over, the share they disagree on;
- ``recall``: of the truth's under/over time, the share called the same;
- ``over T/L``: over-steer share of defined time, truth / log;
- ``undef T/L``: undefined share of the duration, truth / log;
- ``segs T/L``, ``ratio``: segment counts and log / truth.

Targets (for the defaults, with the test car's stated tolerances): wrong ≤ 3 %,
``corner`` ≥ 95 % (the truth's calls kept where |a_y| ≥ 0.5 m/s²), ratio ≤ 2; on a
real log at most one segment per second. Nothing here fails on them; the script reports (the
tests in ``tests/test_noisy_drives.py`` hold the defaults to them). The
``previous`` option set is the defaults before the noise-scaled floors and
the minimum segment (before / after in one run).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from benchmarks.drives import CARS  # noqa: E402
from yawq.measures import OVER  # noqa: E402
from yawq.pipeline import Options, Result, analyse  # noqa: E402
from yawq.testing import (  # noqa: E402
    CORNERING_AY,
    SensorNoise,
    VerdictScore,
    random_drive,
    score_results,
)
from yawq.vehicle import Vehicle  # noqa: E402

OPTION_SETS = {
    "default": Options(),
    # the defaults before the floors scaled with the noise and the minimum segment: per
    # sample, the Table 1 car's 50 N·m moment floor, the fixed 5e-4 rad slip floor
    "previous": Options(min_segment_s=0.0, min_lateral_acc=0.03, min_slip=5e-4),
    "tuned": Options(lowpass_hz=2.0, min_segment_s=0.2, hysteresis=0.02),
}

FIELDS = [  # (column, width, VerdictScore field, scale, format)
    ("wrong", 6, "wrong_share", 100.0, "{:5.1f}%"),
    ("recall", 7, "decisive_recall", 100.0, "{:5.1f}%"),
    ("corner", 7, "cornering_recall", 100.0, "{:5.1f}%"),
    ("over T", 7, "over_share_truth", 100.0, "{:5.1f}%"),
    ("over L", 7, "over_share_analysed", 100.0, "{:5.1f}%"),
    ("undef T", 7, "undefined_share_truth", 100.0, "{:5.1f}%"),
    ("undef L", 7, "undefined_share_analysed", 100.0, "{:5.1f}%"),
    ("segs T", 7, "segments_truth", 1.0, "{:7.0f}"),
    ("segs L", 7, "segments_analysed", 1.0, "{:7.0f}"),
    ("ratio", 6, "segment_ratio", 1.0, "{:6.1f}"),
]


def drive_scores(
    vehicle: Vehicle, steer: str, seed: int, duration: float = 120.0
) -> dict[str, VerdictScore]:
    """One drive: its score under each option set."""
    d = random_drive(vehicle, steer=steer, seed=seed, duration=duration)
    truth = analyse(d.truth, vehicle.exact(), Options())
    assert truth.forces.method == "logged"
    out = {}
    car = replace(vehicle, tolerances=SensorNoise().tolerances())  # as its team states them
    for name, opt in OPTION_SETS.items():
        logged = analyse(d.logged, car, opt)
        assert logged.forces.method == "accel"
        out[name] = score_results(truth, logged)
    return out


def mean_scores(scores: list[VerdictScore]) -> dict[str, float]:
    """Mean of each figure over drives (NaN-aware)."""
    keys = scores[0].to_dict().keys()
    return {k: float(np.nanmean([float(s.to_dict()[k]) for s in scores])) for k in keys}


def header() -> str:
    cols = "".join(f" {c:>{w}}" for c, w, *_ in FIELDS)
    return f"{'car':<18} {'options':<8}{cols}"


def row(car: str, opt: str, m: dict[str, float]) -> str:
    cells = "".join(f" {fmt.format(m[f] * k):>{w}}" for _, w, f, k, fmt in FIELDS)
    return f"{car:<18} {opt:<8}{cells}"


def simulated(n_seeds: int, duration: float = 120.0) -> dict[str, dict[str, dict[str, float]]]:
    """Mean figures per car and option set; prints the table."""
    print(f"random test-car drives: {duration:g} s, 100 Hz, 10-18 m/s, |a_y| <= 4 m/s^2, "
          f"seeds 0..{n_seeds - 1} (mean over drives)")  # fmt: skip
    print(header())
    table: dict[str, dict[str, dict[str, float]]] = {}
    for car, (vehicle, steer) in CARS.items():
        per_seed = [drive_scores(vehicle, steer, seed, duration) for seed in range(n_seeds)]
        table[car] = {}
        for opt in OPTION_SETS:
            m = mean_scores([s[opt] for s in per_seed])
            table[car][opt] = m
            print(row(car, opt, m))
    print(
        "targets (default options, the stated tolerances): wrong <= 3 %, corner >= 95 %, ratio <= 2"
    )
    return table


def real_log(log: str, vehicle_path: str) -> dict[str, dict[str, Any]]:
    """Segments per second and state shares of a real log, per option set."""
    from yawq.io.mapping import parse_channel_map
    from yawq.io.readers import read_log
    from yawq.vehicle import load_vehicle_file

    vf = load_vehicle_file(vehicle_path)
    assert vf.vehicle is not None
    cmap = parse_channel_map(vf.channels, vf.align, vf.path) if vf.channels or vf.align else None
    sig = read_log(log, fallback_map=cmap).signals
    base = Options().updated(vf.analysis, vf.path) if vf.analysis else Options()
    print(f"\nreal log {log} ({len(sig)} samples) with {vehicle_path}")
    print(f"{'options':<8} {'segs':>6} {'segs/s':>7} {'under':>7} {'neutral':>7} "
          f"{'over':>7} {'undef':>7} {'over/def':>8} {'under/def':>9} {'events':>6} "
          f"{'over@|ay|<0.5':>13}")  # fmt: skip
    out: dict[str, dict[str, Any]] = {}
    for name, opt in OPTION_SETS.items():
        tuned = {k: v for k, v in opt.to_dict().items() if v != getattr(Options(), k)}
        res: Result = analyse(sig, vf.vehicle, replace(base, **tuned))
        tot, dur = res.totals_s, res.duration_s
        defined = dur - tot["undefined"]
        shares = {k: tot[k] / dur if dur > 0 else float("nan") for k in tot}
        over_def = tot["over"] / defined if defined > 0 else float("nan")
        under_def = tot["under"] / defined if defined > 0 else float("nan")
        n = len(res.segments)
        n_ev = 0 if res.events is None else len(res.events.events)
        # the share of the over-steer time at |a_y| < 0.5 m/s²: straight running called over
        dt = np.diff(res.signals.time, append=res.signals.time[-1])
        over = res.state == OVER
        low = over & (np.abs(res.signals.get("ay")) < CORNERING_AY)
        over_low = float(dt[low].sum() / dt[over].sum()) if over.any() else float("nan")
        print(f"{name:<8} {n:>6} {n / dur:>7.2f} " + " ".join(
            f"{100 * shares[k]:>6.1f}%" for k in ("under", "neutral", "over", "undefined")
        ) + f" {100 * over_def:>7.1f}% {100 * under_def:>8.1f}% {n_ev:>6}"
          f" {100 * over_low:>12.1f}%")  # fmt: skip
        out[name] = {"segments": n, "segments_per_s": n / dur, "duration_s": dur,
                     "shares": shares, "over_share_of_defined": over_def,
                     "under_share_of_defined": under_def, "events": n_ev,
                     "over_share_at_low_ay": over_low}  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0] if __doc__ else None)
    ap.add_argument("--seeds", type=int, default=3, help="drives per car (seeds 0..N-1)")
    ap.add_argument("--duration", type=float, default=120.0, help="s per drive (120)")
    ap.add_argument("--real", metavar="LOG", help="also a real log (needs --vehicle)")
    ap.add_argument("--vehicle", metavar="CAR", help="the real log's vehicle file (TOML)")
    ap.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    args = ap.parse_args(argv)
    if bool(args.real) != bool(args.vehicle):
        ap.error("--real and --vehicle go together")
    t0 = time.perf_counter()
    figures: dict[str, Any] = {"simulated": simulated(args.seeds, args.duration)}
    if args.real:
        figures["real"] = real_log(args.real, args.vehicle)
    print(f"({time.perf_counter() - t0:.1f} s)")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + "\n", "utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
