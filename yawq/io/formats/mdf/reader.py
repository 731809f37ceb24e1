"""The MDF format's reader (:data:`MDF`): a file of named channels is read by
:mod:`.channels`, one of raw CAN frames (bus logging) with its database by
:mod:`yawq.io.formats.mdf_bus`; ``yawq inspect`` gets its groups (:mod:`.inventory`)
or, for bus logging, its messages and signals."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from yawq.errors import InputError
from yawq.io.formats.mdf.channels import read_mdf
from yawq.io.formats.mdf.file import MAGIC, _damage_is_input_error, _File
from yawq.io.formats.mdf.inventory import MdfInventory, inspect_report, inventory_mdf, render_lines
from yawq.io.mapping import ChannelMap
from yawq.io.protocol import Inventory, LoadedLog, Suggest
from yawq.io.raw import LogInventory


class MdfReader:
    """ASAM MDF4 (``.mf4``) and MDF3 (``.mdf``) files, read with asammdf (``yawq[mdf]``)."""

    name = "mdf"
    suffixes = (".mf4", ".mdf")
    magic = MAGIC
    reads_bytes = False
    #: ``--dbc`` is for this format too: an MF4 of raw CAN frames (bus logging)
    takes_database = True

    @property
    def folder_suffixes(self) -> tuple[str, ...]:
        return self.suffixes

    def claims_folder(self, path: Path) -> bool:
        return False

    def read(
        self,
        path: str,
        channel_map: ChannelMap | None,
        *,
        fallback_map: ChannelMap | None = None,
        sort_time: bool = False,
        data: bytes | None = None,
        salvage: bool = False,
    ) -> LoadedLog:
        maps = [m for m in (channel_map, fallback_map) if m is not None]
        cmap = next((m for m in maps if m.channels), None)  # --dbc comes as a map of only that
        if _reads_frames(path, cmap, any(m.dbc for m in maps)):
            from yawq.io.formats.mdf_bus import MDF_CAN

            return MDF_CAN.read(path, channel_map, fallback_map=fallback_map, sort_time=sort_time)
        return read_mdf(path, cmap or channel_map or fallback_map, sort_time)

    def inventory(self, path: str, dbc: str | None = None) -> LogInventory:
        """The channel groups; a bus-logging file's messages and signals instead when
        its database is given or beside it (without one: an error saying so, or for a
        file with named channels too, its groups with a warning)."""
        from yawq.io.formats.can import find_database
        from yawq.io.formats.mdf_bus import MDF_CAN, WHAT, bus_groups, named_channels

        with _damage_is_input_error(path), _File(path) as f:
            bus, named = bool(bus_groups(f)), named_channels(f)
        if not bus:
            return inventory_mdf(path)
        try:
            find_database(path, ChannelMap(dbc=dbc), WHAT)
        except InputError:
            if not named:
                raise
            inv = inventory_mdf(path)
            inv.warnings.append(
                "the file holds CAN frames (CAN_DataFrame) too: give their database with "
                "--dbc car.dbc to list their messages and signals"
            )
            return inv
        return MDF_CAN.inventory(path, dbc)

    def report(self, inv: Inventory, suggest: Suggest) -> dict[str, Any] | None:
        if not isinstance(inv, MdfInventory):
            return None  # bus logging: messages and signals, as a BLF's
        return inspect_report(inv, suggest)  # channel groups, not topics

    def render(self, info: dict[str, Any]) -> list[str] | None:
        return render_lines(info) if "groups" in info else None


def _reads_frames(path: str, cmap: ChannelMap | None, database: bool) -> bool:
    """Whether the file is read as CAN frames with a database: it holds CAN_DataFrame
    groups and the map names messages and signals, or no map names channels and the
    file holds frames only (or a database is given)."""
    from yawq.io.formats.mdf_bus import bus_groups, named_channels

    with _damage_is_input_error(path), _File(path) as f:
        if not bus_groups(f):
            return False
        named = named_channels(f)
    if cmap is not None:
        return cmap.is_message_map
    return database or not named


MDF = MdfReader()
