"""yawq benchmarks: each case against a baseline measured in the same run.

    python benchmarks/bench.py             # full sizes (several minutes, ~6 GB RAM peak)
    python benchmarks/bench.py --quick     # tiny sizes: correctness only (the test suite runs this)
    python benchmarks/bench.py --only core,parquet --json results.json
    python benchmarks/bench.py --only floor --before /tmp/main-checkout --repeat 5

Cases (targets in brackets, as ratios because shared machines are noisy):

- ``core``: the fused measures kernel on N samples vs copying the same six
  input arrays once, a memory-bound pass [yawq rate ≥ 1/3 of copy rate];
- ``parquet``: ``yawq analyse`` of an N-row Parquet log (a subprocess: read,
  analyse, write all outputs) vs pyarrow reading and writing the same
  columns with the same writer options [≤ 3× the time], at 1/10 and full
  length (time should grow linearly), with peak RSS against the size of the
  decoded channels plus outputs [≤ 3×];
- ``floor``: ``yawq analyse`` of an N-row *noisy* sine-steer Parquet log
  (1 kHz, test-car sensor noise on steer, u, v, yaw rate and a_y, no force
  transducers: noise estimate, low-pass, accel-derived forces, uncertainty
  and events all run) against the floor of the job, measured in the same
  run: pyarrow reading the same file and writing it back with the columns
  yawq adds (yawq's own values, loaded before the clock starts: nothing
  computed) and the same writer options [≤ 2× the time]. Both in-process
  (``read_log`` → ``analyse`` → ``summarise`` → ``write_results`` timed in a
  fresh process after the imports, against read + write) and as whole
  commands (``yawq analyse`` against ``python -c`` read + write, start-up
  and imports included); wall and CPU time, min and median of ``--repeat``
  interleaved runs; at 1/10 and full length (time linear in rows), with
  peak RSS against the decoded inputs plus outputs [≤ 3×]; ``--before DIR``
  adds the same library and command runs of another checkout's yawq (e.g. the
  commit before a change), interleaved, for before/after ratios in one run;
- ``mcap``, ``ros1bag``, ``db3``: ingest of M TwistStamped messages through
  yawq's reader vs the per-message library decoder (``mcap_ros2``
  ``iter_decoded_messages``; rosbags ``deserialize_ros1`` / ``deserialize_cdr``)
  reading the same fields [≥ 8×]. The ``mcap`` case also reports the cost of
  the CRC checks: ingest with them vs without (``mcap_scan.CHECK_CRCS``), for
  the chunk CRCs alone and with a stored data-section CRC (a second pass over
  the file) [reported, no target].

Every timing is the best of ``--repeat`` runs (``floor``: min and median). Data is generated (and cached
in ``--workdir``); nothing here depends on files outside the repository.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from yawq import measures  # noqa: E402
from yawq.io.raw import FieldRequest  # noqa: E402

TOPIC = "/vehicle/twist"
FIELDS = ("twist.linear.x", "twist.linear.y", "twist.angular.z")


def best(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """Best wall time of ``repeat`` calls, and the last result."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def sim_signals(n: int) -> Any:
    """n samples of the Table 1 under-steer vehicle on a 0.5 Hz sine at 1 kHz."""
    from yawq.samples import table1_vehicle
    from yawq.sim import Manoeuvre, simulate

    v = table1_vehicle("under")
    return v, simulate(v, Manoeuvre(steer="sine", duration=(n - 1) / 1000.0, rate=1000.0))


# -- core ---------------------------------------------------------------------------------


def case_core(n: int, repeat: int) -> dict[str, Any]:
    v, s = sim_signals(n)
    cols = [s.get(c) for c in ("steer", "u", "v", "yaw_rate", "fy_front", "fy_rear")]
    t_copy, _ = best(lambda: [c.copy() for c in cols], repeat)
    t_core, out = best(lambda: measures.evaluate(*cols, v.a, v.b), repeat)
    assert np.isfinite(out["eps_d"]).sum() > 0.9 * n  # it computed something real
    return {
        "case": "core", "samples": n,
        "yawq_samples_per_s": n / t_core, "baseline_samples_per_s": n / t_copy,
        "baseline": "copy the 6 input arrays once",
        "ratio": t_copy / t_core, "target": ">= 0.333 (rate ratio)",
        "ok": t_copy / t_core >= 1 / 3,
    }  # fmt: skip


# -- parquet end to end -------------------------------------------------------------------


#: runs a Python snippet and, at exit, writes the process's own peak RSS (VmHWM
#: of its post-exec address space; ru_maxrss would include the forking parent's)
PEAK = """
import atexit, sys
def _peak():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            open({out!r}, "w").write(line.split()[1])
atexit.register(_peak)
sys.argv = {argv!r}
{body}
"""


def _child_run(
    body: str, argv: list[str], work: Path, cwd: Path | None = None
) -> tuple[float, float]:
    """Wall time and peak RSS (bytes) of ``body`` run in a fresh Python process (in
    ``cwd``, default the repository: the yawq it imports)."""
    out = work / "peak_kb.txt"
    code = PEAK.format(out=str(out), argv=argv, body=body)
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd or HERE.parent
    )
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{argv} failed: {proc.stderr[-2000:]}")
    return wall, float(out.read_text()) * 1024.0


def _make_parquet(n: int, work: Path) -> Path:
    path = work / f"run_{n}.parquet"
    if not path.exists():
        from yawq.outputs.logs import write_log

        v, s = sim_signals(n)
        write_log(s, path, v.to_dict())
    return path


BASELINE_RW = """
import pyarrow.parquet as pq
from yawq.io.tabular import PARQUET_READ
from yawq.outputs.annotated import parquet_options
t = pq.ParquetFile(sys.argv[1], **PARQUET_READ).read()  # as yawq reads
pq.write_table(t, sys.argv[2], **parquet_options(t))
"""
YAWQ = """
from yawq.entry import entry  # the console script's entry point: yawq analyse as users run it
entry()
"""


def case_parquet(n: int, repeat: int, work: Path) -> dict[str, Any]:
    import pyarrow.parquet as pq

    log = _make_parquet(n, work)
    out = work / f"out_{n}"
    base = [
        _child_run(BASELINE_RW, ["x", str(log), str(work / "copy.parquet")], work)
        for _ in range(repeat)
    ]
    t_base = min(b[0] for b in base)
    argv = ["yawq", "analyse", str(log), "--out", str(out), "-q"]
    runs = [_child_run(YAWQ, argv, work) for _ in range(repeat)]
    t_yawq = min(r[0] for r in runs)
    rss = max(r[1] for r in runs)
    in_cols = pq.read_schema(log).names
    annotated = pq.read_metadata(out / f"run_{n}.yawq.parquet")
    decoded = n * 8 * len(in_cols)  # float64 channels
    outputs = n * (4 * 8 + 1 + 1 + 4)  # eps_d, eps_n, q, q_s; q_reliable; state; segment
    assert annotated.num_rows == n
    return {
        "case": "parquet", "rows": n, "yawq_s": t_yawq, "baseline_s": t_base,
        "baseline": "pyarrow read + write_table, same columns, reader and writer options",
        "ratio": t_yawq / t_base, "target": "<= 3 (time ratio)", "ok": t_yawq / t_base <= 3,
        "peak_rss_mb": rss / 1e6, "baseline_peak_rss_mb": max(b[1] for b in base) / 1e6,
        "decoded_plus_outputs_mb": (decoded + outputs) / 1e6,
        "rss_ratio": rss / (decoded + outputs), "rss_ok": rss / (decoded + outputs) <= 3,
    }  # fmt: skip


# -- floor: the noisy log against pyarrow's read + write of the same width ------------------

#: white noise added to the 1 kHz sine-steer log (yawq.testing.SensorNoise's test-car levels)
NOISE = {"steer": 0.001, "u": 0.02, "v": 0.02, "yaw_rate": 0.006, "ay": 0.5}
STEER_QUANTUM = 0.0005  # rad, the steer encoder's step


def noisy_signals(n: int) -> Any:
    """n samples of the Table 1 under-steer vehicle at 15 m/s on a 0.2 Hz, 0.05 rad sine
    steer (|a_y| ≈ 3.2 m/s²: 0.4 corners a second) at 1 kHz, logged as a test car
    without force transducers logs it: steer, u, v, yaw rate and a_y with white noise."""
    from yawq.samples import table1_vehicle
    from yawq.signals import Signals
    from yawq.sim import Manoeuvre, simulate

    v = table1_vehicle("under")
    man = Manoeuvre(speed=15.0, steer="sine", amplitude=0.05, frequency=0.2,
                    duration=(n - 1) / 1000.0, rate=1000.0)  # fmt: skip
    s = simulate(v, man)
    rng = np.random.default_rng(7)
    ch = {k: s.channels[k] + sd * rng.standard_normal(n) for k, sd in NOISE.items()}
    ch["steer"] = np.round(ch["steer"] / STEER_QUANTUM) * STEER_QUANTUM
    return v, Signals(time=s.time, channels=ch, source="<noisy sine>")


def _make_noisy_parquet(n: int, work: Path) -> Path:
    path = work / f"noisy_{n}.parquet"
    if not path.exists():
        from yawq.outputs.logs import write_log

        v, s = noisy_signals(n)
        write_log(s, path, v.to_dict())
    return path


#: the floor: read the log, add yawq's columns (loaded before the clock starts), write
FLOOR = """
import json, time
import pyarrow as pa, pyarrow.ipc as ipc, pyarrow.parquet as pq
try:
    pa.set_memory_pool(pa.jemalloc_memory_pool())  # as yawq analyse does
except (NotImplementedError, pa.ArrowException):
    pass
log, out, extras_path, options = sys.argv[1], sys.argv[2], sys.argv[3], json.loads(sys.argv[4])
t_load, c_load = time.perf_counter(), time.process_time()
with pa.OSFile(extras_path) as f:
    extras = ipc.open_file(f).read_all()  # in memory: the clock starts after this
t_load, c_load = time.perf_counter() - t_load, time.process_time() - c_load
t0, c0 = time.perf_counter(), time.process_time()
t = pq.ParquetFile(log, pre_buffer=False, buffer_size=1 << 20).read()  # as yawq reads (PARQUET_READ)
for i, name in enumerate(extras.column_names):
    t = t.append_column(extras.schema.field(i), extras.column(i))
t = t.replace_schema_metadata(extras.schema.metadata)
pq.write_table(t, out, **options)
times = {"s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
         "load_s": t_load, "load_cpu_s": c_load}
open(sys.argv[5], "w").write(json.dumps(times))
"""
#: yawq as a library: the imports first, then read, analyse, summarise, write
LIBRARY = """
import json, time
from pathlib import Path
try:  # as yawq analyse does, before numpy is imported
    from yawq.entry import single_threaded_blas
    single_threaded_blas()
except ImportError:  # an older checkout (--before) that did not
    pass
from yawq import analyse, read_log, summarise
try:
    from yawq.app.settings import resolve_vehicle, Prepared, RunConfig
    from yawq.app.parallel import tune_allocators
except ImportError:  # an older checkout (--before)
    from yawq.batch import resolve_vehicle, Prepared, RunConfig
    try:
        from yawq.batch import tune_allocators
    except ImportError:
        from yawq.batch import prefer_jemalloc as tune_allocators
from yawq.criteria import Criteria
from yawq.outputs.files import write_results
tune_allocators()  # as yawq analyse does
log, out = sys.argv[1], Path(sys.argv[2])
t0, c0 = time.perf_counter(), time.process_time()
loaded = read_log(log)
vehicle = resolve_vehicle(Prepared(RunConfig(), None, None, Criteria()), loaded, log, None)
result = analyse(loaded.signals, vehicle)
write_results(result, summarise(result), out, [log])
times = {"s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}
open(sys.argv[3], "w").write(json.dumps(times))
"""


def _timed_child(
    body: str, argv: list[str], work: Path, timed: bool = True, cwd: Path | None = None
) -> dict[str, float]:
    """Run ``body`` in a fresh Python: its wall time, CPU time (all its threads), peak
    RSS and (``timed``) the in-process times it wrote to the file named by its last
    argument."""
    inner = work / "inner.json"
    inner.unlink(missing_ok=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    wall, rss = _child_run(body, [*argv, str(inner)] if timed else argv, work, cwd)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    out = {"wall_s": wall, "wall_cpu_s": cpu, "rss": rss}
    if inner.exists():
        out.update({f"in_{k}": v for k, v in json.loads(inner.read_text()).items()})
    return out


def _extras(annotated: Path, log: Path, work: Path) -> tuple[Path, int]:
    """The columns yawq added to ``log`` in ``annotated``, as an uncompressed Arrow
    file with the annotated file's metadata, and their decoded size in bytes."""
    import pyarrow as pa
    import pyarrow.ipc as ipc
    import pyarrow.parquet as pq

    table = pq.ParquetFile(annotated).read()
    inputs = set(pq.read_schema(log).names)
    keep = [name for name in table.column_names if name not in inputs]
    extra = table.select(keep).replace_schema_metadata(table.schema.metadata)
    path = work / f"extras_{annotated.stem}.arrow"
    with pa.OSFile(str(path), "wb") as f, ipc.new_file(f, extra.schema) as w:
        w.write_table(extra)
    width = 0
    for field in extra.schema:
        typ = field.type.index_type if pa.types.is_dictionary(field.type) else field.type
        width += 1 if pa.types.is_boolean(typ) else typ.bit_width // 8
    return path, width * table.num_rows


def _stats(xs: list[float]) -> tuple[float, float]:
    return min(xs), float(np.median(xs))


def case_floor(n: int, repeat: int, work: Path, before: Path | None = None) -> dict[str, Any]:
    """``yawq analyse`` of the noisy log against the floor (see the module docstring);
    ``before``: another checkout (e.g. the commit before a change), whose library and
    command runs are interleaved with these and reported as ``*_before``."""
    import pyarrow.parquet as pq

    from yawq.outputs.annotated import parquet_options

    log = _make_noisy_parquet(n, work)
    out = work / f"floor_out_{n}"
    out.mkdir(exist_ok=True)
    cmd = ["yawq", "analyse", str(log), "--out", str(out), "-q"]
    first = _child_run(YAWQ, cmd, work)  # also the reference output the floor writes again
    annotated = out / f"{log.stem}.yawq.parquet"
    extras, extra_bytes = _extras(annotated, log, work)
    schema = pq.read_schema(annotated)
    options = json.dumps(parquet_options(schema.empty_table()))
    floor_argv = ["x", str(log), str(work / "floor.parquet"), str(extras), options]
    runs: dict[str, list[dict[str, float]]] = {"floor": [], "library": [], "command": []}
    trees: list[tuple[str, Path | None]] = [("", None)]
    if before is not None:
        trees.append(("_before", before))
        runs.update({"library_before": [], "command_before": []})
    ways: list[tuple[str, Callable[[], dict[str, float]]]] = [
        ("floor", partial(_timed_child, FLOOR, floor_argv, work))
    ]
    for tag, tree in trees:
        lib_argv = ["x", str(log), str(out)]
        ways.append(("library" + tag, partial(_timed_child, LIBRARY, lib_argv, work, cwd=tree)))
        ways.append(("command" + tag, partial(_timed_child, YAWQ, cmd, work, False, tree)))
    # interleaved, in the reverse order every other round (A B C, C B A, ...): the load and
    # the state a run leaves (page cache, freed memory) then fall alike on every way
    for i in range(repeat):
        for way, fn in ways if i % 2 == 0 else ways[::-1]:
            runs[way].append(fn())
    res: dict[str, Any] = {"case": "floor", "rows": n}
    # whole commands: from spawn to exit; the floor's less reading yawq's columns from
    # their Arrow file (which the floor is given, not made)
    cols = {
        "floor_cmd": [r["wall_s"] - r["in_load_s"] for r in runs["floor"]],
        "floor_cmd_cpu": [r["wall_cpu_s"] - r["in_load_cpu_s"] for r in runs["floor"]],
        "floor_in": [r["in_s"] for r in runs["floor"]],
        "floor_in_cpu": [r["in_cpu_s"] for r in runs["floor"]],
        "library": [r["in_s"] for r in runs["library"]],
        "library_cpu": [r["in_cpu_s"] for r in runs["library"]],
        "command": [r["wall_s"] for r in runs["command"]],
        "command_cpu": [r["wall_cpu_s"] for r in runs["command"]],
    }
    if before is not None:
        cols.update({
            "library_before": [r["in_s"] for r in runs["library_before"]],
            "library_before_cpu": [r["in_cpu_s"] for r in runs["library_before"]],
            "command_before": [r["wall_s"] for r in runs["command_before"]],
            "command_before_cpu": [r["wall_cpu_s"] for r in runs["command_before"]],
        })  # fmt: skip
    for k, xs in cols.items():
        res[f"{k}_min_s"], res[f"{k}_median_s"] = _stats(xs)
        res[f"{k}_runs_s"] = xs
    pairs = [("library", "floor_in"), ("command", "floor_cmd")]
    if before is not None:
        pairs += [("library_before", "floor_in"), ("command_before", "floor_cmd")]
    for mine, base in pairs:
        for cpu in ("", "_cpu"):
            for stat in ("min", "median"):
                res[f"{mine}{cpu}_ratio_{stat}"] = (
                    res[f"{mine}{cpu}_{stat}_s"] / res[f"{base}{cpu}_{stat}_s"]
                )
    rss = max(r["rss"] for r in runs["command"] + [{"rss": first[1]}])
    decoded = n * 8 * len(pq.read_schema(log).names) + extra_bytes
    res.update({
        "baseline": "pyarrow ParquetFile.read + write_table of the log with yawq's columns added",
        "ratio": res["command_ratio_min"], "target": "<= 2 (time ratio)",
        "ok": res["command_ratio_min"] <= 2 and res["library_ratio_min"] <= 2,
        "peak_rss_mb": rss / 1e6, "decoded_plus_outputs_mb": decoded / 1e6,
        "rss_ratio": rss / decoded, "rss_ok": rss / decoded <= 3,
        "floor_peak_rss_mb": max(r["rss"] for r in runs["floor"]) / 1e6,
        "annotated_mb": annotated.stat().st_size / 1e6, "repeat": repeat,
    })  # fmt: skip
    return res


def _linear(small: dict[str, Any], big: dict[str, Any], keys: list[str]) -> None:
    """Growth from ``small`` to ``big`` and the cost per extra million rows, free of
    the fixed start-up, against the baseline's (``keys``: pairs mine/baseline)."""
    rows = big["rows"] - small["rows"]
    for mine, base in zip(keys[::2], keys[1::2], strict=True):
        big[f"{mine}_growth"] = big[mine] / small[mine]
        big[f"{base}_growth"] = big[base] / small[base]
        per = (big[mine] - small[mine]) / rows * 1e6
        per_base = (big[base] - small[base]) / rows * 1e6
        big[f"{mine}_per_million_s"], big[f"{base}_per_million_s"] = per, per_base
        big[f"{mine}_marginal_ratio"] = per / per_base
    big["rss_growth"] = big["peak_rss_mb"] / small["peak_rss_mb"]


def _floor_line(r: dict[str, Any]) -> str:
    def pair(k: str) -> str:
        return f"{r[k + '_ratio_min']:.2f}/{r[k + '_ratio_median']:.2f}"

    line = (
        f"floor    n={r['rows']:>10,}  command {r['command_min_s']:.2f} s vs floor "
        f"{r['floor_cmd_min_s']:.2f} s: ratio min/median wall {pair('command')} CPU "
        f"{pair('command_cpu')}; library {r['library_min_s']:.2f} s vs "
        f"{r['floor_in_min_s']:.2f} s: wall {pair('library')} CPU {pair('library_cpu')}; "
        f"target <= 2 {'ok' if r['ok'] else 'MISSED'}; peak RSS {r['peak_rss_mb']:.0f} MB = "
        f"{r['rss_ratio']:.2f}x decoded+outputs ({'ok' if r['rss_ok'] else 'MISSED'})"
    )
    if "command_before_ratio_min" in r:
        line += (
            f"; before: command {r['command_before_min_s']:.2f} s ({pair('command_before')} "
            f"wall, CPU {pair('command_before_cpu')}), library {r['library_before_min_s']:.2f} s "
            f"({pair('library_before')}, CPU {pair('library_before_cpu')})"
        )
    if "command_min_s_growth" in r:
        line += (
            f"; 10x length: command time x{r['command_min_s_growth']:.1f} (floor "
            f"x{r['floor_cmd_min_s_growth']:.1f}), "
            f"per extra million rows {r['command_min_s_per_million_s']:.2f} s = "
            f"{r['command_min_s_marginal_ratio']:.2f}x the floor's, RSS x{r['rss_growth']:.1f}"
        )
    return line


# -- message-log ingest --------------------------------------------------------------------


def _make_messages(m: int, fmt: str, work: Path) -> Path:
    from yawq.samples.msgwrite import TopicData, write_message_log

    suffix = {"mcap-ros2": ".mcap", "ros1bag": ".bag", "ros2bag-sqlite3": ""}[fmt]
    path = work / f"twist_{m}_{fmt}{suffix}"
    if path.exists():
        return path
    rng = np.random.default_rng(1)
    t = 1_765_530_000_000_000_000 + np.arange(m, dtype=np.int64) * 1_000_000
    fields = {f: rng.normal(size=m) for f in FIELDS}
    write_message_log(path, fmt, [TopicData(TOPIC, "geometry_msgs/msg/TwistStamped", t, fields)])
    return path


def _with_data_crc(path: Path) -> Path:
    """A copy of ``path`` whose DataEnd record stores the data-section CRC."""
    import struct
    import zlib

    out = path.with_name(path.stem + "_datacrc.mcap")
    if not out.exists():
        data = bytearray(path.read_bytes())
        end = int(struct.unpack("<Q", data[-28:-20])[0]) - 13  # DataEnd before the summary
        assert data[end] == 0x0F
        data[end + 9 : end + 13] = struct.pack("<I", zlib.crc32(memoryview(data)[:end]))
        out.write_bytes(bytes(data))
    return out


def _crc_cost(path: Path, reqs: list[FieldRequest], repeat: int) -> dict[str, float]:
    """Ingest time with and without the CRC checks, and with a data-section CRC stored."""
    from yawq.io.formats.mcap import log as mcap_log
    from yawq.io.formats.mcap import scan as mcap_scan

    data_crc = _with_data_crc(path)
    read = mcap_log.read_mcap
    t_on, _ = best(lambda: read(str(path), reqs, warnings=[]), repeat)
    t_data, _ = best(lambda: read(str(data_crc), reqs, warnings=[]), repeat)
    mcap_scan.CHECK_CRCS = False
    try:
        t_off, _ = best(lambda: read(str(path), reqs, warnings=[]), repeat)
    finally:
        mcap_scan.CHECK_CRCS = True
    return {
        "crc_off_s": t_off, "crc_chunks_s": t_on, "crc_chunks_and_data_s": t_data,
        "crc_chunks_cost": t_on / t_off, "crc_chunks_and_data_cost": t_data / t_off,
        "file_mb": path.stat().st_size / 1e6,
    }  # fmt: skip


def _baseline_mcap(path: Path) -> np.ndarray:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    xs: list[float] = []
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, _c, _m, msg in reader.iter_decoded_messages(topics=[TOPIC], log_time_order=False):
            xs.append(msg.twist.linear.x)
            xs.append(msg.twist.linear.y)
            xs.append(msg.twist.angular.z)
    return np.asarray(xs)


def _baseline_bag(path: Path, ros: int) -> np.ndarray:
    from rosbags.highlevel import AnyReader

    from yawq.io.messages import make_typestore

    xs: list[float] = []
    with AnyReader([path], default_typestore=make_typestore(ros)) as reader:
        des = reader.typestore.deserialize_ros1 if ros == 1 else reader.typestore.deserialize_cdr
        for conn, _t, raw in reader.messages(reader.connections):
            msg = des(raw, conn.msgtype)
            xs.append(msg.twist.linear.x)
            xs.append(msg.twist.linear.y)
            xs.append(msg.twist.angular.z)
    return np.asarray(xs)


def case_ingest(kind: str, m: int, repeat: int, work: Path) -> dict[str, Any]:
    fmt = {"mcap": "mcap-ros2", "ros1bag": "ros1bag", "db3": "ros2bag-sqlite3"}[kind]
    path = _make_messages(m, fmt, work)
    reqs = [FieldRequest(TOPIC, f, "header") for f in FIELDS]
    if kind == "mcap":
        from yawq.io.formats.mcap.log import read_mcap as read

        t_base, ref = best(lambda: _baseline_mcap(path), 1)
        baseline = "mcap_ros2 iter_decoded_messages"
    else:
        from yawq.io.formats.rosbag.bag import read_bag as read

        ros = 1 if kind == "ros1bag" else 2
        t_base, ref = best(lambda: _baseline_bag(path, ros), 1)
        baseline = f"rosbags deserialize_{'ros1' if ros == 1 else 'cdr'} per message"
    t_yawq, got = best(lambda: read(str(path), reqs, warnings=[]), repeat)
    mine = np.stack([got[r].values for r in reqs], axis=1).ravel()
    assert np.array_equal(mine, ref), "yawq's reader disagrees with the library decoder"
    extra = _crc_cost(path, reqs, repeat) if kind == "mcap" else {}
    return extra | {
        "case": kind, "messages": m, "yawq_msgs_per_s": m / t_yawq, "baseline_msgs_per_s": m / t_base,
        "baseline": baseline, "ratio": t_base / t_yawq, "target": ">= 8 (rate ratio)",
        "ok": t_base / t_yawq >= 8,
    }  # fmt: skip


# -- main ---------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true", help="tiny sizes, for the test suite")
    ap.add_argument("--only", default="core,parquet,floor,mcap,ros1bag,db3")
    ap.add_argument("--samples", type=int, default=10_000_000)
    ap.add_argument("--messages", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--workdir", default=None, help="where generated data is cached")
    ap.add_argument("--json", default=None, help="also write the results here")
    ap.add_argument(
        "--before", default=None,
        help="floor case: also run the yawq of this checkout (e.g. the previous commit), "
        "interleaved, for before/after ratios in one run",
    )  # fmt: skip
    args = ap.parse_args(argv)
    if args.quick:
        args.samples, args.messages, args.repeat = 20_000, 3_000, 1
    work = Path(args.workdir or tempfile.mkdtemp(prefix="yawq-bench-"))
    work.mkdir(parents=True, exist_ok=True)
    only = args.only.split(",")
    results = []
    if "core" in only:
        results.append(case_core(args.samples, args.repeat))
    if "parquet" in only:
        results.append(case_parquet(max(args.samples // 10, 2), args.repeat, work))
        results.append(case_parquet(args.samples, args.repeat, work))
        small, big = results[-2], results[-1]
        big["growth_10x"] = big["yawq_s"] / small["yawq_s"]
        big["rss_growth_10x"] = big["peak_rss_mb"] / small["peak_rss_mb"]
        # cost of the extra 90 % of rows: free of the fixed start-up (imports)
        rows = big["rows"] - small["rows"]
        big["marginal_s_per_million_rows"] = (big["yawq_s"] - small["yawq_s"]) / rows * 1e6
        big["baseline_marginal_s_per_million_rows"] = (
            (big["baseline_s"] - small["baseline_s"]) / rows * 1e6
        )
        big["marginal_ratio"] = (
            big["marginal_s_per_million_rows"] / big["baseline_marginal_s_per_million_rows"]
        )
    if "floor" in only:
        before = Path(args.before).resolve() if args.before else None
        small = case_floor(max(args.samples // 10, 2), args.repeat, work, before)
        big = case_floor(args.samples, args.repeat, work, before)
        _linear(small, big, ["command_min_s", "floor_cmd_min_s", "library_min_s", "floor_in_min_s"])
        results += [small, big]
    for kind in ("mcap", "ros1bag", "db3"):
        if kind in only:
            results.append(case_ingest(kind, args.messages, args.repeat, work))
    for r in results:
        if r["case"] == "floor":
            print(_floor_line(r))
            continue
        extra = ""
        if r["case"] == "parquet":
            extra = (f"  peak RSS {r['peak_rss_mb']:.0f} MB = {r['rss_ratio']:.2f}x decoded+outputs "
                     f"({'ok' if r['rss_ok'] else 'MISSED'})")  # fmt: skip
            if "growth_10x" in r:
                extra += (
                    f"; 10x length: time x{r['growth_10x']:.1f}, RSS x{r['rss_growth_10x']:.1f}; "
                    f"per extra million rows {r['marginal_s_per_million_rows']:.2f} s = "
                    f"{r['marginal_ratio']:.2f}x pyarrow's"
                )
        if "crc_chunks_cost" in r:
            extra = (
                f"  CRC checks: chunks x{r['crc_chunks_cost']:.3f} "
                f"({r['crc_chunks_s'] * 1e3:.0f} vs {r['crc_off_s'] * 1e3:.0f} ms unchecked), "
                f"+ data section x{r['crc_chunks_and_data_cost']:.3f} "
                f"({r['crc_chunks_and_data_s'] * 1e3:.0f} ms; {r['file_mb']:.0f} MB file)"
            )
        size = r.get("samples") or r.get("rows") or r.get("messages")
        print(f"{r['case']:8} n={size:>10,}  ratio {r['ratio']:7.2f}  target {r['target']:<24} "
              f"{'ok' if r['ok'] else 'MISSED'}{extra}")  # fmt: skip
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"(bench process peak RSS {peak:.0f} MB; data in {work})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
