"""Canonical logs (time + channels) as Parquet (vehicle embedded) or CSV: what
``yawq simulate`` and ``yawq samples`` write."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.csv as pacsv

from ..errors import UsageError
from ..io.tabular import META_MAP, META_VEHICLE
from ..signals import Signals
from .annotated import parquet_meta, write_parquet
from .atomic import atomic_outputs


def write_csv(table: pa.Table, path: Path) -> None:
    """CSV with a plain (unquoted) header and round-trip float text."""
    with path.open("wb") as fh:
        fh.write((",".join(table.column_names) + "\n").encode())
        pacsv.write_csv(table, fh, pacsv.WriteOptions(include_header=False))


def signals_table(signals: Signals, meta: dict[str, Any]) -> pa.Table:
    """A canonical log table (time + channels) with yawq metadata."""
    cols = {"time": signals.time, **signals.channels}
    return pa.table(cols).replace_schema_metadata(parquet_meta(meta))


def write_log(
    signals: Signals,
    path: Path,
    vehicle: dict[str, Any] | None = None,
    channel_map: dict[str, Any] | None = None,
    extra: dict[str, Any] | None = None,
    inputs: list[str] | None = None,
) -> None:
    """Write canonical channels as ``.parquet`` (vehicle embedded) or ``.csv``."""
    meta: dict[str, Any] = dict(extra or {})
    if vehicle is not None:
        meta[META_VEHICLE] = vehicle
    if channel_map is not None:
        meta[META_MAP] = channel_map
    table = signals_table(signals, meta)
    suffix = path.suffix.lower()
    if suffix not in (".parquet", ".csv"):
        raise UsageError(f"cannot write '{suffix}' logs: use .parquet or .csv ({path})")
    with atomic_outputs(inputs or []) as add:
        if suffix == ".parquet":
            add(path, lambda p: write_parquet(table, p))
        else:
            add(path, lambda p: write_csv(table, p))
