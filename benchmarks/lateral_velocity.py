"""How good is yawq's lateral velocity estimate (yawq.lateral) where V is not logged?

    python benchmarks/lateral_velocity.py                       # simulated drives, table
    python benchmarks/lateral_velocity.py --real stanford_track_20140222.parquet
    python benchmarks/lateral_velocity.py --real LOG --vehicle CAR.toml --seeds 5 --json f.json

**Simulated drives** (:func:`yawq.testing.random_drive`, 120 s, 100 Hz, the cars
of ``benchmarks/noisy_verdicts.py``), logged with the test car's sensor
noise (:class:`yawq.testing.SensorNoise`) and without: V is withheld and
estimated, with C_r from the vehicle file ("file") and identified from the
log ("log"). Per car, the mean over the seeds of

- ``rms v``: RMS of the true V; ``err file`` / ``err log``: RMS error of
  the estimate against the truth [m/s];
- ``C_r log``: the identified C_r against the true one [%];
- ``agree``: of the samples that the analysis with the logged (noisy) V
  and the one with the estimate both call under or over, the share they
  call alike; ``wrong L/E``: the share of the truth's decisive samples
  (true forces, no noise) that the analysis with the logged V / with the
  estimate calls the other way (``yawq.testing``).

**A real log** (``--real``): the vehicle file (``--vehicle``) must map the
logged V (the reference, e.g. an INS); without ``--vehicle`` the Stanford
track log's vehicle and map of the README are used. The reference V is
withheld and estimated; the figures are the RMS error against it over the
samples with U ≥ 1 m/s ("while moving") and the agreement of the verdicts
(the state column of ``yawq analyse``) on the samples both call under or
over, the over-steer share of defined time and the share of the reference's
over-steer time called over ("over found"), for the estimate, for V = 0 (what users fake) and for variants
(the published stiffness, other crossovers). Targets: RMS
≤ 0.3 m/s, agreement ≥ 85 %. Nothing here fails on them; the script
reports.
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
from yawq.derive import derive  # noqa: E402
from yawq.lateral import estimate_lateral_velocity  # noqa: E402
from yawq.measures import OVER  # noqa: E402
from yawq.pipeline import Options, Result, analyse  # noqa: E402
from yawq.signals import Signals  # noqa: E402
from yawq.testing import LOGGED, random_drive, score_results, score_states  # noqa: E402
from yawq.vehicle import Vehicle, parse_vehicle_file  # noqa: E402

#: the Stanford track log's vehicle and map (README, "Worked example: a real track log")
STANFORD = {
    "vehicle": {"name": "Stanford test car (MBDS dataset)", "mass": 982.0,
                "yaw_inertia": 1605.0, "a": 1.33, "b": 1.07},
    "channels": {"time": "t", "steer": "delta", "u": "vx", "v": "vy", "yaw_rate": "yawRate",
                 "ay": "ayCGFilt", "yaw_acc": "yawAngAccFilt"},
}  # fmt: skip
#: the axle stiffnesses the published estimators use on that log (MBDS repository)
PUBLISHED_CF_CR = (70000.0, 120000.0)
MOVING = 1.0  # m/s, "while moving": the analysis' default min_speed


def _without_v(sig: Signals) -> Signals:
    return replace(sig, channels={k: x for k, x in sig.channels.items() if k != "v"})


def _rms(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


def _found(ref: Result, other: Result, code: int) -> float:
    """Share of the reference's time in state ``code`` that ``other`` calls the same."""
    dur = np.concatenate((np.diff(ref.signals.time), [0.0]))
    in_ref = ref.state == code
    total = float(dur[in_ref].sum())
    return float(dur[in_ref & (other.state == code)].sum()) / total if total > 0 else float("nan")


def _agreement(ref: Result, other: Result) -> float:
    """Share of the samples both call under or over that they call alike."""
    return 1.0 - score_states(ref.signals.time, ref.state, other.state).wrong_share


# ---------------------------------------------------------------------------
# simulated drives


def clean_log(truth: Signals) -> Signals:
    """What perfect sensors log of a drive (``SensorNoise.none()``: the truth's channels)."""
    return Signals(time=truth.time, channels={c: truth.get(c) for c in LOGGED}, source="<clean>")


def drive_figures(vehicle: Vehicle, truth: Signals, logged_v: Signals) -> dict[str, float]:
    """One drive, its truth and a log of it: estimate errors, identified C_r, verdicts."""
    v_true = truth.get("v")
    blind = _without_v(logged_v)
    est_file = estimate_lateral_velocity(blind, vehicle)
    est_log = estimate_lateral_velocity(blind, replace(vehicle, cf=None, cr=None))
    assert vehicle.cr is not None
    true_states = analyse(truth, vehicle, Options())
    logged = analyse(logged_v, vehicle, Options())
    estimated = analyse(blind, vehicle, Options())
    return {
        "rms_v": _rms(v_true),
        "err_file": _rms(est_file.v - v_true),
        "err_log": _rms(est_log.v - v_true),
        "c_r_log_error": est_log.tyre.c_r / vehicle.cr - 1.0,
        "agreement": _agreement(logged, estimated),
        "wrong_logged": score_results(true_states, logged).wrong_share,
        "wrong_estimated": score_results(true_states, estimated).wrong_share,
    }


COLUMNS = [  # (header, width, key, scale, format)
    ("rms v", 7, "rms_v", 1.0, "{:7.3f}"),
    ("err file", 8, "err_file", 1.0, "{:8.4f}"),
    ("err log", 8, "err_log", 1.0, "{:8.4f}"),
    ("C_r log", 8, "c_r_log_error", 100.0, "{:+7.1f}%"),
    ("agree", 7, "agreement", 100.0, "{:6.1f}%"),
    ("wrong L", 8, "wrong_logged", 100.0, "{:7.1f}%"),
    ("wrong E", 8, "wrong_estimated", 100.0, "{:7.1f}%"),
]


def simulated(n_seeds: int) -> dict[str, dict[str, dict[str, float]]]:
    """Mean figures per car, noisy and clean; prints the table."""
    print(f"random test-car drives, 120 s at 100 Hz, V withheld; seeds 0..{n_seeds - 1} (means)")
    print(f"{'car':<18} {'log':<6}" + "".join(f" {c:>{w}}" for c, w, *_ in COLUMNS))
    table: dict[str, dict[str, dict[str, float]]] = {}
    for car, (vehicle, steer) in CARS.items():
        drives = [random_drive(vehicle, steer=steer, seed=s) for s in range(n_seeds)]
        table[car] = {}
        for label in ("noisy", "clean"):
            runs = [
                drive_figures(
                    vehicle, d.truth, d.logged if label == "noisy" else clean_log(d.truth)
                )
                for d in drives
            ]
            mean = {k: float(np.nanmean([r[k] for r in runs])) for k in runs[0]}
            table[car][label] = mean
            cells = "".join(f" {fmt.format(mean[k] * s):>{w}}" for _, w, k, s, fmt in COLUMNS)
            print(f"{car:<18} {label:<6}{cells}")
    return table


# ---------------------------------------------------------------------------
# a real log


def real_log(log: str, vehicle_path: str | None) -> dict[str, Any]:
    """The estimate against the log's own V (the reference), and the verdicts."""
    from yawq.io.mapping import parse_channel_map
    from yawq.io.readers import read_log
    from yawq.vehicle import load_vehicle_file

    vf = load_vehicle_file(vehicle_path) if vehicle_path else parse_vehicle_file(STANFORD, "")
    assert vf.vehicle is not None
    vehicle = vf.vehicle
    cmap = parse_channel_map(vf.channels, vf.align, vf.path) if vf.channels or vf.align else None
    sig = read_log(log, channel_map=cmap).signals
    if not sig.has("v"):
        raise SystemExit(f"{log}: the map gives no v, so there is nothing to compare with")
    opt = Options().updated(vf.analysis, vf.path) if vf.analysis else Options()
    v_ref = derive(sig, vehicle, opt.convention).get("v")
    moving = sig.get("u") >= MOVING
    ref = analyse(sig, vehicle, opt)
    blind = _without_v(sig)
    cf, cr = PUBLISHED_CF_CR
    variants: list[tuple[str, Vehicle, float | None]] = [
        ("estimate (C_r from the log)", vehicle, None),
        (f"estimate, cr = {cr:.0f} N/rad in the file", replace(vehicle, cf=cf, cr=cr), None),
        ("estimate, crossover 0.1 Hz", vehicle, 0.1),
        ("estimate, crossover 1 Hz", vehicle, 1.0),
    ]
    print(f"\nreal log {log}: {len(sig)} samples, {int(moving.sum())} moving (u >= {MOVING:g} m/s)")
    print(f"reference: the logged v (RMS {_rms(v_ref[moving]):.3f} m/s while moving)")
    print(
        f"{'v used':<40} {'RMS error':>10} {'agree':>7} {'over/def':>9} {'over found':>10} "
        f"{'C_r':>8} {'k':>5}"
    )
    over_ref = ref.totals_s["over"] / (ref.duration_s - ref.totals_s["undefined"])
    print(f"{'logged (reference)':<40} {'':>10} {'':>7} {100 * over_ref:>8.1f}%")
    rows: dict[str, Any] = {}
    zero = analyse(replace(sig, channels={**sig.channels, "v": np.zeros(len(sig))}), vehicle, opt)
    cases: list[tuple[str, np.ndarray, Result, float | None, float | None]] = [
        ("v = 0", np.zeros(len(sig)), zero, None, None)
    ]
    for name, car, crossover in variants:
        derived = derive(blind, car, opt.convention)
        kw = {} if crossover is None else {"crossover_hz": crossover}
        est = estimate_lateral_velocity(
            derived, car, forces=opt.forces, derivative_window_s=opt.derivative_window_s, **kw
        )
        if crossover is None and car is vehicle:  # the pipeline's own path (yawq analyse)
            res = analyse(blind, car, opt)
        else:
            res = analyse(replace(blind, channels={**blind.channels, "v": est.v}), car, opt)
        cases.append((name, est.v, res, est.tyre.c_r, est.tyre.k))
    for name, v, res, c_r, k in cases:
        err = _rms((v - v_ref)[moving])
        agree = _agreement(ref, res)
        over = res.totals_s["over"] / (res.duration_s - res.totals_s["undefined"])
        found = _found(ref, res, OVER)
        extra = "" if c_r is None else f" {c_r:>8.0f} {k:>5.2f}"
        print(
            f"{name:<40} {err:>9.3f}  {100 * agree:>6.1f}% {100 * over:>8.1f}% "
            f"{100 * found:>9.1f}%{extra}"
        )
        rows[name] = {"rms_error_m_per_s": err, "agreement": agree, "over_share_of_defined": over,
                      "over_found": found, "c_r": c_r, "k": k}  # fmt: skip
    print("targets: RMS error <= 0.3 m/s, agreement >= 85 %")
    return {"samples": len(sig), "moving": int(moving.sum()), "rms_v_ref": _rms(v_ref[moving]),
            "over_share_of_defined_ref": over_ref, "cases": rows}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0] if __doc__ else None)
    ap.add_argument("--seeds", type=int, default=3, help="drives per car (seeds 0..N-1)")
    ap.add_argument("--real", metavar="LOG", help="also a real log whose map gives v")
    ap.add_argument("--vehicle", metavar="CAR", help="its vehicle file with the map")
    ap.add_argument("--no-sim", action="store_true", help="skip the simulated drives")
    ap.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    figures: dict[str, Any] = {}
    if not args.no_sim:
        figures["simulated"] = simulated(args.seeds)
    if args.real:
        figures["real"] = real_log(args.real, args.vehicle)
    print(f"({time.perf_counter() - t0:.1f} s)")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + "\n", "utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
