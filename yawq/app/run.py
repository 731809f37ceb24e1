"""One log: read, analyse, judge and write it (:func:`run_one`), or the same with every
error caught into a :class:`LogReport` (:func:`process`), which crosses processes.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

from ..criteria import Check, Gate, LogVerdict, evaluate
from ..errors import OUT_OF_MEMORY, YawqError, display_path, display_text, raise_if_interrupted
from ..io.mapping import ChannelMap, parse_channel_map
from ..io.readers import LoadedLog, detect_format, get_reader, read_log
from ..outputs.files import Product, output_stem, output_warnings, write_outputs
from ..pipeline import Result, analyse
from ..progress import Progress, quiet
from ..summary import Summary, summarise
from .inputs import check_readable
from .settings import Prepared, resolve_options, resolve_vehicle, sidecar


@dataclass
class Outcome:
    """The result of one log (in the process that analysed it)."""

    path: str
    result: Result
    summary: Summary
    gate: Gate | None  # None without criteria
    outputs: dict[str, Path]
    log: LoadedLog


def with_database(
    cmap: ChannelMap | None, dbc: str, path: str, fmt: str | None
) -> ChannelMap | None:
    """The map a log is read with, carrying ``--dbc`` for a raw CAN log (other formats
    are read with ``cmap`` as it is: an empty map would hide their sidecar map)."""
    if not getattr(get_reader(fmt or detect_format(path)), "takes_database", False):
        return cmap
    return dataclasses.replace(cmap, dbc=dbc) if cmap is not None else ChannelMap(dbc=dbc)


def run_one(
    path: str,
    prep: Prepared,
    data: bytes | None = None,
    stem: str | None = None,
    progress: Progress | None = None,
) -> Outcome:
    """Read, analyse, judge and (unless ``config.write`` is false) write one log;
    ``progress`` is called with each stage's name as it starts (:mod:`yawq.progress`)."""
    cfg = prep.config
    say = progress or quiet
    check_readable(path)
    say("reading")
    side = None if prep.vehicle_file is not None and prep.channel_map is not None else sidecar(path)
    side_map = None
    if side is not None and (side.channels or side.align):
        side_map = parse_channel_map(side.channels, side.align, side.path)
    cmap = prep.channel_map
    if cfg.dbc is not None:  # a raw CAN log's database: carried by the map it is read with
        cmap = with_database(cmap, cfg.dbc, path, cfg.fmt)
    log = read_log(path, cfg.fmt, cmap, cfg.sort_time, data, side_map, salvage=cfg.salvage)
    vehicle = resolve_vehicle(prep, log, path, side)
    result = analyse(log.signals, vehicle, resolve_options(prep), say)
    say("summary")
    summ = summarise(result)
    choice = cfg.output_choice
    if cfg.write:  # what the outputs will say is part of the summary the criteria judge
        summ.warnings += output_warnings(log, choice)
    gate = None if prep.criteria.is_empty else Gate(prep.criteria, evaluate(prep.criteria, summ))
    product = Product(result, summ, gate, log, path)
    outputs: dict[str, Path] = {}
    if cfg.write:
        stem = stem or output_stem(result.signals.source)
        outputs = write_outputs(product, choice, Path(cfg.out_dir), [path], stem, say)
    return Outcome(path, result, summ, gate, outputs, log)


@dataclass
class LogReport:
    """What the caller gets back for one log: plain data, so it crosses processes."""

    path: str
    summary: Summary | None
    outputs: dict[str, str]
    error: str | None
    elapsed_s: float
    gate: Gate | None = None  # the criteria judged on it (None without criteria)

    @property
    def checks(self) -> list[Check]:
        """The criteria's outcomes (none without criteria or without a summary)."""
        return [] if self.gate is None else self.gate.checks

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
    path: str,
    prep: Prepared,
    stem: str | None = None,
    data: bytes | None = None,
    progress: Progress | None = None,
) -> LogReport:
    """:func:`run_one` with every :class:`YawqError` caught into the report."""
    raise_if_interrupted()
    t0 = time.perf_counter()
    try:
        out = run_one(path, prep, data, stem, progress)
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
    return LogReport(path, out.summary, outputs, None, time.perf_counter() - t0, out.gate)
