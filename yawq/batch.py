"""Running the analysis on log files: settings from the vehicle file, the map,
the log's embedded data and the command line, merged in that order, then
read → analyse → judge → write, for one log or many (in parallel processes).
The CLI is a thin layer over :func:`prepare`, :func:`expand_inputs` and
:func:`run_many`.
"""

from __future__ import annotations

import glob
import os
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .criteria import Check, Criteria, LogVerdict, evaluate, load_criteria
from .errors import InputError, UsageError, YawqError
from .io.mapping import ChannelMap, load_channel_map, parse_channel_map
from .io.readers import LoadedLog, read_log
from .io.writers import output_stem, write_log, write_results
from .pipeline import Options, Result, analyse
from .report import summary
from .signals import Signals
from .sim import Manoeuvre, simulate
from .vehicle import Vehicle, VehicleFile, load_vehicle_file, parse_vehicle_file, read_toml

#: file name endings taken from a folder (yawq's own outputs are skipped)
LOG_SUFFIXES = (".csv", ".parquet", ".pq", ".mcap", ".bag", ".db3")
OUTPUT_ENDINGS = (".yawq.parquet", ".summary.json", ".summary.md")


@dataclass
class RunConfig:
    """What the user asked for, before any log is read."""

    vehicle_file: str | None = None
    map_file: str | None = None
    criteria_file: str | None = None
    options: dict[str, Any] = field(default_factory=dict)  # CLI overrides (None = not given)
    criteria: dict[str, Any] = field(default_factory=dict)  # CLI limits (None = not given)
    out_dir: str = "."
    fmt: str | None = None
    sort_time: bool = False
    salvage: bool = False  # skip MCAP chunks that fail their CRC check, with a warning
    write: bool = True
    debug: bool = False  # let unexpected exceptions propagate (--debug shows the traceback)
    plot: bool = False  # <stem>.png
    report: str | None = None  # "html": <stem>.report.html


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
    crit = crit.merged(Criteria.from_dict(config.criteria, "command line"))
    if config.report not in (None, "html"):
        raise UsageError(f"unknown --report '{config.report}' (use html)")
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
    return opt.updated(prep.config.options, "command line")


# -- inputs -----------------------------------------------------------------------------


def _is_ros2_folder(p: Path) -> bool:
    return (p / "metadata.yaml").exists()


def _folder_logs(folder: Path) -> list[str]:
    found: list[str] = []
    for root, dirs, files in os.walk(folder):
        here = Path(root)
        if _is_ros2_folder(here) and here != folder:
            found.append(str(here))
            dirs[:] = []
            continue
        dirs.sort()
        for name in sorted(files):
            if name.endswith(OUTPUT_ENDINGS) or name.startswith("."):
                continue
            if name.lower().endswith(LOG_SUFFIXES) and not (
                name.endswith(".db3") and _is_ros2_folder(here)
            ):
                found.append(str(here / name))
    return sorted(found)


def expand_inputs(args: list[str]) -> list[str]:
    """Paths, globs and folders → the logs to analyse, in order, without repeats.

    A folder that is a ROS 2 bag is one log; any other folder contributes
    every log file below it (yawq's own outputs skipped). A glob that
    matches nothing, or a missing path, is kept so that it is reported.
    """
    out: list[str] = []
    for arg in args:
        p = Path(arg)
        if arg == "-" or p.is_file() or (p.is_dir() and _is_ros2_folder(p)):
            out.append(arg)
        elif p.is_dir():
            logs = _folder_logs(p)
            out.extend(logs if logs else [arg])  # an empty folder is reported as such
        elif glob.has_magic(arg):
            matches = sorted(glob.glob(arg, recursive=True))
            out.extend(matches if matches else [arg])
        else:
            out.append(arg)
    seen: set[str] = set()
    return [x for x in out if not (x in seen or seen.add(x))]


def output_stems(paths: list[str]) -> dict[str, str]:
    """A distinct output stem per log: ``run`` normally; where logs share a stem,
    their paths relative to a common folder with ``/`` → ``__`` (``a__run``), and
    with the suffix kept if that still collides (``run.csv`` beside ``run.parquet``)."""
    stems = {p: output_stem(p) for p in paths}
    clash = _clashing(stems)
    if clash:
        real = {p: os.path.abspath(p.rstrip("/")) for p in clash}
        base = os.path.commonpath([os.path.dirname(r) for r in real.values()])
        rel = {p: os.path.relpath(r, base).replace(os.sep, "__") for p, r in real.items()}
        stems.update({p: output_stem(r) for p, r in rel.items()})
        stems.update({p: rel[p] for p in _clashing(stems)})
    return stems


def _clashing(stems: dict[str, str]) -> list[str]:
    count: dict[str, int] = {}
    for s in stems.values():
        count[s] = count.get(s, 0) + 1
    return [p for p, s in stems.items() if count[s] > 1]


# -- one log ----------------------------------------------------------------------------


@dataclass
class Outcome:
    """The result of one log (in the process that analysed it)."""

    path: str
    result: Result
    summary: dict[str, Any]
    outputs: dict[str, Path]
    log: LoadedLog


def _extras(
    result: Result, summ: dict[str, Any], cfg: RunConfig, checks: list[Check]
) -> dict[str, bytes | str]:
    if not (cfg.plot or cfg.report):
        return {}
    from .plot import figure, png_bytes

    png = png_bytes(figure(result, title=summ["file"], epsilon=result.options.epsilon))
    extra: dict[str, bytes | str] = {}
    if cfg.plot:
        extra[".png"] = png
    if cfg.report == "html":
        from .html_report import html_report

        extra[".report.html"] = html_report(summ, png, checks)
    return extra


def run_one(
    path: str, prep: Prepared, data: bytes | None = None, stem: str | None = None
) -> Outcome:
    """Read, analyse, judge and (unless ``config.write`` is false) write one log."""
    cfg = prep.config
    side = None if prep.vehicle_file is not None and prep.channel_map is not None else sidecar(path)
    side_map = None
    if side is not None and (side.channels or side.align):
        side_map = parse_channel_map(side.channels, side.align, side.path)
    log = read_log(
        path, cfg.fmt, prep.channel_map, cfg.sort_time, data, side_map, salvage=cfg.salvage
    )
    vehicle = resolve_vehicle(prep, log, path, side)
    result = analyse(log.signals, vehicle, resolve_options(prep))
    summ = summary(result)
    checks = [] if prep.criteria.is_empty else evaluate(prep.criteria, summ)
    if checks:
        summ["criteria"] = prep.criteria.to_dict()
        summ["checks"] = [c.to_dict() for c in checks]
        summ["passed"] = all(c.passed for c in checks)
    outputs: dict[str, Path] = {}
    if cfg.write:
        extra = _extras(result, summ, cfg, checks)
        outputs = write_results(result, summ, Path(cfg.out_dir), [path], stem, extra)
    return Outcome(path, result, summ, outputs, log)


@dataclass
class LogReport:
    """What the caller gets back for one log: plain data, so it crosses processes."""

    path: str
    summary: dict[str, Any] | None
    checks: list[Check]
    outputs: dict[str, str]
    warnings: list[str]
    error: str | None
    elapsed_s: float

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
    t0 = time.perf_counter()
    try:
        out = run_one(path, prep, data, stem)
    except YawqError as exc:
        msg = str(exc) if exc.path else f"{path}: {exc}"
        return LogReport(path, None, [], {}, [], msg, time.perf_counter() - t0)
    except Exception as exc:  # a bug: this log is an error, the others still run
        if prep.config.debug:
            raise
        first = str(exc).splitlines()[0] if str(exc) else ""
        msg = (
            f"{path}: internal error ({type(exc).__name__}: {first}); "
            "please report it, --debug shows the traceback"
        )
        return LogReport(path, None, [], {}, [], msg, time.perf_counter() - t0)
    checks = [Check(**{**c, "span": None if c["span"] is None else tuple(c["span"])})
              for c in out.summary.get("checks", [])]  # fmt: skip
    return LogReport(
        path, out.summary, checks, {k: str(v) for k, v in out.outputs.items()},
        out.result.warnings, None, time.perf_counter() - t0,
    )  # fmt: skip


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
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        yield from pool.map(_process_star, work)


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
        futures = client.map(_process_star, work, pure=False)
        for fut in futures:
            yield fut.result()
