"""What a log format provides (:class:`LogReader`) and what reading gives
(:class:`LoadedLog`, an inventory for ``yawq inspect``).

Every format is one object satisfying :class:`LogReader`, listed by name in
:data:`yawq.io.readers.REGISTRY`; :func:`yawq.io.readers.detect_format` picks
one from a path (folder claims, suffixes, magic bytes) and
:func:`yawq.io.readers.read_log` / ``yawq inspect`` call it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, TypeAlias

from yawq.io.raw import LogInventory

if TYPE_CHECKING:
    import pyarrow as pa

    from yawq.io.mapping import ChannelMap
    from yawq.signals import Signals


@dataclass
class LoadedLog:
    """Signals of one log plus what the log itself says about the vehicle and map."""

    signals: Signals
    format: str
    embedded_vehicle: dict[str, Any] | None = None
    embedded_map: dict[str, Any] | None = None
    metadata: dict[str, Any] = field(default_factory=dict)


@dataclass
class TableInventory:
    """A tabular log for ``yawq inspect``: its columns as read (no channel mapped)."""

    path: str
    format: str
    table: pa.Table


#: What :meth:`LogReader.inventory` gives: topics of a message log, or a table.
Inventory: TypeAlias = LogInventory | TableInventory
#: A name (column, field, channel) → the canonical channel it probably is, or None.
Suggest: TypeAlias = Callable[[str], str | None]


class LogReader(Protocol):
    """One log format.

    Attributes are read by :func:`yawq.io.readers.detect_format`; the methods
    import their heavy dependencies when called, so listing a format is cheap.
    """

    @property
    def name(self) -> str:
        """The ``--format`` value and ``LoadedLog.format`` (``csv``, ``mcap``, ...)."""
        ...

    @property
    def suffixes(self) -> tuple[str, ...]:
        """Lower-case file suffixes of the format; the first is the one named in messages."""
        ...

    @property
    def folder_suffixes(self) -> tuple[str, ...]:
        """The suffixes of the files a folder scan takes as logs of the format (of
        :attr:`suffixes`: CSV's ``.txt`` is read when named, not taken from a folder)."""
        ...

    @property
    def magic(self) -> tuple[bytes, ...]:
        """Byte strings a file of the format starts with (empty: none, e.g. CSV)."""
        ...

    @property
    def reads_bytes(self) -> bool:
        """Whether :meth:`read` accepts the log's bytes (``data``, e.g. from stdin)."""
        ...

    def claims_folder(self, path: Path) -> bool:
        """Whether the folder ``path`` is one log of this format (e.g. a ROS 2 bag)."""
        ...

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
        """Read the log; see :func:`yawq.io.readers.read_log` for the arguments."""
        ...

    def inventory(self, path: str) -> Inventory:
        """What the log holds, for ``yawq inspect`` (topics, or the table's columns)."""
        ...

    def report(self, inv: Inventory, suggest: Suggest) -> dict[str, Any] | None:
        """The format's own ``yawq inspect`` report of ``inv`` (``suggest(name)``: the
        channel a name probably is), or None for the generic one of its topics or columns."""
        ...

    def render(self, info: dict[str, Any]) -> list[str] | None:
        """The format's own text lines of its :meth:`report` (without the map), or None."""
        ...
