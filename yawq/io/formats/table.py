"""CSV and Parquet logs: a table of columns mapped to channels by name (see
:mod:`yawq.io.tabular`); a Parquet file may carry the vehicle and the map in its
metadata. A run of several tables (one per sensor, in one folder) is one log when
the map names their files (:data:`TABLE_SET`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from yawq.errors import InputError
from yawq.io.mapping import ChannelMap, embedded_channel_map
from yawq.io.protocol import Inventory, LoadedLog, Suggest, TableInventory
from yawq.io.tabular import (
    META_COLUMNS,
    META_MAP,
    META_VEHICLE,
    embedded_json,
    read_csv_table,
    read_parquet_table,
    table_to_signals,
    tables_to_signals,
)

if TYPE_CHECKING:
    import pyarrow as pa


class TableReader:
    """A tabular format; subclasses say how the table and its metadata are read."""

    name = ""
    suffixes: tuple[str, ...] = ()
    magic: tuple[bytes, ...] = ()
    reads_bytes = True

    @property
    def folder_suffixes(self) -> tuple[str, ...]:
        return self.suffixes

    def claims_folder(self, path: Path) -> bool:
        return False

    def report(self, inv: Inventory, suggest: Suggest) -> dict[str, Any] | None:
        return None

    def render(self, info: dict[str, Any]) -> list[str] | None:
        return None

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
        table = without_yawq_columns(table, meta, cmap, path)
        signals = table_to_signals(table, path, cmap, sort_time)
        return LoadedLog(signals, self.name, vehicle, emb_map, meta)

    def inventory(self, path: str) -> TableInventory:
        return TableInventory(path, self.name, self.table(path)[0])


def without_yawq_columns(
    table: pa.Table, meta: dict[str, Any], cmap: ChannelMap, path: str
) -> pa.Table:
    """An annotated Parquet file (yawq's output) analysed again: yawq's own columns
    (``yawq.columns``) left out, so that the input columns are the table again, but for
    those the map reads (the clock of a resampled log, ``yawq_clock_ns``)."""
    own = embedded_json(meta, META_COLUMNS, path)
    if not own:
        return table
    read = {s.field for s in cmap.channels.values()} | {s.nanosec for s in cmap.channels.values()}
    drop = [c for c in own.values() if c in table.column_names and c not in read]
    return table.drop_columns(drop)


class CsvReader(TableReader):
    """CSV (or other delimited text): no metadata."""

    name = "csv"
    suffixes = (".csv", ".txt")

    @property
    def folder_suffixes(self) -> tuple[str, ...]:
        return (".csv",)  # a folder's text files are notes more often than logs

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


def run_files(folder: Path, cmap: ChannelMap) -> dict[str, Path]:
    """The file of each ``file`` entry of ``cmap`` in ``folder``: its name, or a glob that
    matches exactly one file there (``imu_*.csv``)."""
    found: dict[str, Path] = {}
    for pattern in cmap.files:
        matches = sorted(p for p in folder.glob(pattern) if p.is_file())
        if len(matches) != 1:
            have = sorted(
                p.name for p in folder.iterdir() if p.is_file() and not p.name.startswith(".")
            )
            shown = ", ".join(have[:30]) + (", ..." if len(have) > 30 else "")
            what = (
                f"matches {len(matches)} files ({', '.join(p.name for p in matches)}); name one"
                if matches
                else f"is not in the folder (have: {shown or 'nothing'})"
            )
            raise InputError(f"file '{pattern}' named by the channel map {what}", str(folder))
        found[pattern] = matches[0]
    return found


def holds_run_file(folder: Path, cmap: ChannelMap | None) -> bool:
    """Whether ``folder`` holds a file the map's ``file`` entries name: it is then one run
    of several tables (one log), not a folder of logs."""
    if cmap is None or not cmap.files or not folder.is_dir():
        return False
    return any(p.is_file() for pattern in cmap.files for p in folder.glob(pattern))


class TableSetReader:
    """A folder of tables (CSV, Parquet), one per sensor, that make one run: the map's
    ``file`` entries say which table holds which channel; each table has its own time
    column and rate, and the channels are aligned like message topics."""

    name = "tables"
    suffixes: tuple[str, ...] = ()
    magic: tuple[bytes, ...] = ()
    reads_bytes = False
    folder_suffixes: tuple[str, ...] = ()

    def claims_folder(self, path: Path) -> bool:
        return False  # only with a map naming files (see readers.read_log)

    def report(self, inv: Inventory, suggest: Suggest) -> dict[str, Any] | None:
        return None

    def render(self, info: dict[str, Any]) -> list[str] | None:
        return None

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
        cmap = channel_map or fallback_map
        if cmap is None or not cmap.files:
            raise InputError("a run of several tables needs a map whose entries name files", path)
        files = run_files(Path(path), cmap)
        tables = {}
        for file in dict.fromkeys(files.values()):
            reader = PARQUET if file.suffix.lower() in PARQUET.suffixes else CSV
            tables[str(file)] = reader.table(str(file))[0]
        named = {pattern: str(file) for pattern, file in files.items()}
        signals = tables_to_signals(tables, named, path, cmap, sort_time)
        return LoadedLog(signals, self.name, None, None, {})

    def inventory(self, path: str) -> TableInventory:
        raise InputError("inspect one table of the run at a time", path)


TABLE_SET = TableSetReader()
