"""Writing the annotated Parquet: the layout as logged (input columns + yawq_*) against
the layout before it (canonical names, conditioned values only), in one run.

    python benchmarks/annotated_parquet.py                      # 1 M samples, best of 3
    python benchmarks/annotated_parquet.py --rows 10000000 --repeat 1
    python benchmarks/annotated_parquet.py --rows 2000 --repeat 1   # a smoke run

A track-like log of N samples at 1 kHz (the Table 1 under-steer vehicle on a 0.5 Hz
sine, white noise on the steer so that the low-pass runs) is written as Parquet with
its own column names, the steer in degrees, the speed in km/h, an epoch clock and
two columns no channel reads; axle forces are not logged (they come from a_y).

The log is read and analysed once (not timed); the two layouts are then built and
written in turn, ``--repeat`` times interleaved, best wall and CPU time of each. The
peak memory while writing (and what the write adds above what the process held
before it) is measured in a child process per layout (the same log read and analysed there; RSS sampled every
2 ms: Arrow's allocations are not seen by tracemalloc, and an allocator keeps what it
freed, so a second write in one process would add less).

- ``after``: :func:`yawq.outputs.annotated.annotated_table` + ``write_parquet``;
- ``before``: the columns the file had before the input columns were kept (time,
  the conditioned channels, the forces, the carried columns, the verdict with NaN and
  -1), built from the same Result and written with the settings of then (zstd, no
  byte-stream split).

Prints seconds, MB and the ratios after / before.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

CAR_MAP = """
[channels]
time = "t"
steer = { field = "delta", unit = "deg" }
u = { field = "vx", unit = "km/h" }
v = "vy"
yaw_rate = "yawRate"
ay = "ayCG"
yaw_acc = "yawAcc"
"""


def write_log(rows: int, d: Path) -> tuple[Path, Path]:
    """The log (Parquet) and its vehicle file with the map."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    from yawq.samples import table1_vehicle
    from yawq.sim import Manoeuvre, simulate
    from yawq.vehicle import Vehicle

    v: Vehicle = table1_vehicle("under")
    s = simulate(v, Manoeuvre(steer="sine", duration=(rows - 1) / 1000.0, rate=1000.0))
    rng = np.random.default_rng(1)
    cols = {
        "t": s.time + 1_700_000_000.0,
        "delta": np.degrees(s.get("steer") + rng.normal(0.0, 2e-4, len(s))),
        "vx": s.get("u") * 3.6,
        "vy": s.get("v"),
        "yawRate": s.get("yaw_rate"),
        "ayCG": s.get("ay"),
        "yawAcc": s.get("yaw_acc"),
        "axCG": rng.normal(0.0, 0.05, len(s)),
        "lap": (np.arange(len(s)) // 60_000).astype(np.int32),
    }
    log = d / "track.parquet"
    pq.write_table(pa.table(cols), log)
    car = d / "car.toml"
    lines = [f"{k} = {val!r}" for k, val in v.to_dict().items() if isinstance(val, float | int)]
    car.write_text("[vehicle]\n" + "\n".join(lines) + "\n" + CAR_MAP)
    return log, car


def before_table(result: Any) -> Any:
    """The columns of the file before the input columns were kept: time, the conditioned
    channels under canonical names, the forces, the carried columns, the verdict (NaN
    where undefined, Q_s null, event -1 outside events)."""
    import numpy as np
    import pyarrow as pa

    from yawq.arrowconv import as_arrow, from_numpy, from_strings
    from yawq.measures import STATES, state_index

    sig = result.signals
    cols: dict[str, Any] = {"time": sig.time, **sig.channels}
    if result.forces.method != "logged":
        cols["fy_front"], cols["fy_rear"] = result.forces.front, result.forces.rear
    cols.update(sig.passthrough)
    cols.update({"eps_d": result.eps_d, "eps_n": result.eps_n, "q": result.q})
    cols["q_s"] = from_numpy(result.q_s, mask=np.isnan(result.q_s))
    cols["q_reliable"], cols["confidence"] = result.q_reliable, result.confidence
    idx = state_index(result.state)
    cols["state"] = pa.DictionaryArray.from_arrays(from_numpy(idx), from_strings(STATES))
    cols["bridged"], cols["segment"] = result.bridged, result.segment.astype(np.int32)
    cols["event"] = result.events.sample_event
    return pa.table({k: as_arrow(x) for k, x in cols.items()})


def rss() -> int:
    """This process's resident memory [bytes] (Linux)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def peak_during(fn: Any) -> tuple[float, int, int]:
    """Wall time of ``fn()``, the peak RSS while it ran and the RSS before it [bytes]."""
    base = rss()
    peak = [base]
    done = threading.Event()

    def sample() -> None:
        while not done.is_set():
            peak[0] = max(peak[0], rss())
            time.sleep(0.002)

    th = threading.Thread(target=sample)
    th.start()
    t0 = time.perf_counter()
    try:
        fn()
    finally:
        wall = time.perf_counter() - t0
        done.set()
        th.join()
    return wall, max(peak[0], rss()), base


def analysed(log: Path, car: Path) -> Any:
    """The Result of the log (read with its vehicle file's map)."""
    from yawq.io.mapping import parse_channel_map
    from yawq.io.readers import read_log
    from yawq.pipeline import analyse
    from yawq.vehicle import load_vehicle_file

    vf = load_vehicle_file(car)
    cmap = parse_channel_map(vf.channels, vf.align, vf.path)
    assert vf.vehicle is not None
    return analyse(read_log(str(log), channel_map=cmap).signals, vf.vehicle)


def writer(layout: str, result: Any, out: Path) -> Any:
    """Build the ``layout``'s table of ``result`` and write it to ``out``."""
    from yawq.outputs.annotated import annotated_table, write_parquet

    if layout == "after":
        return lambda: write_parquet(annotated_table(result), out)
    return lambda: write_before(before_table(result), out)


def write_before(table: Any, out: Path) -> None:
    """The writer settings before float columns were byte-stream split."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    text = [f.name for f in table.schema if pa.types.is_dictionary(f.type)]
    pq.write_table(table, out, compression="zstd", use_dictionary=text)


def child(layout: str, log: Path, car: Path, out: Path) -> dict[str, Any]:
    """The peak memory one write of ``layout`` adds, in a process of its own (an
    allocator keeps what it freed: a second write in the same process would add less)."""
    import gc

    result = analysed(log, car)
    gc.collect()
    _, peak, base = peak_during(writer(layout, result, out))
    return {"layout": layout, "peak_mb": peak / 1e6, "added_mb": (peak - base) / 1e6}


def run(rows: int, repeat: int, workdir: Path) -> dict[str, Any]:
    import pyarrow.parquet as pq

    log, car = write_log(rows, workdir)
    result = analysed(log, car)
    got: dict[str, dict[str, Any]] = {k: {"s": [], "cpu_s": []} for k in ("before", "after")}
    for _ in range(repeat):  # interleaved: drift on a shared machine hits both alike
        for layout, g in got.items():
            out = workdir / f"{layout}.parquet"
            fn = writer(layout, result, out)
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            g["s"].append(time.perf_counter() - t0)
            g["cpu_s"].append(time.process_time() - c0)
            g["mb"] = out.stat().st_size / 1e6
            g["columns"] = pq.read_schema(out).names.__len__()
    del result
    for layout, g in got.items():
        g["s"], g["cpu_s"] = min(g["s"]), min(g["cpu_s"])
        cmd = [sys.executable, __file__, "--child", layout, "--log", str(log), "--car", str(car),
               "--out", str(workdir / f"{layout}.mem.parquet")]  # fmt: skip
        proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
        g.update(json.loads(proc.stdout.splitlines()[-1]))
    a, b = got["after"], got["before"]
    return {
        "rows": rows,
        "before": b,
        "after": a,
        "time_ratio": a["s"] / b["s"],
        "cpu_ratio": a["cpu_s"] / b["cpu_s"],
        "peak_memory_ratio": a["peak_mb"] / b["peak_mb"],
        "size_ratio": a["mb"] / b["mb"],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", help="also write the results to this file")
    ap.add_argument("--child", choices=("before", "after"), help=argparse.SUPPRESS)
    ap.add_argument("--log", help=argparse.SUPPRESS)
    ap.add_argument("--car", help=argparse.SUPPRESS)
    ap.add_argument("--out", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        r = child(args.child, Path(args.log), Path(args.car), Path(args.out))
        print(json.dumps(r))
        return 0
    with tempfile.TemporaryDirectory() as d:
        r = run(args.rows, args.repeat, Path(d))
    for k in ("before", "after"):
        x = r[k]
        print(
            f"{k:>6}: {x['columns']} columns, write {x['s']:.3f} s (CPU {x['cpu_s']:.3f} s), "
            f"peak RSS {x['peak_mb']:.0f} MB (+{x['added_mb']:.1f} MB by the write), "
            f"file {x['mb']:.1f} MB"
        )
    print(
        f"{r['rows']} samples: after / before = {r['time_ratio']:.2f}x the time "
        f"({r['cpu_ratio']:.2f}x the CPU time), {r['peak_memory_ratio']:.2f}x the peak RSS "
        f"while writing, {r['size_ratio']:.2f}x the file"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(r, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
