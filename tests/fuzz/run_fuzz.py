"""Standalone fuzzer of the log readers, for longer runs than CI's (not collected by
pytest: the name does not start with ``test_``).

    python tests/fuzz/run_fuzz.py --seconds 120 [--seed 1] [--formats csv,mcap-ros2]
                                  [--crashes tests/regressions/found]

Round-robin over the seed formats, it mutates the seed bytes (``random``,
seeded: a run is reproducible up to timing), runs the oracle of
``tests/fuzz/harness.py`` and prints executions, results, YawqErrors and
findings per format. Each finding's mutated bytes are saved in ``--crashes``
with its traceback; the exit code is 1 if there was any.
"""

from __future__ import annotations

import argparse
import random
import sys
import tempfile
import time
import traceback
from collections import Counter
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make ``tests.fuzz`` importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from tests.fuzz.harness import (
    SEEDS,
    FindingError,
    build_seeds,
    inputs_for,
    mutate,
    oracle,
    random_ops,
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--formats", default=",".join(SEEDS))
    ap.add_argument("--crashes", default="fuzz-findings", help="folder for findings")
    args = ap.parse_args(argv)
    names = [n for n in args.formats.split(",") if n]
    unknown = sorted(set(names) - set(SEEDS))
    if unknown:
        ap.error(f"unknown format(s) {', '.join(unknown)} (have: {', '.join(SEEDS)})")
    rng = random.Random(args.seed)
    stats = {n: Counter() for n in names}
    findings = 0
    with tempfile.TemporaryDirectory(prefix="yawq-fuzz-") as tmp:
        base = Path(tmp)
        seeds = build_seeds(base)
        t0 = time.monotonic()
        i = 0
        while time.monotonic() - t0 < args.seconds:
            name = names[i % len(names)]
            i += 1
            seed = seeds[name]
            ops = random_ops(rng)
            data = mutate(seed.data, ops)
            path = seed.place(data, base / "case")
            car, cmap = inputs_for(name, base, rng.random() < 0.5, rng.random() < 0.5)
            stats[name]["executions"] += 1
            try:
                stats[name][oracle(path, car, cmap)] += 1
            except FindingError as exc:
                findings += 1
                stats[name]["findings"] += 1
                out = Path(args.crashes)
                out.mkdir(parents=True, exist_ok=True)
                stem = f"{name}-{findings:03d}"
                (out / f"{stem}.bin").write_bytes(data)
                (out / f"{stem}.txt").write_text(
                    f"seed {name}, vehicle {car}, map {cmap}\nops {ops!r}\n\n"
                    + "".join(traceback.format_exception(exc.__cause__ or exc))
                )
                print(f"FINDING {stem}: {exc}", flush=True)
        elapsed = time.monotonic() - t0
    total = Counter()
    for name in names:
        s = stats[name]
        total.update(s)
        print(
            f"{name:14} {s['executions']:6d} executions  {s['result']:5d} results  "
            f"{s['error']:5d} YawqErrors  {s['findings']:3d} findings"
        )
    print(
        f"{'total':14} {total['executions']:6d} executions in {elapsed:.1f} s "
        f"({total['executions'] / max(elapsed, 1e-9):.1f}/s), {findings} findings"
    )
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
