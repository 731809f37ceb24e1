"""The MCAP format: :data:`MCAP`, its :class:`~yawq.io.protocol.LogReader`; the file
is read by :mod:`.log` (imported when a file is read), its records scanned and CRCs
checked by :mod:`.scan`, its messages decoded by :mod:`.decoders` (in bulk by
:mod:`.bulk`)."""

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
        from yawq.io.formats.mcap import log

        return log.read_mcap, log.mcap_metadata

    def read_options(self, salvage: bool) -> dict[str, Any]:
        return {"salvage": salvage}

    def inventory(self, path: str) -> LogInventory:
        from yawq.io.formats.mcap.log import inventory_mcap

        return inventory_mcap(path)


MCAP = McapReader()
