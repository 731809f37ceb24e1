"""ASAM MDF logs (MDF4 ``.mf4``, MDF3 ``.mdf``) through asammdf, the optional extra
``yawq[mdf]`` (imported when a file is read).

An MDF file holds channel groups, each with its own master (time) channel and rate;
every channel stores its physical unit. A channel map names channels
(``steer = "RoadWheelAngle"``); a name found in several groups is picked with
``group = N`` (asammdf's 0-based group index, as ``yawq inspect`` lists it). Without
``unit`` in the map the file's unit is used, translated to yawq's unit names
(:func:`yawq_unit`); a unit yawq does not know is an error naming the channel. Only
the mapped channels are read (their groups' records), never the whole file; the
groups are then aligned on one time base like message topics
(:func:`yawq.signals.align`), stamps in integer nanoseconds from the file's start
time.

The parts: :mod:`.file` (the open file, asammdf's failures as input errors),
:mod:`.channels` (locating, units and reading the mapped channels), :mod:`.inventory`
(``yawq inspect``'s groups and report), :mod:`.reader` (the format's reader, which
hands files of raw CAN frames to :mod:`yawq.io.formats.mdf_bus`).
"""

from __future__ import annotations

from yawq.io.formats.mdf.channels import (
    LISTED,
    MAX_NS,
    Located,
    factor_of,
    locate,
    read_channels,
    read_mdf,
    stamps_ns,
)
from yawq.io.formats.mdf.file import INSTALL, MAGIC
from yawq.io.formats.mdf.inventory import (
    MdfChannelInfo,
    MdfGroupInfo,
    MdfInventory,
    inspect_report,
    inventory_mdf,
    render_lines,
)
from yawq.io.formats.mdf.reader import MDF, MdfReader

__all__ = [
    "INSTALL",
    "LISTED",
    "MAGIC",
    "MAX_NS",
    "MDF",
    "Located",
    "MdfChannelInfo",
    "MdfGroupInfo",
    "MdfInventory",
    "MdfReader",
    "factor_of",
    "inspect_report",
    "inventory_mdf",
    "locate",
    "read_channels",
    "read_mdf",
    "render_lines",
    "stamps_ns",
]
