"""CSV and Parquet logs: a table of columns mapped to channels by name (see
:mod:`yawq.io.tabular`); a Parquet file may carry the vehicle and the map in its
metadata."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from yawq.io.mapping import ChannelMap, embedded_channel_map
from yawq.io.protocol import LoadedLog, TableInventory
from yawq.io.tabular import (
    META_MAP,
    META_VEHICLE,
    embedded_json,
    read_csv_table,
    read_parquet_table,
    table_to_signals,
)

if TYPE_CHECKING:
    import pyarrow as pa


class TableReader:
    """A tabular format; subclasses say how the table and its metadata are read."""

    name = ""
    suffixes: tuple[str, ...] = ()
    magic: tuple[bytes, ...] = ()
    reads_bytes = True

    def claims_folder(self, path: Path) -> bool:
        return False

    def table(self, path: str, data: bytes | None = None) -> tuple[pa.Table, dict[str, Any]]:
        """The table and its key-value metadata."""
        raise NotImplementedError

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
        table, meta = self.table(path, data)
        vehicle = embedded_json(meta, META_VEHICLE, path)
        emb_map = embedded_json(meta, META_MAP, path)
        cmap = channel_map or embedded_channel_map(emb_map, path) or fallback_map or ChannelMap()
        signals = table_to_signals(table, path, cmap, sort_time)
        return LoadedLog(signals, self.name, vehicle, emb_map, meta)

    def inventory(self, path: str) -> TableInventory:
        return TableInventory(path, self.name, self.table(path)[0])


class CsvReader(TableReader):
    """CSV (or other delimited text): no metadata."""

    name = "csv"
    suffixes = (".csv", ".txt")

    def table(self, path: str, data: bytes | None = None) -> tuple[pa.Table, dict[str, Any]]:
        return read_csv_table(path, data), {}


class ParquetReader(TableReader):
    """Parquet: the vehicle and map may be in the file's key-value metadata."""

    name = "parquet"
    suffixes = (".parquet", ".pq")
    magic = (b"PAR1",)

    def table(self, path: str, data: bytes | None = None) -> tuple[pa.Table, dict[str, Any]]:
        table, meta = read_parquet_table(path, data)
        return table, meta


CSV = CsvReader()
PARQUET = ParquetReader()
