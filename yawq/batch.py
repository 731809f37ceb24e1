"""Running the analysis on log files: settings from the vehicle file, the map,
the log's embedded data and the command line, merged in that order, then
read → analyse → write. The CLI is a thin layer over :func:`run_one`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError, UsageError
from .io.mapping import ChannelMap, load_channel_map, parse_channel_map
from .io.readers import LoadedLog, read_log
from .io.writers import write_log, write_results
from .pipeline import Options, Result, analyse
from .report import summary
from .signals import Signals
from .sim import Manoeuvre, simulate
from .vehicle import Vehicle, VehicleFile, load_vehicle_file


@dataclass
class RunConfig:
    """What the user asked for, before any log is read."""

    vehicle_file: str | None = None
    map_file: str | None = None
    options: dict[str, Any] = field(default_factory=dict)  # CLI overrides (None = not given)
    out_dir: str = "."
    fmt: str | None = None
    sort_time: bool = False
    write: bool = True


@dataclass
class Prepared:
    """The config with its files loaded (done once for many logs)."""

    config: RunConfig
    vehicle_file: VehicleFile | None
    channel_map: ChannelMap | None


def prepare(config: RunConfig) -> Prepared:
    """Load the vehicle file and the map once; errors name the file."""
    vf = load_vehicle_file(config.vehicle_file) if config.vehicle_file else None
    cmap: ChannelMap | None = None
    if config.map_file:
        cmap = load_channel_map(config.map_file)
    elif vf is not None and vf.channels:
        cmap = parse_channel_map(vf.channels, vf.align, vf.path)
    Options().updated(config.options, "command line")  # validate early
    if vf is not None:
        Options().updated(vf.analysis, vf.path)
    return Prepared(config, vf, cmap)


@dataclass
class Outcome:
    """The result of one log."""

    path: str
    result: Result
    summary: dict[str, Any]
    outputs: dict[str, Path]
    log: LoadedLog


def resolve_vehicle(prep: Prepared, log: LoadedLog, path: str) -> Vehicle:
    """The vehicle file's vehicle, else the one embedded in the log."""
    if prep.vehicle_file is not None and prep.vehicle_file.vehicle is not None:
        return prep.vehicle_file.vehicle
    if log.embedded_vehicle is not None:
        return Vehicle.from_dict(log.embedded_vehicle, f"{path} (embedded vehicle)")
    raise InputError("no vehicle data: give --vehicle FILE (the log embeds none)", path)


def resolve_options(prep: Prepared) -> Options:
    """Defaults, then the vehicle file's [analysis], then the command line."""
    opt = Options()
    if prep.vehicle_file is not None:
        opt = opt.updated(prep.vehicle_file.analysis, prep.vehicle_file.path)
    return opt.updated(prep.config.options, "command line")


def run_one(path: str, prep: Prepared, data: bytes | None = None) -> Outcome:
    """Read, analyse and (unless ``config.write`` is false) write one log."""
    cfg = prep.config
    log = read_log(path, cfg.fmt, prep.channel_map, cfg.sort_time, data)
    vehicle = resolve_vehicle(prep, log, path)
    result = analyse(log.signals, vehicle, resolve_options(prep))
    summ = summary(result)
    outputs: dict[str, Path] = {}
    if cfg.write:
        outputs = write_results(result, summ, Path(cfg.out_dir), [path])
    return Outcome(path, result, summ, outputs, log)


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
