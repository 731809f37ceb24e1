"""The annotated Parquet file: every input channel plus the per-sample measures,
states and segments, with the settings that made them in its metadata."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..arrowconv import as_arrow, from_numpy, from_strings
from ..channels import REGISTRY
from ..io.tabular import META_RENAMED, META_VEHICLE, RESERVED_COLUMNS, arrow_path, free_name
from ..measures import STATES, state_index
from ..pipeline import Result
from ..report import settings


def meta_text(text: str) -> str:
    """``text`` as file metadata (Parquet key-value, MCAP Metadata records) holds it:
    valid UTF-8, an undecodable byte of a file name (a lone surrogate) written
    ``\\udce9``, as JSON writes it."""
    return text.encode("utf-8", "backslashreplace").decode("utf-8")


def parquet_meta(obj: dict[str, Any]) -> dict[bytes, bytes]:
    """Parquet key-value metadata (UTF-8): strings as they are, anything else as JSON,
    through :func:`meta_text`."""
    return {
        k.encode(): meta_text(v if isinstance(v, str) else json.dumps(v)).encode("utf-8")
        for k, v in obj.items()
    }


#: Parquet metadata key linking an annotated file to the summary JSON written with it
META_SUMMARY_SHA256 = "yawq.summary_sha256"


def annotated_table(result: Result, summary_sha256: str | None = None) -> pa.Table:
    """Every input channel plus eps_d, eps_n, q, q_s, q_reliable, confidence, state,
    bridged (the state is the minimum segment's, not the sample's own), segment and
    event (−1 outside the events).

    Input columns carried through under a name yawq writes itself (a canonical
    channel or one of :data:`~yawq.io.tabular.ANNOTATION_COLUMNS`) are renamed
    ``input_<name>`` (:func:`~yawq.io.tabular.free_name`); the metadata
    ``yawq.renamed_columns`` maps each new name to the input's.

    ``summary_sha256``: the SHA-256 (hex) of the summary JSON file written
    beside it, recorded as ``yawq.summary_sha256`` so that a reader can tell
    whether the two come from the same run."""
    sig = result.signals
    cols: dict[str, Any] = {"time": sig.time}
    cols.update(sig.channels)
    if result.forces.method != "logged":
        cols["fy_front"] = result.forces.front
        cols["fy_rear"] = result.forces.rear
    renamed = dict(sig.provenance.get("renamed_columns", {}))
    taken = set(cols) | set(sig.passthrough) | RESERVED_COLUMNS
    for name, values in sig.passthrough.items():
        if name in RESERVED_COLUMNS:  # not renamed by the reader (a library caller's Signals)
            new = free_name(name, taken)
            taken.add(new)
            renamed[new] = renamed.pop(name, name)
            name = new
        cols[name] = values
    undefined = np.isnan(result.q_s)
    # dictionary indices follow STATES: 0 under, 1 neutral, 2 over, 3 undefined
    state_idx = state_index(result.state)
    cols["eps_d"] = result.eps_d
    cols["eps_n"] = result.eps_n
    cols["q"] = result.q
    cols["q_s"] = from_numpy(np.asarray(result.q_s, dtype=np.float64), mask=undefined)
    cols["q_reliable"] = result.q_reliable
    cols["confidence"] = result.confidence
    cols["state"] = pa.DictionaryArray.from_arrays(from_numpy(state_idx), from_strings(STATES))
    bridged = result.bridged
    cols["bridged"] = bridged if bridged.size == state_idx.size else np.zeros(state_idx.size, bool)
    cols["segment"] = result.segment.astype(np.int32)
    if result.events is not None:  # the event number of each sample, −1 outside events
        cols["event"] = result.events.sample_event
    # through the buffers: pa.table of NumPy arrays would import pandas (yawq.arrowconv)
    table = pa.table({k: as_arrow(v) for k, v in cols.items()})
    sett = settings(result)
    meta = {
        "yawq.settings": sett,
        META_VEHICLE: result.vehicle.to_dict(),
        "yawq.version": sett["yawq_version"],
        "yawq.source": sig.source,
        "yawq.epsilon": repr(result.options.epsilon),
        "yawq.units": {
            **{c.name: c.unit for c in REGISTRY.values() if c.core},
            **dict.fromkeys(("eps_d", "eps_n", "q", "q_s", "confidence"), "-"),
        },
    }
    if "v_source" in sig.provenance:  # logged | beta | estimated (yawq.lateral)
        meta["yawq.v_source"] = sig.provenance["v_source"]
    if renamed:
        meta[META_RENAMED] = renamed
    if summary_sha256 is not None:
        meta[META_SUMMARY_SHA256] = summary_sha256
    return table.replace_schema_metadata(parquet_meta(meta))


#: Parquet writer settings: zstd, dictionary encoding only for text (state)
#: columns: trying dictionaries on float columns costs time for nothing
def parquet_options(table: pa.Table) -> dict[str, Any]:
    """The ``pq.write_table`` keyword arguments yawq uses for ``table``."""
    text = [
        f.name for f in table.schema if pa.types.is_dictionary(f.type) or pa.types.is_string(f.type)
    ]
    return {"compression": "zstd", "use_dictionary": text}


def write_parquet(table: pa.Table, path: Path) -> None:
    """Parquet with :func:`parquet_options`; a path holding an undecodable byte of a
    file name (not UTF-8, which pyarrow wants) is opened by its bytes."""
    name = str(path)
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        with pa.OSFile(os.fsencode(name), "wb") as f:
            pq.write_table(table, f, **parquet_options(table))
        return
    pq.write_table(table, name, **parquet_options(table))


def summary_matches(annotated: str | Path, summary: str | Path) -> bool:
    """Whether an annotated Parquet file and a summary JSON file were written
    by the same run (the SHA-256 recorded in the one is the other's)."""
    with pa.OSFile(arrow_path(annotated)) as f:
        meta = pq.read_schema(f).metadata or {}
    want = meta.get(META_SUMMARY_SHA256.encode())
    have = hashlib.sha256(Path(summary).read_bytes()).hexdigest()
    return want is not None and want.decode() == have
