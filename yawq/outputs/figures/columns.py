"""The figures' input: the columns of a :class:`yawq.pipeline.Result`, an annotated
table (:func:`yawq.outputs.annotated.annotated_table`, or the ``*.yawq.parquet`` read
back) or a dict of arrays, as NumPy arrays of one length with the states as the indices
of :data:`yawq.measures.STATES`, and the log's metadata (source, ε, vehicle)."""

from __future__ import annotations

import contextlib
import json
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...measures import STATES, state_index

_CODE = {name: i for i, name in enumerate(STATES)}  # under 0, neutral 1, over 2, undefined 3


def _arrow_column(table: Any, name: str, what: str) -> np.ndarray | None:
    """Column ``name`` (holding ``what``: state, event, ...) as NumPy: nulls NaN, a null
    event -1 (outside events)."""
    import pyarrow as pa

    from ...arrowconv import to_bool, to_f64, to_int64, to_numpy, values

    if name not in table.column_names:
        return None
    col = table.column(name)
    if what == "state" and not pa.types.is_integer(col.type):
        return _arrow_states(col)
    if what == "event" and pa.types.is_integer(col.type):
        ints, nulls = to_int64(col)
        return np.where(nulls, -1, ints)
    if pa.types.is_boolean(col.type):
        return to_bool(col, null=False)
    if pa.types.is_timestamp(col.type):
        ints = col.cast(pa.timestamp("ns")).cast(pa.int64())
        ns = values(ints) if ints.null_count == 0 else to_f64(ints)
        return (ns - ns[0]) / 1e9 if len(ns) else ns.astype(float)
    return to_numpy(col)


def _is_integer_arrow(table: Any, name: str) -> bool:
    import pyarrow as pa

    return bool(pa.types.is_integer(table.schema.field(name).type))


def _arrow_states(col: Any) -> NDArray[np.int8]:
    """A dictionary or string state column → STATES indices, without a per-row loop."""
    import pyarrow as pa
    import pyarrow.compute as pc

    from ...arrowconv import to_int64

    undefined = _CODE["undefined"]
    out = np.full(len(col), undefined, dtype=np.int8)
    pos = 0
    for chunk in col.chunks:
        enc = chunk if pa.types.is_dictionary(chunk.type) else pc.dictionary_encode(chunk)
        names = enc.dictionary.to_pylist()
        lut = np.array([_CODE.get(n, undefined) for n in names] + [undefined], dtype=np.int8)
        idx, nulls = to_int64(enc.indices)
        idx = np.where(nulls, len(names), idx)
        out[pos : pos + len(chunk)] = lut[idx]
        pos += len(chunk)
    return out


def _state_codes(values: Any) -> NDArray[np.int8]:
    """Any state representation → STATES indices (0 under … 3 undefined)."""
    arr = np.asarray(values)
    if arr.dtype.kind in "iu":
        return state_index(arr)
    if arr.dtype.kind in "OUS":
        uniq, inv = np.unique(arr.astype(str), return_inverse=True)
        lut = np.array([_CODE.get(u, _CODE["undefined"]) for u in uniq], dtype=np.int8)
        return lut[inv.reshape(arr.shape)]
    raise TypeError(f"cannot interpret a state column of dtype {arr.dtype}")


def _columns(data: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """(columns as numpy arrays, metadata) from a Table, a Result or a mapping."""
    meta: dict[str, Any] = {}
    cols: dict[str, Any] = {}
    states: NDArray[np.int8] | None = None
    names = ("time", "steer", "yaw_rate", "eps_d", "eps_n", "q", "q_s", "q_reliable", "state",
             "confidence", "event")  # fmt: skip
    if hasattr(data, "signals") and hasattr(data, "q_s"):  # a pipeline Result
        sig = data.signals
        cols = {
            "time": sig.time,
            "steer": sig.get("steer"),
            "yaw_rate": sig.get("yaw_rate"),
            "eps_d": data.eps_d,
            "eps_n": data.eps_n,
            "q": data.q,
            "q_s": data.q_s,
            "q_reliable": data.q_reliable,
            "state": data.state,
            "confidence": data.confidence,
            "event": None if data.events is None else data.events.sample_event,
            "ay": _lateral_acc(data.forces.front, data.forces.rear, data.vehicle.mass),
        }
        meta = {"file": sig.source, "epsilon": data.options.epsilon, "vehicle": data.vehicle.name}
    elif hasattr(data, "column_names") and hasattr(data, "schema"):  # a pyarrow Table
        from ..annotated import yawq_columns

        named = yawq_columns(data)
        for n in names:
            cols[n] = _arrow_column(data, named[n], n) if n in named else None
        cols["ay"] = _table_lateral_acc(data, named)
        if cols["state"] is not None and not _is_integer_arrow(data, named["state"]):
            states = cols.pop("state")  # already STATES indices
        raw = data.schema.metadata or {}
        src = raw.get(b"yawq.source")
        eps = raw.get(b"yawq.epsilon")
        if src:
            meta["file"] = src.decode("utf-8", "replace")
        if eps:
            with contextlib.suppress(ValueError):
                meta["epsilon"] = float(eps.decode())
        with contextlib.suppress(KeyError, ValueError, TypeError, AttributeError):
            meta["vehicle"] = json.loads(raw[b"yawq.settings"])["vehicle"]["name"]
    elif isinstance(data, Mapping):
        cols = {n: data.get(n) for n in (*names, "ay")}
    else:
        raise TypeError("figure() takes a pyarrow Table, a yawq Result or a dict of arrays")

    if cols.get("time") is None or (states is None and cols.get("state") is None):
        raise ValueError("figure() needs at least the columns 'time' and 'state'")
    out: dict[str, np.ndarray] = {"time": np.asarray(cols["time"], dtype=np.float64)}
    size = out["time"].size
    out["state"] = states if states is not None else _state_codes(cols["state"])
    for c in ("steer", "yaw_rate", "ay", "eps_d", "eps_n", "q"):
        v = cols.get(c)
        out[c] = np.full(size, np.nan) if v is None else np.asarray(v, dtype=np.float64)
    qs = cols.get("q_s")
    if qs is None:  # derive from the state
        qs = np.array([-1.0, 0.0, 1.0, np.nan])[out["state"]]
    out["q_s"] = np.asarray(qs, dtype=np.float64)
    rel = cols.get("q_reliable")
    out["q_reliable"] = np.ones(size, bool) if rel is None else np.asarray(rel, dtype=bool)
    conf = cols.get("confidence")
    out["confidence"] = np.full(size, np.nan) if conf is None else np.asarray(conf, np.float64)
    ev = cols.get("event")
    out["event"] = np.full(size, -1, np.int64) if ev is None else np.asarray(ev, np.int64)
    for c, v in out.items():
        if v.shape != (size,):
            raise ValueError(f"column '{c}' has {v.size} values, 'time' has {size}")
    return out, meta


def _lateral_acc(front: Any, rear: Any, mass: Any) -> np.ndarray | None:
    """a_y = (F_yf + F_yr)/m, the lateral acceleration the events are found on."""
    if front is None or rear is None or not isinstance(mass, int | float) or mass <= 0:
        return None
    with np.errstate(invalid="ignore"):
        return (np.asarray(front, np.float64) + np.asarray(rear, np.float64)) / float(mass)


def _table_lateral_acc(table: Any, named: dict[str, str]) -> np.ndarray | None:
    """An annotated table's a_y: from its axle forces and the vehicle's mass in its
    metadata (as the analysis had it), else its ``ay`` channel (``named``: the column
    of each role, :func:`yawq.outputs.annotated.yawq_columns`)."""
    from ...io.tabular import META_VEHICLE

    def col(role: str) -> np.ndarray | None:
        return _arrow_column(table, named[role], role) if role in named else None

    mass = None
    with contextlib.suppress(KeyError, ValueError, TypeError, AttributeError):
        mass = json.loads((table.schema.metadata or {})[META_VEHICLE.encode()])["mass"]
    ay = _lateral_acc(col("fy_front"), col("fy_rear"), mass)
    return ay if ay is not None else col("ay")
