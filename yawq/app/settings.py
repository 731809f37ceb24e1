"""Settings of a run: what the user asked for (:class:`RunConfig`) and the files it
names loaded once (:func:`prepare`); per log, the vehicle (:func:`resolve_vehicle`)
and the options (:func:`resolve_options`): the defaults, then the vehicle file's
``[analysis]``, then the command line.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..criteria import Criteria, load_criteria
from ..errors import InputError, UsageError
from ..io.mapping import ChannelMap, load_channel_map, parse_channel_map
from ..io.protocol import LoadedLog
from ..options import Options, Overrides
from ..outputs.catalog import ANNOTATED, REPORTS, OutputChoice
from ..vehicle import Vehicle, VehicleFile, load_vehicle_file, parse_vehicle_file, read_toml

#: the annotated outputs ``--format-out`` chooses from
FORMATS_OUT = tuple(ANNOTATED)


@dataclass
class RunConfig:
    """What the user asked for, before any log is read."""

    vehicle_file: str | None = None
    map_file: str | None = None
    dbc: str | None = None  # raw CAN logs: the CAN database (--dbc)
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

    @property
    def output_choice(self) -> OutputChoice:
        """The outputs each log gets."""
        return OutputChoice(self.formats_out, self.plot, self.report, self.mcap_copy_input)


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
    if config.report is not None and config.report not in REPORTS:
        raise UsageError(f"unknown --report '{config.report}' (use {', '.join(REPORTS)})")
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
