"""Running the analysis on log files: settings from the vehicle file, the map,
the log's embedded data and the command line, merged in that order, then
read → analyse → judge → write, for one log or many (in parallel processes).
The CLI is a thin layer over :func:`prepare`, :func:`expand_inputs` and
:func:`run_many`.
"""

from __future__ import annotations

import contextlib
import glob
import os
import re
import signal
import stat
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType

import numpy as np

from .criteria import Check, Criteria, LogVerdict, evaluate, load_criteria
from .errors import (
    OUT_OF_MEMORY,
    InputError,
    Interrupted,
    UsageError,
    YawqError,
    display_path,
    display_text,
    note_signal,
    raise_if_interrupted,
)
from .io.mapping import ChannelMap, load_channel_map, parse_channel_map
from .io.memory import out_of_memory
from .io.readers import LoadedLog, claimed_folder, folder_suffixes, is_table_run, read_log
from .io.tabular import TEXT_PREFIX, refuse_binary
from .options import Options, Overrides
from .outputs.atomic import Writer, check_output_file, remove_own_temporaries
from .outputs.files import output_stem, write_results
from .outputs.logs import write_log
from .pipeline import Result, analyse
from .signals import Signals
from .sim import Manoeuvre, simulate
from .summary import Gate, Summary, summarise
from .vehicle import Vehicle, VehicleFile, load_vehicle_file, parse_vehicle_file, read_toml

#: yawq's own outputs, skipped in a folder (the logs' endings: io.readers.folder_suffixes)
OUTPUT_ENDINGS = (".yawq.parquet", ".yawq.mcap", ".summary.json", ".summary.md")
#: the annotated outputs ``--format-out`` chooses from (parquet: ``<stem>.yawq.parquet``,
#: mcap: ``<stem>.yawq.mcap``)
FORMATS_OUT = ("parquet", "mcap")


@dataclass
class RunConfig:
    """What the user asked for, before any log is read."""

    vehicle_file: str | None = None
    map_file: str | None = None
    criteria_file: str | None = None
    options: Overrides = field(default_factory=Overrides)  # the command line's options
    criteria: Criteria = field(default_factory=Criteria)  # the command line's limits
    out_dir: str = "."
    fmt: str | None = None
    sort_time: bool = False
    salvage: bool = False  # skip MCAP chunks that fail their CRC check, with a warning
    write: bool = True
    debug: bool = False  # let unexpected exceptions propagate (--debug shows the traceback)
    plot: bool = False  # <stem>.png
    report: str | None = None  # "html": <stem>.report.html
    formats_out: tuple[str, ...] = ("parquet",)  # annotated outputs, of FORMATS_OUT
    mcap_copy_input: bool = False  # an MCAP input's own records into <stem>.yawq.mcap


@dataclass
class Prepared:
    """The config with its files loaded (done once for many logs)."""

    config: RunConfig
    vehicle_file: VehicleFile | None
    channel_map: ChannelMap | None
    criteria: Criteria


def prepare(config: RunConfig) -> Prepared:
    """Load the vehicle file, map and criteria once; errors name the file."""
    vf = load_vehicle_file(config.vehicle_file) if config.vehicle_file else None
    cmap: ChannelMap | None = None
    if config.map_file:
        cmap = load_channel_map(config.map_file)
    elif vf is not None and (vf.channels or vf.align):
        cmap = parse_channel_map(vf.channels, vf.align, vf.path)
    crit = Criteria()
    if vf is not None and vf.criteria:
        crit = Criteria.from_dict(vf.criteria, vf.path)
    if config.criteria_file:
        crit = crit.merged(load_criteria(config.criteria_file))
    # checked here, after the files, as a [criteria] table is
    crit = crit.merged(Criteria.from_dict(config.criteria.to_dict(), "command line"))
    if config.report not in (None, "html"):
        raise UsageError(f"unknown --report '{config.report}' (use html)")
    bad = [f for f in config.formats_out if f not in FORMATS_OUT]
    if bad or not config.formats_out:
        raise UsageError(f"--format-out must be one of {', '.join(FORMATS_OUT)}, got {bad}")
    if config.mcap_copy_input and "mcap" not in config.formats_out:
        raise UsageError("--mcap-copy-input needs --format-out mcap")
    prep = Prepared(config, vf, cmap, crit)
    resolve_options(prep)  # validate early
    return prep


def sidecar(path: str) -> VehicleFile | None:
    """``run.toml`` beside ``run.csv`` (or beside a bag folder ``run/``), if there is one."""
    if path == "-":
        return None
    p = Path(path.rstrip("/\\"))
    side = p.parent / f"{p.stem if p.suffix else p.name}.toml"
    if not side.is_file():
        return None
    return parse_vehicle_file(read_toml(side, "vehicle"), side)


def resolve_vehicle(prep: Prepared, log: LoadedLog, path: str, side: VehicleFile | None) -> Vehicle:
    """--vehicle, else the vehicle embedded in the log, else the sidecar file's."""
    if prep.vehicle_file is not None and prep.vehicle_file.vehicle is not None:
        return prep.vehicle_file.vehicle
    if log.embedded_vehicle is not None:
        return Vehicle.from_dict(log.embedded_vehicle, f"{path} (embedded vehicle)")
    if side is not None and side.vehicle is not None:
        return side.vehicle
    raise InputError(
        "no vehicle data: give --vehicle FILE (the log embeds none and has no <log>.toml beside it)",
        path,
    )


def resolve_options(prep: Prepared) -> Options:
    """Defaults, then the vehicle file's [analysis], then the command line."""
    opt = Options()
    if prep.vehicle_file is not None:
        opt = opt.updated(prep.vehicle_file.analysis, prep.vehicle_file.path)
    return opt.overridden(prep.config.options, "command line")


def prefer_jemalloc() -> None:
    """Use Arrow's jemalloc memory pool where the pyarrow build has one.

    Decoding Parquet with it is about twice as fast as with the default
    mimalloc pool on Linux (10 M rows × 9 columns: ~0.8 s against ~1.8 s,
    measured with benchmarks/bench.py's data). The CLI calls this once per
    process (through :func:`analyse_logs`); the library leaves the process-wide pool alone. An explicit
    ``ARROW_DEFAULT_MEMORY_POOL`` in the environment wins.
    """
    if os.environ.get("ARROW_DEFAULT_MEMORY_POOL"):
        return
    import pyarrow as pa

    # not built in (e.g. Windows wheels): keep the default
    with contextlib.suppress(NotImplementedError, pa.ArrowException):
        pa.set_memory_pool(pa.jemalloc_memory_pool())


#: glibc's mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3


def keep_freed_memory() -> bool:
    """Let glibc's malloc reuse freed large blocks instead of returning them to
    the system; True if it took the setting.

    numpy allocates each array of a long log (80 MB at 10 M samples) with
    malloc, and glibc serves blocks above 32 MB with a fresh ``mmap`` and
    unmaps them on free, so every temporary costs its page faults again: on
    this project's 2-core test machine faulting in fresh pages made about
    half of the analysis time at 10 M rows (benchmarks/stages.py). With both
    thresholds at 1-2 GiB the blocks stay in the heap and are reused; the peak
    resident memory is the same high-water mark. Linux with glibc only; an
    explicit ``MALLOC_MMAP_THRESHOLD_``, ``MALLOC_TRIM_THRESHOLD_`` or
    ``GLIBC_TUNABLES`` in the environment wins.
    """
    if not sys.platform.startswith("linux") or any(
        k in os.environ
        for k in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "GLIBC_TUNABLES")
    ):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL("libc.so.6")
        return bool(
            libc.mallopt(_M_MMAP_THRESHOLD, 1 << 30) and libc.mallopt(_M_TRIM_THRESHOLD, 1 << 31)
        )
    except (OSError, AttributeError):  # not glibc (musl has no libc.so.6 / mallopt)
        return False


def tune_allocators() -> None:
    """Once per ``yawq`` process (and per worker): :func:`prefer_jemalloc` and
    :func:`keep_freed_memory`. The library leaves both alone."""
    prefer_jemalloc()
    keep_freed_memory()


# -- inputs -----------------------------------------------------------------------------


Warn = Callable[[str], None]


def _is_regular(path: str | Path) -> bool:
    """A regular file (after symlinks): not a FIFO, socket or device, whose read may
    block forever or never end."""
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except OSError:
        return True  # a dangling link or a race: reading it reports the problem


def _skip(path: str, warn: Warn | None) -> None:
    if warn is not None:
        warn(f"{display_path(path)}: not a regular file, skipped")


def _table_run(p: Path, cmap: ChannelMap | None) -> bool:
    """A folder holding files that the map (else its sidecar's map) names: one run of tables."""
    if cmap is None:
        try:
            side = sidecar(str(p))
            if side is None or not side.channels:
                return False
            cmap = parse_channel_map(side.channels, side.align, side.path)
        except YawqError:
            return False  # reported when the folder's logs are read
    return is_table_run(p, cmap)


def _folder_logs(
    folder: Path, warn: Warn | None = None, cmap: ChannelMap | None = None
) -> list[str]:
    found: list[str] = []
    suffixes = folder_suffixes()
    for root, dirs, files in os.walk(folder):
        here = Path(root)
        if here != folder and (claimed_folder(here) is not None or _table_run(here, cmap)):
            found.append(str(here))
            dirs[:] = []
            continue
        dirs.sort()
        for name in sorted(files):
            if name.endswith(OUTPUT_ENDINGS) or name.startswith("."):
                continue
            if name.lower().endswith(suffixes):  # (a folder a format claims is one log)
                if _is_regular(here / name):
                    found.append(str(here / name))
                else:
                    _skip(str(here / name), warn)
    return sorted(found)


def expand_inputs(
    args: list[str], warn: Warn | None = None, cmap: ChannelMap | None = None
) -> list[str]:
    """Paths, globs and folders → the logs to analyse, in order, without repeats.

    A folder that is a ROS 2 bag is one log; any other folder contributes
    every log file below it (yawq's own outputs skipped); so is a folder holding
    files that the map ``cmap`` (else the folder's sidecar map) names by ``file``
    (a run of several tables). A glob that
    matches nothing, or a missing path, is kept so that it is reported.
    A FIFO, socket or device found in a folder or by a glob is skipped, and
    ``warn`` is told (``<path>: not a regular file, skipped``); one named
    directly is kept, and reading it is an error (:func:`check_readable`).
    """
    out: list[str] = []
    for arg in args:
        p = Path(arg)
        if (
            arg == "-"
            or p.is_file()
            or (p.is_dir() and (claimed_folder(p) is not None or _table_run(p, cmap)))
        ):
            out.append(arg)
        elif p.is_dir():
            logs = _folder_logs(p, warn, cmap)
            out.extend(logs if logs else [arg])  # an empty folder is reported as such
        elif glob.has_magic(arg):
            matches = sorted(glob.glob(arg, recursive=True))
            kept = [m for m in matches if os.path.isdir(m) or _is_regular(m)]
            for m in matches:
                if m not in kept:
                    _skip(m, warn)
            out.extend(kept if kept else [arg])
        else:
            out.append(arg)
    return list(dict.fromkeys(out))  # in order, without repeats


def check_readable(path: str) -> None:
    """A log named on the command line that is a FIFO, socket or device is an
    error (it could block forever); ``-`` reads standard input."""
    if path != "-" and os.path.exists(path) and not os.path.isdir(path) and not _is_regular(path):
        raise InputError("not a regular file (a FIFO, socket or device); use - for a pipe", path)


def read_stdin(fmt: str | None = None) -> bytes:
    """All of standard input, for ``-``; closed standard input is an input error. For
    ``fmt`` csv, binary data is refused from the first bytes (those buffered), before
    the rest is read; running out of memory is an error of its own."""
    stream = sys.stdin
    if stream is None:
        raise InputError("standard input is closed", "-")
    try:
        buffer = getattr(stream, "buffer", None)
        peek = getattr(buffer, "peek", None)
        if fmt == "csv" and peek is not None:
            refuse_binary(peek(TEXT_PREFIX)[:TEXT_PREFIX], "-")
        with out_of_memory("-"):
            data = buffer.read() if buffer is not None else stream.read().encode()
    except (OSError, ValueError) as exc:  # ValueError: a closed file object
        why = getattr(exc, "strerror", None) or "closed"
        raise InputError(f"cannot read standard input ({why})", "-") from None
    return data  # empty: the reader says "file is empty", as for a file


def output_stems(paths: list[str]) -> dict[str, str]:
    """A distinct, deterministic output stem per log (names compared ignoring case).

    * ``run.csv`` → ``run`` when no other log of the call has the stem ``run``;
    * logs sharing a stem get their path relative to the deepest folder holding
      all of them, ``/`` → ``__``, suffix dropped (``a/run.csv`` → ``a__run``), or
      kept where that is still shared (``run.csv``, ``run.parquet`` →
      ``run.csv``, ``run.parquet``);
    * a name so made that is already taken (a log really named ``a__run.csv``)
      gets ``~2``, ``~3``, ... in input order.
    """
    plain = {p: output_stem(p) for p in paths}
    count = Counter(s.casefold() for s in plain.values())
    stems = {p: s for p, s in plain.items() if count[s.casefold()] == 1}
    taken = {s.casefold() for s in stems.values()}
    groups: dict[str, list[str]] = {}
    for p, s in plain.items():
        if count[s.casefold()] > 1:
            groups.setdefault(s.casefold(), []).append(p)
    derived: dict[str, str] = {}
    for group in groups.values():
        derived.update(_relative_names(group))
    for p in paths:
        if p not in derived:
            continue
        name, n = derived[p], 1
        while (name if n == 1 else f"{name}~{n}").casefold() in taken:
            n += 1
        stems[p] = name if n == 1 else f"{name}~{n}"
        taken.add(stems[p].casefold())
    return stems


def _relative_names(group: list[str]) -> dict[str, str]:
    real = {p: os.path.abspath(p.rstrip("/\\") or p) for p in group}
    try:
        base = os.path.commonpath([os.path.dirname(r) for r in real.values()])
        rel = {p: os.path.relpath(r, base) for p, r in real.items()}
    except ValueError:  # Windows: different drives
        rel = {p: r.replace(":", "") for p, r in real.items()}
    flat = {p: re.sub(r"[\\/]+", "__", r.replace(os.sep, "/")) for p, r in rel.items()}
    names = {p: output_stem(f) for p, f in flat.items()}
    count = Counter(n.casefold() for n in names.values())
    return {p: (flat[p] if count[n.casefold()] > 1 else n) for p, n in names.items()}


# -- one log ----------------------------------------------------------------------------


@dataclass
class Outcome:
    """The result of one log (in the process that analysed it)."""

    path: str
    result: Result
    summary: Summary
    outputs: dict[str, Path]
    log: LoadedLog


def _extras(result: Result, summ: Summary, cfg: RunConfig) -> dict[str, bytes | str]:
    if not (cfg.plot or cfg.report):
        return {}
    from .outputs.figures import figure, png_bytes

    png = png_bytes(figure(result, title=summ.file, epsilon=result.options.epsilon))
    extra: dict[str, bytes | str] = {}
    if cfg.plot:
        extra[".png"] = png
    if cfg.report == "html":
        from .outputs.html import html_report

        extra[".report.html"] = html_report(summ, png)
    return extra


def _mcap_output(
    result: Result, summ: Summary, cfg: RunConfig, log: LoadedLog, path: str
) -> Writer:
    """The ``<stem>.yawq.mcap`` writer; ``--mcap-copy-input`` of a log that is not an
    MCAP file is a summary warning (its annotated MCAP holds the verdict only)."""
    from .outputs.mcap_out import result_mcap_writer
    from .report import summary_json

    copy = cfg.mcap_copy_input and log.format == "mcap"
    if cfg.mcap_copy_input and not copy:
        summ.warnings.append(
            f"--mcap-copy-input: the log is not an MCAP file ({log.format}); "
            "its annotated MCAP holds the verdict only"
        )
    return result_mcap_writer(result, summary_json(summ), path if copy else None)


def run_one(
    path: str, prep: Prepared, data: bytes | None = None, stem: str | None = None
) -> Outcome:
    """Read, analyse, judge and (unless ``config.write`` is false) write one log."""
    cfg = prep.config
    check_readable(path)
    side = None if prep.vehicle_file is not None and prep.channel_map is not None else sidecar(path)
    side_map = None
    if side is not None and (side.channels or side.align):
        side_map = parse_channel_map(side.channels, side.align, side.path)
    log = read_log(
        path, cfg.fmt, prep.channel_map, cfg.sort_time, data, side_map, salvage=cfg.salvage
    )
    vehicle = resolve_vehicle(prep, log, path, side)
    result = analyse(log.signals, vehicle, resolve_options(prep))
    summ = summarise(result)
    if not prep.criteria.is_empty:
        summ.gate = Gate(prep.criteria, evaluate(prep.criteria, summ))
    outputs: dict[str, Path] = {}
    if cfg.write:
        extra: dict[str, bytes | str | Writer] = {}
        if "mcap" in cfg.formats_out:  # first: it may add a warning to the summary
            extra[".yawq.mcap"] = _mcap_output(result, summ, cfg, log, path)
        extra.update(_extras(result, summ, cfg))
        parquet = "parquet" in cfg.formats_out
        outputs = write_results(result, summ, Path(cfg.out_dir), [path], stem, extra, parquet)
    return Outcome(path, result, summ, outputs, log)


@dataclass
class LogReport:
    """What the caller gets back for one log: plain data, so it crosses processes."""

    path: str
    summary: Summary | None
    outputs: dict[str, str]
    error: str | None
    elapsed_s: float

    @property
    def checks(self) -> list[Check]:
        """The criteria's outcomes (none without criteria or without a summary)."""
        gate = None if self.summary is None else self.summary.gate
        return [] if gate is None else gate.checks

    @property
    def warnings(self) -> list[str]:
        """What the analysis assumed or found wrong with usable data."""
        return [] if self.summary is None else self.summary.warnings

    @property
    def verdict(self) -> LogVerdict:
        """For JUnit and the exit code."""
        return LogVerdict(
            self.path, self.checks if self.summary else None, self.error, self.elapsed_s
        )


def process(
    path: str, prep: Prepared, stem: str | None = None, data: bytes | None = None
) -> LogReport:
    """:func:`run_one` with every :class:`YawqError` caught into the report."""
    raise_if_interrupted()
    t0 = time.perf_counter()
    try:
        out = run_one(path, prep, data, stem)
    except YawqError as exc:
        raise_if_interrupted()  # the error may come from an interrupted import
        msg = str(exc) if exc.path else f"{display_path(path)}: {exc}"
        return LogReport(path, None, {}, msg, time.perf_counter() - t0)
    except MemoryError:  # not a bug and not damage: this log needs more than there is
        raise_if_interrupted()
        msg = f"{display_path(path)}: {OUT_OF_MEMORY}"
        return LogReport(path, None, {}, msg, time.perf_counter() - t0)
    except Exception as exc:  # a bug: this log is an error, the others still run
        raise_if_interrupted()
        if prep.config.debug:
            raise
        first = display_text(str(exc).splitlines()[0]) if str(exc) else ""
        msg = (
            f"{display_path(path)}: internal error ({type(exc).__name__}: {first}); "
            "please report it, --debug shows the traceback"
        )
        return LogReport(path, None, {}, msg, time.perf_counter() - t0)
    outputs = {k: str(v) for k, v in out.outputs.items()}
    return LogReport(path, out.summary, outputs, None, time.perf_counter() - t0)


def analyse_logs(
    config: RunConfig,
    logs: list[str],
    jobs: int = 1,
    scheduler: str | None = None,
    junit: str | None = None,
    warn: Callable[[str], None] | None = None,
) -> tuple[int, Iterator[LogReport]]:
    """Everything ``yawq analyse`` does before printing: validate the options
    and files (fail fast, also for the JUnit target), expand the inputs, and
    return how many logs there are and their reports, in input order.
    """
    if jobs < 1:
        raise UsageError("--jobs must be at least 1")
    tune_allocators()
    prep = prepare(config)
    paths = expand_inputs(logs, warn, prep.channel_map)
    if junit:
        check_output_file(junit, paths)  # before any log is analysed
    if "-" not in paths:
        return len(paths), run_many(paths, prep, jobs, scheduler)
    if len(paths) > 1:
        raise UsageError("- (stdin) cannot be combined with other logs")
    if config.fmt not in ("csv", "parquet"):
        raise UsageError("reading a log from stdin (-) needs --format csv or parquet")
    return 1, iter([process("-", prep, "stdin", read_stdin(config.fmt))])


def _process_star(args: tuple[str, Prepared, str]) -> LogReport:
    return process(*args)


def run_many(
    paths: list[str], prep: Prepared, jobs: int = 1, scheduler: str | None = None
) -> Iterator[LogReport]:
    """Reports for ``paths`` in input order; ``jobs > 1`` uses that many local
    processes, ``scheduler`` a Dask distributed cluster (its address).

    Each log is analysed independently and deterministically, so results do
    not depend on ``jobs`` or the cluster. One bad log does not stop the others.
    """
    stems = output_stems(paths)
    work = [(p, prep, stems[p]) for p in paths]
    if scheduler is not None:
        yield from _run_dask(work, scheduler)
        return
    if jobs <= 1 or len(paths) <= 1:
        for item in work:
            yield _process_star(item)
        return
    pool = ProcessPoolExecutor(max_workers=jobs, initializer=_worker_init)
    try:
        for reports in pool.map(_worker_chunk, task_chunks(work, jobs)):
            yield from reports
    except BaseException:  # a signal (or the caller stopped): stop the workers now
        stop_workers(pool)
        raise
    pool.shutdown()


#: per-task overhead against load balance: a task takes consecutive logs up to this
#: many, and up to CHUNK_BYTES of input, and there are at least CHUNKS_PER_WORKER
#: tasks per worker; a log larger than CHUNK_BYTES (or a folder) is a task alone
CHUNK_LOGS = 16
CHUNK_BYTES = 4 << 20
CHUNKS_PER_WORKER = 4

Work = tuple[str, Prepared, str]


def task_chunks(work: list[Work], workers: int) -> list[list[Work]]:
    """``work`` cut into tasks of consecutive logs, in order: one process or Dask task
    per small log costs more than analysing it (a 2,000-row log takes ~15 ms; a task
    crossing processes ~1 ms locally, ~3 ms on Dask), so small logs go in groups."""
    most = max(1, min(CHUNK_LOGS, len(work) // max(1, CHUNKS_PER_WORKER * workers)))
    chunks: list[list[Work]] = []
    size = 0
    for item in work:
        try:
            n = os.stat(item[0]).st_size if os.path.isfile(item[0]) else CHUNK_BYTES + 1
        except OSError:
            n = 0  # reported when it is read
        if not chunks or len(chunks[-1]) >= most or size + n > CHUNK_BYTES:
            chunks.append([])
            size = 0
        chunks[-1].append(item)
        size += n
    return chunks


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and terminate the workers (SIGTERM: each removes
    its temporary files and exits), then reap them."""
    # ``_processes``: no public way to reach the workers before Python 3.14
    live = [p for p in (getattr(pool, "_processes", None) or {}).values() if p.is_alive()]
    pool.shutdown(wait=False, cancel_futures=True)
    for p in live:
        p.terminate()
    for p in live:
        p.join(10)
        if p.is_alive():
            p.kill()
            p.join(5)


_IN_TASK = False


def _worker_init() -> None:
    """A worker process: the main process alone handles SIGINT (it stops the
    workers); SIGTERM ends the current log with its temporary files removed."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _worker_signal)
    tune_allocators()  # spawned workers do not inherit the settings


def _worker_signal(signum: int, frame: FrameType | None) -> None:
    if _IN_TASK:
        raise note_signal(signum)  # unwinds through the writers' clean-up
    os._exit(128 + signum)  # idle: nothing to clean


def _worker_chunk(items: list[Work]) -> list[LogReport]:
    return [_worker_task(item) for item in items]


def _process_chunk(items: list[Work]) -> list[LogReport]:
    return [process(*item) for item in items]


def _worker_task(args: tuple[str, Prepared, str]) -> LogReport:
    global _IN_TASK
    _IN_TASK = True
    try:
        return process(*args)
    except Interrupted as exc:
        remove_own_temporaries()
        os._exit(exc.exit_code)
    finally:
        _IN_TASK = False


# -- simulate ---------------------------------------------------------------------------


def simulate_to_file(
    vehicle_path: str, man: Manoeuvre, out: Path, trace: str | None = None
) -> Signals:
    """``yawq simulate``: load the vehicle (and a steer trace), simulate, write the log."""
    vehicle = load_vehicle_file(vehicle_path).vehicle
    assert vehicle is not None
    steer = None
    if man.steer == "trace":
        if trace is None:
            raise UsageError("--steer trace needs --trace FILE.csv (columns time, steer)")
        steer = _trace_on_grid(trace, man)
    elif trace is not None:
        raise UsageError("--trace is only used with --steer trace")
    signals = simulate(vehicle, man, steer, source=str(out))
    write_log(signals, out, vehicle.to_dict(), extra={"yawq.sim": man.to_dict()})
    return signals


def _trace_on_grid(trace: str, man: Manoeuvre) -> np.ndarray:
    """A user's steer trace (time [s], steer [rad]) linearly interpolated on the sim grid."""
    sig = read_log(trace, None, None).signals
    if not sig.has("steer"):
        raise InputError("steer trace needs a 'steer' column (rad)", trace)
    n = round(man.duration * man.rate) + 1
    grid = np.arange(n) / man.rate
    if grid[-1] > sig.time[-1] + 1e-12:
        raise InputError(
            f"steer trace covers {sig.time[-1]:.3f} s, shorter than --duration {man.duration:g} s",
            trace,
        )
    return np.interp(grid, sig.time, sig.get("steer"))


def _run_dask(work: list[tuple[str, Prepared, str]], scheduler: str) -> Iterator[LogReport]:
    """Per-log work on a Dask distributed cluster; results come back in input order.

    Workers need yawq installed and must see the logs and the output folder
    under the same paths (a shared file system).
    """
    try:
        from distributed import Client
    except ImportError:
        raise UsageError("--scheduler needs Dask: pip install 'yawq[dask]'") from None
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise UsageError(f"cannot reach the Dask scheduler at {scheduler} ({exc})") from None
    with client:
        threads = sum(client.nthreads().values()) or 1
        futures = client.map(_process_chunk, task_chunks(work, threads), pure=False)
        for fut in futures:
            yield from fut.result()
