"""Fleets: one ``yawq analyse`` over a batch of logs, in 1 process, with ``--jobs N``
and on a local Dask cluster of N worker processes (``--scheduler``), timed in one run.

    python benchmarks/fleet.py                     # 1,000 small logs and 20 large ones
    python benchmarks/fleet.py --small 200 --large 4 --large-rows 200000
    python benchmarks/fleet.py --quick             # a smoke run (the tests)

The logs are :func:`bench.noisy_signals` (the noisy 1 kHz sine-steer log of the
``floor`` case: noise estimate, low-pass, forces from a_y, uncertainty and
events all run), ``--small-rows`` rows each for the small batch (default
2,000: two seconds) and ``--large-rows`` for the large one (default 1 M),
copies of one generated file. Every run is a whole command (``python -m
yawq analyse FOLDER --out ... -q``), so start-up and imports count; outputs
are written. Reported per batch: the wall time of each way, the speed-up of
``--jobs N`` over 1 process (the target approaches N, the core count), and
the Dask run against ``--jobs N`` (the cluster is started before the clock
starts, as a standing cluster would be; its first batch pays the workers'
imports, so it is run twice and both are reported). Results are checked to
be the same summaries whichever way ran them.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from bench import noisy_signals  # noqa: E402


def make_batch(folder: Path, count: int, rows: int) -> Path:
    """``count`` copies of one noisy log of ``rows`` rows in ``folder`` (cached)."""
    folder.mkdir(parents=True, exist_ok=True)
    first = folder / "log_00000.parquet"
    if not first.exists():
        from yawq.outputs.logs import write_log

        v, s = noisy_signals(rows)
        write_log(s, first, v.to_dict())
    for i in range(1, count):
        path = folder / f"log_{i:05d}.parquet"
        if not path.exists():
            shutil.copyfile(first, path)
    for extra in sorted(folder.glob("log_*.parquet"))[count:]:
        extra.unlink()
    return folder


def run(folder: Path, out: Path, args: list[str]) -> float:
    """Wall time [s] of ``yawq analyse folder --out out -q ARGS`` in a fresh process."""
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    cmd = [sys.executable, "-m", "yawq", "analyse", str(folder), "--out", str(out), "-q", *args]
    env = {**os.environ, "PYTHONPATH": str(HERE.parent)}
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=HERE.parent)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return wall


def summaries(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(out.glob("*.summary.json"))}


def case(
    name: str, folder: Path, work: Path, jobs: int, cluster: str | None, repeat: int
) -> dict[str, Any]:
    n = len(list(folder.glob("log_*.parquet")))
    ways: dict[str, list[str]] = {"serial": ["--jobs", "1"], "jobs": ["--jobs", str(jobs)]}
    if cluster is not None:
        ways["dask"] = ["--scheduler", cluster]
        ways["dask_again"] = ["--scheduler", cluster]
    times: dict[str, list[float]] = {k: [] for k in ways}
    outs: dict[str, dict[str, bytes]] = {}
    for _ in range(repeat):  # interleaved: the machine's load changes alike for every way
        for way, args in ways.items():
            out = work / f"out_{name}_{way}"
            times[way].append(run(folder, out, args))
            outs[way] = summaries(out)
    for way, got in outs.items():
        assert got == outs["serial"], f"{way}: summaries differ from the serial run's"
        assert len(got) == n
    best = {k: min(v) for k, v in times.items()}
    res: dict[str, Any] = {
        "batch": name, "logs": n, "jobs": jobs,
        **{f"{k}_s": v for k, v in best.items()},
        "speedup": best["serial"] / best["jobs"],
        "per_log_serial_ms": best["serial"] / n * 1e3,
    }  # fmt: skip
    if cluster is not None:
        res["dask_vs_jobs"] = best["dask"] / best["jobs"]
        res["dask_again_vs_jobs"] = best["dask_again"] / best["jobs"]
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--small", type=int, default=1000, help="logs in the small batch")
    ap.add_argument("--small-rows", type=int, default=2000)
    ap.add_argument("--large", type=int, default=20, help="logs in the large batch")
    ap.add_argument("--large-rows", type=int, default=1_000_000)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--no-dask", action="store_true", help="skip the Dask cluster runs")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="tiny batches, for the test suite")
    ap.add_argument("--workdir", default=None, help="where the logs are cached")
    ap.add_argument("--json", default=None, help="also write the results here")
    args = ap.parse_args(argv)
    if args.quick:
        args.small, args.small_rows, args.large, args.large_rows = 6, 2000, 2, 20_000
    work = Path(args.workdir or tempfile.mkdtemp(prefix="yawq-fleet-"))
    batches = {
        "small": make_batch(work / f"small_{args.small_rows}", args.small, args.small_rows),
        "large": make_batch(work / f"large_{args.large_rows}", args.large, args.large_rows),
    }
    cluster = None
    if not args.no_dask:
        from distributed import LocalCluster

        cluster = LocalCluster(
            n_workers=args.jobs, threads_per_worker=1, processes=True,
            dashboard_address=None, scheduler_port=0,
        )  # fmt: skip
    try:
        address = None if cluster is None else cluster.scheduler_address
        results = [case(k, f, work, args.jobs, address, args.repeat) for k, f in batches.items()]
    finally:
        if cluster is not None:
            cluster.close()
    load = os.getloadavg()
    for r in results:
        line = (
            f"{r['batch']:5} {r['logs']:>5} logs: 1 process {r['serial_s']:.1f} s, "
            f"--jobs {r['jobs']} {r['jobs_s']:.1f} s (speed-up x{r['speedup']:.2f})"
        )
        if "dask_s" in r:
            line += (
                f", Dask {r['dask_s']:.1f} s ({r['dask_vs_jobs']:.2f}x --jobs), again "
                f"{r['dask_again_s']:.1f} s ({r['dask_again_vs_jobs']:.2f}x)"
            )
        print(line + f"; {r['per_log_serial_ms']:.0f} ms per log in 1 process")
    print(f"(load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; logs in {work})")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
