"""Writing the annotated MCAP against writing the annotated Parquet, in one run.

    python benchmarks/annotated_mcap.py                # 1 M samples, best of 3
    python benchmarks/annotated_mcap.py --rows 10000000 --repeat 1
    python benchmarks/annotated_mcap.py --rows 2000 --repeat 1   # a smoke run (the tests)

One analysis of N samples (the Table 1 under-steer vehicle on a 0.5 Hz sine at
1 kHz) is written both ways from the same Result, each write making its own
annotated table: ``<stem>.yawq.parquet``
(:func:`yawq.outputs.annotated.write_parquet` of the annotated table) and
``<stem>.yawq.mcap`` (:func:`yawq.outputs.mcap_out.result_mcap_writer` given the
annotated table: the CDR message of every sample, zstd chunks and indexes, built by
``mcap_out.writer.THREADS`` threads). The summary JSON's SHA-256, which both
files record, is computed once beforehand, as ``yawq analyse`` computes it once
for the summary file. Wall and CPU times are reported,
the two writes called in turn (best of ``--repeat`` each). Also
timed, for scale: the ``mcap`` library's own ``Writer.add_message`` loop over
the same payloads (no formatting). Prints seconds, MB and the ratios.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))


def timed(fn: Callable[[], Any]) -> tuple[float, float]:
    """Wall time and CPU time (all threads) of one call [s]."""
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def best(fn: Callable[[], Any], repeat: int) -> tuple[float, float]:
    """Best wall time and best CPU time (all threads) of ``repeat`` calls [s]: on a
    shared machine the CPU time says more about the cost than the wall time."""
    walls, cpus = zip(*(timed(fn) for _ in range(repeat)), strict=True)
    return min(walls), min(cpus)


def best_of_both(
    a: Callable[[], Any], b: Callable[[], Any], repeat: int
) -> tuple[tuple[float, float], tuple[float, float]]:
    """:func:`best` of ``a`` and of ``b``, called in turn (a, b, a, b, ...) so that a
    change in the machine's load falls on both."""
    ta, tb = [], []
    for _ in range(repeat):
        ta.append(timed(a))
        tb.append(timed(b))
    return (min(t[0] for t in ta), min(t[1] for t in ta)), (
        min(t[0] for t in tb),
        min(t[1] for t in tb),
    )


def library_writer_loop(
    payloads: list[bytes], stamps: list[int], definition: bytes, path: Path
) -> None:
    """What one message per ``Writer.add_message`` call costs (the payloads given)."""
    from mcap.writer import CompressionType, Writer

    with path.open("wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start()
        sid = w.register_schema("yawq/msg/Verdict", "ros2msg", definition)
        cid = w.register_channel("/yawq/verdict", "cdr", sid)
        for t, p in zip(stamps, payloads, strict=True):
            w.add_message(cid, t, p, t)
        w.finish()


def run(rows: int, repeat: int, workdir: Path) -> dict[str, Any]:
    from yawq.outputs import mcap_out
    from yawq.outputs.annotated import annotated_table, log_clock, write_parquet
    from yawq.outputs.files import summary_json_text
    from yawq.pipeline import analyse
    from yawq.report import summary_json
    from yawq.samples import table1_vehicle
    from yawq.sim import Manoeuvre, simulate
    from yawq.summary import summarise

    v = table1_vehicle("under")
    sig = simulate(v, Manoeuvre(steer="sine", duration=(rows - 1) / 1000.0, rate=1000.0))
    result = analyse(sig, v)
    obj = summary_json(summarise(result))
    # the summary file's SHA-256, made once per log for the summary file (as yawq
    # analyse does) and recorded in both annotated files
    sha = hashlib.sha256(summary_json_text(obj).encode("utf-8")).hexdigest()
    pq_path, mcap_path, lib_path = (workdir / n for n in ("a.parquet", "a.mcap", "lib.mcap"))
    (t_parquet, c_parquet), (t_mcap, c_mcap) = best_of_both(
        lambda: write_parquet(annotated_table(result, sha), pq_path),
        lambda: mcap_out.result_mcap_writer(result, obj, table=annotated_table(result, sha))(
            mcap_path
        ),
        repeat,
    )
    table = annotated_table(result, sha)
    layout = mcap_out.verdict_layout(table, mcap_out.verdict_fields(table))
    bodies = mcap_out.verdict_bodies(table, layout)
    stamps = log_clock(sig.time_origin, sig.provenance).stamps(sig.time).tolist()
    tails = [b""] * len(stamps) if bodies.tail is None else bodies.tail.to_pylist()
    data = [f.tobytes() + t for f, t in zip(bodies.fixed, tails, strict=True)]
    definition = mcap_out.message_definition(layout).encode()
    t_lib, _ = best(lambda: library_writer_loop(data, stamps, definition, lib_path), 1)
    return {
        "rows": len(sig),
        "parquet_s": t_parquet,
        "parquet_cpu_s": c_parquet,
        "parquet_mb": pq_path.stat().st_size / 1e6,
        "mcap_s": t_mcap,
        "mcap_cpu_s": c_mcap,
        "mcap_mb": mcap_path.stat().st_size / 1e6,
        "mcap_over_parquet": t_mcap / t_parquet,
        "mcap_cpu_over_parquet_cpu": c_mcap / c_parquet,
        "library_add_message_loop_s": t_lib,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", help="also write the results to this file")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        r = run(args.rows, args.repeat, Path(d))
    print(
        f"{r['rows']} samples: annotated Parquet {r['parquet_s']:.3f} s "
        f"(CPU {r['parquet_cpu_s']:.3f} s, {r['parquet_mb']:.1f} MB), annotated MCAP "
        f"{r['mcap_s']:.3f} s (CPU {r['mcap_cpu_s']:.3f} s, {r['mcap_mb']:.1f} MB): "
        f"{r['mcap_over_parquet']:.2f}x the Parquet's time (CPU {r['mcap_cpu_over_parquet_cpu']:.2f}x); "
        f"the mcap library's add_message "
        f"loop over the same payloads alone: {r['library_add_message_loop_s']:.3f} s"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(r, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
