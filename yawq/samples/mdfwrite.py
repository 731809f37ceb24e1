"""Writing ASAM MDF files (MDF4 ``.mf4``, MDF3 ``.mdf``) with asammdf for the sample
log and the test fixtures; the reader (:mod:`yawq.io.formats.mdf`) never imports it.

Files are deterministic: the header start time and the one file-history entry are
fixed (asammdf would stamp the time of writing), so the same yawq and asammdf give
the same bytes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import numpy as np

from ..channels import DEG
from ..signals import Signals

#: when the sample log starts (ns since the epoch), like the message-log samples
EPOCH_NS = 1_765_530_000_000_000_000


@dataclass
class MdfChannel:
    """One channel as the logger stores it: its name, values in ``unit``, a comment."""

    name: str
    values: np.ndarray
    unit: str
    comment: str = ""


@dataclass
class MdfGroup:
    """One channel group: its acquisition name, comment, master time (s) and channels."""

    name: str
    comment: str
    time_s: np.ndarray
    channels: list[MdfChannel] = field(default_factory=list)


def _new_mdf(version: str, start_ns: int) -> Any:
    """An empty asammdf MDF starting at ``start_ns`` (ns since the epoch), its MDF4 file
    history fixed (asammdf would stamp the time of writing)."""
    from asammdf import MDF

    mdf = MDF(version=version)
    start = datetime(1970, 1, 1, tzinfo=UTC) + timedelta(microseconds=start_ns // 1000)
    mdf.header.start_time = start
    if version.startswith("4"):
        from asammdf.blocks.v4_blocks import FileHistory

        fh = FileHistory()
        fh.abs_time = start_ns
        fh.comment = (
            "<FHcomment><TX>created</TX><tool_id>yawq</tool_id><tool_vendor>yawq</tool_vendor>"
            "<tool_version>samples</tool_version></FHcomment>"
        )
        mdf.file_history.append(fh)
    return mdf


def write_mdf(
    path: Path, groups: list[MdfGroup], version: str = "4.10", start_ns: int = EPOCH_NS
) -> Path:
    """Write ``groups`` to ``path`` (version ``4.10``, ``3.30``, ...); returns ``path``."""
    from asammdf import Signal

    mdf = _new_mdf(version, start_ns)
    fixed_history = version.startswith("4")
    for g in groups:
        t = np.asarray(g.time_s, dtype=np.float64)
        sigs = [
            Signal(np.asarray(c.values), t, name=c.name, unit=c.unit, comment=c.comment)
            for c in g.channels
        ]
        if version.startswith("4"):
            mdf.append(sigs, comment=g.comment, acq_name=g.name)
        else:
            mdf.append(sigs, comment=g.comment)
    mdf.save(path, overwrite=True, add_history_block=not fixed_history)
    mdf.close()
    return path


#: the members of a CAN data frame in an MDF4 bus-logging file (ASAM's names)
CAN_FRAME_DTYPE = np.dtype([
    ("CAN_DataFrame.BusChannel", "<u1"), ("CAN_DataFrame.ID", "<u4"),
    ("CAN_DataFrame.IDE", "<u1"), ("CAN_DataFrame.DLC", "<u1"),
    ("CAN_DataFrame.DataLength", "<u1"), ("CAN_DataFrame.DataBytes", "u1", (8,)),
])  # fmt: skip


def write_bus_mdf(
    path: Path, frames: list[Any], start_ns: int, bus: int = 1, groups: list[MdfGroup] | None = None
) -> Path:
    """Classic CAN frames (python-can ``Message`` objects, stamped in s since the epoch)
    as an MDF4 bus-logging file: one CAN_DataFrame channel group, bus channel ``bus``,
    as a logger writes it (asammdf: a structure signal with a CAN bus source); ``groups``:
    named channels besides (master time in s from ``start_ns``)."""
    from asammdf import Signal
    from asammdf.blocks.source_utils import Source

    rec = np.zeros(len(frames), CAN_FRAME_DTYPE)
    ext = np.array([m.is_extended_id for m in frames], bool)
    ids = np.array([m.arbitration_id for m in frames], np.uint32)
    rec["CAN_DataFrame.BusChannel"] = bus
    rec["CAN_DataFrame.ID"] = ids | np.where(ext, np.uint32(0x80000000), np.uint32(0))
    rec["CAN_DataFrame.IDE"] = ext
    rec["CAN_DataFrame.DLC"] = [m.dlc for m in frames]
    rec["CAN_DataFrame.DataLength"] = [len(m.data) for m in frames]
    payload = b"".join(bytes(m.data).ljust(8, b"\0") for m in frames)
    rec["CAN_DataFrame.DataBytes"] = np.frombuffer(payload, np.uint8).reshape(len(frames), 8)
    t = np.array([m.timestamp for m in frames], np.float64) - start_ns * 1e-9
    source = Source(name=f"CAN{bus}", path=f"CAN{bus}", comment="", source_type=Source.SOURCE_BUS,
                    bus_type=Source.BUS_TYPE_CAN)  # fmt: skip
    mdf = _new_mdf("4.10", start_ns)
    mdf.append(Signal(rec, t, name="CAN_DataFrame", source=source))  # asammdf names it CAN
    for g in groups or []:
        t_g = np.asarray(g.time_s, dtype=np.float64)
        sigs = [Signal(np.asarray(c.values), t_g, name=c.name, unit=c.unit, comment=c.comment)
                for c in g.channels]  # fmt: skip
        mdf.append(sigs, comment=g.comment, acq_name=g.name)
    mdf.save(path, overwrite=True, add_history_block=False)
    mdf.close()
    return path


#: the sample logger: a vehicle CAN bus at 50 Hz and an inertial system at 200 Hz,
#: units as such loggers store them: group → (comment, decimation of the 1 kHz
#: simulation, [(MDF channel, canonical channel, unit, factor from SI, comment)])
MDF_GROUPS: dict[str, tuple[str, int, list[tuple[str, str, str, float, str]]]] = {
    "Chassis": ("vehicle CAN bus", 20, [
        ("RoadWheelAngle", "steer", "deg", 1 / DEG, "mean front road-wheel angle"),
        ("VehicleSpeed", "u", "km/h", 3.6, "forward speed at the c.g."),
    ]),
    "INS": ("inertial navigation system at the c.g.", 5, [
        ("Vy", "v", "m/s", 1.0, "lateral velocity, ISO 8855"),
        ("YawRate", "yaw_rate", "deg/s", 1 / DEG, "yaw rate"),
        ("LatAcc", "ay", "m/s^2", 1.0, "lateral acceleration"),
    ]),
}  # fmt: skip
#: the channel map of the sample logger (units come from the file)
MDF_MAP: dict[str, str] = {
    canonical: name for _, _, chans in MDF_GROUPS.values() for name, canonical, *_ in chans
}


def mdf_groups(signals: Signals) -> list[MdfGroup]:
    """Canonical signals (sampled at 1 kHz) as the sample logger's channel groups."""
    groups = []
    for gname, (comment, every, chans) in MDF_GROUPS.items():
        t = signals.time[::every]
        groups.append(
            MdfGroup(
                gname,
                f"{comment}, {1000 / every:g} Hz",
                t,
                [
                    MdfChannel(name, signals.get(canonical)[::every] * k, unit, note)
                    for name, canonical, unit, k, note in chans
                ],
            )
        )
    return groups


def map_toml(cmap: dict[str, str]) -> str:
    """The ``[channels]`` section of the sample logger's map."""
    body = "\n".join(f'{k} = "{v}"' for k, v in cmap.items())
    return "# the logger's channels; their units come from the file\n[channels]\n" + body + "\n"
