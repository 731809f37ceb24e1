"""MCAP files (:mod:`yawq.io.mcap_log`, imported when a file is read)."""

from __future__ import annotations

from typing import Any

from yawq.io.formats.message_log import MessageLogReader, MetadataReader, RawReader
from yawq.io.raw import LogInventory


class McapReader(MessageLogReader):
    """MCAP: ROS 2 / ROS 1 / JSON / protobuf messages; CRCs checked (``salvage`` skips
    damaged chunks)."""

    name = "mcap"
    suffixes = (".mcap",)
    magic = (b"\x89MCAP",)

    def backend(self) -> tuple[RawReader, MetadataReader]:
        from yawq.io import mcap_log

        return mcap_log.read_mcap, mcap_log.mcap_metadata

    def read_options(self, salvage: bool) -> dict[str, Any]:
        return {"salvage": salvage}

    def inventory(self, path: str) -> LogInventory:
        from yawq.io.mcap_log import inventory_mcap

        return inventory_mcap(path)


MCAP = McapReader()
